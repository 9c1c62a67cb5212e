"""The exact optimum over a plane lattice, by dynamic programming.

Every move goes from plane p to plane p+1, so the lattice is a DAG ordered by plane and
one backward sweep, ``V[p, s] = min_m cost[p, s, m] + V[p+1, succ[p, s, m]]``, gives the
exact minimum of the same additive cost the ant colony minimises.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit
from antmarch.planners.plane_lattice import PlaneLattice

__all__ = ["DPResult", "dp_kernel", "solve_dp"]


@dataclass(frozen=True)
class DPResult:
    """The optimal state sequence, its points and cost."""

    states: np.ndarray  # (P,) int64, one state per plane
    path: np.ndarray  # (P, 3) float64 points, in the model's output coordinates
    cost: float  # the optimal cost, in the model's units
    elapsed_s: float  # wall time of the sweep, seconds

    def to_dict(self) -> dict:
        """The CLI's ``optimal`` record."""
        return {"cost": self.cost, "path": self.path.tolist(), "elapsed_s": self.elapsed_s}


@njit(cache=True)
def dp_kernel(succ, cost, start, goal):
    """Backward sweep over the planes; returns (states, cost), cost inf when the goal is unreachable."""
    n_p, n_s, n_m = succ.shape
    value = np.full(n_s, np.inf)
    value[goal] = 0.0
    choice = np.full((n_p, n_s), -1, dtype=np.int64)
    nxt_value = np.empty(n_s)
    for p in range(n_p - 1, -1, -1):
        for s in range(n_s):
            best = np.inf
            arg = -1
            for m in range(n_m):
                n = succ[p, s, m]
                if n >= 0:
                    v = cost[p, s, m] + value[n]
                    if v < best:
                        best = v
                        arg = m
            nxt_value[s] = best
            choice[p, s] = arg
        value, nxt_value = nxt_value, value
    states = np.empty(n_p + 1, dtype=np.int64)
    states[0] = start
    total = value[start]
    if not np.isfinite(total):
        return states, total
    # Re-add the edge costs forward so the reported cost is the plain sum along the path.
    acc = 0.0
    for p in range(n_p):
        m = choice[p, states[p]]
        acc += cost[p, states[p], m]
        states[p + 1] = succ[p, states[p], m]
    return states, acc


def solve_dp(lattice: PlaneLattice) -> DPResult:
    """The exact optimum of ``lattice`` (raises ValueError when no path exists)."""
    t0 = time.perf_counter()
    states, total = dp_kernel(lattice.succ, lattice.cost, lattice.start, lattice.goal)
    elapsed = time.perf_counter() - t0
    if not math.isfinite(total):
        raise InputError("start, goal: no feasible path joins them under this move model")
    return DPResult(states=states, path=lattice.path_points(states), cost=float(total), elapsed_s=elapsed)
