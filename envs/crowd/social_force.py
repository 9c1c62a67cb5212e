"""The social force model of the crowd engine (numba): one env step of walking bodies.

State lives in flat arrays indexed by agent: ``pos`` and ``vel`` (N, 2), ``fs`` (N, NF) for
the float state (:mod:`.state`), ``status`` (N,) and the live rows ``idx``. :func:`move`
advances them by one env step; it takes the parameters as one ``p`` (a NamedTuple with the
fields the evacuation's ``KernelParams`` has) and the world's arrays as one ``w``
(:class:`~antmarch.envs.crowd.world.KernelWorld`), read by name. It knows nothing of
observations, rewards or PettingZoo: a crowd env calls it from its own step kernel.

Per substep (social force model, Helbing & Molnár 1995, with soft parameters for dt = 0.1 s):
1. velocity relaxes toward the desired velocity, exactly: v += (v0 - v) (1 - exp(-dt / tau));
2. each neighbour within the repulsion cut-off pushes with A exp((2r - d) / B), weighted by
   lambda + (1 - lambda)(1 + cos phi) / 2 so people react less to those behind them. Only the
   isotropic share lambda acts as a force between the two, equal and opposite; the rest is the
   person's reaction and bends its desired velocity, whose component along its heading stays
   within [0, its own] (a force that is not equal and opposite would push a dense crowd
   backwards as a whole); bodies in contact add a spring push ``contact_stiffness * overlap``;
3. speed is capped at max_speed, and the positions advance;
4. walls are hard (:mod:`~antmarch.envs.crowd.walls`): the body's disc is swept along its
   move; at its first contact with a wall segment or a bound it stops, loses the velocity into
   the wall and slides along it with the rest of the move, less the part into the wall. So no body overlaps a wall or passes through
   one, however thin or sharp, and none walks further than max_speed * dt in a substep;
5. with ``max_overlap`` (default 0.05 m), the pairs whose new centres are nearer than
   2 radius - max_overlap are set apart to that distance, pass after pass (each body half of
   it, swept against the walls), and lose their closing velocity, so that no two bodies
   overlap by more than ``max_overlap`` at the end of a substep where the passes converge
   (tests/test_evacuation_contact.py holds it at a 1 m door).
   This is a displacement, not a walk: the velocities stay capped at max_speed (the exchange of
   closing velocity is capped too), but a squeezed
   body may be set further than max_speed * dt from where it began the substep (each correction
   is at most one step; ``max_overlap=None`` turns the bound off, and then no body moves further).
In a periodic corridor (``KernelWorld.period``) a body that passes x1 comes back at x0 and
the other way round; rows near a seam are mirrored across it for the forces and the overlap
bound, and the walls hold the obstacles' images across the seams
(:mod:`~antmarch.envs.crowd.seams`), so the crowd feels no seam and no wrap lands a body
in an obstacle.
Then exits evacuate and fire hurts (inside: ``damage_rate``; within ``near_range``: a linear
share of ``near_damage_rate``).
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.common.neighbours import build_grid, cell_of, row_range, sorted_rows
from antmarch.envs.crowd.state import (
    ACTIVE,
    DEAD,
    EVACUATED,
    F_EXPOSURE,
    F_HEALTH,
    F_PATH,
    F_TIME,
)
from antmarch.envs.crowd.walls import resolve_walls
from antmarch.envs.crowd.world import point_in_polygon, segment_distance
from antmarch.planners.jit import njit

__all__ = ["CANDIDATES", "fire_distance", "move", "move_buffers", "slots_of"]

# Neighbour candidates kept per agent; a crowd denser than this falls back to a grid search.
CANDIDATES = 32
# Close pairs kept per agent for the overlap bound (about 20 within reach at 6 P/m²).
CLOSE = 32
# m a pair is set apart beyond the overlap bound.
_SLACK = 1e-6
# Passes of the overlap correction per substep.
_SEPARATION_PASSES = 32


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def fire_distance(x, y, fire_e, fire_off, fire_circ, reach):
    """Distance from (x, y) to the nearest fire (0 inside one); ``reach`` + 1 if none is within reach."""
    best = reach + 1.0
    for f in range(fire_off.shape[0] - 1):
        fx = x - fire_circ[f, 0]
        fy = y - fire_circ[f, 1]
        dc = math.sqrt(fx * fx + fy * fy) - fire_circ[f, 2]
        if dc > reach:
            continue
        a = fire_off[f]
        b = fire_off[f + 1]
        if point_in_polygon(x, y, fire_e, a, b):
            return 0.0
        for e in range(a, b):
            d, _, _ = segment_distance(x, y, fire_e[e, 0], fire_e[e, 1], fire_e[e, 2], fire_e[e, 3])
            if d < best:
                best = d
    return best


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _in_exit(x, y, exits, exit_off, exit_box):
    for q in range(exit_box.shape[0]):
        if exit_box[q, 0] <= x <= exit_box[q, 2] and exit_box[q, 1] <= y <= exit_box[q, 3]:
            if point_in_polygon(x, y, exits, exit_off[q], exit_off[q + 1]):
                return True
    return False


@njit(cache=True, error_model="numpy")
def _live_grid(pos, status, idx, live, reach, max_cells, period):
    """The rows k of ``idx`` still walking, and a grid over them: (rows, meta, start, items, spos).

    The grid holds rows of ``rows`` (not agent ids), so per-row arrays index it directly. In a
    periodic corridor (``period`` x0 < x1), ``rows`` goes on past the live rows with ghosts: the
    rows within ``reach`` of a seam again, shifted by the period, so forces act across it."""
    n = idx.shape[0]
    m = 0
    for k in range(n):
        if status[idx[k]] == ACTIVE:
            live[m] = k
            m += 1
    length = period[1] - period[0]
    g = 0
    if length > 0.0:
        for q in range(m):
            x = pos[idx[live[q]], 0]
            if x < period[0] + reach or x >= period[1] - reach:
                g += 1
    rows = np.empty(m + g, dtype=np.int64)
    rpos = np.empty((m + g, 2))
    for q in range(m):
        rows[q] = live[q]
        i = idx[live[q]]
        rpos[q, 0] = pos[i, 0]
        rpos[q, 1] = pos[i, 1]
    c = m
    for q in range(m if g > 0 else 0):
        x = rpos[q, 0]
        if x < period[0] + reach or x >= period[1] - reach:
            rows[c] = rows[q]
            rpos[c, 0] = x + length if x < period[0] + reach else x - length
            rpos[c, 1] = rpos[q, 1]
            c += 1
    meta, start, items = build_grid(rpos, np.arange(m + g), reach, max_cells * max(m + g, 1))
    return rows, meta, start, items, sorted_rows(rpos, items), m


@njit(cache=True, error_model="numpy")
def slots_of(grid, idx):
    """The row and the agent of each slot of ``grid`` (a grid of :func:`_live_grid` over rows of
    ``idx``), so a scan reads one array per slot, not a chain of three."""
    rows, _, _, items, _, _ = grid
    slot_row = np.empty(items.shape[0], dtype=np.int64)
    slot_agent = np.empty(items.shape[0], dtype=np.int64)
    for s in range(items.shape[0]):
        slot_row[s] = rows[items[s]]
        slot_agent[s] = idx[slot_row[s]]
    return slot_row, slot_agent


@njit(cache=True, error_model="numpy", inline="always")
def _heading(wx, wy, vx, vy):
    """Unit heading: the desired velocity's direction, else the velocity's, else (0, 0)."""
    speed_w = math.sqrt(wx * wx + wy * wy)
    if speed_w > 1e-9:
        return wx / speed_w, wy / speed_w
    sv = math.sqrt(vx * vx + vy * vy)
    ex = vx / sv if sv > 1e-9 else 0.0
    ey = vy / sv if sv > 1e-9 else 0.0
    return ex, ey


@njit(cache=True, error_model="numpy", inline="always")
def _react(wx, wy, ex, ey, rx, ry):
    """The desired velocity (wx, wy) along heading (ex, ey) after the reaction (rx, ry) (m/s).

    The anisotropic push is no force between two bodies: the one behind yields to the one
    ahead, the one ahead is barely pushed on, so as a force it would not be equal and opposite
    and would push a dense crowd backwards as a whole. It is what a person wants: to walk
    slower, or aside. So it changes the desired velocity, whose component along the heading
    stays within [0, its own]: someone pressed from ahead stops, never walks back. Unclipped,
    the step is the same as with the push as a force."""
    w_par = wx * ex + wy * ey
    r_par = rx * ex + ry * ey
    par = min(max(w_par + r_par, 0.0), max(w_par, 0.0))
    # the parts across the heading are kept as they are
    qx = wx + rx - (w_par + r_par) * ex
    qy = wy + ry - (w_par + r_par) * ey
    return qx + par * ex, qy + par * ey


@njit(cache=True, error_model="numpy", inline="always")
def _push(k, x, y, ex, ey, p, grid, slots, record, reach2, cand, ncand, close, nclose, close2):
    """The neighbours' push on row k at (x, y) heading (ex, ey): (ax, ay, bx, by, contacts).

    (ax, ay) is the pair force, equal and opposite within each pair: the isotropic share lambda
    of the repulsion plus the contact springs. (bx, by) is the anisotropic rest, weighted by
    (1 - lambda)(1 + cos phi) / 2: what row k reacts to, most to those ahead of it.

    With ``record``, every agent within sqrt(``reach2``) goes into ``cand[k]``; every row after
    k within sqrt(``close2``) goes into ``close[k]`` (the pairs :func:`_separate` may visit).
    ``slots`` holds the grid's row and agent of each slot (:func:`slots_of`)."""
    _, meta, start, _, spos, _ = grid
    slot_row, slot_agent = slots
    two_r = 2.0 * p.radius
    inv_b = 1.0 / p.repulsion_range
    cut2 = p.repulsion_cutoff * p.repulsion_cutoff
    lam = p.anisotropy
    cap = cand.shape[1]
    close_cap = close.shape[1]
    # counted in locals: through the arrays, every visit would store and load them again
    nc = ncand[k]
    ncl = nclose[k]
    ax = 0.0
    ay = 0.0
    bx = 0.0
    by = 0.0
    touches = 0.0
    cx, cy = cell_of(meta, x, y)
    for gy in range(max(cy - 1, 0), min(cy + 2, int(meta[4]))):
        s0, s1 = row_range(meta, start, cx, gy)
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
            if d2 >= cut2 or d2 == 0.0:
                continue
            d = math.sqrt(d2)
            ux = dx / d
            uy = dy / d
            cos_phi = -(ux * ex + uy * ey)
            f = p.repulsion_strength * math.exp((two_r - d) * inv_b)
            # The share that depends on where the other stands is a reaction (see _step_one).
            g = f * (1.0 - lam) * 0.5 * (1.0 + cos_phi)
            f *= lam
            if d < two_r:
                # Bodies in contact also push like springs, so crowds do not interpenetrate.
                f += p.contact_stiffness * (two_r - d)
                touches += 1.0
            ax += f * ux
            ay += f * uy
            bx += g * ux
            by += g * uy
    ncand[k] = nc
    nclose[k] = ncl
    return ax, ay, bx, by, touches


# The per-agent loops run in functions compiled with _nrt=False, their per-agent bodies inlined:
# no atomic reference counting of the arrays read, and no call per agent. Neither allocates.
@njit(cache=True, error_model="numpy", _nrt=False)
def _step_rows(
    rows, pos, vel, act, p, w, grid, slots, idx, record, reach2, contacts, cand, ncand, close, nxt, nvel
):
    """One substep of each row of ``rows`` (see :func:`_step_one`), into ``nxt`` and ``nvel``."""
    for q in range(rows.shape[0]):
        k = rows[q]
        x, y, vx, vy = _step_one(
            k, idx[k], pos, vel, act, p, w, grid, slots, record, reach2, contacts, cand, ncand, close
        )
        nxt[k, 0] = x
        nxt[k, 1] = y
        nvel[k, 0] = vx
        nvel[k, 1] = vy


@njit(cache=True, error_model="numpy", inline="always")
def _step_one(k, i, pos, vel, act, p, w, grid, slots, record, reach2, contacts, cand, ncand, close):
    """One substep of row k (agent i): social force, speed cap, hard walls. Returns (x, y, vx, vy)."""
    x = pos[i, 0]
    y = pos[i, 1]
    vx = vel[i, 0]
    vy = vel[i, 1]
    dt = p.dt
    vmax = p.max_speed
    wx = act[k, 0] * vmax
    wy = act[k, 1] * vmax
    ex, ey = _heading(wx, wy, vx, vy)
    close_rows, nclose, close2 = close
    ax, ay, bx, by, touches = _push(
        k, x, y, ex, ey, p, grid, slots, record, reach2, cand, ncand, close_rows, nclose, close2
    )
    contacts[k] += touches
    relax = 1.0 - math.exp(-dt / p.relaxation_time)
    wx, wy = _react(wx, wy, ex, ey, bx * dt / relax, by * dt / relax)
    vx += (wx - vx) * relax + ax * dt
    vy += (wy - vy) * relax + ay * dt
    sp = math.sqrt(vx * vx + vy * vy)
    if sp > vmax:
        vx *= vmax / sp
        vy *= vmax / sp
    x, y, vx, vy, touched = resolve_walls(
        x,
        y,
        vx * dt,
        vy * dt,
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
    return x, y, vx, vy


@njit(cache=True, error_model="numpy", _nrt=False)
def _commit(pos, vel, fs, status, idx, rows, nxt, nvel, p, w, t_sub):
    """Move rows ``rows`` to ``nxt``, ``nvel`` at time ``t_sub``; evacuate at exits, hurt by fire."""
    for q in range(rows.shape[0]):
        _commit_row(rows[q], pos, vel, fs, status, idx, nxt, nvel, p, w, t_sub)


@njit(cache=True, error_model="numpy", inline="always")
def _commit_row(k, pos, vel, fs, status, idx, nxt, nvel, p, w, t_sub):
    """Move row k (see :func:`_commit`)."""
    dt = p.dt
    near = p.near_range
    i = idx[k]
    x = nxt[k, 0]
    y = nxt[k, 1]
    dx = x - pos[i, 0]
    dy = y - pos[i, 1]
    fs[i, F_PATH] += math.sqrt(dx * dx + dy * dy)
    if w.period[1] > w.period[0]:
        if x >= w.period[1]:
            x -= w.period[1] - w.period[0]
        elif x < w.period[0]:
            x += w.period[1] - w.period[0]
    pos[i, 0] = x
    pos[i, 1] = y
    vel[i, 0] = nvel[k, 0]
    vel[i, 1] = nvel[k, 1]
    fs[i, F_TIME] = t_sub
    if _in_exit(x, y, w.exits, w.exit_offsets, w.exit_boxes):
        status[i] = EVACUATED
        return
    fd = fire_distance(x, y, w.fire_edges, w.fire_offsets, w.fire_circles, near)
    if fd <= near:
        fs[i, F_EXPOSURE] += dt
        if fd == 0.0:
            fs[i, F_HEALTH] -= p.fire_damage_rate * dt
        elif near > 0.0:
            fs[i, F_HEALTH] -= p.near_damage_rate * (1.0 - fd / near) * dt
        if fs[i, F_HEALTH] <= 0.0:
            fs[i, F_HEALTH] = 0.0
            status[i] = DEAD
            vel[i, 0] = 0.0
            vel[i, 1] = 0.0


# Called per pair: _nrt=False, as _step_one; it allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _nudge(nxt, k, dx, dy, p, w):
    """Move row k's new position by (dx, dy), swept against the walls; the part done along (dx, dy)."""
    x0 = nxt[k, 0]
    y0 = nxt[k, 1]
    # A row already past a seam is swept from its image in the strip, where the wall lists hold
    # every wall near it (those across the seam as images); the walls are periodic there.
    shift = 0.0
    if w.period[1] > w.period[0]:
        if x0 >= w.period[1]:
            shift = w.period[0] - w.period[1]
        elif x0 < w.period[0]:
            shift = w.period[1] - w.period[0]
    x, y, _, _, _ = resolve_walls(
        x0 + shift,
        y0,
        dx,
        dy,
        0.0,
        0.0,
        p.radius,
        w.move_bounds,
        w.walls,
        w.wall_grid,
        w.near_start,
        w.near_items,
    )
    x -= shift
    nxt[k, 0] = x
    nxt[k, 1] = y
    d2 = dx * dx + dy * dy
    return ((x - x0) * dx + (y - y0) * dy) / d2 if d2 > 0.0 else 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _inelastic(nvel, k, j, ux, uy, vmax):
    """Take out the part of rows k and j's relative velocity that closes them along (ux, uy)
    (from j to k), half from each, so their sum is kept; then each speed capped at ``vmax``."""
    vn = (nvel[k, 0] - nvel[j, 0]) * ux + (nvel[k, 1] - nvel[j, 1]) * uy
    if vn < 0.0:
        nvel[k, 0] -= 0.5 * vn * ux
        nvel[k, 1] -= 0.5 * vn * uy
        nvel[j, 0] += 0.5 * vn * ux
        nvel[j, 1] += 0.5 * vn * uy
        for r in (k, j):
            sp = math.hypot(nvel[r, 0], nvel[r, 1])
            if sp > vmax:
                nvel[r, 0] *= vmax / sp
                nvel[r, 1] *= vmax / sp


@njit(cache=True, error_model="numpy", inline="always")
def _nearest_image(dx, period):
    """An x offset (m) as the shortest across the seam of a periodic corridor, if there is one."""
    length = period[1] - period[0]
    if length > 0.0:
        if dx > 0.5 * length:
            return dx - length
        if dx < -0.5 * length:
            return dx + length
    return dx


@njit(cache=True, error_model="numpy")
def _separate(nxt, nvel, rows, close, nclose, moved, p, w):
    """Push apart the pairs of ``close`` whose new centres are nearer than 2 radius - max_overlap.

    Pass after pass (Gauss-Seidel, in row order, so the same every run), each such pair is set
    apart to that distance: each body takes half, swept against the walls, and when a wall
    stops one the other takes what is left; the pair's closing velocity is taken out (an
    inelastic contact), so the next substep does not press it in again. A body moves at most
    one step (max_speed * dt) per correction, so the walls' near lists still hold every wall it
    can meet. A pass after the first visits only pairs of which a body moved in the one before.
    Returns the largest excess (m) found in the last pass (0 when every pair met the bound).
    """
    gap = 2.0 * p.radius - p.max_overlap
    most = p.max_speed * p.dt
    period = w.period  # taken once: per pair it would cost atomic reference counting
    worst = 0.0
    for q in range(rows.shape[0]):
        moved[rows[q]] = 1
    for it in range(_SEPARATION_PASSES):
        worst = 0.0
        for q in range(rows.shape[0]):
            k = rows[q]
            for c in range(nclose[k]):
                j = close[k, c]
                if moved[k] < it + 1 and moved[j] < it + 1:
                    continue  # neither moved in the last pass: checked already
                dx = _nearest_image(nxt[k, 0] - nxt[j, 0], period)
                dy = nxt[k, 1] - nxt[j, 1]
                d2 = dx * dx + dy * dy
                if d2 >= gap * gap:
                    continue
                d = math.sqrt(d2)
                ux = dx / d if d > 0.0 else 1.0
                uy = dy / d if d > 0.0 else 0.0
                excess = gap - d
                worst = max(worst, excess)
                excess += _SLACK  # set a little beyond the bound, so rounding keeps them within it
                half = min(0.5 * excess, most)
                done = half * _nudge(nxt, k, ux * half, uy * half, p, w)
                rest = min(excess - done, most)
                _nudge(nxt, j, -ux * rest, -uy * rest, p, w)
                _inelastic(nvel, k, j, ux, uy, p.max_speed)
                moved[k] = it + 2
                moved[j] = it + 2
        if worst == 0.0:
            break
    return worst


@njit(cache=True, error_model="numpy")
def move_buffers(n, p):
    """What a ``move`` of ``n`` rows works in, for either operational model: (nxt, nvel, live,
    reach, bounded, close_lists, moved).

    ``nxt``, ``nvel`` (n, 2) take each row's new position and velocity in a substep and ``live``
    (n,) its live rows; ``reach`` (m) is the neighbour range plus twice the furthest a body
    can move in the step, the cell size of the neighbour grid; ``bounded`` says whether
    ``p.max_overlap`` is held, and then ``close_lists`` (close, nclose, close²) take the pairs
    :func:`_separate` may visit and ``moved`` when each row last moved in its passes.
    """
    nxt = np.empty((n, 2))
    nvel = np.empty((n, 2))
    live = np.empty(n, dtype=np.int64)
    reach = p.interaction_range + 2.0 * p.max_speed * p.dt * p.substeps
    bounded = p.max_overlap < 2.0 * p.radius
    # Pairs that may come within the bound after the move (and its corrections) start within this.
    close_r = 2.0 * p.radius - p.max_overlap + 4.0 * p.max_speed * p.dt if bounded else 0.0
    close = np.empty((n if bounded else 0, CLOSE), dtype=np.int64)
    nclose = np.zeros(n, dtype=np.int64)
    moved = np.zeros(n, dtype=np.int64)
    close_lists = (close, nclose, close_r * close_r)  # made once: a tuple of arrays per row costs refcounting
    return nxt, nvel, live, reach, bounded, close_lists, moved


@njit(cache=True, error_model="numpy")
def move(pos, vel, fs, status, idx, act, p, w, time_now, contacts, cand, ncand):
    """Advance agents ``idx`` by one env step (all substeps); count contacts per agent.

    On the first substep, ``cand[k, :ncand[k]]`` gets the agents within the neighbour range
    plus twice the furthest a body can move in the step: every agent that can be a neighbour
    of row k afterwards (``ncand[k]`` past the width of ``cand`` means it overflowed). With a
    finite ``p.max_overlap``, :func:`_separate` then holds every pair to it.
    """
    nxt, nvel, live, reach, bounded, close_lists, moved = move_buffers(idx.shape[0], p)
    close, nclose, _ = close_lists
    for sub in range(p.substeps):
        grid = _live_grid(pos, status, idx, live, reach, p.max_cells, w.period)
        rows = grid[0][: grid[5]]  # the live rows, without ghosts
        nclose[:] = 0
        _step_rows(
            rows,
            pos,
            vel,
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
            nxt,
            nvel,
        )
        if bounded:
            _separate(nxt, nvel, rows, close, nclose, moved, p, w)
        # Positions change only once every row has read the old ones.
        _commit(pos, vel, fs, status, idx, rows, nxt, nvel, p, w, time_now + (sub + 1) * p.dt)
