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
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.geometry import FreeSpace, segment_clear
from antmarch.planners.jit import njit
from antmarch.planners.result import PlanError
from antmarch.planners.rings import _segments_distance

__all__ = ["auto_links"]

_ANGLE_TOL = 1e-7  # rad; directions closer than this count as the same
_MAX_DIRS = 256  # most links that may meet at one corner
_NEAREST = 24  # candidate ends per corner in the first pass


def auto_links(free: FreeSpace) -> np.ndarray:
    """MAKLINK free links ((m, 2, 2) float64) for the free space ``free``.

    Scale: a corner's link is short, so each corner first takes only its ``_NEAREST`` nearest
    candidate ends in the directions that would resolve it (and its own border feet); the
    corners still left with a free angle above 180 deg then take 16 times as many ends in
    their free angle, then every end, each time on top of the links so far. Each test of a
    candidate looks only at the rings and links whose bounding boxes meet the candidate's, so
    a scene of n obstacles is linked in about n log n time rather than n^3.
    """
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
    offsets = np.zeros((n_ring, _MAX_DIRS))
    counts = np.zeros(n_ring, dtype=np.int64)
    links = np.zeros((4 * n_ring + 8, 2, 2))
    # first pass: each corner's nearest ends in the directions that resolve it, and its border feet
    near = _nearest_ends(reflex, theta0, width, twin, ends, _NEAREST, True)  # (n_reflex, k), -1 padded
    own = n_ring + np.arange(len(rv))[:, None] + len(rv) * np.arange(4)[None, :]
    ce = np.concatenate([near, own], axis=1).ravel()
    ci = np.repeat(reflex, near.shape[1] + 4)
    n_links = _link_pass(
        ci[ce >= 0], ce[ce >= 0], ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box,
        free.eps, offsets, counts, links, np.int64(0),
    )  # fmt: skip
    gaps = _gaps(offsets, counts, width, is_reflex)
    for k in (16 * _NEAREST, len(ends)):
        left = np.flatnonzero(gaps > math.pi + 1e-6)
        if not len(left):
            break
        # the corners still open take more ends in their free angle, then every end, on top of the links so far
        if k < len(ends):
            near = _nearest_ends(left, theta0, width, twin, ends, k, False)
            ci = np.repeat(left, near.shape[1])
            ce = near.ravel()
            ci, ce = ci[ce >= 0], ce[ce >= 0]
        else:
            ci = np.repeat(left, len(ends))
            ce = np.tile(np.arange(len(ends)), len(left))
        n_links = _link_pass(
            ci, ce, ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box,
            free.eps, offsets, counts, links, n_links,
        )  # fmt: skip
        gaps = _gaps(offsets, counts, width, is_reflex)
    worst_vertex = int(np.argmax(gaps))
    worst_gap = float(gaps[worst_vertex])
    if worst_gap > math.pi + 1e-6:
        v = ring_xy[worst_vertex]
        raise PlanError(
            f"links: could not build MAKLINK links; a free angle of {math.degrees(worst_gap):.1f} deg is left "
            f"at the corner {v.tolist()}"
        )
    return links[:n_links].copy()


def _link_pass(
    ci,
    ce,
    ends,
    n_ring,
    is_reflex,
    theta0,
    width,
    twin,
    ring_xy,
    ring_off,
    ring_box,
    eps,
    offsets,
    counts,
    links,
    n_links,
):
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
        ci, ce, ends, n_ring, is_reflex, theta0, width, twin, ring_xy, ring_off, ring_box, eps, offsets, counts,
        links, n_links,
    )  # fmt: skip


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
def _nearest_ends(pts, theta0, width, twin, ends, k, resolve):
    """Per corner, the ``k`` nearest ends in the directions that resolve it (ties: lower index).

    ``pts`` are ring vertices (indices). A link from corner v whose direction lies more than
    ``width - 180 deg`` and less than 180 deg into v's free angle leaves both sides of it at
    most 180 deg: one such link resolves v. With ``resolve`` False, any direction strictly
    inside the free angle is kept (and at a pinch point, every direction). Ends are bucketed on a grid and searched ring by ring of cells outward, so a query
    costs about k cells, not all the ends. Rows are padded with -1.
    """
    n_end = ends.shape[0]
    k = min(k, n_end)
    out = np.full((pts.shape[0], k), -1, dtype=np.int64)
    lo_x = ends[0, 0]
    lo_y = ends[0, 1]
    hi_x = lo_x
    hi_y = lo_y
    for j in range(n_end):
        lo_x = min(lo_x, ends[j, 0])
        lo_y = min(lo_y, ends[j, 1])
        hi_x = max(hi_x, ends[j, 0])
        hi_y = max(hi_y, ends[j, 1])
    span = max(hi_x - lo_x, hi_y - lo_y, 1e-300)
    side = max(1, min(2048, int(math.sqrt(n_end / 4.0))))
    h = span / side
    cell = np.empty(n_end, dtype=np.int64)
    for j in range(n_end):
        cx = min(side - 1, int((ends[j, 0] - lo_x) / h))
        cy = min(side - 1, int((ends[j, 1] - lo_y) / h))
        cell[j] = cy * side + cx
    order = np.argsort(cell, kind="mergesort")
    first = np.zeros(side * side + 1, dtype=np.int64)
    for j in range(n_end):
        first[cell[j] + 1] += 1
    for c in range(side * side):
        first[c + 1] += first[c]
    best = np.empty(k)
    two_pi = 2.0 * math.pi
    for i in range(pts.shape[0]):
        v = pts[i]
        px = ends[v, 0]
        py = ends[v, 1]
        pinched = twin[v] != v
        gx = min(side - 1, max(0, int((px - lo_x) / h)))
        gy = min(side - 1, max(0, int((py - lo_y) / h)))
        count = 0
        r = 0
        while True:
            for yy in range(gy - r, gy + r + 1):
                if yy < 0 or yy >= side:
                    continue
                step = 1 if (yy == gy - r or yy == gy + r) else 2 * r
                xx = gx - r
                while xx <= gx + r:
                    if 0 <= xx < side:
                        c = yy * side + xx
                        for q in range(first[c], first[c + 1]):
                            j = order[q]
                            if j == v:
                                continue
                            dx = ends[j, 0] - px
                            dy = ends[j, 1] - py
                            d = dx * dx + dy * dy
                            if d <= 0.0 or (count == k and d >= best[k - 1]):
                                continue
                            if not pinched:
                                o = (math.atan2(dy, dx) - theta0[v]) % two_pi
                                if resolve:
                                    # one link this way leaves no free angle above 180 deg at v
                                    if o <= width[v] - math.pi + _ANGLE_TOL or o >= math.pi - _ANGLE_TOL:
                                        continue
                                elif o <= _ANGLE_TOL or o >= width[v] - _ANGLE_TOL:
                                    continue
                            m = count if count < k else k - 1
                            while m > 0 and (best[m - 1] > d or (best[m - 1] == d and out[i, m - 1] > j)):
                                best[m] = best[m - 1]
                                out[i, m] = out[i, m - 1]
                                m -= 1
                            best[m] = d
                            out[i, m] = j
                            if count < k:
                                count += 1
                    xx += step if step > 0 else 1
            if count == k and best[k - 1] <= (r * h) ** 2:
                break
            if r > side:
                break
            r += 1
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


_GRID_SPAN = 64  # cells a link may cover in the grid; a longer one goes on the list every query reads


@njit(cache=True)
def _grid_new(ring_xy, cap):
    """A bucket grid over the rings' extent for up to ``cap`` links (they are added by _grid_add)."""
    lo_x = ring_xy[:, 0].min()
    lo_y = ring_xy[:, 1].min()
    span = max(ring_xy[:, 0].max() - lo_x, ring_xy[:, 1].max() - lo_y, 1e-300)
    side = max(1, min(1024, int(math.sqrt(cap / 2.0))))
    geo = np.array([lo_x, lo_y, span / side])
    meta = np.array([side, 0, 0, 0], dtype=np.int64)  # side, entries, big links, query stamp
    head = np.full(side * side, -1, dtype=np.int64)
    nxt = np.empty(cap * _GRID_SPAN, dtype=np.int64)
    item = np.empty(cap * _GRID_SPAN, dtype=np.int64)
    big = np.empty(cap, dtype=np.int64)
    stamp = np.full(cap, -1, dtype=np.int64)
    return geo, meta, head, nxt, item, big, stamp


@njit(cache=True)
def _grid_cells(geo, side, x0, y0, x1, y1):
    h = geo[2]
    gx0 = min(side - 1, max(0, int((min(x0, x1) - geo[0]) / h)))
    gx1 = min(side - 1, max(0, int((max(x0, x1) - geo[0]) / h)))
    gy0 = min(side - 1, max(0, int((min(y0, y1) - geo[1]) / h)))
    gy1 = min(side - 1, max(0, int((max(y0, y1) - geo[1]) / h)))
    return gx0, gx1, gy0, gy1


@njit(cache=True)
def _grid_add(geo, meta, head, nxt, item, big, links, k):
    side = meta[0]
    gx0, gx1, gy0, gy1 = _grid_cells(
        geo, side, links[k, 0, 0], links[k, 0, 1], links[k, 1, 0], links[k, 1, 1]
    )
    if (gx1 - gx0 + 1) * (gy1 - gy0 + 1) > _GRID_SPAN:
        big[meta[2]] = k
        meta[2] += 1
        return
    for gy in range(gy0, gy1 + 1):
        for gx in range(gx0, gx1 + 1):
            c = gy * side + gx
            e = meta[1]
            item[e] = k
            nxt[e] = head[c]
            head[c] = e
            meta[1] = e + 1


@njit(cache=True)
def _grid_near(geo, meta, head, nxt, item, big, stamp, ax, ay, bx, by, eps, out):
    """Links whose cells meet segment a-b's box (grown by eps), each once, into ``out``; their count."""
    side = meta[0]
    meta[3] += 1
    tag = meta[3]
    n = 0
    for q in range(meta[2]):
        out[n] = big[q]
        n += 1
    gx0, gx1, gy0, gy1 = _grid_cells(
        geo, side, min(ax, bx) - eps, min(ay, by) - eps, max(ax, bx) + eps, max(ay, by) + eps
    )
    for gy in range(gy0, gy1 + 1):
        for gx in range(gx0, gx1 + 1):
            e = head[gy * side + gx]
            while e >= 0:
                k = item[e]
                if stamp[k] != tag:
                    stamp[k] = tag
                    out[n] = k
                    n += 1
                e = nxt[e]
    return n


@njit(cache=True)
def _conflicts(ax, ay, bx, by, links, near, n_near, eps):
    """True when segment a-b meets one of the accepted links ``near[:n_near]`` other than at a shared end point."""
    lo_x = min(ax, bx) - eps
    lo_y = min(ay, by) - eps
    hi_x = max(ax, bx) + eps
    hi_y = max(ay, by) + eps
    for q in range(n_near):
        k = near[q]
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
def _greedy_links(
    ci,
    ce,
    ends,
    n_ring,
    is_reflex,
    theta0,
    width,
    twin,
    ring_xy,
    ring_off,
    ring_box,
    eps,
    offsets,
    counts,
    links,
    n_links,
):
    """Accept candidates in order; ``offsets``, ``counts`` and ``links[:n_links]`` carry the links so far."""
    n_cand = ci.shape[0]
    buf = np.empty(2 * ring_xy.shape[0] + 2)
    sub_xy = np.empty_like(ring_xy)
    sub_off = np.empty(len(ring_off), dtype=ring_off.dtype)
    geo, meta, head, nxt, item, big, stamp = _grid_new(ring_xy, links.shape[0])
    for k in range(n_links):
        _grid_add(geo, meta, head, nxt, item, big, links, k)
    near = np.empty(links.shape[0], dtype=np.int64)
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
        n_near = _grid_near(geo, meta, head, nxt, item, big, stamp, ax, ay, bx, by, eps, near)
        if _conflicts(ax, ay, bx, by, links, near, n_near, eps):
            continue
        links[n_links, 0, 0] = ax
        links[n_links, 0, 1] = ay
        links[n_links, 1, 0] = bx
        links[n_links, 1, 1] = by
        _grid_add(geo, meta, head, nxt, item, big, links, n_links)
        n_links += 1
        if v_reflex and counts[v] < _MAX_DIRS:
            _insert(offsets, counts, v, ov)
        if e_reflex and counts[e] < _MAX_DIRS:
            _insert(offsets, counts, e, oe)
    return n_links


@njit(cache=True)
def _gaps(offsets, counts, width, is_reflex):
    """Largest free angle between links at each corner (0 where not reflex)."""
    out = np.zeros(len(width))
    for v in range(len(width)):
        if is_reflex[v]:
            out[v] = _largest_gap(offsets[v], counts[v], width[v])
    return out
