"""Measurement lines and areas of the evacuation: crossings, flow, specific flow and density.

A scene's ``measure`` list holds lines ``{"name", "line": [[x1, y1], [x2, y2]]}`` and areas
``{"name", "polygon"}``. Each step a kernel tests the straight move of every live agent from
its position before the step to the one after against every line: a crossing is recorded with
the agent, its direction (+1 when the agent passes from the right of the line to its left,
looking from the first point to the second; -1 the other way) and its time (s), interpolated
along the move. The same step counts the agents inside each area and sums their speeds.

From these, :meth:`Measurements.summary` gives, per line, the flow J (persons per second, P/s),
the specific flow J / w (P/(m s), w the line's length in m) over a time window, and per area
the density (P/m²) and mean speed (m/s) over the steps of the window.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.crowd.world import point_in_polygon
from antmarch.envs.scene import Scene, show
from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit
from antmarch.planners.validation import is_number

__all__ = ["Measurements", "area_step", "line_crossings", "walk_to_exits"]


@njit(cache=True, error_model="numpy")
def line_crossings(before, after, idx, lines, t0, dt, out_line, out_agent, out_dir, out_time):
    """Crossings of the moves ``before[k] -> after[idx[k]]`` with ``lines`` (L, 4) in one step.

    Writes line, agent, direction (+1 right to left of the line, -1 left to right) and time
    (``t0`` plus the fraction of ``dt`` at which the move meets the line) into the ``out_*``
    arrays, which hold at least len(idx) * L rows, and returns how many it wrote. A move that
    ends exactly on a line crosses it on the step it leaves to the other side.
    """
    c = 0
    for k in range(idx.shape[0]):
        i = idx[k]
        px = before[k, 0]
        py = before[k, 1]
        qx = after[i, 0]
        qy = after[i, 1]
        for e in range(lines.shape[0]):
            ax = lines[e, 0]
            ay = lines[e, 1]
            ux = lines[e, 2] - ax
            uy = lines[e, 3] - ay
            # side of the line (cross product with its direction): > 0 on its left
            sp = ux * (py - ay) - uy * (px - ax)
            sq = ux * (qy - ay) - uy * (qx - ax)
            if (sp > 0.0) == (sq > 0.0):
                continue
            if sp == sq:
                continue
            f = sp / (sp - sq)  # fraction of the move at the line
            hx = px + f * (qx - px) - ax
            hy = py + f * (qy - py) - ay
            s = (hx * ux + hy * uy) / (ux * ux + uy * uy)
            if s < 0.0 or s > 1.0:
                continue
            out_line[c] = e
            out_agent[c] = i
            out_dir[c] = 1 if sq > 0.0 else -1
            out_time[c] = t0 + f * dt
            c += 1
    return c


@njit(cache=True, error_model="numpy")
def area_step(pos, vel, idx, edges, offsets, boxes, counts, speeds, desired, along):
    """Count the agents ``idx`` inside each area (``edges`` (E, 4) rings, ``offsets`` (A + 1,),
    bounding ``boxes`` (A, 4)) into ``counts`` (A,), and sum their speeds into ``speeds`` (A,)
    and, into ``along`` (A,), their velocities along their own desired direction
    (``desired[k]``, row k's desired velocity; signed, 0 for one who wants to stand)."""
    for a in range(offsets.shape[0] - 1):
        counts[a] = 0.0
        speeds[a] = 0.0
        along[a] = 0.0
    for k in range(idx.shape[0]):
        i = idx[k]
        x = pos[i, 0]
        y = pos[i, 1]
        for a in range(offsets.shape[0] - 1):
            if boxes[a, 0] <= x <= boxes[a, 2] and boxes[a, 1] <= y <= boxes[a, 3]:
                if point_in_polygon(x, y, edges, offsets[a], offsets[a + 1]):
                    counts[a] += 1.0
                    speeds[a] += math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2)
                    w = math.sqrt(desired[k, 0] ** 2 + desired[k, 1] ** 2)
                    if w > 0.0:
                        along[a] += (vel[i, 0] * desired[k, 0] + vel[i, 1] * desired[k, 1]) / w


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


class Measurements:
    """The record of one episode's crossings and area counts (see the module docstring)."""

    def __init__(self, scene: Scene) -> None:
        lines = [m for m in scene.measure if m.line is not None]
        areas = [m for m in scene.measure if m.polygon is not None]
        self.line_names = [m.name for m in lines]
        self.line_widths = np.array([float(np.hypot(*(m.line[1] - m.line[0]))) for m in lines])
        self.lines = np.array([m.line.ravel() for m in lines], dtype=np.float64).reshape(-1, 4)
        self.area_names = [m.name for m in areas]
        self.area_sizes = np.array([_area(m.polygon) for m in areas])
        rows, offsets, boxes = [], [0], []
        for m in areas:
            p = m.polygon
            rows.append(np.column_stack([p, np.roll(p, -1, axis=0)]))
            offsets.append(offsets[-1] + len(p))
            boxes.append([*p.min(axis=0), *p.max(axis=0)])
        self.edges = np.vstack(rows) if rows else np.zeros((0, 4))
        self.offsets = np.asarray(offsets, dtype=np.int64)
        self.boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        self.active = bool(lines or areas)
        self.reset()

    def reset(self) -> None:
        self._events: list[tuple[np.ndarray, ...]] = []
        self._area_times: list[float] = []
        self._area_counts: list[np.ndarray] = []
        self._area_speeds: list[np.ndarray] = []
        self._area_along: list[np.ndarray] = []

    def record(
        self,
        before: np.ndarray,
        pos: np.ndarray,
        vel: np.ndarray,
        idx: np.ndarray,
        t0: float,
        dt: float,
        desired: np.ndarray,
    ):
        """One step: ``before`` (n, 2) are the positions of agents ``idx`` at ``t0``, ``pos`` and
        ``vel`` the env's arrays at ``t0 + dt``, ``desired`` (n, 2) their desired velocities
        (the actions) in the step."""
        if len(self.lines):
            cap = len(idx) * len(self.lines)
            el = np.empty(cap, dtype=np.int64)
            ea = np.empty(cap, dtype=np.int64)
            ed = np.empty(cap, dtype=np.int64)
            et = np.empty(cap)
            c = line_crossings(before, pos, idx, self.lines, t0, dt, el, ea, ed, et)
            if c:
                self._events.append((el[:c], ea[:c], ed[:c], et[:c]))
        if len(self.area_names):
            counts = np.empty(len(self.area_names))
            speeds = np.empty(len(self.area_names))
            along = np.empty(len(self.area_names))
            desired = np.ascontiguousarray(desired, dtype=np.float64).reshape(len(idx), 2)
            area_step(pos, vel, idx, self.edges, self.offsets, self.boxes, counts, speeds, desired, along)
            self._area_times.append(t0 + dt)
            self._area_counts.append(counts)
            self._area_speeds.append(speeds)
            self._area_along.append(along)

    def crossings(self, name: str) -> dict[str, np.ndarray]:
        """Crossings of line ``name``: ``time`` (s), ``agent`` (index in possible_agents) and
        ``direction`` (+1 right to left, -1 left to right), in time order."""
        if not isinstance(name, str) or name not in self.line_names:  # an array of names is none
            raise InputError(
                f"line: no measurement line {show(name)}; lines: {', '.join(self.line_names) or 'none'}"
            )
        e = self.line_names.index(name)
        if self._events:
            el, ea, ed, et = (np.concatenate(col) for col in zip(*self._events))
            keep = el == e
            ea, ed, et = ea[keep], ed[keep], et[keep]
        else:
            ea, ed, et = np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        order = np.argsort(et, kind="stable")
        return {"time": et[order], "agent": ea[order], "direction": ed[order]}

    def summary(self, t_from: float | None = None, t_to: float | None = None) -> dict:
        """Flows per line and density per area over the window [t_from, t_to] (s).

        Lines: ``forward`` / ``backward`` crossings (+1 / -1) in the window, ``width`` (m) and
        ``flow`` (net crossings per second, P/s) and ``specific_flow`` (flow / width,
        P/(m s)). Without a window the flow is taken between the first and the last net-forward
        crossing: (count - 1) / (t_last - t_first), the rate at which the people passed (NaN
        with fewer than two). Areas: ``area`` (m²), ``density`` (mean persons per m² over the
        steps of the window), ``speed`` (mean speed of the people inside, m/s, NaN when none
        were; unsigned), ``velocity`` (their mean velocity along each one's desired direction,
        m/s, signed: below 0 when the crowd goes back against where it walks) and ``steps``.
        """
        for key, v in (("t_from", t_from), ("t_to", t_to)):
            if v is not None and not is_number(v):  # bools are not seconds; numpy numbers are
                raise InputError(f"{key}: expected a finite number of seconds or None, got {show(v)}")
        t_from = None if t_from is None else float(t_from)
        t_to = None if t_to is None else float(t_to)
        if t_from is not None and t_to is not None and t_to <= t_from:
            raise InputError(f"t_to: must be > t_from={t_from}, got {t_to}")
        out: dict = {"lines": {}, "areas": {}}
        for name, width in zip(self.line_names, self.line_widths):
            c = self.crossings(name)
            t, d = c["time"], c["direction"]
            lo = -math.inf if t_from is None else t_from
            hi = math.inf if t_to is None else t_to
            w = (t >= lo) & (t <= hi)
            fwd = int((d[w] > 0).sum())
            bwd = int((d[w] < 0).sum())
            if t_from is not None and t_to is not None:
                flow = (fwd - bwd) / (t_to - t_from)
            else:
                tf = t[w][d[w] > 0] if fwd >= bwd else t[w][d[w] < 0]
                net = abs(fwd - bwd)
                span = float(tf[-1] - tf[0]) if len(tf) >= 2 else 0.0
                flow = math.copysign((net - 1) / span, fwd - bwd) if net >= 2 and span > 0 else math.nan
            out["lines"][name] = {
                "forward": fwd,
                "backward": bwd,
                "width": float(width),
                "flow": float(flow),
                "specific_flow": float(flow / width),
            }
        times, counts, speeds, along = self._area_arrays()
        lo = -math.inf if t_from is None else t_from
        hi = math.inf if t_to is None else t_to
        w = (times >= lo) & (times <= hi)
        for a, (name, size) in enumerate(zip(self.area_names, self.area_sizes)):
            n = counts[w, a]
            total = float(n.sum())
            out["areas"][name] = {
                "area": float(size),
                "density": float(n.mean() / size) if len(n) else math.nan,
                "speed": float(speeds[w, a].sum() / total) if total > 0 else math.nan,
                "velocity": float(along[w, a].sum() / total) if total > 0 else math.nan,
                "steps": int(w.sum()),
            }
        return out

    def _area_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        k = len(self.area_names)
        times = np.asarray(self._area_times, dtype=np.float64)
        counts = np.asarray(self._area_counts, dtype=np.float64).reshape(len(times), k)
        speeds = np.asarray(self._area_speeds, dtype=np.float64).reshape(len(times), k)
        along = np.asarray(self._area_along, dtype=np.float64).reshape(len(times), k)
        return times, counts, speeds, along

    def series(self, name: str) -> dict[str, np.ndarray]:
        """Per step in area ``name``: ``time`` (s), ``count`` (persons), ``density`` (P/m²) and
        ``speed`` (mean m/s of those inside, NaN when none) and ``velocity`` (their mean
        velocity along their desired directions, m/s, signed)."""
        if not isinstance(name, str) or name not in self.area_names:
            raise InputError(
                f"area: no measurement area {show(name)}; areas: {', '.join(self.area_names) or 'none'}"
            )
        a = self.area_names.index(name)
        times, counts, speeds, along = self._area_arrays()
        counts, speeds, along = counts[:, a], speeds[:, a], along[:, a]
        with np.errstate(invalid="ignore", divide="ignore"):
            speed = np.where(counts > 0, speeds / np.maximum(counts, 1), np.nan)
            velocity = np.where(counts > 0, along / np.maximum(counts, 1), np.nan)
        return {
            "time": times,
            "count": counts,
            "density": counts / self.area_sizes[a],
            "speed": speed,
            "velocity": velocity,
        }


def walk_to_exits(env, max_steps: int | None = None) -> float:
    """Drive every live agent of an evacuation env down the exit distance field at its desired
    speed (the crowd of a RiMEA-style test, no policy) until none is left or ``max_steps`` have
    passed; returns the env's time (s). ``env`` is the env or its ``unwrapped``; call ``reset``
    first."""
    u = getattr(env, "unwrapped", env)
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    steps = 0
    while u.agents and (max_steps is None or steps < max_steps):
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        steps += 1
    return u.time
