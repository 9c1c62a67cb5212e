"""Benchmark of mountain_march_v0: agent-steps/s through the parallel API, frames/s, memory, JIT warm-up.

``bench_mountain_march()`` returns one JSON-able dict; ``antmarch bench --env mountain-march``
calls it, and ``python -m antmarch.agents.bench_march [--json]`` runs it alone.

- ``jit_warmup_s``: the first env construction, reset and step in this process (numba
  compiles, or loads its cache), and the first frame of each view.
- ``steps``: for 10, 100 and 1000 agents, random continuous actions through ``env.step`` (the
  dict of actions built per step, as a caller would), as medians over ``runs`` runs of
  ``steps_per_run`` steps after a reset; agent-steps/s counts the agents actually stepped.
- ``render``: rgb_array frames/s of each view at the largest agent count, the background
  (drawn once per reset) excluded, medians over ``runs``.
- ``rss_mb``: the peak resident memory of this process after the largest env has run.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["bench_mountain_march", "main", "print_text"]


def _layout(n_agents: int) -> tuple[int, int]:
    """(n_groups, n_followers) for about ``n_agents`` agents: groups of at most 100."""
    groups = max(1, int(np.ceil(n_agents / 100)))
    return groups, max(0, n_agents // groups - 1)


def _make(n_agents: int, terrain: str, **kw: Any):
    from antmarch.envs import mountain_march_v0

    groups, followers = _layout(n_agents)
    return mountain_march_v0.parallel_env(
        terrain=terrain, n_groups=groups, n_followers=followers, max_cycles=10**9, **kw
    )


def _steps_per_s(env, seed: int, steps: int) -> float:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n = len(env.possible_agents)
    actions = rng.uniform(-1.0, 1.0, (steps, n, 2)).astype(np.float32)
    done = 0
    t0 = time.perf_counter()
    for k in range(steps):
        agents = env.agents
        if not agents:
            break
        env.step(dict(zip(agents, actions[k, : len(agents)])))
        done += len(agents)
    return done / (time.perf_counter() - t0)


def bench_mountain_march(
    counts: Sequence[int] = (10, 100, 1000),
    runs: int = 5,
    steps_per_run: int = 200,
    frames: int = 30,
    terrain: str = "paper",
    render_size: int = 600,
    seed: int = 0,
) -> dict:
    """Run the benchmark; see the module docstring for what each figure means."""
    if runs < 1 or steps_per_run < 1 or frames < 1 or not counts:
        raise ValueError("runs, steps_per_run, frames: must be >= 1, and counts non-empty")
    t0 = time.perf_counter()
    env = _make(10, terrain)
    env.reset(seed=seed)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    warm = {"env": time.perf_counter() - t0}
    for view in ("topdown", "perspective"):
        t0 = time.perf_counter()
        env.unwrapped.frame(view)
        warm[view] = time.perf_counter() - t0
    env.close()

    rows = []
    for count in counts:
        env = _make(count, terrain)
        _steps_per_s(env, seed, min(20, steps_per_run))  # warm-up run
        rates = [_steps_per_s(env, seed + r, steps_per_run) for r in range(runs)]
        median = statistics.median(rates)
        rows.append(
            {
                "agents": len(env.possible_agents),
                "agent_steps_per_s": median,
                "steps_per_s": median / len(env.possible_agents),
                "runs": rates,
            }
        )
    render = {}
    env = _make(counts[-1], terrain, render_mode="rgb_array", render_size=render_size)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        env.step(dict(zip(env.agents, rng.uniform(-1, 1, (len(env.agents), 2)).astype(np.float32))))
    for view in ("topdown", "perspective"):
        shape = env.unwrapped.frame(view).shape  # draws the background
        rates = []
        for _ in range(runs):
            t0 = time.perf_counter()
            for _ in range(frames):
                env.unwrapped.frame(view)
            rates.append(frames / (time.perf_counter() - t0))
        render[view] = {"frames_per_s": statistics.median(rates), "shape": list(shape), "runs": rates}
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "env": "mountain-march",
        "terrain": terrain,
        "jit_warmup_s": warm,
        "steps": rows,
        "render": {"agents": len(env.possible_agents), **render},
        "rss_mb": rss_mb,
        "goal": {"agent_steps_per_s_at_1000": 500_000},
    }


def print_text(result: dict, args: Any = None) -> None:
    """The benchmark as a small table."""
    w = result["jit_warmup_s"]
    print(
        f"mountain-march on {result['terrain']}: JIT warm-up {w['env']:.2f} s "
        f"(first frames: top-down {w['topdown']:.2f} s, perspective {w['perspective']:.2f} s)"
    )
    print(f"{'agents':>8} {'agent-steps/s':>15} {'steps/s':>10}")
    for row in result["steps"]:
        print(f"{row['agents']:>8} {row['agent_steps_per_s']:>15,.0f} {row['steps_per_s']:>10,.1f}")
    r = result["render"]
    for view in ("topdown", "perspective"):
        shape = "x".join(map(str, r[view]["shape"][:2]))
        print(f"rgb_array {view} at {r['agents']} agents ({shape}): {r[view]['frames_per_s']:,.0f} frames/s")
    print(f"peak RSS {result['rss_mb']:.0f} MB")


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Benchmark mountain_march_v0.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--steps", type=int, default=200, help="steps per run")
    p.add_argument("--terrain", default="paper")
    a = p.parse_args(argv)
    result = bench_mountain_march(runs=a.runs, steps_per_run=a.steps, terrain=a.terrain)
    if a.json:
        sys.stdout.write(json.dumps(result) + "\n")
    else:
        print_text(result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
