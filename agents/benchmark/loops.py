"""The consuming loop that ``antmarch bench`` times every env and peer with, and its rates.

:func:`agent_steps_per_s` steps an env with actions drawn before the clock and consumes each
step's result as a training loop does (:func:`consume`, what SuperSuit's vector env does), timing
the step and the consuming apart in the same loop; :func:`median_rate` gives the medians over runs.
The four trainers' loops of the headline are :mod:`antmarch.agents.benchmark.consumers`.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["LOOPS", "agent_steps_per_s", "consume", "continuous", "median_rate"]

LOOPS = {
    "consuming": "env.step, then obs stacked over possible_agents, and rewards, terminations, "
    "truncations and every agent's info fetched per possible agent (SuperSuit's vector env does this)",
    "step_only": "env.step alone; its result is dropped",
}


_EMPTY: dict = {}


def consume(possible: Sequence[str], zero: np.ndarray, out: tuple) -> tuple:
    """What a training loop does with a step's result (as SuperSuit's vector env does)."""
    obs, rewards, terms, truncs, infos = out
    stacked = np.stack([obs.get(a, zero) for a in possible])
    r = np.array([rewards.get(a, 0.0) for a in possible], dtype=np.float32)
    te = np.array([terms.get(a, False) for a in possible], dtype=np.bool_)
    tr = np.array([truncs.get(a, False) for a in possible], dtype=np.bool_)
    inf = [infos.get(a, _EMPTY) for a in possible]
    return stacked, r, te, tr, inf


def agent_steps_per_s(
    env, seed: int, steps: int, sample: Callable[[np.random.Generator, int], Any]
) -> tuple[float, float]:
    """(consuming loop, step only) agent-steps/s over ``steps`` steps after a reset and a warm-up step.

    The actions are drawn before and their dict built outside the clock; the step and the
    consuming of its result are timed apart, in the same loop.
    """
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    possible = list(env.possible_agents)
    zero = np.zeros(env.observation_space(possible[0]).shape, env.observation_space(possible[0]).dtype)
    n = len(env.agents)
    pool = [sample(rng, n) for _ in range(steps + 1)]
    consume(possible, zero, env.step(dict(zip(env.agents, pool[0]))))
    done = 0
    stepping = consuming = 0.0
    for k in range(1, steps + 1):
        agents = env.agents
        if not agents:
            break
        actions = dict(zip(agents, pool[k][: len(agents)]))
        t0 = time.perf_counter()
        out = env.step(actions)
        t1 = time.perf_counter()
        consume(possible, zero, out)
        t2 = time.perf_counter()
        stepping += t1 - t0
        consuming += t2 - t1
        done += len(agents)
    return done / (stepping + consuming), done / stepping


def continuous(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random continuous actions, as a Box(-1, 1, (2,), float32) space samples them."""
    return rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32)


def median_rate(make: Callable[[], Any], runs: int, steps: int, seed: int, sample=continuous) -> dict:
    """Medians (and the runs) of :func:`agent_steps_per_s` over ``runs`` runs of one ``make()`` env,
    run ``r`` seeded ``seed + r``, actions drawn by ``sample(rng, n)``."""
    env = make()
    both = [agent_steps_per_s(env, seed + r, steps, sample) for r in range(runs)]
    n = len(env.possible_agents)
    env.close()
    rates = [c for c, _ in both]
    step_only = [s for _, s in both]
    return {
        "agents": n,
        "agent_steps_per_s": statistics.median(rates),
        "runs": rates,
        "step_only_agent_steps_per_s": statistics.median(step_only),
        "step_only_runs": step_only,
    }
