"""RLlib PPO (new API stack) on the leaders of evacuation_v0, the followers scripted inside the env.

    python examples/rllib_ppo.py --iterations 20

Needs the ``rl`` extra (``pip install torch==2.13.0 -e ".[rl]"``). This is RLlib's own recipe for
a PettingZoo parallel env, with nothing in between: ``ParallelPettingZooEnv`` over a
``ScriptedAgents`` env (ScriptedFollower drives every ``follower_*``; the leaders are exposed),
one policy shared by the leaders, sampling in the driver process.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from antmarch.agents.cli.parser import Parser
from antmarch.agents.policies import ScriptedFollower
from antmarch.agents.team import ScriptedAgents
from antmarch.envs import evacuation_v0

ENV_NAME = "antmarch_evacuation_leaders"


def make_env(config: dict):
    """The RLlib env: ``config`` may set ``n_groups``, ``n_followers``, ``max_cycles``, ``render_mode``."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    env = evacuation_v0.parallel_env(
        n_groups=config.get("n_groups", 2),
        n_followers=config.get("n_followers", 3),
        max_cycles=config.get("max_cycles", 200),
        render_mode=config.get("render_mode"),
    )
    return ParallelPettingZooEnv(ScriptedAgents(env, {"follower_*": ScriptedFollower()}))


def ppo_config(env_config: dict, batch: int, seed: int):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_env)
    return (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_config)
        .env_runners(num_env_runners=0, rollout_fragment_length=batch // 2)
        .learners(num_learners=0)
        .multi_agent(policies={"leader"}, policy_mapping_fn=lambda agent_id, *args, **kwargs: "leader")
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={"leader": RLModuleSpec()}))
        .training(train_batch_size_per_learner=batch, minibatch_size=batch // 2, num_epochs=2)
        .debugging(seed=seed)
    )


def main(argv: Sequence[str] | None = None) -> dict:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--batch", type=int, default=1000, help="env steps per training iteration")
    parser.add_argument("--groups", type=int, default=2)
    parser.add_argument("--followers", type=int, default=3)
    parser.add_argument("--max-cycles", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    import ray

    env_config = {"n_groups": args.groups, "n_followers": args.followers, "max_cycles": args.max_cycles}
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        algo = ppo_config(env_config, args.batch, args.seed).build_algo()
        start = time.perf_counter()
        for i in range(args.iterations):
            result = algo.train()
            runners = result["env_runners"]
            print(
                f"iteration {i + 1}: {int(runners['num_env_steps_sampled_lifetime'])} env steps, "
                f"{int(runners['num_episodes_lifetime'])} episodes, "
                f"mean return {runners.get('episode_return_mean', float('nan')):.3f}"
            )
        elapsed = time.perf_counter() - start
        algo.stop()
    finally:
        if started:
            ray.shutdown()
    return {
        "env_steps": int(runners["num_env_steps_sampled_lifetime"]),
        "episodes": int(runners["num_episodes_lifetime"]),
        "episode_return_mean": float(runners.get("episode_return_mean", float("nan"))),
        "seconds": elapsed,
    }


if __name__ == "__main__":
    main()
