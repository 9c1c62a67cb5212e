"""Flat rings of the 2D free space without shapely: the fast path for disjoint polygons, and distances.

When the obstacles are simple, disjoint and inside the bounds, the free region is the
border (counter-clockwise) with one clockwise hole per obstacle, and ``geometry`` need not
ask shapely for it (:func:`_disjoint_rings`). The point and segment distances here are
shared by the free-space tests (``geometry``) and the MAKLINK link builder.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.jit import njit


def _disjoint_rings(polys: list[np.ndarray], bounds, eps: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Rings without shapely when the polygons are simple, disjoint and inside the bounds.

    The free region is then the border (counter-clockwise) with one clockwise hole per
    polygon. Returns None when that does not hold (shapely then builds the region).
    """
    xmin, ymin, xmax, ymax = bounds
    border = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    off = np.zeros(len(polys) + 2, dtype=np.int64)
    off[1] = 4
    off[2:] = 4 + np.cumsum([len(p) for p in polys])
    ring_xy = np.ascontiguousarray(np.vstack([border, *polys]), dtype=np.float64)
    if not _orient_holes(ring_xy, off, xmin, ymin, xmax, ymax, eps):
        return None
    if not _holes_simple_and_disjoint(ring_xy, off, eps):
        return None
    return ring_xy, off


@njit(cache=True)
def _orient_holes(ring_xy, ring_off, xmin, ymin, xmax, ymax, eps):
    """Make the holes clockwise (free side on the left); False if one leaves the bounds or has no area."""
    for r in range(1, len(ring_off) - 1):
        s = ring_off[r]
        e = ring_off[r + 1]
        n = e - s
        area2 = 0.0
        # the shoelace about the ring's first vertex: products of offsets, not of coordinates,
        # so that the sign does not depend on where the origin is
        x0 = ring_xy[s, 0]
        y0 = ring_xy[s, 1]
        for k in range(n):
            x = ring_xy[s + k, 0]
            y = ring_xy[s + k, 1]
            if x <= xmin + eps or y <= ymin + eps or x >= xmax - eps or y >= ymax - eps:
                return False
            area2 += (x - x0) * (ring_xy[s + (k + 1) % n, 1] - y0) - (ring_xy[s + (k + 1) % n, 0] - x0) * (
                y - y0
            )
        if abs(area2) <= eps:
            return False
        if area2 > 0.0:
            # swap in place, element by element: a slice assignment would compile numba's
            # shape-error formatting, seconds of JIT for nothing
            for k in range(n // 2):
                for d in range(2):
                    tmp = ring_xy[s + k, d]
                    ring_xy[s + k, d] = ring_xy[e - 1 - k, d]
                    ring_xy[e - 1 - k, d] = tmp
    return True


@njit(cache=True)
def _holes_simple_and_disjoint(ring_xy, ring_off, eps):
    """True when no two edges of the holes (rings 1..) meet, except neighbours at their
    shared vertex, and no hole lies inside another."""
    n_rings = len(ring_off) - 1
    for r in range(1, n_rings):
        s = ring_off[r]
        n = ring_off[r + 1] - s
        for k in range(n):
            ax = ring_xy[s + k, 0]
            ay = ring_xy[s + k, 1]
            bx = ring_xy[s + (k + 1) % n, 0]
            by = ring_xy[s + (k + 1) % n, 1]
            if (ax - bx) ** 2 + (ay - by) ** 2 <= eps * eps:
                return False
            for r2 in range(r, n_rings):
                s2 = ring_off[r2]
                n2 = ring_off[r2 + 1] - s2
                k2_start = k + 1 if r2 == r else 0
                for k2 in range(k2_start, n2):
                    if r2 == r and (k2 == k + 1 or (k == 0 and k2 == n - 1)):
                        continue  # neighbouring edges share a vertex
                    cx = ring_xy[s2 + k2, 0]
                    cy = ring_xy[s2 + k2, 1]
                    dx = ring_xy[s2 + (k2 + 1) % n2, 0]
                    dy = ring_xy[s2 + (k2 + 1) % n2, 1]
                    if _segments_distance(ax, ay, bx, by, cx, cy, dx, dy) <= eps:
                        return False
    for r in range(1, n_rings):
        px = ring_xy[ring_off[r], 0]
        py = ring_xy[ring_off[r], 1]
        for r2 in range(1, n_rings):
            if r2 != r and _inside_ring(px, py, ring_xy, ring_off[r2], ring_off[r2 + 1]):
                return False
    return True


@njit(cache=True)
def _inside_ring(px, py, ring_xy, s, e):
    inside = False
    n = e - s
    for k in range(n):
        ax = ring_xy[s + k, 0]
        ay = ring_xy[s + k, 1]
        bx = ring_xy[s + (k + 1) % n, 0]
        by = ring_xy[s + (k + 1) % n, 1]
        if (ay > py) != (by > py):
            if ax + (py - ay) * (bx - ax) / (by - ay) > px:
                inside = not inside
    return inside


@njit(cache=True)
def _segments_distance(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between segments a-b and c-d (0 when they cross)."""
    d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and ((d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)):
        return 0.0
    best = _point_segment_distance(ax, ay, cx, cy, dx, dy)
    best = min(best, _point_segment_distance(bx, by, cx, cy, dx, dy))
    best = min(best, _point_segment_distance(cx, cy, ax, ay, bx, by))
    return min(best, _point_segment_distance(dx, dy, ax, ay, bx, by))


@njit(cache=True)
def _point_segment_distance(px, py, ax, ay, bx, by):
    dx = bx - ax
    dy = by - ay
    ll = dx * dx + dy * dy
    t = 0.0
    if ll > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / ll
        t = min(1.0, max(0.0, t))
    qx = ax + t * dx - px
    qy = ay + t * dy - py
    return math.sqrt(qx * qx + qy * qy)
