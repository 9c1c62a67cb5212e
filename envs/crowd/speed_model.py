"""The speed-based model of the crowd engine (numba): one env step of walking bodies, first order.

The collision-free speed model of Tordeux, Chraibi & Seyfried (2016), as JuPedSim's
``CollisionFreeSpeedModel``. A person has no inertia: each substep it picks a direction and a
speed, and walks them.

1. direction: the desired direction plus a turn away from each neighbour j,
   ``a exp((2 radius - d) / D)`` along the unit vector from j, and from each wall within reach,
   ``a_w exp((radius - d_w) / D_w)`` along the wall's normal, normalised;
2. speed: ``min(v0, max(0, s / T))``, ``v0`` the desired speed (the length of the action's
   desired velocity), ``T`` the time gap and ``s`` the spacing: the least gap ``d - 2 radius``
   to a neighbour ahead in that direction (dot >= 0) whose centre lies within
   ``2 radius - max_overlap`` of the line walked (ours; the model's own rule is ``2 radius``,
   see below); none ahead leaves v0. So nobody walks into the room another body holds,
   and the speed falls with the room ahead as Weidmann's curve does;
3. the body walks ``speed * dt`` that way, against the hard walls as the social force model's
   bodies do (:mod:`~antmarch.envs.crowd.walls`), the overlap bound ``max_overlap`` holds, and
   in a periodic corridor rows near a seam are mirrored across it.

**The line's width (ours).** Tordeux et al. and JuPedSim count a neighbour as ahead when its
centre lies within ``2 radius`` of the line walked, so a body 1 cm short of side by side stops
a person as one dead ahead does. In a 1 m door that locks the crowd: three people across the
door's mouth, their centres 0.40 m apart, the middle one 0.11 m behind the other two (0.38 m
to either side of its line) stands, and its push at contact (``a``, eight times the desired
direction's weight) turns the two beside it into the jambs, where the walls hold them; no one
moves again (RiMEA 9 and 11, tests/test_rimea.py). Here the bodies may overlap by
``max_overlap``, which the overlap bound then holds, so a neighbour counts as ahead only when
walking on would bring the two closer than that allows: within ``2 radius - max_overlap`` of
the line (``2 radius`` with ``max_overlap=None``). The middle one squeezes through, by at
most the overlap the contact model already allows; a neighbour dead ahead is met as before,
so the fundamental diagram of a held crowd does not move.

:func:`move` has the signature of :func:`antmarch.envs.crowd.social_force.move` (parameters
``p`` and world ``w`` read by name) and fills the same neighbour candidates and contact counts,
so an env picks either per run (``PedestrianParams.model``) and observes, scores and measures
them alike. Exits and fire act on the bodies after each substep the same way too.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.common.neighbours import cell_of, row_range
from antmarch.envs.crowd.social_force import _commit, _live_grid, _separate, move_buffers, slots_of
from antmarch.envs.crowd.walls import resolve_walls
from antmarch.envs.crowd.world import segment_distance
from antmarch.planners.jit import njit

__all__ = ["move"]

# Bodies near enough to set a body's speed kept from its turn's scan, so that the speed reads
# them and not the grid again (about 25 at 6 P/m²); a crowd denser than this scans the grid.
NEAR = 64
# m added to the reach of a scan before a column or row of cells is left out as beyond it.
_EDGE_MARGIN = 1e-6


@njit(cache=True, error_model="numpy", inline="always")
def _turn(k, x, y, p, grid, slots, record, reach2, cand, ncand, close, nclose, close2, near, near2):
    """The neighbours' turn on row k at (x, y): (rx, ry, contacts, m). With ``record``, every
    agent within sqrt(``reach2``) goes into ``cand[k]``; every row after k within sqrt(``close2``)
    goes into ``close[k]`` (the pairs the overlap bound may visit). The positions of the other
    bodies within sqrt(``near2``) go into ``near[:m]`` for :func:`_spacing_near`, in the scan's
    order; m past the width of ``near`` means it overflowed. ``slots`` holds the grid's row and
    agent of each slot."""
    _, meta, start, _, spos, _ = grid
    slot_row, slot_agent = slots
    two_r = 2.0 * p.radius
    inv_d = 1.0 / p.neighbour_repulsion_range
    cut2 = p.repulsion_cutoff * p.repulsion_cutoff
    cap = cand.shape[1]
    close_cap = close.shape[1]
    near_cap = near.shape[0]
    # counted in locals: through the arrays, every visit would store and load them again
    nc = ncand[k]
    ncl = nclose[k]
    rx = 0.0
    ry = 0.0
    touches = 0.0
    m = 0
    cx, cy = cell_of(meta, x, y)
    # A neighbouring column or row of cells whose nearest edge lies beyond every distance the
    # scan uses holds no body that counts, so it is not read: the rest are read in the same
    # order, and the sums come out the same. The margin covers the rounding of the edges.
    need2 = max(max(cut2, close2), max(near2, reach2 if record else 0.0))
    need = math.sqrt(need2) + _EDGE_MARGIN
    cell = meta[2]
    x_lo = meta[0] + cx * cell
    y_lo = meta[1] + cy * cell
    nx = int(meta[3])
    c_from = cx - 1 if x - x_lo <= need else cx
    c_to = cx + 1 if x_lo + cell - x <= need else cx
    g_from = cy - 1 if y - y_lo <= need else cy
    g_to = cy + 1 if y_lo + cell - y <= need else cy
    for gy in range(max(g_from, 0), min(g_to + 1, int(meta[4]))):
        s0 = start[gy * nx + max(c_from, 0)]
        s1 = start[gy * nx + min(c_to, nx - 1) + 1]
        for s in range(s0, s1):
            dx = x - spos[s, 0]
            dy = y - spos[s, 1]
            d2 = dx * dx + dy * dy
            if record:
                # written whether in reach or not (the count says which are), without a branch
                if nc < cap:
                    cand[k, nc] = slot_agent[s]
                nc += 1 if d2 < reach2 else 0
            if d2 < close2:
                k2 = slot_row[s]
                if k2 > k and ncl < close_cap:
                    close[k, ncl] = k2
                    ncl += 1
            if d2 < near2 and d2 != 0.0:
                if m < near_cap:
                    near[m, 0] = spos[s, 0]
                    near[m, 1] = spos[s, 1]
                m += 1
            if d2 >= cut2 or d2 == 0.0:
                continue
            d = math.sqrt(d2)
            f = p.neighbour_repulsion * math.exp((two_r - d) * inv_d)
            rx += f * dx / d
            ry += f * dy / d
            if d < two_r:
                touches += 1.0
    ncand[k] = nc
    nclose[k] = ncl
    return rx, ry, touches, m


@njit(cache=True, error_model="numpy", inline="always")
def _gap_ahead(dx, dy, d2, ex, ey, lane, two_r):
    """The gap (m) to a body at offset (dx, dy), ``d2`` its square, when it is ahead along (ex, ey)
    and its centre within ``lane`` of that line; inf otherwise."""
    if dx * ex + dy * ey < 0.0 or abs(dx * ey - dy * ex) > lane:
        return math.inf
    return math.sqrt(d2) - two_r


@njit(cache=True, error_model="numpy", inline="always")
def _spacing(x, y, ex, ey, p, grid, lane):
    """The least gap (m) from the body at (x, y) to a body ahead of it along (ex, ey) whose
    centre is within ``lane`` (m) of that line; inf if none is in the grid's reach."""
    rows, meta, start, items, spos, _ = grid
    two_r = 2.0 * p.radius
    best = math.inf
    cx, cy = cell_of(meta, x, y)
    for gy in range(max(cy - 1, 0), min(cy + 2, int(meta[4]))):
        s0, s1 = row_range(meta, start, cx, gy)
        for s in range(s0, s1):
            dx = spos[s, 0] - x
            dy = spos[s, 1] - y
            d2 = dx * dx + dy * dy
            if d2 == 0.0:
                continue
            gap = _gap_ahead(dx, dy, d2, ex, ey, lane, two_r)
            if gap < best:
                best = gap
    return best


@njit(cache=True, error_model="numpy", inline="always")
def _spacing_near(x, y, ex, ey, p, near, m, lane):
    """:func:`_spacing` over the bodies ``near[:m]`` (positions) :func:`_turn` kept: the same
    gap, when they are every body that can set the speed."""
    two_r = 2.0 * p.radius
    best = math.inf
    for s in range(m):
        dx = near[s, 0] - x
        dy = near[s, 1] - y
        gap = _gap_ahead(dx, dy, dx * dx + dy * dy, ex, ey, lane, two_r)
        if gap < best:
            best = gap
    return best


@njit(cache=True, error_model="numpy", inline="always")
def _wall_turn(x, y, p, w):
    """The walls' turn on the body at (x, y): the near walls' and the bounds', (rx, ry)."""
    r = p.radius
    inv_d = 1.0 / p.wall_repulsion_range
    rx = 0.0
    ry = 0.0
    cx, cy = cell_of(w.wall_grid, x, y)
    c = cy * int(w.wall_grid[3]) + cx
    walls = w.walls
    for s in range(w.near_start[c], w.near_start[c + 1]):
        e = w.near_items[s]
        d, qx, qy = segment_distance(x, y, walls[e, 0], walls[e, 1], walls[e, 2], walls[e, 3])
        if d > 0.0:
            f = p.wall_repulsion * math.exp((r - d) * inv_d)
            rx += f * (x - qx) / d
            ry += f * (y - qy) / d
    b = w.move_bounds
    # the bounds are walls too (x is open in a periodic corridor: its bounds are infinite)
    rx += p.wall_repulsion * (math.exp((r - (x - b[0])) * inv_d) - math.exp((r - (b[2] - x)) * inv_d))
    ry += p.wall_repulsion * (math.exp((r - (y - b[1])) * inv_d) - math.exp((r - (b[3] - y)) * inv_d))
    return rx, ry


# The per-agent loop runs compiled with _nrt=False, its per-agent body inlined: no atomic
# reference counting of the arrays read, and no call per agent. It allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _step_rows(
    rows, pos, act, p, w, grid, slots, idx, record, reach2, contacts, cand, ncand, close, near, nxt, nvel
):
    """One substep of each row of ``rows``: direction, speed, hard walls, into ``nxt``, ``nvel``.
    ``slots`` and ``near`` are :func:`_turn`'s (:func:`~antmarch.envs.crowd.social_force.slots_of`,
    and a scratch (NEAR, 2))."""
    close_rows, nclose, close2 = close
    vmax = p.max_speed
    two_r = 2.0 * p.radius
    # a neighbour is ahead within 2 radius less the overlap the contact bound allows (module doc)
    lane = 2.0 * p.radius - (p.max_overlap if p.max_overlap < 2.0 * p.radius else 0.0)
    for q in range(rows.shape[0]):
        k = rows[q]
        i = idx[k]
        x = pos[i, 0]
        y = pos[i, 1]
        wx = act[k, 0] * vmax
        wy = act[k, 1] * vmax
        v0 = math.sqrt(wx * wx + wy * wy)
        # A body further than 2 radius + v0 T (and a hair for rounding) leaves a gap of more than
        # v0 T: it cannot lower the speed, so the turn's scan need not keep it.
        near2 = 0.0
        if v0 > 1e-9:
            reach_ahead = two_r + v0 * p.time_gap * (1.0 + 1e-9) + 1e-9
            near2 = reach_ahead * reach_ahead
        rx, ry, touches, m = _turn(
            k, x, y, p, grid, slots, record, reach2, cand, ncand, close_rows, nclose, close2, near, near2
        )
        contacts[k] += touches
        vx = 0.0
        vy = 0.0
        if v0 > 1e-9:
            bx, by = _wall_turn(x, y, p, w)
            ex = wx / v0 + rx + bx
            ey = wy / v0 + ry + by
            norm = math.sqrt(ex * ex + ey * ey)
            if norm > 1e-12:
                ex /= norm
                ey /= norm
                if m <= near.shape[0]:
                    gap = _spacing_near(x, y, ex, ey, p, near, m, lane)
                else:
                    gap = _spacing(x, y, ex, ey, p, grid, lane)
                speed = min(v0, max(0.0, gap / p.time_gap))
                vx = speed * ex
                vy = speed * ey
        x, y, vx, vy, touched = resolve_walls(
            x,
            y,
            vx * p.dt,
            vy * p.dt,
            vx,
            vy,
            p.radius,
            w.move_bounds,
            w.walls,
            w.wall_grid,
            w.near_start,
            w.near_items,
        )
        if touched:
            contacts[k] += 1.0
        nxt[k, 0] = x
        nxt[k, 1] = y
        nvel[k, 0] = vx
        nvel[k, 1] = vy


@njit(cache=True, error_model="numpy")
def move(pos, vel, fs, status, idx, act, p, w, time_now, contacts, cand, ncand):
    """Advance agents ``idx`` by one env step (all substeps) with the speed model; count contacts.

    The same contract as :func:`antmarch.envs.crowd.social_force.move`: ``cand[k, :ncand[k]]``
    gets, on the first substep, every agent that can be a neighbour of row k afterwards, and a
    finite ``p.max_overlap`` is held for every pair.
    """
    nxt, nvel, live, reach, bounded, close_lists, moved = move_buffers(idx.shape[0], p)
    close, nclose, _ = close_lists
    near = np.empty((NEAR, 2))
    for sub in range(p.substeps):
        grid = _live_grid(pos, status, idx, live, reach, p.max_cells, w.period)
        rows = grid[0][: grid[5]]
        nclose[:] = 0
        _step_rows(
            rows,
            pos,
            act,
            p,
            w,
            grid,
            slots_of(grid, idx),
            idx,
            sub == 0,
            reach * reach,
            contacts,
            cand,
            ncand,
            close_lists,
            near,
            nxt,
            nvel,
        )
        if bounded:
            _separate(nxt, nvel, rows, close, nclose, moved, p, w)
        _commit(pos, vel, fs, status, idx, rows, nxt, nvel, p, w, time_now + (sub + 1) * p.dt)
