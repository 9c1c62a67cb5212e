"""The numba kernels of the 2D colonies (``aco2d``): pure functions of arrays.

* ``_guides``, ``_direction_distances``: the direction rule (the point nearest O, the
  crossing of line ST with a link);
* ``_heuristic_table``: each point's heuristic after each point of the link before;
* ``_colony``: the iterations; one ant's walk (``_walk``: a corridor, then a point per link
  by the pseudo-random proportional rule ``_pick``, eq. 2 on each point taken) and eq. 3 on
  the best ant (``_deposit``).

Random numbers come in as an array drawn by the caller from its generator.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.jit import njit


@njit(cache=True)
def _crossing(pts, k, i, n, start, dx, dy, norm):
    """Where line ST (from ``start`` along (dx, dy), of length ``norm``) crosses the line of link
    ``i`` of corridor ``k`` (its first and last of ``n`` points): (True, ox, oy), or (False, 0, 0)
    when the two are parallel."""
    ax = pts[k, i, 0, 0]
    ay = pts[k, i, 0, 1]
    ex = pts[k, i, n - 1, 0] - ax
    ey = pts[k, i, n - 1, 1] - ay
    den = dx * ey - dy * ex
    if not abs(den) > 1e-12 * (norm * math.hypot(ex, ey) + 1e-300):
        return False, 0.0, 0.0
    u = ((ax - start[0]) * ey - (ay - start[1]) * ex) / den
    return True, start[0] + u * dx, start[1] + u * dy


@njit(cache=True)
def _guides(pts, npts, nlinks, start, goal, passable, trusted):
    n_corr, lmax = npts.shape
    guide = np.zeros((n_corr, lmax), dtype=np.int64)
    dx = goal[0] - start[0]
    dy = goal[1] - start[1]
    norm = math.hypot(dx, dy)
    for k in range(n_corr):
        prev = 0  # S is row 0 of the first leg
        for i in range(nlinks[k]):
            n = npts[k, i]
            crossing, ox, oy = _crossing(pts, k, i, n, start, dx, dy, norm)
            # the nearest point that is passable (ties: the lower index), else the nearest
            chosen = -1
            best = np.inf
            nearest = 0
            best_any = np.inf
            for j in range(n):
                qx = pts[k, i, j, 0]
                qy = pts[k, i, j, 1]
                if crossing:
                    rank = math.hypot(qx - ox, qy - oy)
                else:
                    rank = abs((qx - start[0]) * dy - (qy - start[1]) * dx)
                if rank < best_any:
                    best_any = rank
                    nearest = j
                if rank < best and (trusted[k, i] or passable[k, i, prev, j]):
                    best = rank
                    chosen = j
            if chosen < 0:
                chosen = nearest
            guide[k, i] = chosen
            prev = chosen
    return guide


@njit(cache=True)
def _direction_distances(pts, npts, nlinks, start, goal):
    n_corr, lmax, pmax = pts.shape[0], pts.shape[1], pts.shape[2]
    out = np.full((n_corr, lmax, pmax), np.inf)
    dx = goal[0] - start[0]
    dy = goal[1] - start[1]
    norm = math.hypot(dx, dy)
    for k in range(n_corr):
        for i in range(nlinks[k]):
            n = npts[k, i]
            crossing, ox, oy = _crossing(pts, k, i, n, start, dx, dy, norm)
            for j in range(n):
                qx = pts[k, i, j, 0]
                qy = pts[k, i, j, 1]
                if crossing:
                    out[k, i, j] = math.hypot(qx - ox, qy - oy)
                elif norm > 0:
                    out[k, i, j] = abs((qx - start[0]) * dy - (qy - start[1]) * dx) / norm
                else:
                    out[k, i, j] = math.hypot(qx - start[0], qy - start[1])
    return out


@njit(cache=True)
def _power(x, p, p_int):
    """x**p, by repeated squaring when p is a whole number (the common case, and much faster)."""
    if p_int < 0:
        return x**p
    out = 1.0
    base = x
    e = p_int
    while e > 0:
        if e & 1:
            out *= base
        base *= base
        e >>= 1
    return out


@njit(cache=True)
def _pick(weights, n, q, r, q0):
    """Pseudo-random proportional rule over weights[:n] (zero weight: not allowed)."""
    total = 0.0
    best = -1
    best_w = 0.0
    for j in range(n):
        w = weights[j]
        total += w
        if w > best_w:
            best_w = w
            best = j
    if best < 0:
        return -1
    if q < q0:
        return best
    target = r * total
    acc = 0.0
    for j in range(n):
        acc += weights[j]
        if weights[j] > 0.0 and acc >= target:
            return j
    return best


@njit(cache=True)
def _heuristic_table(pts, npts, nlinks, start, passable, trusted, eta_static, to_goal, beta, beta_int):
    """eta[k, i, a, j]: heuristic of point j on link i after point a of link i - 1 (a = 0: S).

    It does not change during a run, so it is computed once: zero where the leg is not
    passable, else the static term times (best length to go / length to go via j)^beta.
    """
    n_corr, lmax, pmax = eta_static.shape
    eta = np.zeros((n_corr, lmax, pmax, pmax))
    togo = np.empty(pmax)
    for k in range(n_corr):
        for i in range(nlinks[k]):
            n_prev = 1 if i == 0 else npts[k, i - 1]
            n = npts[k, i]
            for a in range(n_prev):
                if i == 0:
                    cx = start[0]
                    cy = start[1]
                else:
                    cx = pts[k, i - 1, a, 0]
                    cy = pts[k, i - 1, a, 1]
                togo_min = np.inf
                for j in range(n):
                    if trusted[k, i] or passable[k, i, a, j]:
                        d = math.sqrt((pts[k, i, j, 0] - cx) ** 2 + (pts[k, i, j, 1] - cy) ** 2)
                        togo[j] = d + to_goal[k, i, j]
                        togo_min = min(togo_min, togo[j])
                    else:
                        togo[j] = np.inf
                for j in range(n):
                    if togo[j] < np.inf:
                        w = eta_static[k, i, j]
                        if beta > 0.0:
                            # length still to go through each point, relative to the best of them
                            w *= _power(togo_min / togo[j], beta, beta_int)
                        eta[k, i, a, j] = w
    return eta


@njit(cache=True)
def _walk(
    pts, npts, nlinks, start, goal, passable, trusted, eta, tau, tau_corr, corr_eta, q0, rho_local, tau0, r, weights,
    choice,
):  # fmt: skip
    """One ant: a corridor, then a point on each link (eq. 2 on each); returns (corridor, length or inf)."""
    n_corr = pts.shape[0]
    for k in range(n_corr):
        weights[k] = tau_corr[k] * corr_eta[k]
    k = _pick(weights, n_corr, r[0], r[1], q0) if n_corr > 1 else 0
    tau_corr[k] = (1.0 - rho_local) * tau_corr[k] + rho_local * tau0  # eq. 2 on the corridor
    cx = start[0]
    cy = start[1]
    prev = 0
    length = 0.0
    nl = nlinks[k]
    for i in range(nl):
        n = npts[k, i]
        for j in range(n):
            weights[j] = tau[k, i, j] * eta[k, i, prev, j]
        j = _pick(weights, n, r[2 + 2 * i], r[3 + 2 * i], q0)
        if j < 0:
            return k, np.inf
        tau[k, i, j] = (1.0 - rho_local) * tau[k, i, j] + rho_local * tau0  # eq. 2
        choice[i] = j
        nx = pts[k, i, j, 0]
        ny = pts[k, i, j, 1]
        length += math.sqrt((nx - cx) ** 2 + (ny - cy) ** 2)
        cx = nx
        cy = ny
        prev = j
    if not (trusted[k, nl] or passable[k, nl, prev, 0]):
        return k, np.inf
    gx = goal[0] - cx
    gy = goal[1] - cy
    return k, length + math.sqrt(gx * gx + gy * gy)


@njit(cache=True)
def _deposit(tau, tau_corr, k, nl, choice, length, rho_global):
    """Eq. 3: the points of one ant's path (and its corridor) move toward 1 / L*."""
    deposit = 1.0 / length
    for i in range(nl):
        j = choice[i]
        tau[k, i, j] = (1.0 - rho_global) * tau[k, i, j] + rho_global * deposit
    tau_corr[k] = (1.0 - rho_global) * tau_corr[k] + rho_global * deposit


@njit(cache=True)
def _colony(
    pts, npts, nlinks, start, goal, passable, trusted, eta, tau, tau_corr, corr_eta, q0, rho_local, tau0, rho_global,
    best_so_far, rand,
):  # fmt: skip
    """All iterations; returns (best length so far per iteration, best corridor, its points)."""
    n_iter = rand.shape[0]
    n_ants = rand.shape[1]
    lmax = pts.shape[1]
    history = np.empty(n_iter)
    weights = np.empty(max(pts.shape[2], pts.shape[0]))
    ant_corr = np.empty(n_ants, dtype=np.int64)
    ant_choice = np.empty((n_ants, lmax), dtype=np.int64)
    ant_len = np.empty(n_ants)
    best_len = np.inf
    best_corr = -1
    best_choice = np.full(lmax, -1, dtype=np.int64)
    for it in range(n_iter):
        for a in range(n_ants):
            ant_corr[a], ant_len[a] = _walk(
                pts,
                npts,
                nlinks,
                start,
                goal,
                passable,
                trusted,
                eta,
                tau,
                tau_corr,
                corr_eta,
                q0,
                rho_local,
                tau0,
                rand[it, a],
                weights,
                ant_choice[a],
            )
        it_best = 0
        for a in range(1, n_ants):
            if ant_len[a] < ant_len[it_best]:
                it_best = a
        if ant_len[it_best] < best_len:
            best_len = ant_len[it_best]
            best_corr = ant_corr[it_best]
            for i in range(nlinks[best_corr]):
                best_choice[i] = ant_choice[it_best, i]
        history[it] = best_len
        # eq. 3: global update on the best ant (so far, or of the iteration)
        if best_so_far and best_corr >= 0:
            _deposit(tau, tau_corr, best_corr, nlinks[best_corr], best_choice, best_len, rho_global)
        elif not best_so_far and ant_len[it_best] < np.inf:
            k = ant_corr[it_best]
            _deposit(tau, tau_corr, k, nlinks[k], ant_choice[it_best], ant_len[it_best], rho_global)
    return history, best_corr, best_choice
