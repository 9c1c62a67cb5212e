"""What every scripted policy shares: the protocol, the view of the env it reads, and actions.

A policy is an object with ``reset(env, seed=None)`` at the start of an episode and
``act_batch(agents, observations) -> actions`` once per step, for the agents it drives
(``observations`` is the ``(n, obs_dim)`` stack of theirs, or None for a policy whose
``reads_observations`` is False: the team then skips stacking them). Scripted policies read the world
through the env's view alone, ``env.unwrapped.view()`` (:mod:`antmarch.envs.common.view`,
and each env's ``view`` module for its fields and units), kept in ``policy.world``; what they
do differently per env is its task, ``policy.task`` (:mod:`antmarch.agents.policies.tasks`).
They never change the env, except to hand a planned path over for rendering. A policy for a
new env is written against that env's view.

Actions are desired velocities as a fraction of the maximum speed, ``(n, 2)``; :func:`to_actions`
turns them into the env's action space: ``Box(-1, 1, (2,))`` rows, or ``Discrete(9)`` indices of
the nearest of the eight headings (0, stand, for a slow request).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from antmarch.agents.policies.tasks import task_of
from antmarch.planners.jit import njit

__all__ = ["PlanningClock", "Policy", "to_actions"]

# Unit headings of Discrete(9) actions 1..8 (E, NE, N, NW, W, SW, S, SE); 0 stands still.
_HEADINGS = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])
# A request slower than this fraction of the discrete speed becomes "stand".
_STAND_BELOW = 0.25


class Policy:
    """Base of the scripted policies: the episode's env and the planning CPU time it cost."""

    #: short name used in tables
    name = "policy"
    #: whether ``act_batch`` reads its ``observations``; the built-in scripted policies read the
    #: world through the env's view instead, and get None
    reads_observations = True

    def __init__(self) -> None:
        self.env: Any = None
        self.world: Any = None  # the env's view (antmarch.envs.common.view.AgentsView)
        self.task: Any = None  # what the policy does in this env (antmarch.agents.policies.tasks)
        self.clock = PlanningClock()

    def reset(self, env: Any, seed: int | None = None) -> None:
        """Start an episode on ``env`` (after ``env.reset``); ``seed`` seeds the policy's rng."""
        self.env = env
        self.world = env.unwrapped.view()
        self.task = task_of(self.world)
        self.rng = np.random.default_rng(seed)
        self.clock = PlanningClock()

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> list:
        """Actions of ``agents`` (live agents of the env) in the env's action space."""
        raise NotImplementedError

    def __getstate__(self) -> dict:
        # The view holds live views of the env's arrays, which a pickle would copy apart from
        # the env: it is taken again from the env once unpickled.
        state = dict(self.__dict__)
        state["world"] = state["task"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        if self.env is not None:
            self.world = self.env.unwrapped.view()
            self.task = task_of(self.world)


class PlanningClock:
    """CPU seconds spent in planning calls (``time.process_time``), and how many calls."""

    def __init__(self) -> None:
        self.cpu_s = 0.0
        self.calls = 0
        self.last = 0.0

    def __enter__(self) -> PlanningClock:
        self._t0 = time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.last = time.process_time() - self._t0
        self.cpu_s += self.last
        self.calls += 1


def to_actions(velocity: np.ndarray, space: spaces.Space) -> list:
    """Desired velocities ``(n, 2)`` (fractions of max speed) as actions of ``space``.

    Continuous: each row scaled into the unit disc, float32. Discrete(9): the heading nearest the
    request, or 0 when the request is below a quarter of the discrete speed.
    """
    v = np.asarray(velocity, dtype=np.float64).reshape(-1, 2)
    if isinstance(space, spaces.Box):
        out = np.empty(v.shape, dtype=np.float32)
        bad = _into_unit_disc(v, out)
        if bad >= 0:
            raise ValueError(f"velocity: must be finite, got {v[bad].tolist()}")
        return list(out)
    if not np.all(np.isfinite(v)):
        raise ValueError(f"velocity: must be finite, got {v[~np.isfinite(v).all(axis=1)][:1].tolist()}")
    speed = np.hypot(v[:, 0], v[:, 1])
    if isinstance(space, spaces.Discrete) and space.n == 9:
        best = np.argmax(v @ _HEADINGS.T, axis=1) + 1
        return np.where(speed < _STAND_BELOW, 0, best).astype(np.int64).tolist()
    raise ValueError(f"action space: expected Box(-1, 1, (2,)) or Discrete(9), got {space}")


@njit(cache=True)
def _into_unit_disc(v, out):
    """Each row of ``v`` (n, 2) scaled into the unit disc, into ``out`` (float32); -1, or the first non-finite row."""
    for i in range(v.shape[0]):
        x = v[i, 0]
        y = v[i, 1]
        if not (math.isfinite(x) and math.isfinite(y)):
            return i
        speed = math.hypot(x, y)
        if speed > 1.0:
            x /= speed
            y /= speed
        out[i, 0] = min(1.0, max(-1.0, x))
        out[i, 1] = min(1.0, max(-1.0, y))
    return -1
