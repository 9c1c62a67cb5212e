"""Shortest paths on small dense graphs: Dijkstra (numba) and Yen's k shortest simple paths.

The MAKLINK graphs have tens to a few hundred nodes, so a dense O(n^2) Dijkstra over a
weight matrix (inf where there is no edge) is fast and simple. Ties are broken toward
the lower node index, so the answers do not depend on anything but the graph.
"""

from __future__ import annotations

import heapq

import numpy as np

from antmarch.planners.jit import njit

__all__ = ["dijkstra_dense", "k_shortest_paths"]


@njit(cache=True)
def _dijkstra(w, src, dst, banned):
    n = w.shape[0]
    dist = np.full(n, np.inf)
    prev = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    dist[src] = 0.0
    for _ in range(n):
        u = -1
        best = np.inf
        for i in range(n):
            if not done[i] and not banned[i] and dist[i] < best:
                best = dist[i]
                u = i
        if u < 0 or u == dst:
            break
        done[u] = True
        for v in range(n):
            if not done[v] and not banned[v]:
                d = dist[u] + w[u, v]
                if d < dist[v]:
                    dist[v] = d
                    prev[v] = u
    return dist[dst], prev


def dijkstra_dense(
    w: np.ndarray, src: int, dst: int, banned: np.ndarray | None = None
) -> tuple[float, list[int]]:
    """Shortest path ``src`` -> ``dst`` over weights ``w`` ((n, n), inf = no edge); ([], inf) if none."""
    if banned is None:
        banned = np.zeros(len(w), dtype=np.bool_)
    total, prev = _dijkstra(w, src, dst, banned)
    if not np.isfinite(total):
        return float("inf"), []
    path = [dst]
    while path[-1] != src:
        path.append(int(prev[path[-1]]))
    return float(total), path[::-1]


def k_shortest_paths(w: np.ndarray, src: int, dst: int, k: int) -> list[tuple[float, list[int]]]:
    """Yen's algorithm: up to ``k`` shortest simple paths, shortest first, as (length, nodes)."""
    w = np.ascontiguousarray(w, dtype=np.float64)
    length, first = dijkstra_dense(w, src, dst)
    if not first:
        return []
    found = [(length, first)]
    seen = {tuple(first)}
    candidates: list[tuple[float, tuple[int, ...]]] = []
    while len(found) < k:
        last = found[-1][1]
        for i in range(len(last) - 1):
            spur = last[i]
            root = last[: i + 1]
            w_cut = w.copy()
            for _, p in found:
                if len(p) > i and p[: i + 1] == root:
                    w_cut[p[i], p[i + 1]] = np.inf
                    w_cut[p[i + 1], p[i]] = np.inf
            banned = np.zeros(len(w), dtype=np.bool_)
            banned[root[:-1]] = True
            spur_len, spur_path = dijkstra_dense(w_cut, spur, dst, banned)
            if not spur_path:
                continue
            path = tuple(root[:-1] + spur_path)
            if path in seen:
                continue
            seen.add(path)
            total = float(sum(w[a, b] for a, b in zip(path[:-1], path[1:])))
            heapq.heappush(candidates, (total, path))
        if not candidates:
            break
        total, path = heapq.heappop(candidates)
        found.append((total, list(path)))
    return found
