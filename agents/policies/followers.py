"""The paper's followers: each walks the breadcrumb trail of the agent ahead of it in its column.

"The marching soldiers march following the leader ... the army walking with a random distance"
(Yan 2017, Fig. 14). A follower never plans: it keeps the spacing the env drew for it at reset
behind the agent ahead, measured along that agent's trail, so a column bends around corners
the way its leader did instead of cutting them.

When the agent ahead dies the follower takes the next live agent further up the column; when it
leaves through an exit (or arrives) the follower walks its trail to the end, into the same exit.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from antmarch.agents.policies.base import Policy, to_actions
from antmarch.agents.policies.steering import follow_columns, record_trails
from antmarch.planners.errors import InputError

__all__ = ["ScriptedFollower"]


class ScriptedFollower(Policy):
    """Follows the trail of the agent ahead at that follower's spacing (drawn by the env).

    crumb: metres between two breadcrumbs of a trail.
    capacity: breadcrumbs kept per agent (``crumb * capacity`` m of trail).
    lookahead: metres along the trail the follower aims ahead of its projection.
    gain: 1/s, speed per metre of gap error, on top of the ahead agent's speed.

    The three are scaled to the env's step at reset: an env step that carries an agent many
    metres (a march step of 10 s) gets at least 16 crumbs per step, a lookahead of at least
    1.5 steps, and a gain of at most half the gap error per step, so that a follower neither
    loses the trail nor overshoots its spacing. The speed asked for is turned into the action
    that walks it (on a march, a fraction of the follower's own top speed on its slope).
    """

    name = "follower"
    reads_observations = False

    def __init__(self, crumb: float = 0.25, capacity: int = 1024, lookahead: float = 1.0, gain: float = 1.5):
        super().__init__()
        for field, value in (("crumb", crumb), ("lookahead", lookahead), ("gain", gain)):
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise InputError(f"{field}: must be a positive number, got {value!r}")
        if not isinstance(capacity, int) or capacity < 2:
            raise InputError(f"capacity: must be an integer >= 2, got {capacity!r}")
        self.crumb = float(crumb)
        self.capacity = capacity
        self.lookahead = float(lookahead)
        self.gain = float(gain)

    def reset(self, env: Any, seed: int | None = None) -> None:
        super().reset(env, seed)
        w = self.world
        step = w.step_length
        self._crumb = max(self.crumb, step / 16.0)
        self._lookahead = max(self.lookahead, 1.5 * step)
        self._gain = min(self.gain, 0.5 / w.dt)
        n = len(w.names)
        self.xy = np.zeros((n, self.capacity, 2))
        self.s = np.zeros((n, self.capacity))
        self.count = np.zeros(n, dtype=np.int64)
        self.proj = np.zeros(n, dtype=np.int64)
        pos = w.positions
        # Each trail starts at the agent right behind, so a follower first walks to its ahead agent.
        behind = np.full(n, -1, dtype=np.int64)
        has_ahead = w.column_ahead >= 0
        behind[w.column_ahead[has_ahead]] = np.nonzero(has_ahead)[0]
        first = np.where(behind >= 0, behind, np.arange(n))
        record_trails(self.xy, self.s, self.count, pos[first], np.ones(n, dtype=bool), self._crumb)
        record_trails(self.xy, self.s, self.count, pos, np.ones(n, dtype=bool), 1e-12)
        self._prev = None
        self._rows_key: tuple[str, ...] = ()
        self._rows_of = np.zeros(0, dtype=np.int64)
        self._space: Any = None  # the action space of the agents in _rows_key

    def _rows(self, agents: Sequence[str]) -> np.ndarray:
        """Rows of ``agents``, kept while the same list comes back (it changes only when agents leave)."""
        key = tuple(agents)
        if key != self._rows_key:
            index = self.world.index
            self._rows_key = key
            self._rows_of = np.fromiter((index[a] for a in agents), dtype=np.int64, count=len(agents))
            self._space = self.world.action_space(agents[0]) if key else None
        return self._rows_of

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray | list:
        w = self.world
        if not agents:
            return []
        rows = self._rows(agents)
        pos = w.positions
        vel = w.velocities
        if vel is None:  # the env gives no velocities: take them from the last step's positions
            vel = (pos - self._prev) / w.dt if self._prev is not None else np.zeros_like(pos)
            self._prev = pos.copy()
        out = np.empty((len(rows), 2))
        leader = follow_columns(
            self.xy, self.s, self.count, pos, vel, w.active, w.health, w.column_ahead, rows, w.spacing,
            self.proj, self._crumb, self._lookahead, self._gain, w.max_speed, w.dt, out,
        )  # fmt: skip
        if leader >= 0:
            raise InputError(
                f"agents: {w.names[leader]!r} is a leader; ScriptedFollower drives followers only"
            )
        return to_actions(out, self._space, w.top_speed(rows, out))
