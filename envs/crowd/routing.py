"""Routes to named exits: one geodesic distance field per exit, assigned exits and exit choice.

The env's own exit field (:mod:`.fire`) leads everyone to the nearest safe exit. A RiMEA test
of routes (10: assigned exits, 11: exit choice) needs a person to walk to an exit that is not
the nearest. :class:`ExitRoutes` computes, once for a scene, the field of each exit alone with
the same machinery (:mod:`.field`: fast marching from that exit's cells, blocked cells a body
radius from the walls, the steepest-descent directions), and answers, per person, the way to
and the distance from the exit it is given. It steers from outside the world step (as any
policy does), so nothing in the dynamics changes.

**Exit choice (ours).** :class:`ExitChoice` gives each person the exit that minimises its
estimated time out,

    tau_q(i) = L_q(i) / v0 + N_q(i) / J_q,

where ``L_q(i)`` is the geodesic distance (m) from person i to exit q, ``v0`` the desired
speed (m/s), ``N_q(i)`` the number of people already heading for q who are nearer to it than
i, and ``J_q`` the flow the exit lets through (``capacity``, P/s). The people decide in order
of their distance to the nearest exit, so each one counts the queue of those ahead of it.
Every ``interval`` seconds they decide again, and a person changes exit only when the new one
saves more than ``margin`` seconds (no one flickers between two doors of equal cost). This is
a rule of our own, not RiMEA's: the guideline asks only that the nearer exit be preferred and
the other be used too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from antmarch.envs.crowd.field import (
    blocked_cells,
    direction_field,
    fast_marching,
    field_query_many,
    polygon_cells,
)
from antmarch.envs.crowd.world import Geometry
from antmarch.envs.values import show
from antmarch.planners.budget import MAX_CELLS, check_budget, grid_size
from antmarch.planners.errors import InputError
from antmarch.planners.validation import is_number

__all__ = ["ExitChoice", "ExitRoutes", "walk_assigned", "walk_choosing"]


class ExitRoutes:
    """The geodesic distance to each exit of an evacuation env's current scene, on its own grid.

    ``env`` is the env or its ``unwrapped``, after ``reset`` (the scene of the episode: exits
    closed at reset are not in it, so build the routes again after a reset that closes
    others). ``cell`` (m) is the grid's cell, the env's ``sensors.field_cell`` by default. The
    fields ignore fire.
    """

    def __init__(self, env, cell: float | None = None) -> None:
        u = getattr(env, "unwrapped", env)
        scene = u.scene
        radius = u.config.dynamics.radius
        if cell is None:
            cell = u.config.sensors.field_cell
        elif not is_number(cell) or not cell > 0:
            raise InputError(f"cell: expected a positive number of metres, got {show(cell)}")
        cell = float(cell)
        if not scene.exits:
            raise InputError("scene: has no exits to route to")
        geo = Geometry.build(scene, near_reach=radius, far_reach=radius)
        xmin, ymin, xmax, ymax = scene.bounds
        nx, ny = grid_size(xmax - xmin, cell), grid_size(ymax - ymin, cell)
        check_budget(
            nx * ny * len(scene.exits),
            MAX_CELLS,
            f"cell: {cell} m over a {scene.width:.4g} x {scene.height:.4g} m scene, {len(scene.exits)} exits",
            "cells of the exit fields",
        )
        nx, ny = int(nx), int(ny)
        self.names = [e.name for e in scene.exits]
        self.cell = cell
        self.meta = np.array([xmin, ymin, cell, nx, ny], dtype=np.float64)
        blocked = blocked_cells(geo.bounds, geo.walls, geo.wall_offsets, xmin, ymin, cell, nx, ny, radius)
        cost = np.ones((ny, nx))
        self._t, self._d = [], []
        for q, ex in enumerate(scene.exits):
            src = polygon_cells(geo.exits, geo.exit_offsets, np.array([q]), xmin, ymin, cell, nx, ny)
            src &= ~blocked
            if not src.any():
                raise InputError(
                    f"exits: {ex.name!r} covers no free cell of a {cell} m grid; pass a finer cell"
                )
            t = fast_marching(blocked, cost, src, cell)
            self._t.append(t)
            self._d.append(direction_field(t, cell))

    def index(self, exits) -> np.ndarray:
        """(n,) exit indices from ``exits``: names of exits, or indices into :attr:`names`."""
        arr = np.asarray(exits, dtype=object).reshape(-1)
        out = np.empty(len(arr), dtype=np.int64)
        for k, e in enumerate(arr):
            if isinstance(e, str):
                if e not in self.names:
                    raise InputError(f"exits[{k}]: no exit {e!r}; exits: {', '.join(self.names)}")
                out[k] = self.names.index(e)
            elif isinstance(e, (int, np.integer)) and not isinstance(e, (bool, np.bool_)):
                if not 0 <= int(e) < len(self.names):
                    raise InputError(f"exits[{k}]: index {int(e)} out of range 0..{len(self.names) - 1}")
                out[k] = int(e)
            else:
                raise InputError(f"exits[{k}]: expected an exit name or index, got {show(e)}")
        return out

    def distances(self, positions: np.ndarray) -> np.ndarray:
        """(n, nX) geodesic distance (m) from each position to each exit (inf: unreachable)."""
        pos = _positions(positions)
        out = np.empty((len(pos), len(self.names)))
        dirs = np.empty((len(pos), 2))
        for q in range(len(self.names)):
            field_query_many(self._t[q], self._d[q], self.meta, pos, dirs, out[:, q])
        return out

    def directions(self, positions: np.ndarray, exits) -> tuple[np.ndarray, np.ndarray]:
        """Unit directions (n, 2) toward each row's exit (``exits``: n names or indices) and the
        distances (n,) m; direction (0, 0) and distance inf where that exit cannot be reached."""
        pos = _positions(positions)
        which = self.index(exits)
        if len(which) != len(pos):
            raise InputError(f"exits: expected one per position ({len(pos)}), got {len(which)}")
        dirs = np.zeros((len(pos), 2))
        dists = np.full(len(pos), np.inf)
        for q in np.unique(which):
            rows = np.flatnonzero(which == q)
            d = np.empty((len(rows), 2))
            t = np.empty(len(rows))
            field_query_many(self._t[q], self._d[q], self.meta, np.ascontiguousarray(pos[rows]), d, t)
            dirs[rows] = d
            dists[rows] = t
        return dirs, dists


def _positions(positions) -> np.ndarray:
    pos = np.asarray(positions)
    if pos.dtype == bool or not np.issubdtype(pos.dtype, np.number):
        raise InputError(f"positions: expected numbers, got an array of {pos.dtype}")
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2 or not np.isfinite(pos).all():
        raise InputError(f"positions: expected a finite (n, 2) array, got shape {pos.shape}")
    return pos


def _drive(u, exits_of, max_steps: int | None) -> float:
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    steps = 0
    while u.agents and (max_steps is None or steps < max_steps):
        idx = u.live_indices
        d = exits_of(idx)
        u.step_arrays((d * frac).astype(np.float32))
        steps += 1
    return u.time


def walk_assigned(env, exits, routes: ExitRoutes | None = None, max_steps: int | None = None) -> float:
    """Drive every live agent of an evacuation env to its assigned exit at its desired speed
    until none is left or ``max_steps`` have passed; returns the env's time (s).

    ``exits`` holds one exit (name or index) per agent of ``possible_agents``. Call ``reset``
    first. A person whose way to its exit passes through another exit leaves there: the scene
    decides where one is out, the assignment only where one walks.
    """
    u = getattr(env, "unwrapped", env)
    routes = ExitRoutes(u) if routes is None else routes
    which = routes.index(exits)
    if len(which) != len(u.possible_agents):
        raise InputError(f"exits: expected one per agent ({len(u.possible_agents)}), got {len(which)}")
    return _drive(u, lambda idx: routes.directions(u.positions[idx], which[idx])[0], max_steps)


@dataclass(frozen=True)
class ExitChoice:
    """The exit-choice rule of the module docstring (ours): nearest in time, queue included."""

    capacity: float = 1.5  # P/s, the flow an exit lets through (J_q): a 1 m door at 1.5 P/(m s)
    interval: float = 1.0  # s, how often the people decide again
    margin: float = 5.0  # s, the least saving for which a person changes exit

    def __post_init__(self) -> None:
        for name in ("capacity", "interval"):
            v = getattr(self, name)
            if not is_number(v) or not v > 0:
                raise InputError(f"{name}: expected a positive number, got {show(v)}")
        if not is_number(self.margin) or not self.margin >= 0:
            raise InputError(f"margin: expected a number >= 0 of seconds, got {show(self.margin)}")

    def choose(self, dist: np.ndarray, speed: float, current: np.ndarray | None = None) -> np.ndarray:
        """(n,) exit indices for people at distances ``dist`` (n, nX) m walking at ``speed`` m/s;
        ``current`` (n,) their present exits (-1: none yet), kept unless another saves more
        than ``margin`` s."""
        n, nq = dist.shape
        current = np.full(n, -1, dtype=np.int64) if current is None else np.asarray(current, dtype=np.int64)
        order = np.argsort(dist.min(axis=1), kind="stable")
        queue = np.zeros(nq)
        out = np.empty(n, dtype=np.int64)
        for i in order:
            tau = dist[i] / speed + queue / self.capacity
            best = int(np.argmin(tau))
            c = int(current[i])
            if c >= 0 and math.isfinite(tau[c]) and tau[c] - tau[best] <= self.margin:
                best = c
            out[i] = best
            queue[best] += 1.0
        return out


def walk_choosing(
    env,
    rule: ExitChoice | None = None,
    routes: ExitRoutes | None = None,
    max_steps: int | None = None,
    record: list | None = None,
) -> np.ndarray:
    """Drive every live agent of an evacuation env out by the exit ``rule`` chooses (by default
    :class:`ExitChoice()`), deciding again every ``rule.interval`` s, until none is left or
    ``max_steps`` have passed. Returns (N,) the exit index (into ``routes.names``) each agent of
    ``possible_agents`` was heading for when it left (or at the end). With ``record`` a list,
    the number of exit changes at each decision after the first is appended to it."""
    u = getattr(env, "unwrapped", env)
    rule = ExitChoice() if rule is None else rule
    routes = ExitRoutes(u) if routes is None else routes
    speed = u.config.dynamics.desired_speed
    chosen = np.full(len(u.possible_agents), -1, dtype=np.int64)
    every = max(int(round(rule.interval / u.config.dynamics.dt)), 1)
    state = {"step": 0}

    def exits_of(idx: np.ndarray) -> np.ndarray:
        if state["step"] % every == 0:
            before = chosen[idx].copy()
            chosen[idx] = rule.choose(routes.distances(u.positions[idx]), speed, before)
            if record is not None and state["step"] > 0:
                record.append(int((chosen[idx] != before).sum()))
        state["step"] += 1
        return routes.directions(u.positions[idx], chosen[idx])[0]

    _drive(u, exits_of, max_steps)
    return chosen
