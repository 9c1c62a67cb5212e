"""Shortest paths: Dijkstra (numba, dense and sparse) and Yen's k shortest simple paths.

``dijkstra_dense`` takes a weight matrix (inf where there is no edge): O(n^2), right for
the visibility graph, where most pairs are joined. A MAKLINK graph has a few edges per node
and, with hundreds of obstacles, thousands of nodes, so :func:`dijkstra_sparse` and Yen's
algorithm run a binary-heap Dijkstra over its edge list (CSR): O(e log n). Both settle
nodes in the order (distance, node index), so ties go toward the lower node index and
the two give the same paths.
"""

from __future__ import annotations

import heapq

import numpy as np

from antmarch.planners.jit import njit

__all__ = ["dijkstra_dense", "dijkstra_sparse", "k_shortest_paths", "to_csr"]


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


def to_csr(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(indptr, indices, weights) of the finite entries of a dense weight matrix."""
    w = np.asarray(w, dtype=np.float64)
    rows, cols = np.nonzero(np.isfinite(w))
    indptr = np.zeros(len(w) + 1, dtype=np.int64)
    np.add.at(indptr, rows + 1, 1)
    return np.cumsum(indptr), cols.astype(np.int64), w[rows, cols].copy()


@njit(cache=True)
def _heap_push(hd, hn, size, d, v):
    i = size
    hd[i] = d
    hn[i] = v
    while i > 0:
        p = (i - 1) // 2
        if hd[p] < hd[i] or (hd[p] == hd[i] and hn[p] <= hn[i]):
            break
        hd[p], hd[i] = hd[i], hd[p]
        hn[p], hn[i] = hn[i], hn[p]
        i = p
    return size + 1


@njit(cache=True)
def _heap_pop(hd, hn, size):
    d = hd[0]
    v = hn[0]
    size -= 1
    hd[0] = hd[size]
    hn[0] = hn[size]
    i = 0
    while True:
        a = 2 * i + 1
        b = a + 1
        m = i
        if a < size and (hd[a] < hd[m] or (hd[a] == hd[m] and hn[a] < hn[m])):
            m = a
        if b < size and (hd[b] < hd[m] or (hd[b] == hd[m] and hn[b] < hn[m])):
            m = b
        if m == i:
            break
        hd[m], hd[i] = hd[i], hd[m]
        hn[m], hn[i] = hn[i], hn[m]
        i = m
    return d, v, size


@njit(cache=True)
def _dijkstra_csr(indptr, indices, wts, edge_ok, src, dst, banned):
    n = indptr.shape[0] - 1
    dist = np.full(n, np.inf)
    prev = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    cap = indices.shape[0] + 1
    hd = np.empty(cap)
    hn = np.empty(cap, dtype=np.int64)
    dist[src] = 0.0
    size = _heap_push(hd, hn, 0, 0.0, src)
    while size > 0:
        d, u, size = _heap_pop(hd, hn, size)
        if done[u] or d > dist[u]:
            continue
        if u == dst:
            break
        done[u] = True
        for e in range(indptr[u], indptr[u + 1]):
            if not edge_ok[e]:
                continue
            v = indices[e]
            if done[v] or banned[v]:
                continue
            nd = d + wts[e]
            if nd < dist[v]:
                dist[v] = nd
                prev[v] = u
                size = _heap_push(hd, hn, size, nd, v)
    return dist[dst], prev


def dijkstra_sparse(
    csr: tuple[np.ndarray, np.ndarray, np.ndarray],
    src: int,
    dst: int,
    banned: np.ndarray | None = None,
    edge_ok: np.ndarray | None = None,
) -> tuple[float, list[int]]:
    """Shortest path ``src`` -> ``dst`` over a CSR graph (:func:`to_csr`); (inf, []) if none."""
    indptr, indices, wts = csr
    n = len(indptr) - 1
    if banned is None:
        banned = np.zeros(n, dtype=np.bool_)
    if edge_ok is None:
        edge_ok = np.ones(len(indices), dtype=np.bool_)
    total, prev = _dijkstra_csr(indptr, indices, wts, edge_ok, np.int64(src), np.int64(dst), banned)
    if not np.isfinite(total):
        return float("inf"), []
    path = [dst]
    while path[-1] != src:
        path.append(int(prev[path[-1]]))
    return float(total), path[::-1]


def k_shortest_paths(
    w: np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray], src: int, dst: int, k: int
) -> list[tuple[float, list[int]]]:
    """Yen's algorithm: up to ``k`` shortest simple paths, shortest first, as (length, nodes).

    ``w`` is a dense weight matrix (inf = no edge) or a CSR graph from :func:`to_csr`.
    """
    csr = w if isinstance(w, tuple) else to_csr(w)
    indptr, indices, wts = csr
    n = len(indptr) - 1
    edge_of: dict[tuple[int, int], int] = {}
    rows = np.repeat(np.arange(n), np.diff(indptr))
    for e, (a, b) in enumerate(zip(rows.tolist(), indices.tolist())):
        edge_of[(a, b)] = e
    length, first = dijkstra_sparse(csr, src, dst)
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
            edge_ok = np.ones(len(indices), dtype=np.bool_)
            for _, p in found:
                if len(p) > i and p[: i + 1] == root:
                    for a, b in ((p[i], p[i + 1]), (p[i + 1], p[i])):
                        e = edge_of.get((a, b))
                        if e is not None:
                            edge_ok[e] = False
            banned = np.zeros(n, dtype=np.bool_)
            banned[root[:-1]] = True
            _, spur_path = dijkstra_sparse(csr, spur, dst, banned, edge_ok)
            if not spur_path:
                continue
            path = tuple(root[:-1] + spur_path)
            if path in seen:
                continue
            seen.add(path)
            total = float(sum(wts[edge_of[(a, b)]] for a, b in zip(path[:-1], path[1:])))
            heapq.heappush(candidates, (total, path))
        if not candidates:
            break
        total, path = heapq.heappop(candidates)
        found.append((total, list(path)))
    return found
