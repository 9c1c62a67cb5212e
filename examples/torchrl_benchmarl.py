"""evacuation_v0 in TorchRL (``PettingZooWrapper``) and MAPPO on it in BenchMARL.

    python examples/torchrl_benchmarl.py --frames 6000

Needs the ``rl`` extra (``pip install torch==2.13.0 -e ".[rl]"``). TorchRL takes the env as it is:
``PettingZooWrapper(env=..., use_mask=True)`` (agents leave the env early, so the masks say who
is still in), the groups ``leader`` and ``follower_<g>``, the flat infos as tensors.
BenchMARL runs an env it does not ship through a task class; ``AntmarchTask`` is that class.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence

from antmarch.agents.cli.parser import Parser
from antmarch.envs import evacuation_v0


def torchrl_env(seed: int = 0, **kwargs):
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    return PettingZooWrapper(env=evacuation_v0.parallel_env(**kwargs), use_mask=True, seed=seed)


def benchmarl_experiment(frames: int, batch: int, seed: int, folder: str, **kwargs):
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from antmarch.agents.rl.benchmarl_task import AntmarchTask

    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = frames
    config.on_policy_collected_frames_per_batch = batch
    config.on_policy_n_envs_per_worker = 1
    config.on_policy_minibatch_size = max(1, batch // 2)
    config.on_policy_n_minibatch_iters = 2
    config.sampling_device = config.train_device = "cpu"
    config.loggers = []
    config.create_json = False
    config.evaluation = False
    config.render = False
    config.checkpoint_at_end = False
    config.save_folder = folder
    return Experiment(
        task=AntmarchTask.evacuation(**kwargs),
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=seed,
        config=config,
    )


def main(argv: Sequence[str] | None = None) -> dict:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6000, help="env steps BenchMARL trains for")
    parser.add_argument("--batch", type=int, default=1000, help="env steps per training iteration")
    parser.add_argument("--followers", type=int, default=3)
    parser.add_argument("--max-cycles", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    from torchrl.envs.utils import check_env_specs

    kwargs = {"n_groups": 1, "n_followers": args.followers, "max_cycles": args.max_cycles}
    env = torchrl_env(seed=args.seed, **kwargs)
    check_env_specs(env)
    rollout = env.rollout(args.max_cycles + 5, break_when_any_done=False)
    print(f"TorchRL: groups {env.group_map}; a rollout of {rollout.batch_size[0]} steps")
    with tempfile.TemporaryDirectory() as folder:
        experiment = benchmarl_experiment(args.frames, args.batch, args.seed, folder, **kwargs)
        start = time.perf_counter()
        experiment.run()
        elapsed = time.perf_counter() - start
    print(f"BenchMARL MAPPO: {experiment.total_frames} frames in {elapsed:.1f} s")
    return {"rollout": rollout, "frames": int(experiment.total_frames), "seconds": elapsed}


if __name__ == "__main__":
    main()
