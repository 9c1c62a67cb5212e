"""The geodesic distance to the nearest safe exit, on a grid over the free space.

The field solves the eikonal equation |grad T| = cost with the fast marching method, from the
cells inside the safe exits (T = 0). Cells whose centre is closer than a body radius to a wall
or the bounds are blocked. Cells inside fire cost ``field_cost`` times more, so the field leads
around fire and, from inside it, out by the shortest way.

A direction field (the unit steepest descent of T, by upwind differences) is stored beside T.
A query interpolates both bilinearly over the free cells around the point; a point whose four
cells are all blocked (pressed against a wall) uses the nearest free cell within two cells.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.crowd.world import point_in_polygon, segment_distance
from antmarch.planners.jit import njit

__all__ = [
    "blocked_cells",
    "blocked_cells_work",
    "direction_field",
    "fast_marching",
    "field_query",
    "polygon_cells",
]

INF = np.inf


@njit(cache=True, error_model="numpy")
def blocked_cells(bounds, walls, wall_offsets, x0, y0, h, nx, ny, radius):
    """(ny, nx) bool: cell centre inside an obstacle or within ``radius`` of a wall or the bounds.

    Each obstacle is tested only on the cells of its bounding box grown by ``radius`` (no
    other cell can be inside it or that close to its walls), so the work is the sum over the
    obstacles of box cells x walls (:func:`blocked_cells_work`), not all cells x all walls.
    """
    out = np.zeros((ny, nx), dtype=np.bool_)
    for cy in range(ny):
        py = y0 + (cy + 0.5) * h
        for cx in range(nx):
            px = x0 + (cx + 0.5) * h
            if (
                px - bounds[0] < radius
                or bounds[2] - px < radius
                or py - bounds[1] < radius
                or bounds[3] - py < radius
            ):
                out[cy, cx] = True
    n_poly = wall_offsets.shape[0] - 1
    for p in range(n_poly):
        a = wall_offsets[p]
        b = wall_offsets[p + 1]
        c0, c1, r0, r1 = _box_cells(walls, a, b, x0, y0, h, nx, ny, radius)
        for cy in range(r0, r1 + 1):
            py = y0 + (cy + 0.5) * h
            for cx in range(c0, c1 + 1):
                if out[cy, cx]:
                    continue
                px = x0 + (cx + 0.5) * h
                if point_in_polygon(px, py, walls, a, b):
                    out[cy, cx] = True
                    continue
                for e in range(a, b):
                    d, _, _ = segment_distance(px, py, walls[e, 0], walls[e, 1], walls[e, 2], walls[e, 3])
                    if d < radius:
                        out[cy, cx] = True
                        break
    return out


@njit(cache=True, error_model="numpy")
def _box_cells(walls, a, b, x0, y0, h, nx, ny, radius):
    """Cell index ranges (c0, c1, r0, r1), inclusive, of the box of walls[a:b] grown by ``radius``."""
    xmin = walls[a, 0]
    xmax = xmin
    ymin = walls[a, 1]
    ymax = ymin
    for e in range(a, b):
        xmin = min(xmin, walls[e, 0])
        xmax = max(xmax, walls[e, 0])
        ymin = min(ymin, walls[e, 1])
        ymax = max(ymax, walls[e, 1])
    c0 = max(int(math.floor((xmin - radius - x0) / h)) - 1, 0)
    c1 = min(int(math.ceil((xmax + radius - x0) / h)) + 1, nx - 1)
    r0 = max(int(math.floor((ymin - radius - y0) / h)) - 1, 0)
    r1 = min(int(math.ceil((ymax + radius - y0) / h)) + 1, ny - 1)
    return c0, c1, r0, r1


def blocked_cells_work(walls, wall_offsets, x0, y0, h, nx, ny, radius) -> float:
    """Estimated cell-wall tests of :func:`blocked_cells` (a float, so that it cannot overflow)."""
    total = float(nx) * float(ny)
    for p in range(len(wall_offsets) - 1):
        a, b = int(wall_offsets[p]), int(wall_offsets[p + 1])
        xy = walls[a:b, :2]
        lo = xy.min(axis=0) - radius
        hi = xy.max(axis=0) + radius
        cols = min(float(nx), (hi[0] - lo[0]) / h + 3)
        rows = min(float(ny), (hi[1] - lo[1]) / h + 3)
        total += cols * rows * (b - a)
    return total


@njit(cache=True, error_model="numpy")
def polygon_cells(edges, offsets, which, x0, y0, h, nx, ny):
    """(ny, nx) bool: cell centre inside any of the polygons ``which`` (indices into offsets)."""
    out = np.zeros((ny, nx), dtype=np.bool_)
    for k in range(which.shape[0]):
        p = which[k]
        a = offsets[p]
        b = offsets[p + 1]
        xmin = edges[a, 0]
        xmax = xmin
        ymin = edges[a, 1]
        ymax = ymin
        for e in range(a, b):
            xmin = min(xmin, edges[e, 0])
            xmax = max(xmax, edges[e, 0])
            ymin = min(ymin, edges[e, 1])
            ymax = max(ymax, edges[e, 1])
        c0 = max(int(math.floor((xmin - x0) / h)), 0)
        c1 = min(int(math.ceil((xmax - x0) / h)), nx - 1)
        r0 = max(int(math.floor((ymin - y0) / h)), 0)
        r1 = min(int(math.ceil((ymax - y0) / h)), ny - 1)
        for cy in range(r0, r1 + 1):
            py = y0 + (cy + 0.5) * h
            for cx in range(c0, c1 + 1):
                px = x0 + (cx + 0.5) * h
                if point_in_polygon(px, py, edges, a, b):
                    out[cy, cx] = True
    return out


@njit(cache=True, error_model="numpy")
def _heap_push(keys, vals, size, key, val):
    i = size
    keys[i] = key
    vals[i] = val
    while i > 0:
        parent = (i - 1) >> 1
        if keys[parent] <= keys[i]:
            break
        keys[parent], keys[i] = keys[i], keys[parent]
        vals[parent], vals[i] = vals[i], vals[parent]
        i = parent
    return size + 1


@njit(cache=True, error_model="numpy")
def _heap_pop(keys, vals, size):
    key = keys[0]
    val = vals[0]
    size -= 1
    keys[0] = keys[size]
    vals[0] = vals[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            child = left + 1
        if keys[i] <= keys[child]:
            break
        keys[child], keys[i] = keys[i], keys[child]
        vals[child], vals[i] = vals[i], vals[child]
        i = child
    return key, val, size


@njit(cache=True, error_model="numpy")
def fast_marching(blocked, cost, sources, h):
    """First-order fast marching: T (ny, nx), 0 on ``sources``, inf where blocked or unreached."""
    ny, nx = blocked.shape
    t = np.full((ny, nx), INF)
    done = np.zeros((ny, nx), dtype=np.bool_)
    cap = 4 * ny * nx + 16
    keys = np.empty(cap)
    vals = np.empty(cap, dtype=np.int64)
    size = 0
    for cy in range(ny):
        for cx in range(nx):
            if sources[cy, cx] and not blocked[cy, cx]:
                t[cy, cx] = 0.0
                size = _heap_push(keys, vals, size, 0.0, cy * nx + cx)
    while size > 0:
        key, c, size = _heap_pop(keys, vals, size)
        cy = c // nx
        cx = c - cy * nx
        if done[cy, cx] or key > t[cy, cx]:
            continue
        done[cy, cx] = True
        for k in range(4):
            ny_ = cy + (1 if k == 0 else -1 if k == 1 else 0)
            nx_ = cx + (1 if k == 2 else -1 if k == 3 else 0)
            if ny_ < 0 or ny_ >= ny or nx_ < 0 or nx_ >= nx:
                continue
            if done[ny_, nx_] or blocked[ny_, nx_]:
                continue
            a = INF
            if nx_ > 0 and done[ny_, nx_ - 1]:
                a = t[ny_, nx_ - 1]
            if nx_ < nx - 1 and done[ny_, nx_ + 1]:
                a = min(a, t[ny_, nx_ + 1])
            b = INF
            if ny_ > 0 and done[ny_ - 1, nx_]:
                b = t[ny_ - 1, nx_]
            if ny_ < ny - 1 and done[ny_ + 1, nx_]:
                b = min(b, t[ny_ + 1, nx_])
            f = cost[ny_, nx_] * h
            # Upwind update of the eikonal equation from the accepted neighbours.
            if a > b:
                a, b = b, a
            if b - a >= f:
                new = a + f
            else:
                new = 0.5 * (a + b + math.sqrt(2.0 * f * f - (a - b) * (a - b)))
            if new < t[ny_, nx_]:
                t[ny_, nx_] = new
                if size < cap:
                    size = _heap_push(keys, vals, size, new, ny_ * nx + nx_)
    return t


@njit(cache=True, error_model="numpy")
def direction_field(t, h):
    """(ny, nx, 2) unit steepest-descent directions of ``t`` (upwind), zero where flat or inf."""
    ny, nx = t.shape
    out = np.zeros((ny, nx, 2))
    for cy in range(ny):
        for cx in range(nx):
            tc = t[cy, cx]
            if not np.isfinite(tc):
                continue
            gx = 0.0
            left = t[cy, cx - 1] if cx > 0 else INF
            right = t[cy, cx + 1] if cx < nx - 1 else INF
            if left < tc or right < tc:
                gx = (tc - left) / h if left < right else (right - tc) / h
            gy = 0.0
            down = t[cy - 1, cx] if cy > 0 else INF
            up = t[cy + 1, cx] if cy < ny - 1 else INF
            if down < tc or up < tc:
                gy = (tc - down) / h if down < up else (up - tc) / h
            norm = math.sqrt(gx * gx + gy * gy)
            if norm > 0.0:
                out[cy, cx, 0] = -gx / norm
                out[cy, cx, 1] = -gy / norm
    return out


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def field_query(t, d, meta, x, y):
    """Distance and unit direction (dist, ux, uy) at (x, y); dist is inf where no exit is reachable.

    ``meta`` is (x0, y0, h, nx, ny) of the field grid.
    """
    h = meta[2]
    nx = int(meta[3])
    ny = int(meta[4])
    fx = (x - meta[0]) / h - 0.5
    fy = (y - meta[1]) / h - 0.5
    ix = int(math.floor(fx))
    iy = int(math.floor(fy))
    tx = fx - ix
    ty = fy - iy
    wsum = 0.0
    tsum = 0.0
    ux = 0.0
    uy = 0.0
    for k in range(4):
        cx = ix + (k & 1)
        cy = iy + (k >> 1)
        if cx < 0 or cx >= nx or cy < 0 or cy >= ny:
            continue
        tc = t[cy, cx]
        if not np.isfinite(tc):
            continue
        w = (tx if k & 1 else 1.0 - tx) * (ty if k >> 1 else 1.0 - ty)
        if w <= 0.0:
            w = 1e-12
        wsum += w
        tsum += w * tc
        ux += w * d[cy, cx, 0]
        uy += w * d[cy, cx, 1]
    if wsum == 0.0:
        # Pressed against a wall: take the nearest reached cell within two cells.
        best = INF
        bx = -1
        by = -1
        cx0 = int(math.floor(fx + 0.5))
        cy0 = int(math.floor(fy + 0.5))
        for cy in range(cy0 - 2, cy0 + 3):
            for cx in range(cx0 - 2, cx0 + 3):
                if cx < 0 or cx >= nx or cy < 0 or cy >= ny or not np.isfinite(t[cy, cx]):
                    continue
                dd = (cx - fx) * (cx - fx) + (cy - fy) * (cy - fy)
                if dd < best:
                    best = dd
                    bx = cx
                    by = cy
        if bx < 0:
            return INF, 0.0, 0.0
        return t[by, bx] + math.sqrt(best) * h, d[by, bx, 0], d[by, bx, 1]
    dist = tsum / wsum
    norm = math.sqrt(ux * ux + uy * uy)
    if norm > 1e-9:
        return dist, ux / norm, uy / norm
    return dist, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def field_query_many(t, d, meta, pos, out_dir, out_dist):
    """``field_query`` for every row of ``pos`` (n, 2)."""
    for i in range(pos.shape[0]):
        dist, ux, uy = field_query(t, d, meta, pos[i, 0], pos[i, 1])
        out_dist[i] = dist
        out_dir[i, 0] = ux
        out_dir[i, 1] = uy
