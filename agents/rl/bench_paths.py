"""SB3 PPO through SuperSuit, the native vector env and the batched one, timed in one run (extra ``rl``).

:func:`time_paths` trains the same PPO (same seed, same env, same hyperparameters) through each
vector env: SuperSuit's, the native :class:`~antmarch.agents.rl.vec_env.ArrayVecEnv` and, when
given, the :class:`~antmarch.agents.rl.vec_env.BatchedVecEnv` on the batched API. Their runs
alternate so that all see the same load, and each run's wall time is split into where it goes:
stepping the vector env (``step_wait``: the env, the scripted agents and, on SuperSuit's path,
the per-agent dicts), PPO's own work while collecting (the policy's forward pass, the rollout
buffer) and PPO's update (``train``: the gradient epochs).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

__all__ = ["time_paths"]


def _timed_run(
    make_vec: Callable[[], Any], copies: int, timesteps: int, seed: int, ppo_kwargs: dict
) -> dict[str, float]:
    from stable_baselines3 import PPO

    vec = make_vec()
    spent = {"env": 0.0, "update": 0.0}
    step_wait = vec.step_wait

    def timed_step_wait():
        t0 = time.perf_counter()
        try:
            return step_wait()
        finally:
            spent["env"] += time.perf_counter() - t0

    vec.step_wait = timed_step_wait
    model = PPO("MlpPolicy", vec, seed=seed, device="cpu", verbose=0, **ppo_kwargs)
    train = model.train

    def timed_train():
        t0 = time.perf_counter()
        try:
            return train()
        finally:
            spent["update"] += time.perf_counter() - t0

    model.train = timed_train
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - t0
    vec.close()
    env_steps = model.num_timesteps * copies / vec.num_envs
    return {
        "wall_s": wall,
        "env_steps": env_steps,
        "env_steps_per_s": env_steps / wall,
        "env_s": spent["env"],
        "update_s": spent["update"],
        "collect_other_s": wall - spent["env"] - spent["update"],
        "env_only_env_steps_per_s": env_steps / spent["env"],
    }


def time_paths(
    env_fn: Callable[[], Any],
    n_envs: int,
    timesteps: int,
    seed: int = 0,
    runs: int = 3,
    batched: Callable[[], Any] | None = None,
    **ppo_kwargs: Any,
) -> dict[str, Any]:
    """Each path ``runs`` times, alternating; per path the runs and their medians, and the ratios.

    ``batched`` makes the batched path's vector env (a ``BatchedVecEnv`` of ``n_envs`` copies of
    the env ``env_fn`` makes, with the same agents scripted); without it two paths are timed.
    ``ratio_env_steps_per_s`` and ``ratio_env_only`` are the native path's over SuperSuit's (its
    training rate, and its vector env's stepping alone), ``batched_ratio_*`` the batched path's.
    """
    from antmarch.agents.rl.sb3 import make_vec_env
    from antmarch.agents.rl.vec_env import ArrayVecEnv

    makers = {
        "supersuit": lambda: make_vec_env(env_fn, n_envs=n_envs),
        "native": lambda: ArrayVecEnv(env_fn, n_envs=n_envs),
    }
    if batched is not None:
        makers["batched"] = batched
    out: dict[str, Any] = {name: [] for name in makers}
    for r in range(runs):
        for name, make in makers.items():
            out[name].append(_timed_run(make, n_envs, timesteps, seed + r, dict(ppo_kwargs)))
    for name in makers:
        out[f"{name}_median"] = {k: statistics.median(run[k] for run in out[name]) for k in out[name][0]}
    s = out["supersuit_median"]
    for name in makers.keys() - {"supersuit"}:
        m = out[f"{name}_median"]
        prefix = "" if name == "native" else f"{name}_"
        out[f"{prefix}ratio_env_steps_per_s"] = m["env_steps_per_s"] / s["env_steps_per_s"]
        out[f"{prefix}ratio_env_only"] = m["env_only_env_steps_per_s"] / s["env_only_env_steps_per_s"]
    n = out["native_median"]
    out["native_bound_if_env_free"] = s["wall_s"] / (n["update_s"] + n["collect_other_s"])
    return out
