"""Automatic MAKLINK free links: shortest-first links that leave only convex free cells.

At every corner that juts into the free space (a reflex vertex of the free region: the
free angle there exceeds 180 deg), links are added until no free angle above 180 deg is
left. A cell whose every angle is at most 180 deg is convex and simply connected, so the
links cut the free space into convex cells. Candidates join a corner to any other ring
vertex or to its perpendicular feet on the four border sides, shortest first; a candidate
is taken when it lies strictly inside a free angle above 180 deg at one of its corners,
crosses no obstacle and touches no accepted link except at a shared end point.

Every corner has a candidate that resolves it (in a simple polygon a reflex vertex always
sees another vertex strictly inside its angle, and the cell vertices are all candidates),
so the greedy pass ends with convex cells; the result is checked all the same.

Scale: a corner's link is short, so each corner first takes only its ``_NEAREST`` nearest
candidate ends (and its own border feet); should a corner be left with a free angle above
180 deg, the pass is run again with four times as many, up to all of them. Each test of a
candidate looks only at the rings and links whose bounding boxes meet the candidate's, so
a scene of n obstacles is linked in about n log n time rather than n^3.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.geometry import FreeSpace, _segments_distance, segment_clear
from antmarch.planners.jit import njit
from antmarch.planners.result import PlanError

__all__ = ["auto_links"]

_ANGLE_TOL = 1e-7  # rad; directions closer than this count as the same
_MAX_DIRS = 256  # most links that may meet at one corner
_NEAREST = 24  # candidate ends per corner in the first pass


def auto_links(free: FreeSpace) -> np.ndarray:
    """MAKLINK free links ((m, 2, 2) float64) for the free space ``free``."""
    ring_xy, ring_off = free.ring_xy, free.ring_off
    theta0, width, twin = _wedges(ring_xy, ring_off)
    # a corner where rings pinch (an obstacle touching the border or another one at a point)
    # may jut into the free space by its own ring, yet leave only small free angles
    reflex = free.reflex_vertices()
    reflex = reflex[width[reflex] > math.pi + _ANGLE_TOL]
    if len(reflex) == 0:
        return np.zeros((0, 2, 2))
    xmin, ymin, xmax, ymax = free.bounds
    c = free.clearance
    lo_x, lo_y, hi_x, hi_y = xmin + c, ymin + c, xmax - c, ymax - c
    rv = ring_xy[reflex]
    feet = np.concatenate(
        [
            np.column_stack([np.full(len(rv), lo_x), rv[:, 1]]),
            np.column_stack([np.full(len(rv), hi_x), rv[:, 1]]),
            np.column_stack([rv[:, 0], np.full(len(rv), lo_y)]),
            np.column_stack([rv[:, 0], np.full(len(rv), hi_y)]),
        ]
    )
    ends = np.concatenate([ring_xy, feet])  # candidate far ends: ring vertices, then border feet
    n_ring = len(ring_xy)
    is_reflex = np.zeros(n_ring, dtype=np.bool_)
    is_reflex[reflex] = True
    ring_box = _ring_boxes(ring_xy, ring_off)
    nearest = _NEAREST
    while True:
        full = nearest >= len(ends)
        if full:
            ci = np.repeat(reflex, len(ends))
            ce = np.tile(np.arange(len(ends)), len(reflex))
        else:
            near = _nearest_ends(rv, ends, nearest)  # (n_reflex, nearest)
            own = n_ring + np.arange(len(rv))[:, None] + len(rv) * np.arange(4)[None, :]  # its border feet
            ce = np.concatenate([near, own], axis=1).ravel()
            ci = np.repeat(reflex, near.shape[1] + 4)
        links, worst_vertex, worst_gap = _link_pass(
            ci, ce, ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box, free.eps
        )
        if worst_gap <= math.pi + 1e-6 or full:
            break
        nearest *= 4
    if worst_gap > math.pi + 1e-6:
        v = ring_xy[worst_vertex]
        raise PlanError(
            f"links: could not build MAKLINK links; a free angle of {math.degrees(worst_gap):.1f} deg is left "
            f"at the corner {v.tolist()}"
        )
    return links


def _link_pass(ci, ce, ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box, eps):
    """One greedy pass over the (corner, end) candidates ``ci``, ``ce``, shortest first."""
    # a pair of two corners is kept once, from the lower one
    keep = ce != ci
    ci, ce = ci[keep], ce[keep]
    both = (ce < n_ring) & is_reflex[np.minimum(ce, n_ring - 1)]
    swap = both & (ce < ci)
    ci, ce = np.where(swap, ce, ci), np.where(swap, ci, ce)
    pair = np.unique(ci.astype(np.int64) * len(ends) + ce)
    ci, ce = pair // len(ends), pair % len(ends)
    d = ends[ce] - ring_xy[ci]
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length > 2 * eps
    ci, ce, length = ci[keep], ce[keep], length[keep]
    order = np.lexsort((ce, ci, length))
    ci, ce = ci[order], ce[order]
    return _greedy_links(
        ci, ce, ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box, eps
    )


@njit(cache=True)
def _ring_boxes(ring_xy, ring_off):
    n = len(ring_off) - 1
    box = np.empty((n, 4))
    for r in range(n):
        s = ring_off[r]
        e = ring_off[r + 1]
        box[r, 0] = ring_xy[s, 0]
        box[r, 1] = ring_xy[s, 1]
        box[r, 2] = ring_xy[s, 0]
        box[r, 3] = ring_xy[s, 1]
        for k in range(s + 1, e):
            box[r, 0] = min(box[r, 0], ring_xy[k, 0])
            box[r, 1] = min(box[r, 1], ring_xy[k, 1])
            box[r, 2] = max(box[r, 2], ring_xy[k, 0])
            box[r, 3] = max(box[r, 3], ring_xy[k, 1])
    return box


@njit(cache=True)
def _nearest_ends(pts, ends, k):
    """Indices of the ``k`` ends nearest each point (ties: the lower index), (len(pts), k)."""
    k = min(k, ends.shape[0])
    out = np.empty((pts.shape[0], k), dtype=np.int64)
    best = np.empty(k)
    for i in range(pts.shape[0]):
        count = 0
        for j in range(ends.shape[0]):
            d = (ends[j, 0] - pts[i, 0]) ** 2 + (ends[j, 1] - pts[i, 1]) ** 2
            if count == k and d >= best[k - 1]:
                continue
            m = count if count < k else k - 1
            while m > 0 and best[m - 1] > d:
                best[m] = best[m - 1]
                out[i, m] = out[i, m - 1]
                m -= 1
            best[m] = d
            out[i, m] = j
            if count < k:
                count += 1
    return out


@njit(cache=True)
def _local_rings(ax, ay, bx, by, ring_xy, ring_off, ring_box, eps, sub_xy, sub_off):
    """Copy the rings whose boxes come within ``eps`` of segment a-b's box into sub_xy/sub_off.

    A ring whose box is farther cannot meet the segment, nor hold or come near its middle,
    so every test of the segment gives the same answer on these rings alone.
    """
    lo_x = min(ax, bx) - eps
    lo_y = min(ay, by) - eps
    hi_x = max(ax, bx) + eps
    hi_y = max(ay, by) + eps
    n_sub = 0
    n_pts = 0
    sub_off[0] = 0
    for r in range(len(ring_off) - 1):
        if ring_box[r, 0] > hi_x or ring_box[r, 2] < lo_x or ring_box[r, 1] > hi_y or ring_box[r, 3] < lo_y:
            continue
        for k in range(ring_off[r], ring_off[r + 1]):
            sub_xy[n_pts, 0] = ring_xy[k, 0]
            sub_xy[n_pts, 1] = ring_xy[k, 1]
            n_pts += 1
        n_sub += 1
        sub_off[n_sub] = n_pts
    return n_sub


def _wedges(ring_xy: np.ndarray, ring_off: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per ring vertex: the direction where its free angle starts (CCW), its size, and its twin.

    Rings may pinch: touch at a vertex that each of them holds (an obstacle touching the
    border, or another obstacle, at a point). There the free angle of one ring holds the
    walls of the others, and the free directions are the gaps between the rings' blocked
    angles. Each ring vertex keeps the gap that starts at its own wall: its free angle
    ends where the next blocked angle (CCW) begins. ``twin[v]`` is the next ring vertex at
    the same point (a cycle; ``v`` itself where no other ring touches).
    """
    idx = np.arange(len(ring_xy))
    start = np.repeat(ring_off[:-1], np.diff(ring_off))
    size = np.repeat(np.diff(ring_off), np.diff(ring_off))
    nxt = ring_xy[start + (idx - start + 1) % size]
    prv = ring_xy[start + (idx - start - 1) % size]
    a_next = np.arctan2(nxt[:, 1] - ring_xy[:, 1], nxt[:, 0] - ring_xy[:, 0])
    a_prev = np.arctan2(prv[:, 1] - ring_xy[:, 1], prv[:, 0] - ring_xy[:, 0])
    # free region on the left of each edge: the free angle runs CCW from the next edge to the previous one
    theta0 = a_next
    width = np.mod(a_prev - a_next, 2 * np.pi)
    twin = np.arange(len(ring_xy))
    order = np.lexsort((ring_xy[:, 1], ring_xy[:, 0]))
    same = np.all(ring_xy[order[1:]] == ring_xy[order[:-1]], axis=1)
    starts = np.flatnonzero(np.r_[True, ~same])
    for a, b in zip(starts, np.r_[starts[1:], len(order)]):
        group = order[a:b]
        if len(group) < 2:
            continue
        blocked_from = theta0[group] + width[group]  # where each ring's blocked angle begins
        for v in group:
            width[v] = np.min(np.mod(blocked_from - theta0[v], 2 * np.pi))
        twin[group] = np.roll(group, -1)
    return theta0, width, twin


@njit(cache=True)
def _largest_gap(offsets, count, width):
    """Largest angle between consecutive link directions (sorted offsets) within a free angle."""
    best = 0.0
    prev = 0.0
    for k in range(count):
        best = max(best, offsets[k] - prev)
        prev = offsets[k]
    return max(best, width - prev)


@njit(cache=True)
def _splits_big_gap(offsets, count, width, o):
    """True when direction offset ``o`` lies strictly inside a gap above 180 deg."""
    if o <= _ANGLE_TOL or o >= width - _ANGLE_TOL:
        return False
    lo = 0.0
    hi = width
    for k in range(count):
        if offsets[k] <= o:
            lo = offsets[k]
        else:
            hi = offsets[k]
            break
    if o - lo <= _ANGLE_TOL or hi - o <= _ANGLE_TOL:
        return False
    return hi - lo > math.pi + 1e-9


@njit(cache=True)
def _insert(offsets, counts, v, o):
    n = counts[v]
    k = n
    while k > 0 and offsets[v, k - 1] > o:
        offsets[v, k] = offsets[v, k - 1]
        k -= 1
    offsets[v, k] = o
    counts[v] = n + 1


@njit(cache=True)
def _conflicts(ax, ay, bx, by, links, n_links, eps):
    """True when segment a-b meets an accepted link other than at a shared end point."""
    lo_x = min(ax, bx) - eps
    lo_y = min(ay, by) - eps
    hi_x = max(ax, bx) + eps
    hi_y = max(ay, by) + eps
    for k in range(n_links):
        cx = links[k, 0, 0]
        cy = links[k, 0, 1]
        dx = links[k, 1, 0]
        dy = links[k, 1, 1]
        if min(cx, dx) > hi_x or max(cx, dx) < lo_x or min(cy, dy) > hi_y or max(cy, dy) < lo_y:
            continue  # boxes apart: the segments cannot meet
        shared = False
        for s in range(4):
            px = ax if s < 2 else bx
            py = ay if s < 2 else by
            qx = cx if s % 2 == 0 else dx
            qy = cy if s % 2 == 0 else dy
            if abs(px - qx) <= eps and abs(py - qy) <= eps:
                shared = True
                # two segments from one point meet only there unless they run the same way
                ox = bx if s < 2 else ax
                oy = by if s < 2 else ay
                rx = dx if s % 2 == 0 else cx
                ry = dy if s % 2 == 0 else cy
                ux = ox - px
                uy = oy - py
                wx = rx - px
                wy = ry - py
                cross = ux * wy - uy * wx
                dot = ux * wx + uy * wy
                nu = math.sqrt(ux * ux + uy * uy) * math.sqrt(wx * wx + wy * wy)
                if abs(cross) <= _ANGLE_TOL * nu and dot > 0:
                    return True
        if not shared and _segments_distance(ax, ay, bx, by, cx, cy, dx, dy) <= eps:
            return True
    return False


@njit(cache=True)
def _owner(v, angle, theta0, width, twin):
    """The ring vertex at v's point whose free angle holds direction ``angle``, and the offset there."""
    two_pi = 2.0 * math.pi
    u = v
    while True:
        o = (angle - theta0[u]) % two_pi
        if o < width[u]:
            return u, o
        u = twin[u]
        if u == v:
            return v, (angle - theta0[v]) % two_pi


@njit(cache=True)
def _greedy_links(ci, ce, ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box, eps):
    n_cand = ci.shape[0]
    offsets = np.zeros((n_ring, _MAX_DIRS))
    counts = np.zeros(n_ring, dtype=np.int64)
    links = np.zeros((min(n_cand, 4 * n_ring + 8), 2, 2))
    n_links = np.int64(0)  # not a literal 0, which would compile _conflicts a second time
    buf = np.empty(2 * ring_xy.shape[0] + 2)
    sub_xy = np.empty_like(ring_xy)
    sub_off = np.empty(len(ring_off), dtype=ring_off.dtype)
    for c in range(n_cand):
        if n_links >= links.shape[0]:
            break
        ax = ring_xy[ci[c], 0]
        ay = ring_xy[ci[c], 1]
        bx = ends[ce[c], 0]
        by = ends[ce[c], 1]
        # at a pinch point the link leaves through the free angle of one of the rings there
        v, ov = _owner(ci[c], math.atan2(by - ay, bx - ax), theta0, width, twin)
        v_reflex = is_reflex[v]
        useful = v_reflex and counts[v] < _MAX_DIRS and _splits_big_gap(offsets[v], counts[v], width[v], ov)
        e = ce[c]
        oe = 0.0
        e_reflex = False
        if e < n_ring:
            e, oe = _owner(e, math.atan2(ay - by, ax - bx), theta0, width, twin)
            e_reflex = is_reflex[e]
            if e_reflex and counts[e] < _MAX_DIRS and _splits_big_gap(offsets[e], counts[e], width[e], oe):
                useful = True
        if not useful:
            continue
        n_sub = _local_rings(ax, ay, bx, by, ring_xy, ring_off, ring_box, eps, sub_xy, sub_off)
        if not segment_clear(ax, ay, bx, by, sub_xy, sub_off[: n_sub + 1], eps, buf):
            continue
        if _conflicts(ax, ay, bx, by, links, n_links, eps):
            continue
        links[n_links, 0, 0] = ax
        links[n_links, 0, 1] = ay
        links[n_links, 1, 0] = bx
        links[n_links, 1, 1] = by
        n_links += 1
        if v_reflex and counts[v] < _MAX_DIRS:
            _insert(offsets, counts, v, ov)
        if e_reflex and counts[e] < _MAX_DIRS:
            _insert(offsets, counts, e, oe)
    worst_gap = 0.0
    worst_vertex = -1
    for v in range(n_ring):
        if is_reflex[v]:
            g = _largest_gap(offsets[v], counts[v], width[v])
            if g > worst_gap:
                worst_gap = g
                worst_vertex = v
    return links[:n_links].copy(), worst_vertex, worst_gap
