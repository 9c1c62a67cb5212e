"""Exact references for the 2D planners.

* :func:`visibility_optimum`: the continuous shortest path around the obstacles (grown by
  the clearance). A shortest path in a polygonal domain bends only at corners that jut
  into the free space, so a shortest path over the visibility graph of those corners
  plus S and T is the optimum.
* :func:`point_set_optimum`: the best path that crosses the links of a sequence at their
  division points, by dynamic programming over the links. This is what an ant colony
  over the same points can at best find.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.geometry import FreeSpace, _reflex_vertices, segment_free
from antmarch.planners.jit import njit
from antmarch.planners.ksp import _dijkstra
from antmarch.planners.result import PlanError

__all__ = ["point_set_optimum", "visibility_optimum"]


@njit(cache=True)
def _tangent(vx, vy, wx, wy, nbr, i):
    """True when the line v-w leaves both ring neighbours of corner i on one side (or on it)."""
    if nbr[i, 0] != nbr[i, 0]:  # NaN: S or T, no neighbours
        return True
    ux = wx - vx
    uy = wy - vy
    c1 = ux * (nbr[i, 1] - vy) - uy * (nbr[i, 0] - vx)
    c2 = ux * (nbr[i, 3] - vy) - uy * (nbr[i, 2] - vx)
    return c1 * c2 >= 0.0


@njit(cache=True)
def _visibility_shortest(pts, nbr, ring_xy, ring_off, eps):
    """Dijkstra from pts[0] to pts[-1] over the visibility graph of ``pts`` (dense, O(n^2)).

    ``nbr[i]`` holds the two ring neighbours of corner i (NaN for S and T). A shortest
    path bends only where it wraps a corner, so edges that are not tangent at a corner
    are left out (a path straight through a corner has the same length without it).
    """
    n = pts.shape[0]
    buf = np.empty(2 * ring_xy.shape[0] + 2)
    w = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            if not _tangent(pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1], nbr, i):
                continue
            if not _tangent(pts[j, 0], pts[j, 1], pts[i, 0], pts[i, 1], nbr, j):
                continue
            if segment_free(pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1], ring_xy, ring_off, eps, buf):
                d = math.hypot(pts[i, 0] - pts[j, 0], pts[i, 1] - pts[j, 1])
                w[i, j] = d
                w[j, i] = d
    # int64 ends, not literals, so the cached _dijkstra of the MAKLINK graph serves here too
    return _dijkstra(w, np.int64(0), np.int64(n - 1), np.zeros(n, dtype=np.bool_))


def visibility_optimum(free: FreeSpace, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The shortest path from ``start`` to ``goal`` in ``free`` ((n, 2)); raises when none."""
    # plain writable float64 copies: one kernel specialisation whatever arrays come in
    start = np.array(start, dtype=np.float64)
    goal = np.array(goal, dtype=np.float64)
    path = _visibility_path(start, goal, free.ring_xy, free.ring_off, free.eps)
    if len(path) == 0:
        raise PlanError("goal: not reachable from start in the free space")
    return path


@njit(cache=True)
def _visibility_path(start, goal, ring_xy, ring_off, eps):
    """Corners with their ring neighbours, then the shortest path; empty when there is none."""
    idx = _reflex_vertices(ring_xy, ring_off, eps)
    n = len(idx) + 2
    pts = np.empty((n, 2))
    nbr = np.full((n, 4), np.nan)
    # element by element: a slice assignment would compile numba's shape-error formatting
    for d in range(2):
        pts[0, d] = start[d]
        pts[n - 1, d] = goal[d]
    r = 0
    for c in range(len(idx)):
        i = idx[c]
        while ring_off[r + 1] <= i:
            r += 1
        lo = ring_off[r]
        size = ring_off[r + 1] - lo
        before = lo + (i - lo - 1) % size
        after = lo + (i - lo + 1) % size
        for d in range(2):
            pts[c + 1, d] = ring_xy[i, d]
            nbr[c + 1, d] = ring_xy[before, d]
            nbr[c + 1, 2 + d] = ring_xy[after, d]
    total, prev = _visibility_shortest(pts, nbr, ring_xy, ring_off, eps)
    if not np.isfinite(total):
        return np.empty((0, 2))
    count = 1
    j = n - 1
    while j != 0:
        j = prev[j]
        count += 1
    path = np.empty((count, 2))
    j = n - 1
    for k in range(count - 1, -1, -1):
        path[k, 0] = pts[j, 0]
        path[k, 1] = pts[j, 1]
        j = prev[j]
    return path


@njit(cache=True)
def _dp_over_links(pts, npts, nlinks, start, goal, passable, trusted):
    """Best path S -> one point per link -> T for each corridor; returns (lengths, choice).

    pts (K, L, P, 2); npts (K, L); nlinks (K,); passable (K, L + 1, P, P) checked legs;
    trusted (K, L + 1): legs inside one convex cell, where every pair is passable.
    """
    n_corr = pts.shape[0]
    lmax = pts.shape[1]
    pmax = pts.shape[2]
    best_len = np.full(n_corr, np.inf)
    choice = np.full((n_corr, max(lmax, 1)), -1, dtype=np.int64)
    cost = np.empty(pmax)
    new = np.empty(pmax)
    back = np.full((max(lmax, 1), pmax), -1, dtype=np.int64)
    for k in range(n_corr):
        nl = nlinks[k]
        if nl == 0:
            if trusted[k, 0] or passable[k, 0, 0, 0]:
                best_len[k] = math.hypot(goal[0] - start[0], goal[1] - start[1])
            continue
        for j in range(npts[k, 0]):
            ok = trusted[k, 0] or passable[k, 0, 0, j]
            cost[j] = math.hypot(pts[k, 0, j, 0] - start[0], pts[k, 0, j, 1] - start[1]) if ok else np.inf
        for i in range(1, nl):
            for j in range(npts[k, i]):
                bj = np.inf
                arg = -1
                for a in range(npts[k, i - 1]):
                    if cost[a] == np.inf:
                        continue
                    if not (trusted[k, i] or passable[k, i, a, j]):
                        continue
                    d = cost[a] + math.hypot(
                        pts[k, i, j, 0] - pts[k, i - 1, a, 0], pts[k, i, j, 1] - pts[k, i - 1, a, 1]
                    )
                    if d < bj:
                        bj = d
                        arg = a
                new[j] = bj
                back[i, j] = arg
            for j in range(npts[k, i]):
                cost[j] = new[j]
        last = nl - 1
        bj = np.inf
        arg = -1
        for a in range(npts[k, last]):
            if cost[a] == np.inf or not (trusted[k, nl] or passable[k, nl, a, 0]):
                continue
            d = cost[a] + math.hypot(goal[0] - pts[k, last, a, 0], goal[1] - pts[k, last, a, 1])
            if d < bj:
                bj = d
                arg = a
        if arg < 0:
            continue
        best_len[k] = bj
        choice[k, last] = arg
        for i in range(last, 0, -1):
            choice[k, i - 1] = back[i, choice[k, i]]
    return best_len, choice


def point_set_optimum(points) -> tuple[float, int, np.ndarray]:
    """Exact optimum over a :class:`~antmarch.planners.aco2d.LinkPoints` set.

    Returns (length, corridor index, path (n, 2)).
    """
    lengths, choice = _dp_over_links(
        points.pts, points.npts, points.nlinks, points.start, points.goal, points.passable, points.trusted
    )
    k = int(np.argmin(lengths))
    if not np.isfinite(lengths[k]):
        raise PlanError("goal: no passable path over the link division points")
    return float(lengths[k]), k, points.path(k, choice[k, : points.nlinks[k]])
