"""Division points on the links of MAKLINK corridors, the search space of the 2D colonies.

A corridor is a sequence of free links from S to T (consecutive links bound a common
cell). A path over a corridor picks one division point on each link. The arrays are
padded so one numba kernel can walk any of several corridors: ``pts[k, i, j]`` is point
j of the i-th link of corridor k. Leg i joins link i-1 (or S when i == 0) to link i (or
T when i == nlinks[k]); a leg inside one convex cell is ``trusted`` (every pair of points
sees each other), the others have their point pairs checked into ``passable``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from antmarch.planners.budget import MAX_CELLS, MAX_POINTS, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.geometry import segments_free
from antmarch.planners.maklink import MaklinkGraph

__all__ = ["LinkPoints", "book_fractions", "even_fractions", "link_points"]


@dataclass(frozen=True, eq=False)
class LinkPoints:
    """Division points over one or more corridors (padded arrays for the kernels)."""

    sequences: tuple[tuple[int, ...], ...]  # K corridors, each a tuple of 0-based link indices
    pts: np.ndarray  # (K, L, P, 2) float64 division points, scene units
    frac: np.ndarray  # (K, L, P) float64 position along the link, 0 at its first end point
    npts: np.ndarray  # (K, L) int64 points on each link
    nlinks: np.ndarray  # (K,) int64 links in each corridor
    start: np.ndarray  # (2,)
    goal: np.ndarray  # (2,)
    passable: np.ndarray  # (K, L + 1, P, P) bool, for legs that are not trusted
    trusted: np.ndarray  # (K, L + 1) bool, legs inside one convex cell

    def path(self, k: int, choice: Sequence[int]) -> np.ndarray:
        """The path (n, 2) of corridor ``k`` through point ``choice[i]`` of each link i."""
        nl = int(self.nlinks[k])
        inner = [self.pts[k, i, int(choice[i])] for i in range(nl)]
        return np.vstack([self.start[None], *[p[None] for p in inner], self.goal[None]])


def book_fractions(length: float) -> np.ndarray:
    """The textbook's points: h = j/10 for j = 1..10 (the first end point is never reached)."""
    return np.arange(1, 11) / 10.0


def even_fractions(length: float, zeta: float) -> np.ndarray:
    """Eq. 1: divide a link of ``length`` into an even number of segments of about ``zeta``.

    Points at k / Pi for k = 0..Pi, both end points included; at least 2 segments.
    """
    check_budget(length / zeta, MAX_POINTS, f"zeta: {zeta} m on a link of {length:.4g} m", "division points")
    n = int(length / zeta)
    if n % 2 == 1:
        n += 1
    n = max(n, 2)
    return np.arange(n + 1) / n


def link_points(
    graph: MaklinkGraph,
    sequences: Sequence[Sequence[int]],
    fractions: Callable[[float], np.ndarray],
) -> LinkPoints:
    """Place ``fractions(link_length)`` points on every link of every corridor."""
    seqs = tuple(tuple(int(i) for i in s) for s in sequences)
    if not seqs:
        raise InputError("sequences: need at least one corridor")
    links = graph.links
    per_link: dict[int, np.ndarray] = {}
    for s in seqs:
        for i in s:
            if i not in per_link:
                p, q = links[i]
                per_link[i] = np.asarray(fractions(float(np.hypot(*(q - p)))), dtype=np.float64)
    n_corr = len(seqs)
    lmax = max(1, max(len(s) for s in seqs))
    pmax = max([1, *[len(f) for f in per_link.values()]])
    check_budget(
        n_corr * (lmax + 1) * pmax * pmax,
        MAX_CELLS,
        f"zeta: {pmax} division points on a link, {n_corr} corridors of up to {lmax} links,",
        "pairs of points to test",
    )
    pts = np.zeros((n_corr, lmax, pmax, 2))
    frac = np.zeros((n_corr, lmax, pmax))
    npts = np.zeros((n_corr, lmax), dtype=np.int64)
    nlinks = np.array([len(s) for s in seqs], dtype=np.int64)
    trusted = np.zeros((n_corr, lmax + 1), dtype=np.bool_)
    passable = np.zeros((n_corr, lmax + 1, pmax, pmax), dtype=np.bool_)
    start = np.asarray(graph.start, dtype=np.float64)
    goal = np.asarray(graph.goal, dtype=np.float64)
    free = graph.free
    m = graph.n_links
    for k, s in enumerate(seqs):
        for i, li in enumerate(s):
            f = per_link[li]
            p, q = links[li]
            pts[k, i, : len(f)] = p[None] + f[:, None] * (q - p)[None]
            frac[k, i, : len(f)] = f
            npts[k, i] = len(f)
        nodes = [0, *[li + 1 for li in s], m + 1]
        for leg in range(len(s) + 1):
            a, b = nodes[leg], nodes[leg + 1]
            if graph.trusted[a, b]:
                trusted[k, leg] = True
                continue
            src = start[None] if leg == 0 else pts[k, leg - 1, : npts[k, leg - 1]]
            dst = goal[None] if leg == len(s) else pts[k, leg, : npts[k, leg]]
            aa = np.repeat(src, len(dst), axis=0)
            bb = np.tile(dst, (len(src), 1))
            ok = segments_free(aa, bb, free.ring_xy, free.ring_off, free.eps)
            passable[k, leg, : len(src), : len(dst)] = ok.reshape(len(src), len(dst))
    return LinkPoints(seqs, pts, frac, npts, nlinks, start, goal, passable, trusted)
