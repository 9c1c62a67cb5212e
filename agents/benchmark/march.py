"""Benchmark of mountain_march_v0: the figures of :mod:`antmarch.agents.benchmark.envs`, on the march.

``bench_mountain_march()`` returns one JSON-able dict; ``antmarch bench --env mountain-march``
calls it (``--json`` prints it as one JSON object). Agent-steps/s at 10, 100 and 1000 agents (columns of at most 100), the API
floor, the peers where installed, rgb_array frames/s of the top-down and the perspective view,
the peak RSS of a fresh process running only the env, and the JIT warm-up.
"""

from __future__ import annotations

from collections.abc import Sequence

from antmarch.agents.benchmark.envs import bench_env

__all__ = ["bench_mountain_march"]


def _columns(n_agents: int) -> dict:
    """n_groups and n_followers for about ``n_agents`` agents: groups of at most 100."""
    groups = max(1, -(-n_agents // 100))
    return {"n_groups": groups, "n_followers": max(0, n_agents // groups - 1)}


def bench_mountain_march(
    runs: int = 5,
    steps_per_run: int = 200,
    seed: int = 0,
    counts: Sequence[int] = (10, 100, 1000),
    frames: int = 30,
    render_size: int = 600,
    peers: bool = True,
    rss: bool = True,
    terrain: str = "paper",
) -> dict:
    """Run the benchmark on ``terrain``; see :mod:`antmarch.agents.benchmark.envs` for each figure."""
    return bench_env(
        "antmarch.envs.mountain_march_v0",
        _columns,
        ("topdown", "perspective"),
        {"terrain": terrain},
        {"agent_steps_per_s_at_1000": 500_000},
        runs=runs,
        steps_per_run=steps_per_run,
        seed=seed,
        counts=counts,
        frames=frames,
        render_size=render_size,
        peers=peers,
        rss=rss,
        env_kwargs={"terrain": terrain},
    )
