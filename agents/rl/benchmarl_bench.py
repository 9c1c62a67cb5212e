"""BenchMARL MAPPO on a benchmark task's training episodes, and its policy as a benchmark team (extra ``rl``).

:class:`TaskEpisodes` is a PettingZoo parallel env whose every episode is one training episode of
a :class:`~antmarch.agents.benchmark.suite.BenchTask` (the map, start and reset options of a
training seed drawn from its own seeded generator, reset with that seed), so a library that
resets envs with no options of its own still trains on the task's training seeds only.
:class:`BenchmarkTask` is the BenchMARL task over it (:class:`~antmarch.agents.rl.benchmarl_task.AntmarchTask`
with that env), for tasks that expose every agent.

:func:`train_mappo` runs BenchMARL's MAPPO on it for a budget of frames (env steps) with the
discrete actions (``Discrete(9)``: BenchMARL's MAPPO learns them far sooner than Gaussian
ones at a small budget), and exports the trained policy, its groups and its training curve to
one file. :class:`MarlPolicy` plays that file as a benchmark team (``benchmarl:PATH``): each
group's policy acts for the group's agents alive, in the evaluation env's own action space (a
discrete move is handed to a continuous env as the same velocity fraction).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from benchmarl.experiment.callback import Callback
from pettingzoo.utils.wrappers import BaseParallelWrapper

from antmarch.agents.benchmark.suite import BenchTask, get_task
from antmarch.agents.output.files import atomic_output
from antmarch.agents.rl.benchmarl_task import AntmarchTask
from antmarch.envs.common.actions import DISCRETE_DIRECTIONS
from antmarch.planners.errors import InputError, MissingFileError

__all__ = ["BenchmarkTask", "MarlPolicy", "TaskEpisodes", "train_mappo"]

FORMAT = 1


def _make(task: BenchTask, kwargs: dict, extra: dict):
    from antmarch.envs.registry import get as get_spec

    return get_spec(task.env).parallel_env(**kwargs, **extra)


class TaskEpisodes(BaseParallelWrapper):
    """The env of ``task``'s training episodes (see the module docstring).

    seed: seeds the draw of the training seeds; a reset with a seed draws from a generator
        seeded with it instead. extra: env kwargs added to the task's (``continuous_actions``).
    """

    def __init__(self, task: BenchTask, seed: int = 0, **extra: Any) -> None:
        self.task = task
        self._extra = dict(extra)
        self._draw_seed = int(seed)
        self._rng = np.random.default_rng([self._draw_seed, len(task.train_seeds)])
        self._kwargs, _ = task.episode(task.train_seeds[0], train=True)
        super().__init__(_make(task, self._kwargs, self._extra))
        self.possible_agents = list(self.env.possible_agents)
        self.metadata = self.env.metadata
        self.render_mode = getattr(self.env, "render_mode", None)

    def reset(self, seed: int | None = None, options: dict | None = None):
        if options:
            raise InputError(f"options: the task's episodes set their own, got {options!r}")
        if seed is not None:
            self._rng = np.random.default_rng([int(seed), len(self.task.train_seeds)])
        train_seed = int(self._rng.choice(self.task.train_seeds))
        kwargs, task_options = self.task.episode(train_seed, train=True)
        if kwargs != self._kwargs:  # another map, start or goal: a fresh env
            env = _make(self.task, kwargs, self._extra)
            if list(env.possible_agents) != self.possible_agents:
                raise InputError(
                    f"{self.task.id}: training seed {train_seed} has other agents than the first"
                )
            self.env.close()
            self.env, self._kwargs = env, kwargs
        return self.env.reset(seed=train_seed, options=task_options)

    @property
    def agents(self) -> list[str]:
        return self.env.agents


class BenchmarkTask(AntmarchTask):
    """BenchMARL's task of benchmark task ``task_id``'s training episodes, every agent exposed."""

    def __init__(self, name: str, config: dict[str, Any] | None = None) -> None:
        config = dict(config or {})
        task = get_task(config.get("bench_task", ""))
        if task.exposed != "*":
            raise InputError(
                f"{task.id}: exposes {task.exposed!r}; BenchMARL trains every agent, so it needs a task "
                "that exposes every agent ('*')"
            )
        config.setdefault("max_cycles", task.max_cycles)
        config.setdefault("draw_seed", 0)
        super().__init__(name, config)

    @classmethod
    def of_task(cls, task_id: str, seed: int = 0) -> BenchmarkTask:
        task = get_task(task_id)
        from antmarch.envs.registry import get as get_spec

        return cls(get_spec(task.env).benchmarl, {"bench_task": task_id, "draw_seed": int(seed)})

    def _make_env(self, config: dict[str, Any]):
        extra = {k: v for k, v in config.items() if k not in ("bench_task", "draw_seed", "max_cycles")}
        return TaskEpisodes(get_task(config["bench_task"]), int(config["draw_seed"]), **extra)


def _experiment(task: BenchmarkTask, frames: int, batch: int, seed: int, folder: str, callbacks: list):
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = frames
    config.on_policy_collected_frames_per_batch = batch
    config.on_policy_n_envs_per_worker = 1
    config.on_policy_minibatch_size = max(1, batch // 4)
    config.on_policy_n_minibatch_iters = 4
    config.prefer_continuous_actions = False
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.loggers = []
    config.create_json = False
    config.evaluation = False
    config.render = False
    config.checkpoint_at_end = False
    config.checkpoint_interval = 0
    config.save_folder = folder
    return Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=seed,
        config=config,
        callbacks=callbacks,
    )


class CurveCallback(Callback):
    """One row per collected batch: frames so far, the mean return of the agents' episodes it ended."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict[str, float]] = []
        self.started = time.perf_counter()

    def on_batch_collected(self, batch) -> None:
        frames = int(self.experiment.total_frames)  # already counts this batch
        returns = []
        for group in self.experiment.group_map:
            done = batch.get(("next", group, "done"), None)
            ret = batch.get(("next", group, "episode_reward"), None)
            if done is None or ret is None:
                continue
            done = done.reshape(-1).numpy().astype(bool)
            returns.extend(ret.reshape(-1).numpy()[done].tolist())
        self.rows.append(
            {
                "env_steps": frames,
                "train_s": round(time.perf_counter() - self.started, 3),
                "return": float(np.mean(returns)) if returns else None,
                "agent_episodes": len(returns),
            }
        )


def train_mappo(
    task_id: str, out: str | os.PathLike, *, frames: int, seed: int = 0, batch: int = 2000
) -> dict[str, Any]:
    """BenchMARL MAPPO on ``task_id``'s training episodes for ``frames`` env steps, exported to ``out``.

    The file holds the groups' policy (torch), the groups, the discrete move table, the training
    record and curve (one row per collected batch); :class:`MarlPolicy` plays it.
    """
    import tempfile

    import torch

    for name, value in (("frames", frames), ("batch", batch)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise InputError(f"{name}: must be a positive integer, got {value!r}")
    torch.set_num_threads(1)
    task = BenchmarkTask.of_task(task_id, seed)
    curve = CurveCallback()
    with tempfile.TemporaryDirectory() as folder:
        experiment = _experiment(task, frames, batch, seed, folder, [curve])
        curve.started = time.perf_counter()
        experiment.run()
        seconds = time.perf_counter() - curve.started
    rows = curve.rows
    record = {
        "format": FORMAT,
        "library": "BenchMARL MAPPO",
        "task": task_id,
        "seed": int(seed),
        "budget_env_steps": int(frames),
        "env_steps": int(experiment.total_frames),
        "frames_per_batch": int(batch),
        "train_seconds": seconds,
        "actions": "Discrete(9)",
        "reward": "the env's reward terms at their default weights, no shaping",
    }
    payload = {
        "record": record,
        "curve": rows,
        "group_map": {g: list(a) for g, a in experiment.group_map.items()},
        "policy": experiment.policy,
        "moves": DISCRETE_DIRECTIONS.copy(),
    }
    with atomic_output(Path(out)) as tmp:
        torch.save(payload, tmp)
    return {**record, "curve": rows}


class MarlPolicy:
    """Plays a file of :func:`train_mappo` for the agents of its groups (see the module docstring)."""

    reads_observations = True
    name = "mappo"

    def __init__(self, path: str | os.PathLike) -> None:
        try:
            import torch
            from tensordict import TensorDict
            from torchrl.envs.utils import ExplorationType, set_exploration_type
        except ImportError as exc:
            raise InputError(
                f"benchmarl:PATH needs the 'rl' extra (torch, TorchRL), missing {exc.name!r}"
            ) from None
        # one thread: on a few shared cores, more make a small MLP's every call far slower
        torch.set_num_threads(1)
        self.path = Path(path)
        if not self.path.is_file():
            raise MissingFileError(f"BenchMARL policy file not found: {str(self.path)!r}")
        try:
            data = torch.load(self.path, weights_only=False)
        except Exception as exc:  # noqa: BLE001 - any unpickling failure: not our file
            raise InputError(f"{str(self.path)!r} is not a BenchMARL policy file: {exc}") from None
        if not isinstance(data, dict) or data.get("record", {}).get("format") != FORMAT:
            raise InputError(f"{str(self.path)!r} is not a BenchMARL policy file of format {FORMAT}")
        self.record = data["record"]
        self.group_map: dict[str, list[str]] = data["group_map"]
        self.policy = data["policy"]
        self.moves = np.asarray(data["moves"], dtype=np.float32)
        self._where = {a: (g, i) for g, agents in self.group_map.items() for i, a in enumerate(agents)}
        self._torch, self._td = torch, TensorDict
        self._mode = lambda: set_exploration_type(ExplorationType.DETERMINISTIC)
        self.continuous = True

    def __reduce__(self):
        return (self.__class__, (self.path,))

    def reset(self, env: Any = None, seed: int | None = None) -> None:
        if env is not None:
            space = env.action_space(env.possible_agents[0])
            self.continuous = getattr(space, "shape", None) == (2,)
            obs_space = env.observation_space(env.possible_agents[0])
            missing = [a for a in env.possible_agents if a not in self._where]
            if missing:
                raise InputError(f"{str(self.path)!r}: its groups have no agent {missing[0]!r}")
            self._obs_dim = int(obs_space.shape[0])

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray:
        agents = list(agents)
        obs = np.asarray(observations, dtype=np.float32)
        if obs.shape[0] != len(agents) or obs.ndim != 2:
            raise InputError(f"observations: expected ({len(agents)}, D), got {obs.shape}")
        for a in agents:
            if a not in self._where:
                raise InputError(f"{str(self.path)!r}: agent {a!r} is in none of its groups")
        torch = self._torch
        source: dict[str, Any] = {}
        for g, members in self.group_map.items():
            block = np.zeros((len(members), obs.shape[1]), dtype=np.float32)
            mask = np.zeros(len(members), dtype=bool)
            for row, a in enumerate(agents):
                grp, i = self._where[a]
                if grp == g:
                    block[i] = obs[row]
                    mask[i] = True
            source[g] = self._td(
                {"observation": torch.from_numpy(block), "mask": torch.from_numpy(mask)},
                batch_size=[len(members)],
            )
        td = self._td(source, batch_size=[])
        with torch.no_grad(), self._mode():
            td = self.policy(td)
        moves = np.empty(len(agents), dtype=np.int64)
        for row, a in enumerate(agents):
            g, i = self._where[a]
            moves[row] = int(td.get((g, "action"))[i].reshape(-1)[0])
        if not self.continuous:
            return moves
        return self.moves[moves]

    def act(self, agent: str, observation: np.ndarray, env: Any = None):
        return self.act_batch([agent], np.asarray(observation)[None])[0]
