"""What a trainer's reading of each step costs: four consuming loops, the env against MAgent2.

:func:`consumer_loops` runs the env (at the bench's largest agent count) and MAgent2 battle_v4 (968
agents, where installed) under each of :data:`CONSUMERS`, runs alternating (ours, then the peer,
each consumer in turn) so that a load that drifts over the benchmark falls on both, and reports the
medians of agent-steps/s, each consumer's ratio of the medians (``ratio``) and the median of its
per-run ratios (``run_ratio``: each run over the peer's run beside it, which a machine whose speed
changes between runs sways less), and the load average before and after. ``us_per_step`` (and
``peer_us_per_step``) splits a loop's time per step into building the action dict, ``env.step``
and the consumer's reading of its result (medians over runs), so a ratio that falls short shows
where: in the step, or in the reading, which is the same code on both sides. Each loop runs on a new
env, built off the clock. The actions are drawn before the clock, and each step's action dict is
built inside it, as a trainer builds it. ``kernel_share`` is the share of ``env.step`` spent in
calls of the env's step kernels (dispatch included), from one more step-only run with those calls
timed, so the figures beside it are not slowed by the timing (None for an env with no kernel listed
in ``BenchDefaults.step_kernels`` of its spec). ``pool`` is what the observation pool (which
leans on CPython's reference counts, :data:`~antmarch.envs.common.dicts.POOLING`) buys the
step-only consumer: :data:`DIFFERENCE_PAIRS` runs of it (or ``runs``, if more) with the pool on
and off, alternating, and the median of their per-run ratios; the pool stays only while it buys
at least :data:`POOL_GOAL`. :func:`add_step_budgets` then puts beside each consumer the env.step its goal needs
(``step_us_for_goal``): a ratio that falls short says by how much the step must shrink.
"""

from __future__ import annotations

import importlib
import os
import statistics
import time
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "CONSUMERS",
    "DIFFERENCE_PAIRS",
    "POOL_GOAL",
    "RATIOS",
    "LoopTime",
    "add_step_budgets",
    "consumer_goal",
    "consumer_loops",
    "pool_line",
]

CONSUMERS = {
    "step": "env.step alone; its result is dropped",
    "sb3": "obs stacked, rewards and flags fetched, two info keys read per agent (as SB3 does)",
    "full": "as sb3, but every agent's info copied whole with dict(info) (TorchRL's wrapper reads every key)",
    "hold": "as full, and the step's dicts and info copies kept for the run (RLlib's episode buffers)",
}

# What the two ratios of each consumer are, as the bench's printer and the recorded table say it.
RATIOS = "ratio: of the medians; by run: the median of each run's ratio to the peer's run beside it"

_NO_INFO: dict = {}

# The least gain on a consumer that keeps the observation pool, which leans on CPython's reference counts.
POOL_GOAL = 0.10

# The fewest run pairs behind a figure that is the difference of two noisy loops (the pool's gain, the
# infos' cost), whatever --runs says: with 5 to 7, the pool's gain on one commit came out anywhere from +4.7%
# to +21%.
DIFFERENCE_PAIRS = 15


def _actions(env: Any, rng: np.random.Generator, agents: list[str]) -> list[dict]:
    """Eight action dicts over ``agents`` drawn from each agent's action space."""
    pools = []
    for _ in range(8):
        acts = {}
        for a in agents:
            space = env.action_space(a)
            if hasattr(space, "low"):
                acts[a] = rng.uniform(space.low, space.high).astype(space.dtype)
            else:
                acts[a] = int(rng.integers(space.n))
        pools.append(acts)
    return pools


class LoopTime(NamedTuple):
    """One consuming loop: its agent-steps/s, and its mean µs per step in each of its parts."""

    rate: float
    actions_us: float  # building the step's action dict
    step_us: float  # env.step
    reading_us: float  # the consumer reading the step's result


def _loop(env: Any, steps: int, consumer: str, seed: int) -> LoopTime:
    """``steps`` steps of ``env`` consumed as ``consumer`` (one of CONSUMERS), timed whole and by part."""
    env.reset(seed=seed)
    pools = _actions(env, np.random.default_rng(seed), list(env.agents))
    kept = []
    count = n = 0
    spent_actions = spent_step = spent_reading = 0.0
    clock = time.perf_counter
    t0 = clock()
    while n < steps and env.agents:
        ta = clock()
        pool = pools[n % 8]
        acts = {a: pool[a] for a in env.agents}
        count += len(acts)
        tb = clock()
        out = env.step(acts)
        tc = clock()
        spent_actions += tb - ta
        spent_step += tc - tb
        n += 1
        if consumer == "step":
            continue
        obs, rewards, terms, truncs, infos = out
        names = list(obs)
        np.stack([obs[a] for a in names])
        [rewards.get(a, 0) for a in names]
        [terms.get(a) for a in names]
        [truncs.get(a) for a in names]
        if consumer == "sb3":
            for a in names:
                info = infos.get(a, _NO_INFO)
                info.get("episode")
                info.get("is_success")
        else:
            copies = [dict(infos.get(a, _NO_INFO)) for a in names]
            if consumer == "hold":
                kept.append((obs, rewards, terms, truncs, infos, copies))
        spent_reading += clock() - tc
    total = clock() - t0
    per = 1e6 / max(n, 1)
    return LoopTime(count / total, spent_actions * per, spent_step * per, spent_reading * per)


class KernelClock:
    """Seconds spent inside calls of the kernels named ``"module:attribute"``, while in a ``with``.

    Each kernel is replaced on its module by a wrapper that times its calls (dispatch included),
    and put back when the block ends, however it ends. ``seconds`` is read or reset inside.
    """

    def __init__(self, paths: Iterable[str]) -> None:
        self.paths = tuple(paths)
        self.seconds = 0.0
        self._patched: list[tuple[Any, str, Callable]] = []

    def _timed(self, kernel: Callable) -> Callable:
        def call(*args: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return kernel(*args)
            finally:
                self.seconds += time.perf_counter() - t0

        return call

    def __enter__(self) -> KernelClock:
        for path in self.paths:
            module_name, _, name = path.partition(":")
            module = importlib.import_module(module_name)
            kernel = getattr(module, name)
            self._patched.append((module, name, kernel))
            setattr(module, name, self._timed(kernel))
        return self

    def __exit__(self, *exc: Any) -> None:
        for module, name, kernel in reversed(self._patched):
            setattr(module, name, kernel)
        self._patched.clear()


def _kernel_share(env: Any, steps: int, seed: int) -> float | None:
    """Share of ``env.step`` spent in calls of the env's step kernels, over ``steps`` steps."""
    from antmarch.envs.registry import registered

    module_name = type(env.unwrapped).__module__
    paths = [p for s in registered() if s.bench is not None for p in s.bench.step_kernels]
    mine = [p for p in paths if p.partition(":")[0] == module_name]
    if not mine:
        return None
    env.reset(seed=seed)
    pools = _actions(env, np.random.default_rng(seed), list(env.agents))
    spent = 0.0
    with KernelClock(mine) as clock:
        for n in range(steps):
            if not env.agents:
                break
            pool = pools[n % 8]
            acts = {a: pool[a] for a in env.agents}
            t0 = time.perf_counter()
            env.step(acts)
            spent += time.perf_counter() - t0
    return clock.seconds / spent if spent > 0.0 else None


def _pool_gain(make_ours: Callable[[], Any], runs: int, steps: int, seed: int) -> dict[str, Any]:
    """The step-only consumer with the observation pool on and off, ``runs`` of each, alternating."""
    from antmarch.envs.common import dicts

    if not dicts.POOLING:
        return {"pooling": False}
    on: list[float] = []
    off: list[float] = []
    try:
        for r in range(runs):
            for pooling, rates in ((True, on), (False, off)):
                dicts.POOLING = pooling
                env = make_ours()
                rates.append(_loop(env, steps, "step", seed + r).rate)
                env.close()
    finally:
        dicts.POOLING = True
    return {
        "pooling": True,
        "on_agent_steps_per_s": statistics.median(on),
        "off_agent_steps_per_s": statistics.median(off),
        "on_runs": on,
        "off_runs": off,
        "gain": statistics.median(a / b for a, b in zip(on, off)) - 1.0,
        "goal": POOL_GOAL,
    }


def pool_line(pool: dict[str, Any]) -> str:
    """One sentence of the pool's gain, as the bench's printer and the recorded table say it."""
    if not pool["pooling"]:
        return "The observation pool is off: this interpreter's reference counts do not tell held arrays from free ones."
    return (
        f"The observation pool buys the step-only consumer {100 * pool['gain']:+.1f}% (pool on "
        f"{pool['on_agent_steps_per_s']:,.0f}, off {pool['off_agent_steps_per_s']:,.0f} agent-steps/s; the "
        f"median of {len(pool['on_runs'])} alternating run pairs). It stays while it buys a consumer at least "
        f"{100 * pool['goal']:.0f}%."
    )


def _parts(times: list[LoopTime]) -> dict[str, float]:
    """The median over runs of each part's µs per step."""
    return {
        part: statistics.median(getattr(t, f"{part}_us") for t in times)
        for part in ("actions", "step", "reading")
    }


def _load() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def consumer_loops(
    make_ours: Callable[[], Any], runs: int, steps: int, seed: int, with_peer: bool = True
) -> dict[str, Any]:
    """Each consumer's agent-steps/s of ``make_ours()``'s env and of MAgent2 battle_v4, runs
    alternating; the peer is left out (``peer`` None) when MAgent2 is not installed or
    ``with_peer`` is False."""
    battle_v4, reason = None, "not asked for (--no-peers)"
    if with_peer:
        try:
            from magent2.environments import battle_v4
        except ImportError as exc:
            reason = str(exc)

    def make_peer() -> Any:
        return battle_v4.parallel_env(map_size=110, max_cycles=10**6)

    ours = make_ours()
    peer = None if battle_v4 is None else make_peer()
    load_before = _load()
    loops: dict[tuple[str, str], list[LoopTime]] = {}

    def run(side: str, make: Callable[[], Any], consumer: str, r: int) -> None:
        env = make()  # a new env per loop: no run inherits the pools or the heap another left
        loops.setdefault((side, consumer), []).append(_loop(env, steps, consumer, seed + r))
        env.close()

    for r in range(runs):
        for consumer in CONSUMERS:
            run("ours", make_ours, consumer, r)
            if peer is not None:
                run("peer", make_peer, consumer, r)
    out: dict[str, Any] = {
        "agents": len(ours.possible_agents),
        "peer": None if peer is None else "magent2_battle_v4",
        "peer_agents": None if peer is None else len(peer.possible_agents),
        "runs": runs,
        "steps_per_run": steps,
        "load_avg_before": load_before,
        "load_avg_after": _load(),
        "loops": dict(CONSUMERS),
        "consumers": {},
    }
    if peer is None:
        out["peer_reason"] = reason
    share_env = make_ours()
    out["kernel_share"] = _kernel_share(share_env, steps, seed)
    share_env.close()
    out["pool"] = _pool_gain(make_ours, max(runs, DIFFERENCE_PAIRS), steps, seed)
    for consumer in CONSUMERS:
        mine = [t.rate for t in loops[("ours", consumer)]]
        row: dict[str, Any] = {
            "agent_steps_per_s": statistics.median(mine),
            "runs": mine,
            "us_per_step": _parts(loops[("ours", consumer)]),
        }
        if peer is not None:
            theirs = [t.rate for t in loops[("peer", consumer)]]
            row["peer_agent_steps_per_s"] = statistics.median(theirs)
            row["peer_runs"] = theirs
            row["peer_us_per_step"] = _parts(loops[("peer", consumer)])
            row["ratio"] = row["agent_steps_per_s"] / row["peer_agent_steps_per_s"]
            # each run against the peer's run beside it, as the head-to-head figures are taken
            row["run_ratio"] = statistics.median(a / b for a, b in zip(mine, theirs))
        out["consumers"][consumer] = row
    ours.close()
    if peer is not None:
        peer.close()
    return out


def consumer_goal(goals: dict[str, float], consumer: str) -> float | None:
    """The ratio to MAgent2 that ``consumer`` is held to: the step-only goal for ``"step"`` where
    the env has one of its own, else the goal of every consumer (None for none)."""
    goal = goals.get("consumers_ratio_to_magent2")
    return goals.get("step_only_ratio_to_magent2", goal) if consumer == "step" else goal


def add_step_budgets(consumers: dict[str, Any], goals: dict[str, float]) -> None:
    """Put ``step_us_for_goal`` in each row of ``consumers["consumers"]`` (what :func:`consumer_loops`
    returns) that has a peer and a goal: how many µs env.step may take for that loop to run at its
    goal times the peer's rate, the rest of the loop (building the actions, the reading) as measured.

    A loop's time a step is the sum of its parts' medians; at the goal it would be that times
    ``rate / (goal * peer rate)``, and the whole difference is taken from env.step. Above the
    step's own µs, the loop meets its goal with that much to spare."""
    for name, row in consumers["consumers"].items():
        goal = consumer_goal(goals, name)
        if goal is None or "peer_agent_steps_per_s" not in row:
            continue
        parts = row["us_per_step"]
        loop_us = parts["actions"] + parts["step"] + parts["reading"]
        at_goal = row["agent_steps_per_s"] / (goal * row["peer_agent_steps_per_s"])
        row["step_us_for_goal"] = parts["step"] - loop_us * (1.0 - at_goal)
