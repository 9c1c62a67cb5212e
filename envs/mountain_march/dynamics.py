"""The march's dynamics kernel: walking on the ground, cliffs, separation, sniper damage.

Pure functions of arrays; they know nothing of PettingZoo and draw no random numbers. A
step is one kernel call, :func:`~antmarch.envs.mountain_march.observations.step_and_observe`
(:func:`march_step`, then the observations), so that at 10 agents the dispatch cost stays
small and at 1000 agents every per-agent loop runs compiled. :func:`march_step` says how
agents walk, meet cliffs and keep apart.

The kernel convention (the same in both envs; the pattern for the next one): ``params.py``
builds a ``KernelParams`` NamedTuple of scalars, with units, by one function
(:func:`~antmarch.envs.mountain_march.params.kernel_params`); ``world.py`` packs the world's
arrays into a ``KernelWorld`` NamedTuple (:func:`~antmarch.envs.mountain_march.world.kernel_world`);
each kernel takes the state arrays, then ``p`` and ``w``, and reads them by field name
(``p.dt``, ``w.cliff``), never by position, once, handing its per-agent and per-pair helpers
the few fields they need (numba passes a NamedTuple by value, and types it by its fields, so
the kernels compile once per env configuration and a field read costs what a local does).
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.common.neighbours import _grid_shape, _grown, close_pairs
from antmarch.planners.jit import njit
from antmarch.planners.terrain import segment_hits_mask

__all__ = ["bilinear_at", "clamp", "hold_back", "march_step", "node_weights", "separate", "tobler_speed"]

_BISECT = 20  # halvings of a blocked step: the stop lies within 1e-6 of the step from the cliff edge
_MAX_CELLS = 1 << 16  # cells of the separation grid at most
_SKIN = 1.0  # the pair list reaches this many minimum separations beyond the minimum separation
_FEW_BACK = 32  # agents sent back in a round up to which the next lists only their pairs


@njit(cache=True)
def tobler_speed(slope, peak_kmh, decay):
    """Tobler's hiking function (1993): W = 6 exp(-3.5 |S + 0.05|) km/h, here in m/s."""
    return peak_kmh / 3.6 * math.exp(-decay * abs(slope + 0.05))


# Called per agent and per push: _nrt=False spares the atomic reference counting of the mask on
# every call; neither this nor _move_swept allocates.
@njit(cache=True, _nrt=False)
def _swept(cliff, cell, x0, y0, ox, oy, ax, ay, bx, by):
    """The furthest point q of the move a->b such that the straight line o->q touches no cliff
    cell, and whether the move was cut short. The line o->a must touch none (o is where the
    agent stood at the start of the step, so the step as a whole stays clear)."""
    if not segment_hits_mask(cliff, cell, x0, y0, ox, oy, bx, by):
        return bx, by, False
    lo = 0.0
    hi = 1.0
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        if segment_hits_mask(cliff, cell, x0, y0, ox, oy, ax + mid * (bx - ax), ay + mid * (by - ay)):
            hi = mid
        else:
            lo = mid
    return ax + lo * (bx - ax), ay + lo * (by - ay), True


@njit(cache=True)
def clamp(v, lo, hi):
    return min(max(v, lo), hi)


@njit(cache=True, inline="always")
def node_weights(nr, nc, cell, x0, y0, x, y):
    """The node cell (r, c) and fractions (tx, ty) that ``bilinear_height`` finds for the world
    point (x, y) on a grid of (nr, nc) nodes: the same operations, so that the rasters of one
    grid (the :class:`KernelWorld`'s) are looked up at one point with the cell found once."""
    fx = (x - x0) / cell
    fy = (y - y0) / cell
    fx = min(max(fx, 0.0), nc - 1.0)
    fy = min(max(fy, 0.0), nr - 1.0)
    c = min(int(fx), nc - 2)
    r = min(int(fy), nr - 2)
    return r, c, fx - c, fy - r


@njit(cache=True, inline="always")
def bilinear_at(raster, r, c, tx, ty):
    """``bilinear_height`` of ``raster`` from its cell and fractions (:func:`node_weights`)."""
    h00 = raster[r, c]
    h01 = raster[r, c + 1]
    h10 = raster[r + 1, c]
    h11 = raster[r + 1, c + 1]
    return (h00 * (1.0 - tx) + h01 * tx) * (1.0 - ty) + (h10 * (1.0 - tx) + h11 * tx) * ty


@njit(cache=True, _nrt=False)
def _move_swept(pos, start, i, dx, dy, cliff, cell, x0, y0, xmax, ymax):
    """Move agent i by (dx, dy), inside the map, as far as the line from its start stays clear.

    Returns whether the move was cut short (by a cliff or the map's edge).
    """
    ax = pos[i, 0]
    ay = pos[i, 1]
    bx = clamp(ax + dx, x0, xmax)
    by = clamp(ay + dy, y0, ymax)
    qx, qy, blocked = _swept(cliff, cell, x0, y0, start[i, 0], start[i, 1], ax, ay, bx, by)
    pos[i, 0] = qx
    pos[i, 1] = qy
    return blocked or bx != ax + dx or by != ay + dy


@njit(cache=True)
def _gap_along(pos, i, j, ex, ey):
    return (pos[j, 0] - pos[i, 0]) * ex + (pos[j, 1] - pos[i, 1]) * ey


@njit(cache=True, inline="always")  # a call per agent (pair) would pay for its array arguments
def _push_apart(pos, start, i, j, dx, dy, d2, target, cliff, cell, x0, y0, xmax, ymax):
    """Push agents i and j (``dx, dy`` from i to j, ``d2`` its square) apart to ``target`` m, half
    each, the rest to one when a cliff or the map's edge cuts the other short; whether either moved."""
    ix = pos[i, 0]
    iy = pos[i, 1]
    jx = pos[j, 0]
    jy = pos[j, 1]
    if d2 > 1e-18:
        d = math.sqrt(d2)
        f = 0.5 * (target - d) / d
        ux = f * dx
        uy = f * dy
        ex = dx / d
        ey = dy / d
    else:
        # Coincident agents split along x, the lower index to the west.
        ux = 0.5 * target
        uy = 0.0
        ex = 1.0
        ey = 0.0
    if _move_swept(pos, start, i, -ux, -uy, cliff, cell, x0, y0, xmax, ymax):
        # i was cut short: j takes the rest.
        rest = target - _gap_along(pos, i, j, ex, ey)
        if rest > 0.0:
            _move_swept(pos, start, j, rest * ex, rest * ey, cliff, cell, x0, y0, xmax, ymax)
    elif _move_swept(pos, start, j, ux, uy, cliff, cell, x0, y0, xmax, ymax):
        # j was cut short: i takes the rest.
        rest = target - _gap_along(pos, i, j, ex, ey)
        if rest > 0.0:
            _move_swept(pos, start, i, -rest * ex, -rest * ey, cliff, cell, x0, y0, xmax, ymax)
    return pos[i, 0] != ix or pos[i, 1] != iy or pos[j, 0] != jx or pos[j, 1] != jy


@njit(cache=True)
def separate(pos, start, live, min_sep, max_passes, w):
    """Gauss-Seidel passes pushing apart pairs of live agents closer than ``min_sep`` (see
    :func:`_separate`), on the cliffs and the map of the :class:`KernelWorld` ``w``."""
    return _separate(pos, start, live, min_sep, max_passes, w.cliff, w.cell, w.x0, w.y0, w.xmax, w.ymax)


@njit(cache=True)
def _separate(pos, start, live, min_sep, max_passes, cliff, cell, x0, y0, xmax, ymax):
    """Gauss-Seidel passes pushing apart pairs of live agents closer than ``min_sep``, until none is.

    In each pass every listed pair that is too close (visited in list order) is moved apart
    along the line between them, half the overlap each. Every move is swept against the cliffs
    from where the agent began the step (its row of ``start``), so that the straight line from
    there stays clear of cliff cells. When a cliff or the map's edge cuts one agent's half
    short, the other takes the rest, so an agent pressed against a cliff does not keep its
    neighbour too close. The pairs come from :func:`close_pairs` out to ``min_sep`` plus a
    skin; a pair left out was at least that far apart, so it cannot be too close before one of
    its agents has moved half the skin, and the list is made again when any agent has. Returns the passes made, or ``max_passes`` if some
    pair may still be too close (when the passes ran out, or a pass moved nobody).
    """
    n = live.shape[0]
    if n < 2:
        return 0
    skin = _SKIN * min_sep
    # Pairs within 0.01 % of the distance count as apart, and pushes aim 0.01 % beyond it, so
    # that rounding does not keep a resolved pair in play pass after pass.
    r2 = (min_sep * (1.0 - 1e-4)) ** 2
    target = min_sep * (1.0 + 1e-4)
    drift2 = (0.5 * skin) ** 2
    listed = np.zeros(pos.shape[0], dtype=np.bool_)
    movers = np.empty(0, dtype=np.int64)
    listed_at = np.empty((0, 2))
    pair_i = np.empty(0, dtype=np.int64)
    pair_j = np.empty(0, dtype=np.int64)
    stale = True
    passes = 0
    while passes < max_passes:
        if stale:
            pair_i, pair_j = close_pairs(pos, live, min_sep + skin, _MAX_CELLS)
            movers, listed_at = _movers(pos, pair_i, pair_j, listed)
        passes += 1
        pushed = False
        moved = False
        for q in range(pair_i.shape[0]):
            i = pair_i[q]
            j = pair_j[q]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            d2 = dx * dx + dy * dy
            if d2 >= r2:
                continue
            pushed = True
            if _push_apart(pos, start, i, j, dx, dy, d2, target, cliff, cell, x0, y0, xmax, ymax):
                moved = True
        if not pushed:
            break
        if not moved:
            # Every pair still too close is pinned: another pass would do the same.
            passes = max_passes
            break
        stale = False
        for k in range(movers.shape[0]):
            dx = pos[movers[k], 0] - listed_at[k, 0]
            dy = pos[movers[k], 1] - listed_at[k, 1]
            if dx * dx + dy * dy > drift2:
                stale = True
                break
    return passes


@njit(cache=True)
def _movers(pos, pair_i, pair_j, listed):
    """The agents of the pairs, each once, and where they stand: the passes move no other agent,
    so the list goes stale only when one of these has drifted. ``listed`` (all False) is scratch."""
    movers = np.empty(2 * pair_i.shape[0], dtype=np.int64)
    m = 0
    for q in range(pair_i.shape[0]):
        for i in (pair_i[q], pair_j[q]):
            if not listed[i]:
                listed[i] = True
                movers[m] = i
                m += 1
    at = np.empty((m, 2))
    for k in range(m):
        i = movers[k]
        listed[i] = False
        at[k, 0] = pos[i, 0]
        at[k, 1] = pos[i, 1]
    return movers[:m], at


@njit(cache=True)
def hold_back(pos, start, live, min_sep):
    """Agents of ``live`` that the separation left closer than ``min_sep`` stay where they began
    the step (their row of ``start``), until no pair is too close; returns how many stayed.

    The passes can leave a pair too close only where cliffs pin both agents, as at a point where
    two cliff cells meet. Starting positions were apart, so each round either sends one more
    agent back or finds no pair too close: it ends after at most as many rounds as agents, and
    an agent sent back never moved into a cliff.

    Each round visits the pairs closer than the distance that :func:`close_pairs` lists, in its
    order. After the first, a pair can be too close with one agent still out only if the last
    round sent one of the two back (any other pair in the list was there in the last round, as
    near, and sent an agent back then, or had both back already: a pair that does nothing), so
    when that round sent few back the round lists only their pairs (:func:`_pairs_of`), in the
    same order.
    """
    n = live.shape[0]
    back = np.zeros(pos.shape[0], dtype=np.bool_)
    sent = np.empty(n, dtype=np.int64)  # the agents the last round sent back, the first n_sent
    place = np.empty(pos.shape[0], dtype=np.int64)  # each live agent's place in live
    for k in range(n):
        place[live[k]] = k
    stayed = 0
    reach = min_sep * (1.0 - 1e-4)
    n_sent = -1  # the first round lists every pair
    for _ in range(n):
        if 0 <= n_sent <= _FEW_BACK:
            pair_i, pair_j = _pairs_of(pos, live, place, sent[:n_sent], back, reach)
        else:
            pair_i, pair_j = close_pairs(pos, live, reach, _MAX_CELLS)
        n_sent = 0
        for q in range(pair_i.shape[0]):
            dx = pos[pair_j[q], 0] - pos[pair_i[q], 0]
            dy = pos[pair_j[q], 1] - pos[pair_i[q], 1]
            if dx * dx + dy * dy >= reach * reach:
                continue  # apart since an agent of an earlier pair went back
            for i in (pair_j[q], pair_i[q]):
                if not back[i]:
                    back[i] = True
                    stayed += 1
                    pos[i, 0] = start[i, 0]
                    pos[i, 1] = start[i, 1]
                    sent[n_sent] = i
                    n_sent += 1
                    break
        if n_sent == 0:
            break
    return stayed


@njit(cache=True)
def _pairs_of(pos, live, place, sent, back, reach):
    """The pairs of :func:`close_pairs` (``pos``, ``live``, ``reach``) that hold an agent of
    ``sent``, in its order: by the place in ``live`` of the pair's lower agent, then by the cell
    of the other on the grid it would lay, then by that one's place. ``back`` is True for every
    agent of ``sent``."""
    n = live.shape[0]
    x0, y0, cell, nx, ny = _grid_shape(pos, live, reach, _MAX_CELLS)
    inv = 1.0 / cell
    r2 = reach * reach
    found_i = np.empty(4 * sent.shape[0] + 4, dtype=np.int64)
    found_j = np.empty(found_i.shape[0], dtype=np.int64)
    m = 0
    for a in sent:
        for k in range(n):
            b = live[k]
            if b == a or (b < a and back[b] and _in(sent, b)):
                continue  # itself, or a pair found from the other agent sent back
            i = min(a, b)
            j = max(a, b)
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            if dx * dx + dy * dy >= r2:
                continue
            if m == found_i.shape[0]:
                found_i, found_j = _grown(found_i, found_j, m)
            found_i[m] = i
            found_j[m] = j
            m += 1
    keys = np.empty(m, dtype=np.int64)
    for q in range(m):
        j = found_j[q]
        cx = min(int((pos[j, 0] - x0) * inv), nx - 1)
        cy = min(int((pos[j, 1] - y0) * inv), ny - 1)
        keys[q] = (place[found_i[q]] * (nx * ny) + cy * nx + cx) * n + place[j]
    order = np.argsort(keys)
    out_i = np.empty(m, dtype=np.int64)
    out_j = np.empty(m, dtype=np.int64)
    for q in range(m):
        out_i[q] = found_i[order[q]]
        out_j[q] = found_j[order[q]]
    return out_i, out_j


@njit(cache=True, inline="always")
def _in(arr, v):
    for x in arr:
        if x == v:
            return True
    return False


@njit(cache=True)
def march_step(
    pos, z, health, live, act, fitness, p, w,
    out_progress, out_climb, out_damage, out_length, out_in_view, out_status,
):  # fmt: skip
    """Advance the live agents ``live`` by one step of ``p.dt`` seconds, in place.

    ``p`` is the :class:`~antmarch.envs.mountain_march.params.KernelParams` and ``w`` the
    :class:`~antmarch.envs.mountain_march.world.KernelWorld`.

    Walking: an agent asks for a velocity as a fraction of its own top speed. Its speed is
    Tobler's hiking function of the slope along its heading, times its fitness. Every move of a
    step is swept against the cliff mask along the straight line from where the agent began the
    step: a move is cut short (by bisection on the exact cell walk of ``segment_hits_mask``) at
    the last point whose line from the start touches no cliff cell. So no step ends on, or passes
    through, a cliff cell, however long the step, and the straight line from the old position to
    the new one is clear. An agent that would enter a cliff stops at its edge and slides along it
    with what is left of its step, axis by axis. Separation then pushes apart agents closer than
    the minimum distance, pass after pass until no pair is too close; when a cliff (or the map's
    edge) stops one agent of a pair, the other takes the whole push. Where cliffs pin both (as
    where two cliff cells meet at a corner), the passes give up after ``sep_iters``, and the agents
    still too close stay where they began the step (:func:`hold_back`). The pairs that may come too
    close are listed once from a uniform grid, out to the minimum distance plus a skin, and the
    passes visit only them; the list is made again only when some agent has moved more than half
    the skin since, so it always holds every pair that can be too close.

    ``act[k]`` is the desired velocity of agent ``live[k]`` as a fraction of its top speed (the
    norm is capped at 1). Per live agent it writes: metres of straight-line distance to the goal
    gained, metres climbed, health lost, 3D path length, whether a sniper saw it, and its
    status (0 marching, 1 arrived, 2 casualty).
    """
    # Where each agent began the step, by agent id: every move of the step is swept from there.
    start = pos.copy()
    _walk(pos, live, act, fitness, p, w)
    cliff, cell, x0, y0, xmax, ymax = w.cliff, w.cell, w.x0, w.y0, w.xmax, w.ymax
    if _separate(pos, start, live, p.min_sep, p.sep_iters, cliff, cell, x0, y0, xmax, ymax) >= p.sep_iters:
        hold_back(pos, start, live, p.min_sep)
    _score(
        pos, z, health, live, start, p, w,
        out_progress, out_climb, out_damage, out_length, out_in_view, out_status,
    )  # fmt: skip


@njit(cache=True, inline="always")  # a call per agent (pair) would pay for its array arguments
def _walk(pos, live, act, fitness, p, w):
    """Each live agent walks its action for one step, swept against the cliffs (see :func:`march_step`)."""
    n = live.shape[0]
    cliff, cell, x0, y0, xmax, ymax = w.cliff, w.cell, w.x0, w.y0, w.xmax, w.ymax
    nr, nc = w.heights.shape  # every raster's grid
    for k in range(n):
        i = live[k]
        px = pos[i, 0]
        py = pos[i, 1]
        ax = act[k, 0]
        ay = act[k, 1]
        m = math.sqrt(ax * ax + ay * ay)
        if m == 0.0:
            continue
        ux = ax / m
        uy = ay / m
        m = min(m, 1.0)
        r, c, tx, ty = node_weights(nr, nc, cell, x0, y0, px, py)
        slope = bilinear_at(w.grad_x, r, c, tx, ty) * ux + bilinear_at(w.grad_y, r, c, tx, ty) * uy
        step = tobler_speed(slope, p.peak_kmh, p.decay) * fitness[i] * m * p.dt
        bx = clamp(px + ux * step, x0, xmax)
        by = clamp(py + uy * step, y0, ymax)
        qx, qy, blocked = _swept(cliff, cell, x0, y0, px, py, px, py, bx, by)
        if blocked:
            # Slide along the cliff with the rest of the step, one axis at a time.
            qx, qy, _ = _swept(cliff, cell, x0, y0, px, py, qx, qy, bx, qy)
            qx, qy, _ = _swept(cliff, cell, x0, y0, px, py, qx, qy, qx, by)
        pos[i, 0] = qx
        pos[i, 1] = qy


@njit(cache=True, inline="always")  # a call per agent (pair) would pay for its array arguments
def _score(
    pos, z, health, live, start, p, w,
    out_progress, out_climb, out_damage, out_length, out_in_view, out_status,
):  # fmt: skip
    """After the moves: each live agent's height, climb, path, progress, sniper damage and status."""
    n = live.shape[0]
    cell, x0, y0 = w.cell, w.x0, w.y0
    nr, nc = w.heights.shape  # every raster's grid
    for k in range(n):
        i = live[k]
        px = pos[i, 0]
        py = pos[i, 1]
        r, c, tx, ty = node_weights(nr, nc, cell, x0, y0, px, py)
        nz = bilinear_at(w.heights, r, c, tx, ty)
        dz = nz - z[i]
        dx = px - start[i, 0]
        dy = py - start[i, 1]
        out_climb[k] = max(dz, 0.0)
        out_length[k] = math.sqrt(dx * dx + dy * dy + dz * dz)
        d_new = math.sqrt((px - p.goal_x) ** 2 + (py - p.goal_y) ** 2)
        out_progress[k] = math.sqrt((start[i, 0] - p.goal_x) ** 2 + (start[i, 1] - p.goal_y) ** 2) - d_new
        z[i] = nz
        rate = max(bilinear_at(w.damage_rate, r, c, tx, ty), 0.0)
        out_in_view[k] = rate > 0.0
        loss = min(rate * p.dt, health[i])
        health[i] -= loss
        out_damage[k] = loss
        if health[i] <= 1e-12:
            health[i] = 0.0
            out_status[k] = 2
        elif d_new <= p.goal_radius:
            out_status[k] = 1
        else:
            out_status[k] = 0
