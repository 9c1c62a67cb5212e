"""Observations of the evacuation env: the layout (names, sizes, bounds) and the numba kernel.

Every entry is normalised; :func:`observation_layout` gives each field's slice and bounds,
and the env's docstring documents them. The rays point in fixed world directions, evenly
spread counter-clockwise from east, like the velocity and offsets (all in world axes).

The kernel :func:`observe` takes the parameters as one ``p`` (``KernelParams``) and the world's
arrays as one ``w`` (``KernelWorld``), read by name (see :mod:`antmarch.envs.crowd.world`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from antmarch.envs.common.neighbours import build_grid, cell_of, knn_candidates, knn_query, sorted_rows
from antmarch.envs.crowd.state import ACTIVE, F_DIST, F_HEALTH
from antmarch.envs.crowd.world import point_in_polygon
from antmarch.planners.jit import njit

__all__ = ["RayTables", "observation_layout", "observe", "ray_directions", "ray_tables"]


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


@njit(cache=True, error_model="numpy")
def _ray_directions(n_rays):
    """The rays' unit directions (dx, dy), counter-clockwise from east."""
    ray_dx = np.empty(n_rays)
    ray_dy = np.empty(n_rays)
    for q in range(n_rays):
        a = 2.0 * math.pi * q / n_rays
        ray_dx[q] = math.cos(a)
        ray_dy[q] = math.sin(a)
    return ray_dx, ray_dy


@njit(cache=True, error_model="numpy")
def _inverse_crosses(ray_dx, ray_dy, segments):
    """1 / (ray x segment) for every segment (x1, y1, x2, y2, ...) and ray, 0 if parallel:
    the only division of a ray-segment test, done once per step rather than per agent."""
    n_rays = ray_dx.shape[0]
    inv_den = np.zeros((segments.shape[0], n_rays))
    for e in range(segments.shape[0]):
        ex = segments[e, 2] - segments[e, 0]
        ey = segments[e, 3] - segments[e, 1]
        for q in range(n_rays):
            den = ray_dx[q] * ey - ray_dy[q] * ex
            if abs(den) > 1e-12:
                inv_den[e, q] = 1.0 / den
    return inv_den


class RayTables(NamedTuple):
    """What the ray kernels need of the rays and the world, worked out once per world (its
    walls never move; the fire's edges only when the fire grows) rather than once per step."""

    ray_dx: np.ndarray  # (R,) unit direction of each ray, x
    ray_dy: np.ndarray  # (R,) and y
    wall_inv: np.ndarray  # (E, R) 1 / (ray x wall segment), 0 if parallel
    fire_inv: np.ndarray  # (F, R) 1 / (ray x fire edge), 0 if parallel


def ray_tables(n_rays: int, w: Any) -> RayTables:
    """The :class:`RayTables` of ``n_rays`` rays against the walls and fire of the kernel world ``w``."""
    ray_dx, ray_dy = _ray_directions(n_rays)
    wall_inv = _inverse_crosses(ray_dx, ray_dy, w.walls)
    return RayTables(ray_dx, ray_dy, wall_inv, _inverse_crosses(ray_dx, ray_dy, w.fire_edges))


@njit(cache=True, error_model="numpy", inline="always")
def _nearest_hits(x, y, segments, e, inv_den, ray_dx, ray_dy, active, ray_t):
    """Shorten ``ray_t[q]`` of each ray with ``active[q]`` to its hit on segment ``e``, if nearer."""
    qx = segments[e, 0] - x
    qy = segments[e, 1] - y
    cross_qe = qx * (segments[e, 3] - segments[e, 1]) - qy * (segments[e, 2] - segments[e, 0])
    for q in range(ray_dx.shape[0]):
        inv = inv_den[e, q]
        if not active[q] or inv == 0.0:
            continue
        hit = cross_qe * inv
        u = (qx * ray_dy[q] - qy * ray_dx[q]) * inv
        if 0.0 <= hit < ray_t[q] and 0.0 <= u <= 1.0:
            ray_t[q] = hit


@njit(cache=True, error_model="numpy")
def _neighbour_grid(pos, status, idx, ncand, use_cand, cap, p):
    """A grid over the live agents when some row needs one (no lists, or a list overflowed):
    (m, meta, start, items, spos), m = 0 and an empty grid otherwise."""
    n = idx.shape[0]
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
    meta, start, items = build_grid(pos, live, p.interaction_range, p.max_cells * max(m, 1))
    return m, meta, start, items, sorted_rows(pos, items)


@njit(cache=True, error_model="numpy", inline="always")
def _own_fields(obs, k, i, pos, vel, fs, ahead, dirs, p):
    """Velocity, exit direction and distance, leader flag, the agent ahead: ``obs[k, 0:10]``."""
    inv_v = 1.0 / p.max_speed
    inv_2v = 0.5 / p.max_speed
    x = pos[i, 0]
    y = pos[i, 1]
    vx = vel[i, 0]
    vy = vel[i, 1]
    obs[k, 0] = _clip(vx * inv_v, -1.0, 1.0)
    obs[k, 1] = _clip(vy * inv_v, -1.0, 1.0)
    dist = fs[i, F_DIST]
    obs[k, 2] = dirs[k, 0]
    obs[k, 3] = dirs[k, 1]
    obs[k, 4] = dist / (dist + p.dist_scale) if np.isfinite(dist) else 1.0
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
        norm = max(math.sqrt(ox * ox + oy * oy), p.follow_range)
        obs[k, 5] = 0.0
        obs[k, 6] = ox / norm
        obs[k, 7] = oy / norm
        obs[k, 8] = _clip((vel[a, 0] - vx) * inv_2v, -1.0, 1.0)
        obs[k, 9] = _clip((vel[a, 1] - vy) * inv_2v, -1.0, 1.0)


@njit(cache=True, error_model="numpy", inline="always")
def _neighbour_fields(obs, k, i, pos, vel, slots, got, c, p):
    """The K nearest (agent ids ``slots[:got]``) from column ``c`` of ``obs[k]``, 5 values each."""
    inv_rng = 1.0 / p.interaction_range
    inv_2v = 0.5 / p.max_speed
    x = pos[i, 0]
    y = pos[i, 1]
    vx = vel[i, 0]
    vy = vel[i, 1]
    for q in range(p.n_neighbours):
        if q < got:
            j = slots[q]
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


@njit(cache=True, error_model="numpy", inline="always")
def _wall_rays(obs, k, x, y, w, rays, scratch, c, p):
    """Distance along each ray to the first wall or bound, / ray range, from column ``c``."""
    ray_dx, ray_dy, wall_inv, _ = rays
    ray_t, active = scratch
    gx, gy = cell_of(w.wall_grid, x, y)
    cell = gy * int(w.wall_grid[3]) + gx
    lo_x = w.move_bounds[0] - x
    hi_x = w.move_bounds[2] - x
    lo_y = w.move_bounds[1] - y
    hi_y = w.move_bounds[3] - y
    for q in range(p.n_rays):
        ray_t[q] = _ray_bounds(lo_x, hi_x, lo_y, hi_y, ray_dx[q], ray_dy[q], p.ray_range)
        active[q] = True
    for s in range(w.far_start[cell], w.far_start[cell + 1]):
        _nearest_hits(x, y, w.walls, w.far_items[s], wall_inv, ray_dx, ray_dy, active, ray_t)
    inv_ray = 1.0 / p.ray_range
    for q in range(p.n_rays):
        obs[k, c + q] = ray_t[q] * inv_ray


@njit(cache=True, error_model="numpy", inline="always")
def _fire_rays(obs, k, x, y, w, rays, scratch, c, p):
    """Distance along each ray to the first fire, / ray range (0 inside fire), from column ``c``."""
    ray_dx, ray_dy, _, fire_inv = rays
    ray_t, active = scratch
    ray_range = p.ray_range
    fire_e = w.fire_edges
    for q in range(p.n_rays):
        ray_t[q] = ray_range
    for f in range(w.fire_offsets.shape[0] - 1):
        fcx = w.fire_circles[f, 0] - x
        fcy = w.fire_circles[f, 1] - y
        rad = w.fire_circles[f, 2]
        dcen = math.sqrt(fcx * fcx + fcy * fcy)
        if dcen - rad > ray_range:
            continue
        e0 = w.fire_offsets[f]
        e1 = w.fire_offsets[f + 1]
        if dcen <= rad and point_in_polygon(x, y, fire_e, e0, e1):
            for q in range(p.n_rays):
                ray_t[q] = 0.0
            break
        # Only the rays that meet the fire's bounding circle test its edges.
        hits_circle = False
        for q in range(p.n_rays):
            along = fcx * ray_dx[q] + fcy * ray_dy[q]
            active[q] = dcen <= rad or (along >= 0.0 and dcen * dcen - along * along <= rad * rad)
            hits_circle = hits_circle or active[q]
        if hits_circle:
            for e in range(e0, e1):
                _nearest_hits(x, y, fire_e, e, fire_inv, ray_dx, ray_dy, active, ray_t)
    inv_ray = 1.0 / ray_range
    for q in range(p.n_rays):
        obs[k, c + q] = ray_t[q] * inv_ray


@njit(cache=True, error_model="numpy")
def observe(pos, vel, fs, status, ahead, idx, p, w, rays, dirs, cand, ncand, use_cand, obs):
    """Write the observation of each agent ``idx[k]`` into ``obs[k]``.

    ``rays`` holds the :class:`RayTables` of ``w`` (:func:`ray_tables`). ``dirs[k]`` is the
    exit direction at the agent and ``fs[i, F_DIST]`` the distance there. With ``use_cand``, ``cand[k, :ncand[k]]`` lists (agent ids) every agent that can be within
    the neighbour range of row k (:func:`~antmarch.envs.crowd.social_force.move` records them);
    rows whose list overflowed, or all rows without ``use_cand``, search a grid instead. Both
    ways give the same neighbours.
    """
    k_nb = p.n_neighbours
    scratch = (np.empty(p.n_rays), np.empty(p.n_rays, dtype=np.bool_))
    live_mask = status == ACTIVE
    m, meta, start, items, spos = _neighbour_grid(pos, status, idx, ncand, use_cand, cand.shape[1], p)
    nb = (np.empty(max(k_nb, 1), dtype=np.int64), np.empty(max(k_nb, 1)))
    grid = (m, meta, start, items, spos)
    _observe_rows(
        obs, pos, vel, fs, ahead, idx, p, w, dirs, cand, ncand, use_cand, live_mask, grid, rays, scratch, nb
    )


# The loop over agents runs with _nrt=False and the row's body inlined: no atomic reference
# counting of the arrays read, and no call per agent (which a _nrt=False call per row would
# still make). It allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _observe_rows(
    obs, pos, vel, fs, ahead, idx, p, w, dirs, cand, ncand, use_cand, live_mask, grid, rays, scratch, nb
):
    """Write ``obs[k]`` for every row k of ``idx`` (see :func:`observe`)."""
    for k in range(idx.shape[0]):
        _observe_row(
            obs,
            k,
            pos,
            vel,
            fs,
            ahead,
            idx,
            p,
            w,
            dirs,
            cand,
            ncand,
            use_cand,
            live_mask,
            grid,
            rays,
            scratch,
            nb,
        )


# Inlined into _observe_rows, compiled without reference counting (inlined into observe's own
# loop, which counts references, every array it reads would be counted per agent).
@njit(cache=True, error_model="numpy", inline="always")
def _observe_row(
    obs, k, pos, vel, fs, ahead, idx, p, w, dirs, cand, ncand, use_cand, live_mask, grid, rays, scratch, nb
):
    """Write ``obs[k]``, the observation of agent ``idx[k]`` (see :func:`observe`)."""
    m, meta, start, items, spos = grid
    nb_slot, nb_d2 = nb
    k_nb = p.n_neighbours
    c_wall = 10 + 5 * k_nb
    c_fire = c_wall + p.n_rays
    i = idx[k]
    x = pos[i, 0]
    y = pos[i, 1]
    _own_fields(obs, k, i, pos, vel, fs, ahead, dirs, p)
    got = 0
    if use_cand and ncand[k] <= cand.shape[1]:
        got = knn_candidates(
            pos, live_mask, cand[k], ncand[k], x, y, i, k_nb, p.interaction_range, nb_slot, nb_d2
        )
    elif m > 0:
        # An agent that has just left is not in the grid but still observes the others.
        got = knn_query(spos, items, meta, start, x, y, i, k_nb, p.interaction_range, nb_slot, nb_d2)
        for q in range(got):
            nb_slot[q] = items[nb_slot[q]]
    _neighbour_fields(obs, k, i, pos, vel, nb_slot, got, 10, p)
    _wall_rays(obs, k, x, y, w, rays, scratch, c_wall, p)
    _fire_rays(obs, k, x, y, w, rays, scratch, c_fire, p)
    obs[k, c_fire + p.n_rays] = _clip(fs[i, F_HEALTH], 0.0, 1.0)
