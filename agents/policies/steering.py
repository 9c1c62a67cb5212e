"""Steering: pure pursuit along a planned path, and breadcrumb trails for column following.

Pure pursuit (Coulter 1992) aims at the point one lookahead distance further along the path
than the agent's projection on it; the projection only moves forward, so an agent pushed off
its route comes back to where it was, not to an earlier leg.

A breadcrumb trail is the polyline an agent walked, sampled every ``crumb`` metres, kept in a
ring of ``capacity`` points per agent with cumulative arc length; the agent's current position
is the trail's head. The kernels are pure functions of arrays (numba).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit

__all__ = ["PurePursuit", "follow_columns", "follow_trails", "record_trails"]


class PurePursuit:
    """Pure pursuit along one path ``(n, 2)``; ``progress`` is the arc length reached so far.

    window: metres ahead of ``progress`` the projection may jump in one call; default twice the
    lookahead (at least 10 m), so an agent covering many metres per step is never projected
    behind where it stands.
    """

    def __init__(self, path: np.ndarray, lookahead: float, window: float | None = None) -> None:
        path = np.asarray(path, dtype=np.float64)[:, :2]
        if path.ndim != 2 or len(path) < 1 or not np.all(np.isfinite(path)):
            raise InputError(f"path: expected a finite (n, 2) array with n >= 1, got shape {path.shape}")
        if not lookahead > 0:
            raise InputError(f"lookahead: must be > 0 m, got {lookahead!r}")
        if window is not None and not window > 0:
            raise InputError(f"window: must be > 0 m, got {window!r}")
        if len(path) == 1:
            path = np.vstack([path, path])
        self.path = path
        self.lookahead = float(lookahead)
        self.window = float(window) if window is not None else max(10.0, 2.0 * self.lookahead)
        seg = np.diff(path, axis=0)
        self.seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.length = float(self.cum[-1])
        self.progress = 0.0

    def point_at(self, s: float) -> np.ndarray:
        """The path point at arc length ``s`` (clamped to the path)."""
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self.cum, s, side="right") - 1)
        k = min(k, len(self.seg_len) - 1)
        if self.seg_len[k] <= 0:
            return self.path[k].copy()
        t = (s - self.cum[k]) / self.seg_len[k]
        return self.path[k] + t * (self.path[k + 1] - self.path[k])

    def project(self, position: np.ndarray, window: float | None = None) -> float:
        """Advance ``progress`` to the nearest path point to ``position`` within ``window`` m ahead."""
        window = self.window if window is None else window
        p = np.asarray(position, dtype=np.float64)[:2]
        a, b = self.path[:-1], self.path[1:]
        d = b - a
        ll = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / ll, 0.0, 1.0)
        s = self.cum[:-1] + t * self.seg_len
        dist = np.hypot(*(a + t[:, None] * d - p).T)
        ok = (s >= self.progress - 1e-9) & (s <= self.progress + window)
        if ok.any():
            dist = np.where(ok, dist, np.inf)
            self.progress = max(self.progress, float(s[int(np.argmin(dist))]))
        return self.progress

    def remaining(self) -> np.ndarray:
        """The path still ahead: the projection point, then the remaining vertices."""
        k = int(np.searchsorted(self.cum, self.progress, side="right"))
        return np.vstack([self.point_at(self.progress), self.path[k:]])

    def steer(
        self,
        position: np.ndarray,
        speed: float,
        clear: Callable[[np.ndarray, np.ndarray], bool] | None = None,
    ) -> np.ndarray:
        """Desired velocity (same units as ``speed``) toward the lookahead point.

        clear: ``clear(position, target)`` is False when the straight walk to ``target`` is
        blocked (a cliff). Then the lookahead is halved until the walk is clear, down to the
        projection point itself, so the agent cuts no corner of its route into a cliff.
        """
        p = np.asarray(position, dtype=np.float64)[:2]
        self.project(p)
        look = self.lookahead
        target = self.point_at(self.progress + look)
        if clear is not None:
            while look > 1e-3 * self.lookahead and not clear(p, target):
                look *= 0.5
                target = self.point_at(self.progress + look)
            if not clear(p, target):
                target = self.point_at(self.progress)
        d = target - p
        n = math.hypot(d[0], d[1])
        if n < 1e-9:
            return np.zeros(2)
        # near the end the request shrinks, so the agent stops on the goal instead of circling it
        return d / n * speed * min(1.0, n / self.lookahead) if self.done else d / n * speed

    @property
    def done(self) -> bool:
        return self.progress >= self.length - self.lookahead


@njit(cache=True)
def record_trails(xy, s, count, positions, active, crumb):
    """Append each active agent's position to its trail once it is ``crumb`` m from the last crumb."""
    cap = xy.shape[1]
    for i in range(positions.shape[0]):
        if not active[i]:
            continue
        px = positions[i, 0]
        py = positions[i, 1]
        c = count[i]
        if c == 0:
            xy[i, 0, 0] = px
            xy[i, 0, 1] = py
            s[i, 0] = 0.0
            count[i] = 1
            continue
        j = (c - 1) % cap
        d = math.hypot(px - xy[i, j, 0], py - xy[i, j, 1])
        if d >= crumb:
            k = c % cap
            xy[i, k, 0] = px
            xy[i, k, 1] = py
            s[i, k] = s[i, j] + d
            count[i] = c + 1


@njit(cache=True)
def _nearest_on_trail(xy, s, count, lo_abs, head_x, head_y, head_s, a, px, py, start, window):
    """Arc length of the nearest point to (px, py) on trail ``a`` from absolute index ``start``."""
    cap = xy.shape[1]
    best_d = 1e300
    best_s = s[a, start % cap]
    best_k = start
    k = start
    end = count[a]  # segment k joins point k and point k+1 (or the head for the last one)
    while k < end and k < start + window:
        j = k % cap
        ax = xy[a, j, 0]
        ay = xy[a, j, 1]
        sa = s[a, j]
        if k + 1 < end:
            jn = (k + 1) % cap
            bx = xy[a, jn, 0]
            by = xy[a, jn, 1]
            sb = s[a, jn]
        else:
            bx = head_x
            by = head_y
            sb = head_s
        dx = bx - ax
        dy = by - ay
        ll = dx * dx + dy * dy
        t = 0.0
        if ll > 0.0:
            t = min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / ll))
        qx = ax + t * dx - px
        qy = ay + t * dy - py
        d = qx * qx + qy * qy
        if d < best_d:
            best_d = d
            best_s = sa + t * (sb - sa)
            best_k = k
        k += 1
    return best_s, best_k


@njit(cache=True)
def _trail_point(xy, s, count, lo_abs, head_x, head_y, head_s, a, target_s, from_k):
    """The point at arc length ``target_s`` on trail ``a``, searching forward from index ``from_k``."""
    cap = xy.shape[1]
    end = count[a]
    if target_s >= head_s:
        return head_x, head_y
    k = max(from_k, lo_abs)
    if target_s <= s[a, k % cap]:
        j = k % cap
        return xy[a, j, 0], xy[a, j, 1]
    while k < end:
        j = k % cap
        if k + 1 < end:
            jn = (k + 1) % cap
            bx = xy[a, jn, 0]
            by = xy[a, jn, 1]
            sb = s[a, jn]
        else:
            bx = head_x
            by = head_y
            sb = head_s
        if sb >= target_s:
            sa = s[a, j]
            t = 0.0 if sb <= sa else (target_s - sa) / (sb - sa)
            return xy[a, j, 0] + t * (bx - xy[a, j, 0]), xy[a, j, 1] + t * (by - xy[a, j, 1])
        k += 1
    return head_x, head_y


@njit(cache=True)
def follow_trails(
    xy, s, count, positions, velocities, followers, ahead, spacing, proj, lookahead, gain, max_speed, dt, out
):
    """Desired velocities (m/s) of ``followers`` walking the trail of ``ahead`` at ``spacing``.

    Each follower projects itself on the trail of the agent ahead (forward from ``proj``, its
    last projection, updated in place) and sets its speed to the ahead agent's speed plus
    ``gain`` times the arc-length gap error, within [0, max_speed]. It aims at the trail point
    one ``lookahead`` (or one step of ``dt`` at that speed, if longer) further on, never past
    the point ``spacing`` behind where the agent ahead will be after this step: its trail
    extended by one step of its velocity. So a follower whose step is longer than its spacing
    (a march step of seconds) lands behind the agent ahead instead of on its last position.
    """
    cap = xy.shape[1]
    for n in range(followers.shape[0]):
        f = followers[n]
        a = ahead[n]
        px = positions[f, 0]
        py = positions[f, 1]
        c = count[a]
        out[n, 0] = 0.0
        out[n, 1] = 0.0
        if c == 0:
            continue
        lo_abs = max(0, c - cap)
        jl = (c - 1) % cap
        head_x = positions[a, 0]
        head_y = positions[a, 1]
        head_s = s[a, jl] + math.hypot(head_x - xy[a, jl, 0], head_y - xy[a, jl, 1])
        start = max(proj[n], lo_abs)
        s_f, k_f = _nearest_on_trail(xy, s, count, lo_abs, head_x, head_y, head_s, a, px, py, start, 64)
        proj[n] = k_f
        gap = head_s - s_f
        err = gap - spacing[n]
        # ahead's speed along its own heading: the feed-forward that keeps the gap steady
        vx = velocities[a, 0]
        vy = velocities[a, 1]
        v_ahead = math.hypot(vx, vy)
        ext = v_ahead * dt
        speed = min(max_speed, max(0.0, v_ahead + gain * err))
        look = min(s_f + max(lookahead, speed * dt), head_s + ext - spacing[n])
        if look <= s_f:
            look = s_f + 1e-6 if err + ext > 0.0 else s_f
        if look > head_s and v_ahead > 0.0:
            # past the head: on the ahead agent's predicted walk along its velocity
            tx = head_x + (look - head_s) * vx / v_ahead
            ty = head_y + (look - head_s) * vy / v_ahead
        else:
            tx, ty = _trail_point(xy, s, count, lo_abs, head_x, head_y, head_s, a, min(look, head_s), k_f)
        dx = tx - px
        dy = ty - py
        dn = math.hypot(dx, dy)
        if dn < 1e-9 or speed <= 0.0:
            continue
        out[n, 0] = dx / dn * speed
        out[n, 1] = dy / dn * speed


@njit(cache=True)
def follow_columns(
    xy, s, count, positions, velocities, active, health, column_ahead, rows, spacing, proj,
    crumb, lookahead, gain, max_speed, dt, out,
):  # fmt: skip
    """One step of column following for the followers ``rows``, in one call.

    Lays this step's breadcrumbs of the ``active`` agents (:func:`record_trails`), picks the
    agent each follower follows (the one ahead in its column, or past casualties, health at 0,
    the next live one further up), follows it to the end of its trail when it got out (it is no
    longer active and not a casualty) and at the follower's ``spacing[row]`` otherwise, and
    writes the desired velocities (m/s) to ``out`` (:func:`follow_trails`); ``proj[row]`` is
    each follower's projection on that trail, updated in place. Returns -1, or the first row of
    ``rows`` that is a leader (it has no agent ahead), in which case nothing is written.
    """
    n = rows.shape[0]
    for i in range(n):
        if column_ahead[rows[i]] < 0:
            return rows[i]
    record_trails(xy, s, count, positions, active, crumb)
    ahead = np.empty(n, dtype=np.int64)
    gap = np.empty(n)
    mine = np.empty(n, dtype=np.int64)
    for i in range(n):
        a = column_ahead[rows[i]]
        while health[a] <= 0.0 and column_ahead[a] >= 0:
            a = column_ahead[a]
        ahead[i] = a
        gap[i] = 0.0 if (not active[a] and health[a] > 0.0) else spacing[rows[i]]
        mine[i] = proj[rows[i]]
    follow_trails(
        xy, s, count, positions, velocities, rows, ahead, gap, mine, lookahead, gain, max_speed, dt, out
    )
    for i in range(n):
        proj[rows[i]] = mine[i]
    return -1
