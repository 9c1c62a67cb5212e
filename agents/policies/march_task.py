"""The mountain march's task (:mod:`antmarch.agents.policies.tasks`): reach the goal past the
snipers, off the cliffs, at the column's pace. The march's registry entry names it
(``antmarch.envs.mountain_march.spec``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from antmarch.agents.policies.march_routes import plan_march
from antmarch.agents.policies.tasks import Plan
from antmarch.planners.aco3d import warm_up_kernels
from antmarch.planners.plane_lattice import MarchModel
from antmarch.planners.terrain import segment_hits_mask

if TYPE_CHECKING:
    from antmarch.agents.policies.leaders import RoutePlanner
    from antmarch.agents.policies.steering import PurePursuit
    from antmarch.envs.mountain_march.view import MarchView

__all__ = ["MARCH_PACE", "MarchTask"]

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
    def plan(self, planner: RoutePlanner, agent: str, position: np.ndarray) -> Plan:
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

    def march_model(self, planner: RoutePlanner) -> MarchModel:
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

    def planning_threats(self, planner: RoutePlanner) -> tuple:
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

    def replan_reason(self, planner: RoutePlanner, agent: str, route: PurePursuit) -> str | None:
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

    def column_pace(self, planner: RoutePlanner, rows: np.ndarray) -> np.ndarray:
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
