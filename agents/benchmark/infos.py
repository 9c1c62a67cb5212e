"""What the per-agent infos cost a training loop: the same loop with them and without, alternating.

:func:`infos_cost` steps an env and consumes each step's result as the benchmark's consuming loop
does (every agent's info fetched), once with the env's infos and once with ``_infos`` answering
one shared empty dict, in alternating runs, in CPU time. The difference is everything the infos
cost: building the table and the per-agent objects, and the garbage collections that those
objects set off later in the loop, which a timer around the building alone would miss.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["infos_cost"]

_EMPTY: dict = {}


def _loop_cpu_s(env: Any, steps: int, rng: np.random.Generator) -> float:
    possible = env.possible_agents
    spent = 0.0
    for _ in range(steps):
        actions = dict(zip(env.agents, rng.uniform(-1.0, 1.0, (len(env.agents), 2)).astype(np.float32)))
        t0 = time.process_time()
        infos = env.step(actions)[4]
        [infos.get(a, _EMPTY) for a in possible]
        spent += time.process_time() - t0
    return spent / steps


def infos_cost(make: Callable[[], Any], runs: int = 5, steps: int = 40, seed: int = 0) -> dict[str, Any]:
    """The infos' share of a consuming step of ``make()``'s env (its medians over ``runs`` run pairs)."""
    env = make()
    raw = env.unwrapped
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)

    def no_infos(terms: np.ndarray) -> dict:
        raw._terms = terms
        return _EMPTY

    with_infos, without = [], []
    try:
        _loop_cpu_s(env, 3, rng)
        for _ in range(runs):
            with_infos.append(_loop_cpu_s(env, steps, rng))
            raw._infos = no_infos  # an instance attribute, removed below
            try:
                without.append(_loop_cpu_s(env, steps, rng))
            finally:
                del raw._infos
    finally:
        env.close()
    shares = [a / b - 1.0 for a, b in zip(with_infos, without)]
    return {
        "agents": len(env.possible_agents),
        "step_ms": 1e3 * statistics.median(with_infos),
        "step_without_infos_ms": 1e3 * statistics.median(without),
        "share": statistics.median(shares),
        "shares": shares,
    }
