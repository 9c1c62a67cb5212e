"""What every scripted policy shares: the protocol, the view of the env it reads, and actions.

A policy is an object with ``reset(env, seed=None)`` at the start of an episode and
``act_batch(agents, observations) -> actions`` once per step, for the agents it drives
(``observations`` is the ``(n, obs_dim)`` stack of theirs, or None for a policy whose
``reads_observations`` is False: the team then skips stacking them). Scripted policies read the world
through the env's view alone, ``env.unwrapped.view()`` (:mod:`antmarch.envs.common.view`,
and each env's ``view`` module for its fields and units), kept in ``policy.world``; what they
do differently per env is its task, ``policy.task`` (:mod:`antmarch.envs.common.planning`).
They never change the env, except to hand a planned path over for rendering. A policy for a
new env is written against that env's view.

Actions are desired velocities as a fraction of the maximum speed (or in m/s with the env's top
speeds), ``(n, 2)``; :func:`to_actions` turns them into the env's action space: the rows of one
``(n, 2)`` float32 array for ``Box(-1, 1, (2,))``, or ``Discrete(9)`` indices of the nearest of
the eight headings (0, stand, for a slow request).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from antmarch.envs.common.planning import task_of
from antmarch.planners.errors import InputError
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
        self.task: Any = None  # what the policy does in this env (antmarch.envs.common.planning)
        self.clock = PlanningClock()

    def reset(self, env: Any, seed: int | None = None) -> None:
        """Start an episode on ``env`` (after ``env.reset``); ``seed`` seeds the policy's rng."""
        self.env = env
        self.world = env.unwrapped.view()
        self.task = task_of(self.world)
        self.rng = np.random.default_rng(seed)
        self.clock = PlanningClock()

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray | list:
        """Actions of ``agents`` (live agents of the env) in the env's action space, one per agent
        (the rows of an array, or a list)."""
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
    """CPU seconds spent in planning calls, and how many calls.

    The clock is the calling thread's (``time.thread_time``): planning runs in the thread that
    calls it, and the process's clock would also count whatever its other threads did meanwhile
    (a thread pool of a library, a test runner's helpers)."""

    def __init__(self) -> None:
        self.cpu_s = 0.0
        self.calls = 0
        self.last = 0.0

    def __enter__(self) -> PlanningClock:
        self._t0 = time.thread_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.last = time.thread_time() - self._t0
        self.cpu_s += self.last
        self.calls += 1


def to_actions(
    velocity: np.ndarray, space: spaces.Space, top_speed: np.ndarray | float | None = None
) -> np.ndarray | list:
    """Desired velocities ``(n, 2)`` as actions of ``space``, one per row.

    The rows are fractions of the maximum speed, or, given ``top_speed`` (the env's walking
    rule, ``view.top_speed(rows, velocity)``: ``(n,)`` m/s, or one float for every row),
    velocities in m/s that are divided by it first. Continuous: an ``(n, 2)`` float32 array,
    each row scaled into the unit disc (its rows are the agents' actions). Discrete(9): a list
    of the indices of the heading nearest each request, or 0 when the request is below a
    quarter of the discrete speed.
    """
    v = np.asarray(velocity, dtype=np.float64).reshape(-1, 2)
    if isinstance(top_speed, bool | np.bool_):
        raise InputError(f"top_speed: expected a number or an (n,) array of m/s, got {top_speed!r}")
    if top_speed is None or isinstance(top_speed, int | float | np.number) or np.ndim(top_speed) == 0:
        top, top_all = _NO_SCALE, 1.0 if top_speed is None else float(top_speed)
    else:
        top, top_all = np.asarray(top_speed, dtype=np.float64).reshape(-1), 1.0
        if top.shape[0] != v.shape[0]:
            raise InputError(
                f"top_speed: expected {v.shape[0]} speeds, one per velocity, got shape {top.shape}"
            )
    box = isinstance(space, spaces.Box)
    # One pass checks and scales every row for both spaces: the unit disc changes neither a
    # request's heading nor whether it is below the stand threshold.
    out = np.empty(v.shape, dtype=np.float32 if box else np.float64)
    bad = _into_unit_disc(v, top, top_all, out)
    if bad >= 0:
        _raise_not_finite(v[bad], float(top[bad]) if top.shape[0] else top_all)
    if box:
        return out
    if isinstance(space, spaces.Discrete) and space.n == 9:
        best = np.argmax(out @ _HEADINGS.T, axis=1) + 1
        stand = np.hypot(out[:, 0], out[:, 1]) < _STAND_BELOW
        return np.where(stand, 0, best).astype(np.int64).tolist()
    raise InputError(f"action space: expected Box(-1, 1, (2,)) or Discrete(9), got {space}")


def _raise_not_finite(velocity: np.ndarray, top_speed: float) -> None:
    """The error for a row of :func:`to_actions` that gives no finite action, naming what is wrong."""
    if not (math.isfinite(top_speed) and top_speed > 0.0):
        raise InputError(f"top_speed: must be finite and positive, got {top_speed}")
    if not np.isfinite(velocity).all():
        raise InputError(f"velocity: must be finite, got {velocity.tolist()}")
    raise InputError(f"velocity / top_speed: not finite, got {velocity.tolist()} / {top_speed}")


_NO_SCALE = np.empty(0)  # to_actions' top speeds when one holds for every row


@njit(cache=True)
def _into_unit_disc(v, top, top_all, out):
    """Each row of ``v`` (n, 2), divided by its top speed (``top[i]``, or ``top_all`` when
    ``top`` is empty), scaled into the unit disc, into ``out``; -1, or the first row
    that is not finite or whose top speed is not finite and positive."""
    each = top.shape[0] > 0
    for i in range(v.shape[0]):
        t = top[i] if each else top_all
        if not (math.isfinite(t) and t > 0.0):
            return i
        x = v[i, 0] / t
        y = v[i, 1] / t
        if not (math.isfinite(x) and math.isfinite(y)):
            return i
        speed = math.hypot(x, y)
        if speed > 1.0:
            x /= speed
            y /= speed
        out[i, 0] = min(1.0, max(-1.0, x))
        out[i, 1] = min(1.0, max(-1.0, y))
    return -1
