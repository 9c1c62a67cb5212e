"""Uniform-grid neighbour search (numba), so that agent-agent interactions cost O(N), not O(N²).

The grid covers the bounding box of the agents it holds, not the whole scene, so a few agents
in a large scene cost a few cells. Cells are at least ``cell_min`` wide (the interaction
range): all neighbours within ``cell_min`` of an agent lie in the 3 x 3 cells around its cell.
When the box would need more than ``max_cells`` cells, the cells are made wider, which stays
correct (a wider cell still holds every neighbour in range) and bounds the memory.

``build_grid`` sorts the agents into cells by counting sort; ``meta`` holds
``(x0, y0, cell, nx, ny)``; the agents of cell ``c`` are ``items[start[c]:start[c + 1]]`` (their
"slots"). Cells are numbered row by row, so the three cells of one row around a cell are one
slot range (:func:`row_range`), and a scan over a copy of the positions in slot order
(:func:`sorted_rows`) reads memory in order. :func:`close_pairs` lists the pairs within a
distance once, for loops that visit them many times while the agents move a little.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.jit import njit

__all__ = ["build_grid", "cell_of", "close_pairs", "knn_candidates", "knn_query", "row_range", "sorted_rows"]

# Cells per agent beyond which close_pairs sorts the agents by cell rather than list each cell.
_SORTED_PAIRS_CELLS = 16


@njit(cache=True, error_model="numpy", inline="always")
def _grid_shape(pos, idx, cell_min, max_cells):
    """The grid over agents ``idx`` (at least one) that :func:`build_grid` lays: (x0, y0, cell, nx, ny)."""
    n = idx.shape[0]
    x0 = pos[idx[0], 0]
    x1 = x0
    y0 = pos[idx[0], 1]
    y1 = y0
    for k in range(1, n):
        i = idx[k]
        x = pos[i, 0]
        y = pos[i, 1]
        if x < x0:
            x0 = x
        if x > x1:
            x1 = x
        if y < y0:
            y0 = y
        if y > y1:
            y1 = y
    cell = cell_min
    w = x1 - x0
    h = y1 - y0
    if (w / cell + 1.0) * (h / cell + 1.0) > max_cells:
        # Smallest cell with (w/c + 1)(h/c + 1) <= max_cells: a quadratic in 1/c.
        a = max_cells - 1.0
        b = w + h
        c = w * h
        cell = (b + math.sqrt(b * b + 4.0 * a * c)) / (2.0 * a)
        cell = max(cell, cell_min) * 1.000001
    nx = int(w / cell) + 1
    ny = int(h / cell) + 1
    return x0, y0, cell, nx, ny


@njit(cache=True, error_model="numpy")
def build_grid(pos, idx, cell_min, max_cells):
    """Grid over agents ``idx`` (int64 array of rows of ``pos``); returns (meta, start, items)."""
    n = idx.shape[0]
    meta = np.empty(5, dtype=np.float64)
    if n == 0:
        meta[0] = 0.0
        meta[1] = 0.0
        meta[2] = cell_min
        meta[3] = 1.0
        meta[4] = 1.0
        return meta, np.zeros(2, dtype=np.int64), np.empty(0, dtype=np.int64)
    x0, y0, cell, nx, ny = _grid_shape(pos, idx, cell_min, max_cells)
    meta[0] = x0
    meta[1] = y0
    meta[2] = cell
    meta[3] = nx
    meta[4] = ny
    ncell = nx * ny
    start = np.zeros(ncell + 1, dtype=np.int64)
    cells = np.empty(n, dtype=np.int64)
    inv = 1.0 / cell
    for k in range(n):
        i = idx[k]
        cx = min(int((pos[i, 0] - x0) * inv), nx - 1)
        cy = min(int((pos[i, 1] - y0) * inv), ny - 1)
        c = cy * nx + cx
        cells[k] = c
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(n, dtype=np.int64)
    for k in range(n):
        c = cells[k]
        items[fill[c]] = idx[k]
        fill[c] += 1
    return meta, start, items


@njit(cache=True, error_model="numpy")
def close_pairs(pos, idx, reach, max_cells):
    """Every pair (i, j), i < j, of agents ``idx`` closer than ``reach``: two int64 arrays.

    Found on one grid of cells at least ``reach`` wide (the grid :func:`build_grid` lays);
    pairs are ordered by i in the order of ``idx``, then by the grid's order of j (by cell, and
    within a cell in the order of ``idx``). A grid of many more cells than agents (a crowd
    spread wide) is not laid out cell by cell: its agents are sorted by cell instead
    (:func:`_close_pairs_sorted`), which finds the same pairs in the same order.
    """
    n = idx.shape[0]
    if n < 2:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    x0, y0, cell, nx, ny = _grid_shape(pos, idx, reach, max_cells)
    if nx * ny > _SORTED_PAIRS_CELLS * n:
        return _close_pairs_sorted(pos, idx, reach, x0, y0, cell, nx, ny)
    return _close_pairs_dense(pos, idx, reach, max_cells)


@njit(cache=True, error_model="numpy")
def _close_pairs_dense(pos, idx, reach, max_cells):
    """:func:`close_pairs` on the cell lists of :func:`build_grid`."""
    n = idx.shape[0]
    meta, start, items = build_grid(pos, idx, reach, max_cells)
    ny = int(meta[4])
    r2 = reach * reach
    out_i = np.empty(4 * n, dtype=np.int64)
    out_j = np.empty(4 * n, dtype=np.int64)
    cap = 4 * n
    m = 0
    for k in range(n):
        i = idx[k]
        x = pos[i, 0]
        y = pos[i, 1]
        cx, cy = cell_of(meta, x, y)
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            s0, s1 = row_range(meta, start, cx, gy)
            # appended here, as in _close_pairs_sorted: a helper taking the output arrays costs
            # reference counting on every call
            for s in range(s0, s1):
                j = items[s]
                if j <= i:
                    continue
                dx = pos[j, 0] - x
                dy = pos[j, 1] - y
                if dx * dx + dy * dy >= r2:
                    continue
                if m == cap:
                    out_i, out_j = _grown(out_i, out_j, m)
                    cap = 2 * m
                out_i[m] = i
                out_j[m] = j
                m += 1
    return out_i[:m], out_j[:m]


@njit(cache=True, error_model="numpy")
def _grown(out_i, out_j, m):
    """The pair arrays twice as long, their first ``m`` pairs kept."""
    grown_i = np.empty(2 * m, dtype=np.int64)
    grown_j = np.empty(2 * m, dtype=np.int64)
    for q in range(m):
        grown_i[q] = out_i[q]
        grown_j[q] = out_j[q]
    return grown_i, grown_j


@njit(cache=True, error_model="numpy")
def _close_pairs_sorted(pos, idx, reach, x0, y0, cell, nx, ny):
    """:func:`close_pairs` on the grid (x0, y0, cell, nx, ny), with its agents sorted by cell
    instead of listed per cell: the work and memory go with the agents, not the cells.

    The agents are visited in cell order, so the first and last cell of each of the three rows
    of cells around the one visited only move forward, and a cursor per row finds their slots.
    Within a cell the agents stay in the order of ``idx``, as in the cell lists, and the pairs of each agent are put back in the order of ``idx``: the same list as the
    cell lists give."""
    n = idx.shape[0]
    r2 = reach * reach
    inv = 1.0 / cell
    # Each key is the cell above the agent's place k in idx: the keys are distinct, and sorted
    # they give the agents by cell, then by place in idx.
    bits = 1
    while (n - 1) >> bits:
        bits += 1
    low = (1 << bits) - 1
    keys = np.empty(n, dtype=np.int64)
    for k in range(n):
        i = idx[k]
        cx = min(int((pos[i, 0] - x0) * inv), nx - 1)
        cy = min(int((pos[i, 1] - y0) * inv), ny - 1)
        keys[k] = ((cy * nx + cx) << bits) | k
    _sort_cells(keys, bits, nx * ny)
    # slot t: the agent's place in idx, its cell (a sentinel past the last cell ends the scans),
    # its id and position, so that the scans read memory in order
    order = np.empty(n, dtype=np.int64)
    sc = np.empty(n + 1, dtype=np.int64)
    items = np.empty(n, dtype=np.int64)
    sx = np.empty(n)
    sy = np.empty(n)
    for t in range(n):
        k = keys[t] & low
        order[t] = k
        sc[t] = keys[t] >> bits
        j = idx[k]
        items[t] = j
        sx[t] = pos[j, 0]
        sy[t] = pos[j, 1]
    sc[n] = nx * ny
    first = np.empty(n, dtype=np.int64)  # each agent's (by its place in idx) first pair in found
    count = np.zeros(n, dtype=np.int64)
    cap = 4 * n
    found_i = np.empty(cap, dtype=np.int64)
    found_j = np.empty(cap, dtype=np.int64)
    m = 0
    # The row cursors are scalars, and the pairs are appended here rather than by a helper: one
    # taking the output arrays costs reference counting on every call.
    lo0 = hi0 = lo1 = hi1 = lo2 = hi2 = 0
    for t in range(n):
        k = order[t]
        i = items[t]
        x = sx[t]
        y = sy[t]
        cy = sc[t] // nx
        cx = sc[t] - cy * nx
        first[k] = m
        xa = max(cx - 1, 0)
        xb = min(cx + 1, nx - 1)
        for d in range(3):
            gy = cy - 1 + d
            if gy < 0 or gy >= ny:
                continue
            c0 = gy * nx + xa
            c1 = gy * nx + xb
            if d == 0:
                lo, hi = lo0, hi0
            elif d == 1:
                lo, hi = lo1, hi1
            else:
                lo, hi = lo2, hi2
            while sc[lo] < c0:
                lo += 1
            if hi < lo:
                hi = lo
            while sc[hi] <= c1:
                hi += 1
            if d == 0:
                lo0, hi0 = lo, hi
            elif d == 1:
                lo1, hi1 = lo, hi
            else:
                lo2, hi2 = lo, hi
            for s in range(lo, hi):
                j = items[s]
                if j <= i:
                    continue
                dx = sx[s] - x
                dy = sy[s] - y
                if dx * dx + dy * dy >= r2:
                    continue
                if m == cap:
                    found_i, found_j = _grown(found_i, found_j, m)
                    cap = 2 * m
                found_i[m] = i
                found_j[m] = j
                m += 1
        count[k] = m - first[k]
    out_i = np.empty(m, dtype=np.int64)
    out_j = np.empty(m, dtype=np.int64)
    q = 0
    for k in range(n):
        for s in range(first[k], first[k] + count[k]):
            out_i[q] = found_i[s]
            out_j[q] = found_j[s]
            q += 1
    return out_i, out_j


@njit(cache=True, error_model="numpy")
def _sort_cells(keys, bits, ncell):
    """Sort ``keys`` (cell << ``bits`` | place, cells below ``ncell``) in place, by an LSD radix
    sort of the cell, 11 bits a digit; each pass is stable and the keys start in order of place,
    so the result is ``np.sort(keys)``."""
    n = keys.shape[0]
    tmp = np.empty(n, dtype=np.int64)
    count = np.empty(2049, dtype=np.int64)
    shift = bits
    while True:
        count[:] = 0
        for t in range(n):
            count[((keys[t] >> shift) & 2047) + 1] += 1
        for b in range(2048):
            count[b + 1] += count[b]
        for t in range(n):
            key = keys[t]
            b = (key >> shift) & 2047
            tmp[count[b]] = key
            count[b] += 1
        keys[:] = tmp
        shift += 11
        if (ncell - 1) >> (shift - bits) == 0:
            break


@njit(cache=True, error_model="numpy", inline="always")
def cell_of(meta, x, y):
    """The (cx, cy) cell of point (x, y), clamped to the grid."""
    inv = 1.0 / meta[2]
    nx = int(meta[3])
    ny = int(meta[4])
    cx = int(math.floor((x - meta[0]) * inv))
    cy = int(math.floor((y - meta[1]) * inv))
    cx = min(max(cx, 0), nx - 1)
    cy = min(max(cy, 0), ny - 1)
    return cx, cy


@njit(cache=True, error_model="numpy")
def sorted_rows(arr, items):
    """``arr[items]`` as a new contiguous array: the rows in cell order, for cache-friendly scans."""
    out = np.empty((items.shape[0], arr.shape[1]), dtype=arr.dtype)
    for s in range(items.shape[0]):
        for c in range(arr.shape[1]):
            out[s, c] = arr[items[s], c]
    return out


@njit(cache=True, error_model="numpy", inline="always")
def row_range(meta, start, cx, gy):
    """Slots of cells (cx - 1 .. cx + 1, gy): one contiguous range, since cells are row-major."""
    nx = int(meta[3])
    c0 = gy * nx + max(cx - 1, 0)
    c1 = gy * nx + min(cx + 1, nx - 1)
    return start[c0], start[c1 + 1]


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def knn_query(spos, items, meta, start, x, y, self_id, k, radius, out_slot, out_d2):
    """The up to ``k`` nearest grid agents to (x, y) within ``radius`` (<= the cell size).

    ``spos`` holds the grid's positions in slot order (:func:`sorted_rows`). Skips agent
    ``self_id``. Fills ``out_slot[:m]`` (slots: ``items[slot]`` is the agent) and ``out_d2[:m]``
    (squared distances), nearest first, and returns m. Ties go to the lower agent index, so the
    result does not depend on the order within cells.
    """
    if k == 0:
        return 0
    ny = int(meta[4])
    cx, cy = cell_of(meta, x, y)
    r2 = radius * radius
    m = 0
    worst = r2
    for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
        s0, s1 = row_range(meta, start, cx, gy)
        for s in range(s0, s1):
            dx = spos[s, 0] - x
            dy = spos[s, 1] - y
            d2 = dx * dx + dy * dy
            if d2 > worst:
                continue
            j = items[s]
            if j == self_id:
                continue
            if m == k and d2 == worst and j > items[out_slot[k - 1]]:
                continue
            # Insertion into the sorted list of the best k.
            p = m if m < k else k - 1
            while p > 0 and (out_d2[p - 1] > d2 or (out_d2[p - 1] == d2 and items[out_slot[p - 1]] > j)):
                out_d2[p] = out_d2[p - 1]
                out_slot[p] = out_slot[p - 1]
                p -= 1
            out_d2[p] = d2
            out_slot[p] = s
            if m < k:
                m += 1
            if m == k:
                worst = out_d2[k - 1]
    return m


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call; the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def knn_candidates(pos, live, cand, count, x, y, self_id, k, radius, out_idx, out_d2):
    """Like :func:`knn_query`, over the agent ids ``cand[:count]`` instead of a grid.

    ``live[j]`` says whether agent j may be found. Fills ``out_idx[:m]`` with agent ids (not
    slots), nearest first, ties to the lower id, and returns m. Given every live agent within
    ``radius`` among the candidates, the result equals the grid query's.
    """
    if k == 0:
        return 0
    worst = radius * radius
    m = 0
    for t in range(count):
        j = cand[t]
        if j == self_id or not live[j]:
            continue
        dx = pos[j, 0] - x
        dy = pos[j, 1] - y
        d2 = dx * dx + dy * dy
        if d2 > worst:
            continue
        if m == k and d2 == worst and j > out_idx[k - 1]:
            continue
        p = m if m < k else k - 1
        while p > 0 and (out_d2[p - 1] > d2 or (out_d2[p - 1] == d2 and out_idx[p - 1] > j)):
            out_d2[p] = out_d2[p - 1]
            out_idx[p] = out_idx[p - 1]
            p -= 1
        out_d2[p] = d2
        out_idx[p] = j
        if m < k:
            m += 1
        if m == k:
            worst = out_d2[k - 1]
    return m
