"""The evacuation world's dynamics kernels (numba). They know nothing of PettingZoo.

State lives in flat arrays indexed by agent: ``pos`` and ``vel`` (N, 2), ``fs`` (N, NF) for
the float state (health, path length, fire exposure, spacing, finish time), ``status`` (N,)
(ACTIVE, EVACUATED, DEAD) and ``ahead`` (N,), the agent ahead in the column or -1.

One call of :func:`world_step` advances the live agents ``idx`` by one env step and writes
their observations and reward terms, so a step costs one kernel dispatch at any agent count.

Per substep (social force model, Helbing & Molnár 1995, with soft parameters for dt = 0.1 s):
1. velocity relaxes toward the desired velocity, exactly: v += (v0 - v) (1 - exp(-dt / tau));
2. each neighbour within the repulsion cut-off pushes with A exp((2r - d) / B), weighted by
   lambda + (1 - lambda)(1 + cos phi) / 2 so people react less to those behind them;
   bodies in contact add a spring push ``contact_stiffness * overlap``;
3. speed is capped at max_speed, and the positions advance;
4. walls are hard: the body's disc is swept along its move; at its first contact with a wall
   segment or a bound it stops, loses the velocity into the wall and slides along it with the
   rest of the move, less the part into the wall. So no body overlaps a wall or passes through
   one, however thin or sharp, and none moves further than max_speed * dt in a substep.
Then exits evacuate and fire hurts (inside: ``damage_rate``; within ``near_range``: a linear
share of ``near_damage_rate``).
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.common.neighbours import build_grid, cell_of, row_range, sorted_rows
from antmarch.envs.evacuation.field import field_query
from antmarch.envs.evacuation.geometry import point_in_polygon, segment_distance
from antmarch.envs.evacuation.observations import observe
from antmarch.envs.evacuation.rewards import reward_terms
from antmarch.envs.evacuation.state import (
    ACTIVE,
    DEAD,
    EVACUATED,
    F_DIST,
    F_EXPOSURE,
    F_HEALTH,
    F_PATH,
    F_TIME,
    P_ANISO,
    P_CONTACT,
    P_CUTOFF,
    P_DT,
    P_FIRE_RATE,
    P_MAX_CELLS,
    P_MAX_SPEED,
    P_NEAR_RANGE,
    P_NEAR_RATE,
    P_RADIUS,
    P_RANGE,
    P_RELAX,
    P_REP_A,
    P_REP_B,
    P_SUBSTEPS,
)
from antmarch.planners.jit import njit

__all__ = ["CANDIDATES", "fire_distance", "move", "world_step"]

# Neighbour candidates kept per agent; a crowd denser than this falls back to a grid search.
CANDIDATES = 32


# A move into a wall slower than this (m per substep) counts as sliding along it: the rounding
# left in a slid move must not stop it at the same wall again.
_INTO = 1e-12
# Contacts a move may slide along in one substep; at the last one it stops.
_SLIDES = 4


@njit(cache=True, error_model="numpy", inline="always")
def _disc_hits_point(x, y, dx, dy, r, px, py, t_best):
    """First t in [0, t_best) at which a disc of radius r at (x, y) + t (dx, dy) moving into point
    (px, py) touches it: (t, nx, ny), nx, ny the unit normal from the point to the centre; t_best
    if none."""
    wx = x - px
    wy = y - py
    b = wx * dx + wy * dy
    if b >= -_INTO:
        return t_best, 0.0, 0.0
    c = wx * wx + wy * wy - r * r
    if c <= 0.0:
        t = 0.0
    else:
        a = dx * dx + dy * dy
        disc = b * b - a * c
        if disc <= 0.0:
            return t_best, 0.0, 0.0
        t = c / (-b + math.sqrt(disc))  # the smaller root, without cancellation
    if t >= t_best:
        return t_best, 0.0, 0.0
    hx = wx + t * dx
    hy = wy + t * dy
    h = math.sqrt(hx * hx + hy * hy)
    if h == 0.0:
        return t_best, 0.0, 0.0
    return t, hx / h, hy / h


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _first_contact(x, y, dx, dy, r, bounds, walls, near_items, a, b):
    """The first contact of a disc of radius r moving from (x, y) by (dx, dy) with a wall segment
    ``near_items[a:b]`` or a bound: (t, nx, ny), t the fraction of the move done at contact and
    (nx, ny) the unit normal of the contact, pointing away from the wall; t = 2 if none.

    A wall segment repels the disc when the centre comes within r of it: the edge of a capsule,
    two straight sides and a half circle round each end. Only motion into the capsule counts,
    so a body at contact may slide along it or leave."""
    t_best = 2.0
    hx = 0.0
    hy = 0.0
    step = math.sqrt(dx * dx + dy * dy)
    if step == 0.0:
        return t_best, hx, hy
    # The bounds: a body's centre keeps a radius inside them.
    if dx < -_INTO and x + dx < bounds[0] + r:
        t = max((bounds[0] + r - x) / dx, 0.0)
        if t < t_best:
            t_best, hx, hy = t, 1.0, 0.0
    if dx > _INTO and x + dx > bounds[2] - r:
        t = max((bounds[2] - r - x) / dx, 0.0)
        if t < t_best:
            t_best, hx, hy = t, -1.0, 0.0
    if dy < -_INTO and y + dy < bounds[1] + r:
        t = max((bounds[1] + r - y) / dy, 0.0)
        if t < t_best:
            t_best, hx, hy = t, 0.0, 1.0
    if dy > _INTO and y + dy > bounds[3] - r:
        t = max((bounds[3] - r - y) / dy, 0.0)
        if t < t_best:
            t_best, hx, hy = t, 0.0, -1.0
    for s in range(a, b):
        e = near_items[s]
        x1 = walls[e, 0]
        y1 = walls[e, 1]
        x2 = walls[e, 2]
        y2 = walls[e, 3]
        d, _, _ = segment_distance(x, y, x1, y1, x2, y2)
        if d >= r + step:
            continue  # out of reach of the whole move
        nx = walls[e, 4]
        ny = walls[e, 5]
        # The straight sides, at r on either side of the segment, between its ends.
        s0 = (x - x1) * nx + (y - y1) * ny
        ds = dx * nx + dy * ny
        side = 1.0 if s0 >= 0.0 else -1.0
        if side * ds < -_INTO:
            t = max((side * s0 - r) / (-side * ds), 0.0)
            if t < t_best:
                # Along the segment (tangent (-ny, nx)), the contact must lie between the ends.
                u = (x + t * dx - x1) * (-ny) + (y + t * dy - y1) * nx
                length = (x2 - x1) * (-ny) + (y2 - y1) * nx
                if 0.0 <= u <= length:
                    t_best, hx, hy = t, side * nx, side * ny
        # The half circles round the ends.
        t, cx, cy = _disc_hits_point(x, y, dx, dy, r, x1, y1, t_best)
        if t < t_best:
            t_best, hx, hy = t, cx, cy
        t, cx, cy = _disc_hits_point(x, y, dx, dy, r, x2, y2, t_best)
        if t < t_best:
            t_best, hx, hy = t, cx, cy
    return t_best, hx, hy


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _resolve_walls(ox, oy, dx, dy, vx, vy, r, bounds, walls, wgrid, near_start, near_items):
    """Hard walls for one body moving from (ox, oy) by (dx, dy): returns (x, y, vx, vy, touched).

    The disc is swept along the move: at its first contact with a wall (or a bound) it stops,
    loses the velocity into the wall, and slides along the wall with the part of the rest of
    the move that is not into it; that slide is swept the same way, up to ``_SLIDES`` contacts.
    So a body a radius clear of every wall stays so, passes through none however thin, and
    goes no further than the move asked (a slide is a projection of what is left of it).
    """
    touched = False
    # Every wall within a radius of the swept path is within a radius plus a step of the start,
    # so in the near list of the start's cell.
    cx, cy = cell_of(wgrid, ox, oy)
    c = cy * int(wgrid[3]) + cx
    a = near_start[c]
    b = near_start[c + 1]
    x = ox + dx
    y = oy + dy
    if a == b and bounds[0] + r <= x <= bounds[2] - r and bounds[1] + r <= y <= bounds[3] - r:
        return x, y, vx, vy, False  # no wall near, and the bounds are convex
    x = ox
    y = oy
    for k in range(_SLIDES + 1):
        t, nx, ny = _first_contact(x, y, dx, dy, r, bounds, walls, near_items, a, b)
        if t >= 1.0:
            x += dx
            y += dy
            break
        touched = True
        x += t * dx
        y += t * dy
        vn = vx * nx + vy * ny
        if vn < 0.0:
            vx -= vn * nx
            vy -= vn * ny
        if k == _SLIDES:
            break
        dx *= 1.0 - t
        dy *= 1.0 - t
        dn = dx * nx + dy * ny
        if dn < 0.0:
            dx -= dn * nx
            dy -= dn * ny
    return x, y, vx, vy, touched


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
def move(pos, vel, fs, status, idx, act, prm, geo, fire, time_now, contacts, cand, ncand):
    """Advance agents ``idx`` by one env step (all substeps); count contacts per agent.

    On the first substep, ``cand[k, :ncand[k]]`` gets the agents within the neighbour range
    plus twice the furthest a body can move in the step: every agent that can be a neighbour
    of row k afterwards (``ncand[k]`` past the width of ``cand`` means it overflowed).
    """
    bounds, walls, _, wgrid, near_start, near_items, _, _, exits, exit_off, exit_box = geo
    fire_e, fire_off, fire_circ = fire
    n = idx.shape[0]
    substeps = int(prm[P_SUBSTEPS])
    dt = prm[P_DT]
    r = prm[P_RADIUS]
    vmax = prm[P_MAX_SPEED]
    relax = 1.0 - math.exp(-dt / prm[P_RELAX])
    rep_a = prm[P_REP_A]
    inv_b = 1.0 / prm[P_REP_B]
    stiff = prm[P_CONTACT]
    rng = prm[P_RANGE]
    cut = prm[P_CUTOFF]
    cut2 = cut * cut
    lam = prm[P_ANISO]
    two_r = 2.0 * r
    fire_rate = prm[P_FIRE_RATE]
    near = prm[P_NEAR_RANGE]
    near_rate = prm[P_NEAR_RATE]
    nxt = np.empty((n, 2))
    nvel = np.empty((n, 2))
    live = np.empty(n, dtype=np.int64)
    cap = cand.shape[1]
    reach = rng + 2.0 * vmax * dt * substeps
    reach2 = reach * reach
    for sub in range(substeps):
        m = 0
        for k in range(n):
            if status[idx[k]] == ACTIVE:
                live[m] = k
                m += 1
        # The grid holds rows k of idx (not agent ids), so per-row arrays index it directly.
        rows = live[:m]
        rpos = np.empty((m, 2))
        for q in range(m):
            i = idx[rows[q]]
            rpos[q, 0] = pos[i, 0]
            rpos[q, 1] = pos[i, 1]
        record = sub == 0
        meta, start, items = build_grid(rpos, np.arange(m), reach, prm[P_MAX_CELLS] * max(m, 1))
        spos = sorted_rows(rpos, items)
        ny = int(meta[4])
        for q in range(m):
            k = rows[q]
            i = idx[k]
            x = pos[i, 0]
            y = pos[i, 1]
            vx = vel[i, 0]
            vy = vel[i, 1]
            wx = act[k, 0] * vmax
            wy = act[k, 1] * vmax
            speed_w = math.sqrt(wx * wx + wy * wy)
            if speed_w > 1e-9:
                ex = wx / speed_w
                ey = wy / speed_w
            else:
                sv = math.sqrt(vx * vx + vy * vy)
                ex = vx / sv if sv > 1e-9 else 0.0
                ey = vy / sv if sv > 1e-9 else 0.0
            ax = 0.0
            ay = 0.0
            cx, cy = cell_of(meta, x, y)
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                s0, s1 = row_range(meta, start, cx, gy)
                for s in range(s0, s1):
                    dx = x - spos[s, 0]
                    dy = y - spos[s, 1]
                    d2 = dx * dx + dy * dy
                    if record and d2 < reach2:
                        c = ncand[k]
                        if c < cap:
                            cand[k, c] = idx[rows[items[s]]]
                        ncand[k] = c + 1
                    if d2 >= cut2 or d2 == 0.0:
                        continue
                    d = math.sqrt(d2)
                    ux = dx / d
                    uy = dy / d
                    cos_phi = -(ux * ex + uy * ey)
                    f = rep_a * math.exp((two_r - d) * inv_b) * (lam + (1.0 - lam) * 0.5 * (1.0 + cos_phi))
                    if d < two_r:
                        # Bodies in contact also push like springs, so crowds do not interpenetrate.
                        f += stiff * (two_r - d)
                        contacts[k] += 1.0
                    ax += f * ux
                    ay += f * uy
            vx += (wx - vx) * relax + ax * dt
            vy += (wy - vy) * relax + ay * dt
            sp = math.sqrt(vx * vx + vy * vy)
            if sp > vmax:
                vx *= vmax / sp
                vy *= vmax / sp
            x, y, vx, vy, touched = _resolve_walls(
                x,
                y,
                vx * dt,
                vy * dt,
                vx,
                vy,
                r,
                bounds,
                walls,
                wgrid,
                near_start,
                near_items,
            )
            if touched:
                contacts[k] += 1.0
            nxt[k, 0] = x
            nxt[k, 1] = y
            nvel[k, 0] = vx
            nvel[k, 1] = vy
        # Positions change only once every row has read the old ones.
        t_sub = time_now + (sub + 1) * dt
        for q in range(m):
            k = rows[q]
            i = idx[k]
            x = nxt[k, 0]
            y = nxt[k, 1]
            dx = x - pos[i, 0]
            dy = y - pos[i, 1]
            fs[i, F_PATH] += math.sqrt(dx * dx + dy * dy)
            pos[i, 0] = x
            pos[i, 1] = y
            vel[i, 0] = nvel[k, 0]
            vel[i, 1] = nvel[k, 1]
            fs[i, F_TIME] = t_sub
            if _in_exit(x, y, exits, exit_off, exit_box):
                status[i] = EVACUATED
                continue
            fd = fire_distance(x, y, fire_e, fire_off, fire_circ, near)
            if fd <= near:
                fs[i, F_EXPOSURE] += dt
                if fd == 0.0:
                    fs[i, F_HEALTH] -= fire_rate * dt
                elif near > 0.0:
                    fs[i, F_HEALTH] -= near_rate * (1.0 - fd / near) * dt
                if fs[i, F_HEALTH] <= 0.0:
                    fs[i, F_HEALTH] = 0.0
                    status[i] = DEAD
                    vel[i, 0] = 0.0
                    vel[i, 1] = 0.0


@njit(cache=True, error_model="numpy")
def world_step(
    pos, vel, fs, status, ahead, idx, act, prm, weights, geo, field, fire, time_now, refresh, obs, terms
):
    """One env step of agents ``idx``: move, score, relink columns, observe.

    ``geo``, ``field`` and ``fire`` are tuples of the packed scene arrays (see evacuation.py).
    ``fs[:, F_DIST]`` holds each agent's geodesic distance from the last observation; with
    ``refresh`` (the field has changed since) it is measured again first. Writes ``obs``
    (n, D) and ``terms`` (n, T) for the rows of ``idx`` and returns the reward of each row
    (the sum of its weighted terms).
    """
    n = idx.shape[0]
    ft, fd, fmeta = field
    dist_before = np.empty(n)
    health_before = np.empty(n)
    for k in range(n):
        i = idx[k]
        if refresh:
            fs[i, F_DIST], _, _ = field_query(ft, fd, fmeta, pos[i, 0], pos[i, 1])
        dist_before[k] = fs[i, F_DIST]
        health_before[k] = fs[i, F_HEALTH]
    contacts = np.zeros(n)
    start = np.empty((n, 2))
    for k in range(n):
        start[k, 0] = pos[idx[k], 0]
        start[k, 1] = pos[idx[k], 1]
    cand = np.empty((n, CANDIDATES), dtype=np.int64)
    ncand = np.zeros(n, dtype=np.int64)
    move(pos, vel, fs, status, idx, act, prm, geo, fire, time_now, contacts, cand, ncand)
    # The lists hold every possible neighbour only if no body moved further than it can walk.
    limit = prm[P_MAX_SPEED] * prm[P_DT] * prm[P_SUBSTEPS] + 1e-9
    use_cand = True
    for k in range(n):
        dx = pos[idx[k], 0] - start[k, 0]
        dy = pos[idx[k], 1] - start[k, 1]
        if dx * dx + dy * dy > limit * limit:
            use_cand = False
            break
    dirs = np.empty((n, 2))
    for k in range(n):
        i = idx[k]
        if status[i] == EVACUATED:
            fs[i, F_DIST] = 0.0
            dirs[k, 0] = 0.0
            dirs[k, 1] = 0.0
        else:
            fs[i, F_DIST], dirs[k, 0], dirs[k, 1] = field_query(ft, fd, fmeta, pos[i, 0], pos[i, 1])
    rewards = reward_terms(pos, fs, status, ahead, idx, weights, dist_before, health_before, contacts, terms)
    # Followers whose agent ahead has left now follow the next one still walking.
    for k in range(n):
        i = idx[k]
        a = ahead[i]
        while a >= 0 and status[a] != ACTIVE:
            a = ahead[a]
        ahead[i] = a
    observe(pos, vel, fs, status, ahead, idx, prm, geo, dirs, fire, cand, ncand, use_cand, obs)
    return rewards
