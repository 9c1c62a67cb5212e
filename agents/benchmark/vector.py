"""``antmarch bench --vector``: throughput and memory of the batched API (:mod:`antmarch.envs.vector`).

The figures (medians over ``runs`` runs of ``steps`` steps, each run after a reset and one
warm-up step; random actions drawn before the clock starts):

- ``cases``: agent-steps/s of ``VectorEnv.step`` (observations, rewards, flags and the alive
  mask written into the batch's arrays; nothing per agent in Python) for each case of each
  env's bench defaults (``BenchDefaults.vector_cases``: the evacuation at 4 copies x 1000
  agents and 64 x 10, and the march at 4 x 1000). An agent-step is one live
  agent stepped once. Each case gives ``per_core`` (the figure over the cores its threads could
  use), ``one_thread_agent_steps_per_s`` (the same batch on one thread), ``fused`` (stepped by
  the batch kernel), ``kernel_share`` (the share of a step spent in calls of the env's step
  kernels, ``BenchDefaults.step_kernels``, dispatch included, from a run on one thread with those calls timed, so the figure
  beside it is not slowed by the timing) and the load average (1 min) before and after: the
  machine may be shared.
- ``supersuit``: env-steps/s at 8 copies of the 10-agent env whose bench defaults set
  ``vector_peers`` (the evacuation) of SuperSuit's vector env
  (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` over ``black_death_v3``: the
  PettingZoo SB3 recipe, :func:`~antmarch.agents.rl.sb3.make_vec_env`), of the SB3 vector env on
  the batched API (:class:`~antmarch.agents.rl.vec_env.BatchedVecEnv`) and of ``VectorEnv``
  itself, their runs alternating; ``ratio`` and ``raw_ratio`` are the median per-run ratios
  to SuperSuit's. Each side of a run repeats its episode of ``steps`` steps (from the same
  reset, timed without the resets) until it has stepped :data:`MIN_RUN_SECONDS`, so a short
  wait for a busy machine's scheduler cannot swing a ratio. Needs the ``rl`` extra; left out
  (with the reason) without it.
- ``rss_mb``: the peak resident memory (VmHWM) of a fresh Python process that imports the batched
  API, builds the first case of that env (the evacuation at 4 x 1000), resets it and runs
  ``steps`` steps.

``goals`` holds the issue's targets beside them.
"""

from __future__ import annotations

import os
import re
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from antmarch.agents.benchmark.consumers import KernelClock
from antmarch.agents.benchmark.memory import PROBE_PRELUDE, run_probe
from antmarch.envs.registry import EnvSpec, registered
from antmarch.planners.errors import InputError

__all__ = ["GOALS", "run", "run_vector_bench", "vector_cases"]

# The figures of the batched API itself, beside each case's goal (see goals()).
PEER_GOALS = {"ratio_to_supersuit_10x8": 10.0, "rss_mb_4x1000": 400}
PEER_COPIES, PEER_AGENTS = 8, 10  # SuperSuit's vector env is compared at 8 copies of 10 agents


def _module_name(spec: EnvSpec) -> str:
    return spec.module_name


def _goal_key(spec: EnvSpec, copies: int, agents: int) -> str:
    return f"{re.sub(r'_v[0-9]+$', '', _module_name(spec))}_{copies}x{agents}_agent_steps_per_s"


def vector_cases() -> list[tuple[EnvSpec, int, int, float]]:
    """(spec, copies, agents per copy, goal) of every case the registered envs' bench defaults name."""
    return [
        (spec, copies, agents, goal)
        for spec in registered()
        if spec.bench is not None
        for copies, agents, goal in spec.bench.vector_cases
    ]


def goals() -> dict[str, float]:
    """The goal of every case (``<env>_<copies>x<agents>_agent_steps_per_s``) and of the peers' figures."""
    return {**{_goal_key(s, c, a): g for s, c, a, g in vector_cases()}, **PEER_GOALS}


GOALS = goals()


def _spec_of(name: str) -> EnvSpec:
    """The registered env whose versioned module is ``name`` and that has bench defaults."""
    for spec in registered():
        if _module_name(spec) == name and spec.bench is not None:
            return spec
    raise InputError(f"--vector: no env module {name!r} with bench defaults")


def _peer_spec() -> EnvSpec:
    """The env compared with SuperSuit and measured for memory (``BenchDefaults.vector_peers``)."""
    for spec in registered():
        if spec.bench is not None and spec.bench.vector_peers and spec.bench.vector_cases:
            return spec
    raise InputError("--vector: no registered env's bench defaults set vector_peers")


def _layout(name: str, agents: int) -> dict:
    """The env's kwargs for about ``agents`` agents per copy, as ``antmarch bench --env`` lays them
    out: its registry entry's bench defaults (``name`` is the env's versioned module's)."""
    b = _spec_of(name).bench
    return {**b.env_kwargs, **b.layout(agents)}


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def _actions(vec: Any, rng: np.random.Generator, steps: int) -> np.ndarray:
    if vec.continuous:
        return rng.uniform(-1, 1, (steps, vec.num_envs, vec.num_agents, 2)).astype(np.float32)
    return rng.integers(0, 9, (steps, vec.num_envs, vec.num_agents))


def _timed_run(vec: Any, seed: int, steps: int) -> tuple[float, int]:
    """(seconds stepping, live agent-steps) of one run after a reset and a warm-up step."""
    actions = _actions(vec, np.random.default_rng(seed), steps + 1)
    vec.reset(seed=seed)
    vec.step(actions[0])
    live = 0
    spent = 0.0
    for k in range(1, steps + 1):
        live += int(vec.alive.sum())
        t0 = time.perf_counter()
        vec.step(actions[k])
        spent += time.perf_counter() - t0
    return spent, live


def _one_thread(vec: Any) -> Callable[[], None]:
    """Run ``vec`` on the calling thread alone; returns the function that undoes it."""
    threads = vec.threads
    vec.set_threads(1)
    return lambda: vec.set_threads(threads)


def _kernel_share(vec: Any, seed: int, steps: int) -> float:
    """Share of ``vec.step`` spent in the env's step kernels (their calls, dispatch included),
    on one thread, with the calls timed."""
    undo = _one_thread(vec)
    try:
        with KernelClock(_spec_of(vec.name).bench.step_kernels) as clock:
            actions = _actions(vec, np.random.default_rng(seed), steps + 1)
            vec.reset(seed=seed)
            vec.step(actions[0])
            clock.seconds = 0.0
            t0 = time.perf_counter()
            for k in range(1, steps + 1):
                vec.step(actions[k])
            spent = time.perf_counter() - t0
    finally:
        undo()
    return clock.seconds / spent


def bench_case(name: str, num_envs: int, agents: int, runs: int, steps: int, seed: int) -> dict:
    from antmarch.envs.vector import VectorEnv

    vec = VectorEnv(name, num_envs, max_cycles=10**6, **_layout(name, agents))
    load_before = _load()
    rates = []
    for r in range(runs):
        spent, live = _timed_run(vec, seed + r, steps)
        rates.append(live / spent)
    load_after = _load()
    undo = _one_thread(vec)
    try:
        one = [live / spent for spent, live in (_timed_run(vec, seed + r, steps) for r in range(runs))]
    finally:
        undo()
    rate = statistics.median(rates)
    cores_used = min(vec.threads, _cores())
    out = {
        "env": name,
        "num_envs": num_envs,
        "num_agents": vec.num_agents,
        "threads": vec.threads,
        "fused": vec.fused,
        "agent_steps_per_s": rate,
        "per_core": rate / cores_used,
        "runs": rates,
        "one_thread_agent_steps_per_s": statistics.median(one),
        "load_1min_before": load_before,
        "load_1min_after": load_after,
        "kernel_share": _kernel_share(vec, seed, steps),
    }
    vec.close()
    return out


# Each side of a run of the SuperSuit comparison steps for at least this long (s), its episode
# of ``steps`` steps timed again from the same reset as often as that takes: the batched side's
# episode is over in a few milliseconds, short enough for one wait on a busy machine's
# scheduler to halve its figure, and with it the ratio.
MIN_RUN_SECONDS = 0.5


def _repeated(episode: Callable[[], float]) -> tuple[float, int]:
    """(seconds, episodes) of ``episode()`` (which returns the seconds it was timed) called
    until those add up to :data:`MIN_RUN_SECONDS`."""
    spent = 0.0
    n = 0
    while n == 0 or spent < MIN_RUN_SECONDS:
        spent += episode()
        n += 1
    return spent, n


def _supersuit_ratio(runs: int, steps: int, seed: int) -> dict:
    try:
        from antmarch.agents.rl.sb3 import make_vec_env
        from antmarch.agents.rl.vec_env import BatchedVecEnv
    except ImportError as exc:
        return {"skipped": f"needs the rl extra: {exc}"}
    from antmarch.envs.vector import VectorEnv

    spec = _peer_spec()
    name, copies = _module_name(spec), PEER_COPIES
    kw = {**_layout(name, PEER_AGENTS), "max_cycles": 10**6}
    supersuit = make_vec_env(lambda: spec.parallel_env(**kw), n_envs=copies)
    batched = BatchedVecEnv(name, copies, **kw)
    raw = VectorEnv(name, copies, **kw)

    def sb3_run(vec: Any, r: int) -> float:
        acts = np.random.default_rng(seed + r).uniform(-1, 1, (steps + 1, vec.num_envs, 2)).astype(np.float32)

        def episode() -> float:
            vec.seed(seed + r)
            vec.reset()
            vec.step(acts[0])
            t0 = time.perf_counter()
            for k in range(1, steps + 1):
                vec.step(acts[k])
            return time.perf_counter() - t0

        spent, n = _repeated(episode)
        return copies * steps * n / spent

    def raw_run(r: int) -> float:
        spent, n = _repeated(lambda: _timed_run(raw, seed + r, steps)[0])
        return copies * steps * n / spent

    makers: dict[str, Callable[[int], float]] = {
        "supersuit": lambda r: sb3_run(supersuit, r),
        "batched_sb3": lambda r: sb3_run(batched, r),
        "vector": raw_run,
    }
    load_before = _load()
    rows: dict[str, list[float]] = {k: [] for k in makers}
    for r in range(runs):
        for key, fn in makers.items():
            rows[key].append(fn(r))
    out: dict[str, Any] = {
        "env": name,
        "copies": copies,
        "agents": PEER_AGENTS,
        "load_1min_before": load_before,
        "load_1min_after": _load(),
    }
    for key, values in rows.items():
        out[f"{key}_env_steps_per_s"] = statistics.median(values)
    out["ratio"] = statistics.median(b / s for b, s in zip(rows["batched_sb3"], rows["supersuit"]))
    out["raw_ratio"] = statistics.median(v / s for v, s in zip(rows["vector"], rows["supersuit"]))
    for vec in (supersuit, batched, raw):
        vec.close()
    return out


_RSS_PROBE = (
    PROBE_PRELUDE
    + """
args = json.loads(sys.argv[1])
from antmarch.envs import vector
out = {"imports_mb": peak()}
vec = vector.make(args["name"], args["num_envs"], **args["kwargs"])
vec.reset(seed=args["seed"])
rng = np.random.default_rng(args["seed"])
for _ in range(args["steps"]):
    vec.step(rng.uniform(-1, 1, (vec.num_envs, vec.num_agents, 2)).astype(np.float32))
out.update(peak_mb=peak(), private_mb=status("RssAnon"), shared_libs_mb=status("RssFile"))
print(json.dumps(out))
"""
)


def rss_in_fresh_process(name: str, num_envs: int, agents: int, steps: int, seed: int) -> dict:
    """Peak resident memory (MB) of a new Python process that steps only ``num_envs`` batched
    copies of ``name`` at about ``agents`` agents each (``peak_mb``), and its parts."""
    args = {"name": name, "num_envs": num_envs, "kwargs": _layout(name, agents), "steps": steps, "seed": seed}
    return run_probe(_RSS_PROBE, args, f"the batched {name}")


def run_vector_bench(runs: int = 3, steps: int = 100, seed: int = 0, peers: bool = True) -> dict:
    """Every figure of the module docstring, as one JSON-able dict."""
    # each case carries its goal, so whoever prints or records it needs no lookup of its own
    cases = [
        {**bench_case(_module_name(s), c, a, runs, steps, seed), "goal": g} for s, c, a, g in vector_cases()
    ]
    peer = _peer_spec()
    copies, agents, _ = peer.bench.vector_cases[0]
    rss = rss_in_fresh_process(_module_name(peer), copies, agents, steps, seed)
    out: dict[str, Any] = {
        "cores": _cores(),
        "cases": cases,
        "supersuit": _supersuit_ratio(runs, steps, seed) if peers else {"skipped": "--no-peers"},
        "rss": {"num_envs": copies, "agents": agents, **rss},
        "goals": goals(),
    }
    out["rss_mb"] = out["rss"]["peak_mb"]
    return out


def run(args: Any) -> dict:
    """``antmarch bench --vector`` (its ``--runs``, ``--steps``, ``--seed`` and ``--peers``)."""
    if args.runs < 3:
        raise InputError(f"--runs: medians need at least 3 runs, got {args.runs}")
    if args.steps < 1:
        raise InputError(f"--steps: must be >= 1, got {args.steps}")
    return run_vector_bench(runs=args.runs, steps=args.steps, seed=args.seed, peers=args.peers)
