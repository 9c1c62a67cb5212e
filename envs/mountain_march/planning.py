"""The mountain march's planning: a marching leader's problem on a terrain with its snipers, and
the env's task (:mod:`antmarch.envs.common.planning`): reach the goal past the snipers, off the
cliffs, at the column's pace. The march's registry entry names the task
(``antmarch.envs.mountain_march.spec``).

:func:`plan_march` plans over the ``march`` lattice of a terrain and its threats, each method
name (:data:`~antmarch.envs.common.planning.METHODS`) its own 3D planner; each says how.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from antmarch.envs.common.planning import METHODS, Plan
from antmarch.planners import PlanError
from antmarch.planners.aco3d import ACO3D, ACO3DParams, warm_up_kernels
from antmarch.planners.dp3d import solve_dp
from antmarch.planners.errors import InputError
from antmarch.planners.ksp import dijkstra_sparse
from antmarch.planners.plane_lattice import MarchModel, PlaneLattice, march_lattice, march_path_cost
from antmarch.planners.terrain import segment_hits_mask

if TYPE_CHECKING:
    from antmarch.envs.mountain_march.view import MarchView

__all__ = [
    "DIJKSTRA_COARSENING",
    "MARCH_PACE",
    "MARCH_PARAMS",
    "MarchTask",
    "coarse_dijkstra",
    "lattice_dijkstra",
    "plan_march",
]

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


# On a march, the share of its top speed an agent walks at: a column led at 90% of its slowest
# soldier's speed keeps an 11% margin to close gaps, and still arrives within the env's default
# 3000 steps of 10 s on the paper terrain.
MARCH_PACE = 0.9


class MarchTask:
    """The march: plan over the terrain past the snipers, keep off cliffs, walk at the column's pace."""

    counters: tuple[str, ...] = ("cliff_agent_steps",)  # live agents on a cliff cell, summed over steps
    distance_field = None  # the march has no geodesic distance field

    def __init__(self, view: MarchView) -> None:
        self.view = view
        self.desired_speed = MARCH_PACE * view.max_speed  # m/s, so that followers can catch up
        self.pace = self.desired_speed / view.max_speed

    # --- leaders
    def plan(self, planner: Any, agent: str, position: np.ndarray) -> Plan:
        """Plan with ACO3D's march model (or ``planner.method``) over the terrain and snipers."""
        v = self.view
        model = self.march_model(planner)
        with planner.clock:
            path3, length, optimal = plan_march(
                v.terrain, position, v.goal, self.planning_threats(planner), method=planner.method,
                rng=planner.rng, model=model, with_optimum=planner.measure_gap,
            )  # fmt: skip
        cpu = planner.clock.last
        lookahead = planner.march_lookahead or 2.0 * v.step_length
        return Plan(path3[:, :2], path3, length, optimal, cpu, lookahead, {})

    def march_model(self, planner: Any) -> MarchModel:
        """The planner's march model, never more permissive on slopes than the env's cliff limit,
        with the height the env's snipers aim at."""
        v = self.view
        model = planner.march_model or MarchModel()
        limit = min(model.cliff_slope_deg, v.cliff_limit_deg)
        return replace(model, cliff_slope_deg=limit, target_height=v.target_height)

    @property
    def march_speed(self) -> float:
        """m/s an agent of fitness 1 walks on flat ground at the march pace (Tobler's rule)."""
        return self.pace * self.view.flat_speed

    def planning_threats(self, planner: Any) -> tuple:
        """The env's snipers, each with the exposure cost its damage deserves (see ``health_value``)."""
        v = self.view
        threats = v.threats
        if not threats:
            return threats
        value = planner.health_value
        if value is None:
            value = float(np.hypot(*(v.goal - v.start)))
        per_metre = v.sniper_damage_rate / self.march_speed
        return tuple(replace(t, hinder_strength=float(value * r)) for t, r in zip(threats, per_metre))

    def replan_reason(self, planner: Any, agent: str, route: Any) -> str | None:
        """None: the terrain and the snipers stay as planned on."""
        return None

    def clear_walk(self) -> Callable[[np.ndarray, np.ndarray], bool]:
        """``clear(a, b)``: the straight walk a -> b enters no cliff cell of the env."""
        t = self.view.terrain
        mask = self.view.cliff
        x0, y0 = t.origin
        cell = t.cell_size

        def clear(a: np.ndarray, b: np.ndarray) -> bool:
            return not segment_hits_mask(
                mask, cell, x0, y0, float(a[0]), float(a[1]), float(b[0]), float(b[1])
            )

        return clear

    def column_pace(self, planner: Any, rows: np.ndarray) -> np.ndarray:
        """(n,) action fraction each driven agent walks at: the march pace, and for a column's
        leader that times the fitness of its slowest live soldier over its own, so that its
        column can keep up with it."""
        v = self.view
        pace = np.full(len(rows), self.pace)
        if not planner.leads_column:
            return pace
        fit_all = v.fitness
        own = fit_all[rows]
        for n, r in enumerate(rows):
            members = (v.group == v.group[r]) & v.active
            members[r] = True
            pace[n] *= float(fit_all[members].min()) / float(own[n])
        return pace

    # --- baselines
    def greedy_targets(self, pos: np.ndarray) -> np.ndarray:
        """(n, 2) the goal, for every agent."""
        return np.broadcast_to(self.view.goal, pos.shape)

    # --- evaluation
    def count(self, positions: np.ndarray) -> tuple[int, ...]:
        """Live agents at ``positions`` standing on a cliff cell (the env should never let one)."""
        t = self.view.terrain
        return (
            int(np.count_nonzero(t.cliff_at(positions[:, 0], positions[:, 1], self.view.cliff_limit_deg))),
        )

    def optimal_length(self, position: np.ndarray, margin: float) -> float:
        """m of the straight line on the ground to the goal: the lower bound a march is measured
        against (``margin`` is not used)."""
        return float(np.hypot(*(self.view.goal - np.asarray(position)[:2])))

    def warm_up(self) -> None:
        """Compile (or load) ACO3D's kernels, off every planning clock."""
        warm_up_kernels()
