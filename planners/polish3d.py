"""Band polish: our local refinement of a 3D colony's route (not in the seed).

The colony's best route visits one state per plane. The polish solves the plane lattice
exactly, but only over the states within ``width`` lateral positions of that route in each
plane (all levels): a backward sweep like the DP of :mod:`antmarch.planners.dp3d`, on a
band ``2 * width + 1`` positions wide. The route it returns is never worse than the
colony's (the colony's route lies in the band), and it is a local optimum of every change
that stays within the band. ``width = 0`` leaves the route as it is. Its cost is
O(planes x band x moves): a fraction of the colony's.
"""

from __future__ import annotations

import numpy as np

from antmarch.planners.jit import njit

__all__ = ["band_polish"]


@njit(cache=True)
def band_polish(succ, cost, states, n_levels, width):
    """The cheapest route through the band of ``width`` lateral positions around ``states``.

    ``succ``/``cost`` are the lattice's (P-1, N, M) arrays, ``states`` a feasible route
    (P,). Returns (states, cost); the cost is summed forward along the returned route.
    """
    n_p, n_s, n_m = succ.shape
    n_lat = n_s // n_levels
    inside = np.zeros((n_p + 1, n_s), dtype=np.bool_)
    for p in range(n_p + 1):
        lat = states[p] // n_levels
        for q in range(max(0, lat - width), min(n_lat, lat + width + 1)):
            for h in range(n_levels):
                inside[p, q * n_levels + h] = True
    value = np.full(n_s, np.inf)
    value[states[n_p]] = 0.0
    nxt_value = np.full(n_s, np.inf)
    choice = np.full((n_p, n_s), -1, dtype=np.int64)
    for p in range(n_p - 1, -1, -1):
        for s in range(n_s):
            nxt_value[s] = np.inf
            if not inside[p, s]:
                continue
            for m in range(n_m):
                n = succ[p, s, m]
                if n >= 0 and inside[p + 1, n]:
                    v = cost[p, s, m] + value[n]
                    if v < nxt_value[s]:
                        nxt_value[s] = v
                        choice[p, s] = m
        value, nxt_value = nxt_value, value
    out = np.empty(n_p + 1, dtype=np.int64)
    out[0] = states[0]
    acc = 0.0
    for p in range(n_p):
        m = choice[p, out[p]]
        acc += cost[p, out[p], m]
        out[p + 1] = succ[p, out[p], m]
    return out, acc
