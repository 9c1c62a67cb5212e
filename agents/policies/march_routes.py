"""The planning problem of a marching leader: a terrain with its snipers.

:func:`plan_march` plans over the ``march`` lattice of a terrain and its threats, each method
name its own 3D planner; each says how.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from antmarch.agents.policies.routes import METHODS
from antmarch.planners import PlanError
from antmarch.planners.aco3d import ACO3D, ACO3DParams
from antmarch.planners.dp3d import solve_dp
from antmarch.planners.errors import InputError
from antmarch.planners.ksp import dijkstra_sparse
from antmarch.planners.plane_lattice import MarchModel, PlaneLattice, march_lattice, march_path_cost

__all__ = ["DIJKSTRA_COARSENING", "MARCH_PARAMS", "coarse_dijkstra", "lattice_dijkstra", "plan_march"]

# The march colony: ACO3D's weights with a stronger pull to cheap steps (w1) and a milder local
# decay (eq. 4), then the band polish of the best route (planners/polish3d.py, ours), all chosen
# on generated maps 1-5. 10 ants x 60 iterations with the polish end closer to the DP optimum
# than the seed's 20 x 120 without it, in half the time; examples/bench_plan3d.py measures each
# of these choices on held-out maps.
MARCH_PARAMS = ACO3DParams(w_distance=16.0, local_decay=0.2, n_ants=10, n_iterations=60, polish_width=2)
DIJKSTRA_COARSENING = 4  # lattice coarsening of the mountain ``dijkstra`` planner


def plan_march(
    terrain,
    start: np.ndarray,
    goal: np.ndarray,
    threats,
    *,
    method: str = "aco_improved",
    rng: np.random.Generator | None = None,
    model: MarchModel | None = None,
    params: ACO3DParams | None = None,
    with_optimum: bool = False,
) -> tuple[np.ndarray, float, float | None]:
    """(path (P, 3) world metres, its march cost, the DP optimum's cost or None).

    Each method name is its own planner, over the ``march`` lattice of the terrain and threats:

    * ``aco_improved``: Yan's 3D colony (ACO3D with its default weights: the eq. 6 heuristic in
      the visual area) from the uniform starting pheromone, which plans better than the
      coarse-to-fine start (examples/bench_plan3d.py);
    * ``aco_plus``: the same colony with ``MARCH_PARAMS``: our weights for marches, 10 ants x 60
      iterations, and the band polish of its best route (ours);
    * ``aco_basic``: the textbook's chapter-24 colony (``ACO3DParams.textbook()``, q = S*M*D);
    * ``dijkstra``: Dijkstra (binary heap) over the lattice ``DIJKSTRA_COARSENING`` times coarser
      in both directions, as the 2D Dijkstra runs over the coarse MAKLINK graph; its cost is
      that of the route it returns (``march_path_cost``);
    * ``optimal``: the exact DP optimum of the lattice (an oracle).
    """
    if method not in METHODS:
        raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    model = MarchModel() if model is None else model
    if method == "dijkstra":
        path = coarse_dijkstra(terrain, start, goal, tuple(threats), model)
        cost = march_path_cost(terrain, path, tuple(threats), model)  # walked on the ground, leg by leg
        opt = (
            float(solve_dp(march_lattice(terrain, start, goal, tuple(threats), model)).cost)
            if with_optimum
            else None
        )
        return path, cost, opt
    lattice = march_lattice(terrain, start, goal, tuple(threats), model)
    if method == "optimal":
        dp = solve_dp(lattice)
        path = lattice.path_points(dp.states)
        return path, float(dp.cost), float(dp.cost) if with_optimum else None
    if rng is None:
        raise InputError("rng: ACO methods need a seeded numpy Generator")
    if method in ("aco_improved", "aco_plus"):
        default = ACO3DParams() if method == "aco_improved" else MARCH_PARAMS
        res = ACO3D(lattice, default if params is None else params).plan(rng, with_optimum=with_optimum)
    else:
        res = ACO3D(lattice, ACO3DParams.textbook() if params is None else params).plan(
            rng, with_optimum=with_optimum
        )
    return res.path, float(res.cost), res.optimal_cost


def lattice_dijkstra(lattice: PlaneLattice) -> np.ndarray:
    """Dijkstra from the start to the goal over the lattice's edges: the states, one per plane."""
    n_s = lattice.n_states
    p, st, m = np.nonzero(lattice.succ >= 0)
    src = p * n_s + st
    dst = (p + 1) * n_s + lattice.succ[p, st, m]
    order = np.argsort(src, kind="stable")
    src, dst, w = src[order], dst[order], lattice.cost[p, st, m][order]
    n_nodes = lattice.n_planes * n_s
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.add.at(indptr, src + 1, 1)
    csr = (np.cumsum(indptr), dst.astype(np.int64), w.astype(np.float64))
    goal = (lattice.n_planes - 1) * n_s + int(lattice.goal)
    _, nodes = dijkstra_sparse(csr, int(lattice.start), goal)
    if not nodes:
        raise PlanError("goal: not reachable over the march lattice")
    return np.array(nodes, dtype=np.int64) % n_s


def _on_the_ground(terrain, path: np.ndarray) -> np.ndarray:
    """The route resampled every cell along each leg, at the ground's height (how it is walked)."""
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b[:2] - a[:2])) / terrain.cell_size)))
        s = (np.arange(1, n + 1) / n)[:, None]
        xy = a[None, :2] + s * (b[:2] - a[:2])[None]
        z = terrain.height_at(xy[:, 0], xy[:, 1])
        z[-1] = b[2]
        out.append(np.column_stack([xy, z]))
    return np.vstack(out)


def coarse_dijkstra(terrain, start, goal, threats, model: MarchModel) -> np.ndarray:
    """Dijkstra's route (P, 3) over the march lattice ``DIJKSTRA_COARSENING`` times coarser (finer if it must)."""
    base = model.plane_spacing or terrain.cell_size
    lat_base = model.lateral_spacing or terrain.cell_size
    for f in (DIJKSTRA_COARSENING, 2, 1):
        coarse_model = replace(model, plane_spacing=base * f, lateral_spacing=lat_base * f)
        try:
            lattice = march_lattice(terrain, start, goal, threats, coarse_model)
            return _on_the_ground(terrain, lattice.path_points(lattice_dijkstra(lattice)))
        except (ValueError, PlanError):
            if f == 1:
                raise
    raise AssertionError("unreachable")
