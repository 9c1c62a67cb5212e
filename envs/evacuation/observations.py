"""Observations of the evacuation env: the layout (names, sizes, bounds) and the numba kernel.

Every entry is normalised; :func:`observation_layout` gives each field's slice and bounds,
and the env's docstring documents them. The rays point in fixed world directions, evenly
spread counter-clockwise from east, like the velocity and offsets (all in world axes).
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.common.neighbours import build_grid, cell_of, knn_candidates, knn_query, sorted_rows
from antmarch.envs.evacuation.geometry import point_in_polygon
from antmarch.envs.evacuation.state import (
    ACTIVE,
    F_DIST,
    F_HEALTH,
    P_DIST_SCALE,
    P_FOLLOW,
    P_K,
    P_MAX_CELLS,
    P_MAX_SPEED,
    P_RANGE,
    P_RAY_RANGE,
    P_RAYS,
)
from antmarch.planners.jit import njit

__all__ = ["observation_layout", "observe", "ray_directions"]


def observation_layout(n_neighbours: int, n_rays: int) -> list[tuple[str, int, float, float]]:
    """The fields in order: (name, size, low, high)."""
    return [
        ("velocity", 2, -1.0, 1.0),
        ("exit_direction", 2, -1.0, 1.0),
        ("exit_distance", 1, 0.0, 1.0),
        ("is_leader", 1, 0.0, 1.0),
        ("ahead_offset", 2, -1.0, 1.0),
        ("ahead_velocity", 2, -1.0, 1.0),
        ("neighbours", 5 * n_neighbours, -1.0, 1.0),
        ("wall_rays", n_rays, 0.0, 1.0),
        ("fire_rays", n_rays, 0.0, 1.0),
        ("health", 1, 0.0, 1.0),
    ]


def ray_directions(n_rays: int) -> np.ndarray:
    """(n_rays, 2) unit vectors, counter-clockwise from east."""
    a = 2.0 * np.pi * np.arange(n_rays) / max(n_rays, 1)
    return np.column_stack([np.cos(a), np.sin(a)])


@njit(cache=True, error_model="numpy", inline="always")
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


@njit(cache=True, error_model="numpy", inline="always")
def _ray_bounds(lo_x, hi_x, lo_y, hi_y, dx, dy, t):
    """Nearer of ``t`` and where the ray (dx, dy) leaves the box [lo_x, hi_x] x [lo_y, hi_y] around it."""
    if dx > 1e-12:
        t = min(t, hi_x / dx)
    elif dx < -1e-12:
        t = min(t, lo_x / dx)
    if dy > 1e-12:
        t = min(t, hi_y / dy)
    elif dy < -1e-12:
        t = min(t, lo_y / dy)
    return max(t, 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def _ray_segment(x, y, dx, dy, x1, y1, x2, y2, t):
    """Nearer of ``t`` and the ray's hit on segment (x1, y1)-(x2, y2)."""
    ex = x2 - x1
    ey = y2 - y1
    denom = dx * ey - dy * ex
    if abs(denom) < 1e-12:
        return t
    qx = x1 - x
    qy = y1 - y
    s = (qx * ey - qy * ex) / denom
    u = (qx * dy - qy * dx) / denom
    if 0.0 <= s < t and 0.0 <= u <= 1.0:
        return s
    return t


@njit(cache=True, error_model="numpy")
def observe(pos, vel, fs, status, ahead, idx, prm, geo, dirs, fire, cand, ncand, use_cand, obs):
    """Write the observation of each agent ``idx[k]`` into ``obs[k]``.

    ``dirs[k]`` is the exit direction at the agent and ``fs[i, F_DIST]`` the distance there.
    With ``use_cand``, ``cand[k, :ncand[k]]`` lists (agent ids) every agent that can be within
    the neighbour range of row k (:func:`~antmarch.envs.evacuation.world.move` records them);
    rows whose list overflowed, or all rows without ``use_cand``, search a grid instead. Both
    ways give the same neighbours.
    """
    bounds, walls, _, wgrid, _, _, far_start, far_items, _, _, _ = geo
    fire_e, fire_off, fire_circ = fire
    n = idx.shape[0]
    vmax = prm[P_MAX_SPEED]
    inv_v = 1.0 / vmax
    inv_2v = 0.5 / vmax
    rng = prm[P_RANGE]
    inv_rng = 1.0 / rng
    k_nb = int(prm[P_K])
    n_rays = int(prm[P_RAYS])
    ray_range = prm[P_RAY_RANGE]
    inv_ray = 1.0 / ray_range
    follow = prm[P_FOLLOW]
    scale = prm[P_DIST_SCALE]
    ray_dx = np.empty(n_rays)
    ray_dy = np.empty(n_rays)
    for q in range(n_rays):
        a = 2.0 * math.pi * q / n_rays
        ray_dx[q] = math.cos(a)
        ray_dy[q] = math.sin(a)
    # 1 / (ray x wall) for every pair: the only division of a ray-segment test.
    n_walls = walls.shape[0]
    inv_den = np.zeros((n_walls, n_rays))
    for e in range(n_walls):
        ex = walls[e, 2] - walls[e, 0]
        ey = walls[e, 3] - walls[e, 1]
        for q in range(n_rays):
            den = ray_dx[q] * ey - ray_dy[q] * ex
            if abs(den) > 1e-12:
                inv_den[e, q] = 1.0 / den
    ray_t = np.empty(n_rays)
    live_mask = status == ACTIVE
    cap = cand.shape[1]
    need_grid = not use_cand
    if use_cand:
        for k in range(n):
            if ncand[k] > cap:
                need_grid = True
                break
    m = 0
    live = np.empty(n, dtype=np.int64)
    if need_grid:
        for k in range(n):
            if status[idx[k]] == ACTIVE:
                live[m] = idx[k]
                m += 1
    live = live[:m]
    meta, start, items = build_grid(pos, live, rng, prm[P_MAX_CELLS] * max(m, 1))
    spos = sorted_rows(pos, items)
    nb_slot = np.empty(max(k_nb, 1), dtype=np.int64)
    nb_d2 = np.empty(max(k_nb, 1))
    n_fire = fire_off.shape[0] - 1
    wnx = int(wgrid[3])
    c_nb = 10
    c_wall = c_nb + 5 * k_nb
    c_fire = c_wall + n_rays
    c_health = c_fire + n_rays
    for k in range(n):
        i = idx[k]
        x = pos[i, 0]
        y = pos[i, 1]
        vx = vel[i, 0]
        vy = vel[i, 1]
        obs[k, 0] = _clip(vx * inv_v, -1.0, 1.0)
        obs[k, 1] = _clip(vy * inv_v, -1.0, 1.0)
        dist = fs[i, F_DIST]
        obs[k, 2] = dirs[k, 0]
        obs[k, 3] = dirs[k, 1]
        obs[k, 4] = dist / (dist + scale) if np.isfinite(dist) else 1.0
        a = ahead[i]
        if a < 0:
            obs[k, 5] = 1.0
            obs[k, 6] = 0.0
            obs[k, 7] = 0.0
            obs[k, 8] = 0.0
            obs[k, 9] = 0.0
        else:
            ox = pos[a, 0] - x
            oy = pos[a, 1] - y
            norm = max(math.sqrt(ox * ox + oy * oy), follow)
            obs[k, 5] = 0.0
            obs[k, 6] = ox / norm
            obs[k, 7] = oy / norm
            obs[k, 8] = _clip((vel[a, 0] - vx) * inv_2v, -1.0, 1.0)
            obs[k, 9] = _clip((vel[a, 1] - vy) * inv_2v, -1.0, 1.0)
        got = 0
        if use_cand and ncand[k] <= cap:
            got = knn_candidates(pos, live_mask, cand[k], ncand[k], x, y, i, k_nb, rng, nb_slot, nb_d2)
        elif m > 0:
            # An agent that has just left is not in the grid but still observes the others.
            got = knn_query(spos, items, meta, start, x, y, i, k_nb, rng, nb_slot, nb_d2)
            for q in range(got):
                nb_slot[q] = items[nb_slot[q]]
        c = c_nb
        for q in range(k_nb):
            if q < got:
                j = nb_slot[q]
                obs[k, c] = 1.0
                obs[k, c + 1] = _clip((pos[j, 0] - x) * inv_rng, -1.0, 1.0)
                obs[k, c + 2] = _clip((pos[j, 1] - y) * inv_rng, -1.0, 1.0)
                obs[k, c + 3] = _clip((vel[j, 0] - vx) * inv_2v, -1.0, 1.0)
                obs[k, c + 4] = _clip((vel[j, 1] - vy) * inv_2v, -1.0, 1.0)
            else:
                obs[k, c] = 0.0
                obs[k, c + 1] = 0.0
                obs[k, c + 2] = 0.0
                obs[k, c + 3] = 0.0
                obs[k, c + 4] = 0.0
            c += 5
        gx, gy = cell_of(wgrid, x, y)
        cell = gy * wnx + gx
        w0 = far_start[cell]
        w1 = far_start[cell + 1]
        lo_x = bounds[0] - x
        hi_x = bounds[2] - x
        lo_y = bounds[1] - y
        hi_y = bounds[3] - y
        for q in range(n_rays):
            ray_t[q] = _ray_bounds(lo_x, hi_x, lo_y, hi_y, ray_dx[q], ray_dy[q], ray_range)
        for s in range(w0, w1):
            e = far_items[s]
            qx = walls[e, 0] - x
            qy = walls[e, 1] - y
            cross_qe = qx * (walls[e, 3] - walls[e, 1]) - qy * (walls[e, 2] - walls[e, 0])
            for q in range(n_rays):
                inv = inv_den[e, q]
                hit = cross_qe * inv
                u = (qx * ray_dy[q] - qy * ray_dx[q]) * inv
                if inv != 0.0 and 0.0 <= hit < ray_t[q] and 0.0 <= u <= 1.0:
                    ray_t[q] = hit
        for q in range(n_rays):
            obs[k, c_wall + q] = ray_t[q] * inv_ray
        for q in range(n_rays):
            obs[k, c_fire + q] = 1.0
        for f in range(n_fire):
            fcx = fire_circ[f, 0] - x
            fcy = fire_circ[f, 1] - y
            rad = fire_circ[f, 2]
            dcen = math.sqrt(fcx * fcx + fcy * fcy)
            if dcen - rad > ray_range:
                continue
            e0 = fire_off[f]
            e1 = fire_off[f + 1]
            inside = dcen <= rad and point_in_polygon(x, y, fire_e, e0, e1)
            for q in range(n_rays):
                if inside:
                    obs[k, c_fire + q] = 0.0
                    continue
                dx = ray_dx[q]
                dy = ray_dy[q]
                # Skip the edges when the ray misses the fire's bounding circle.
                along = fcx * dx + fcy * dy
                if dcen > rad and (along < 0.0 or dcen * dcen - along * along > rad * rad):
                    continue
                t = obs[k, c_fire + q] * ray_range
                for e in range(e0, e1):
                    t = _ray_segment(x, y, dx, dy, fire_e[e, 0], fire_e[e, 1], fire_e[e, 2], fire_e[e, 3], t)
                obs[k, c_fire + q] = t * inv_ray
        obs[k, c_health] = _clip(fs[i, F_HEALTH], 0.0, 1.0)
