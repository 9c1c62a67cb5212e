"""What the scripted policies do differently in each env: the one place that tells the envs apart.

A policy reads the env only through its view (``env.unwrapped.view()``, see
:mod:`antmarch.envs.common.view`). Most of what it does is the same in every env: it steers
along a route, follows the agent ahead, turns a speed into an action through the view's
``top_speed`` (:func:`~antmarch.agents.policies.base.to_actions`). What is not the same (what
a leader plans on and when it replans, the speed a walker asks for, where "straight at the
goal" points) is a *task*, chosen once per reset by :func:`task_of` from the type of the view:

- :class:`EvacuationTask`: reach the nearest exit that fire does not block, around the fire;
- :class:`MarchTask`: reach the goal past the snipers, off the cliffs, at the column's pace.

A policy for a new env needs a view for it and a task here, and nothing else.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from shapely.geometry import Polygon

from antmarch.agents.policies.routes import exit_open, length_into, plan_evacuation, plan_march, route_blocked
from antmarch.envs.evacuation.view import EvacuationView
from antmarch.envs.mountain_march.view import MarchView
from antmarch.planners import PlanError
from antmarch.planners.aco3d import warm_up_kernels
from antmarch.planners.errors import InputError
from antmarch.planners.plane_lattice import MarchModel
from antmarch.planners.terrain import segment_hits_mask

if TYPE_CHECKING:
    from antmarch.agents.policies.leaders import RoutePlanner
    from antmarch.agents.policies.steering import PurePursuit

__all__ = ["MARCH_PACE", "EvacuationTask", "MarchTask", "Plan", "task_of"]

# On a march, the share of its top speed an agent walks at: a column led at 90% of its slowest
# soldier's speed keeps an 11% margin to close gaps, and still arrives within the env's default
# 3000 steps of 10 s on the paper terrain.
MARCH_PACE = 0.9


@dataclass(frozen=True)
class Plan:
    """A leader's planned route, as its task made it."""

    path: np.ndarray  # (n, 2) m, the waypoints it steers along
    drawn: np.ndarray  # (n, 2 or 3) m, the path handed to the env for rendering
    length: float  # the planner's length or cost of the route
    optimal: float | None  # the exact optimum of the same problem, if measured
    cpu_s: float  # CPU seconds of the planning call
    lookahead: float  # m of pure-pursuit lookahead along it
    extra: dict[str, Any]  # task-specific items of the plan record


class EvacuationTask:
    """The evacuation: plan to the nearest open exit around the fire, replan when fire nears."""

    counters: tuple[str, ...] = ()  # per-step counts the metrics keep (none here)

    def __init__(self, view: EvacuationView) -> None:
        self.view = view
        self.desired_speed = view.desired_speed  # m/s
        self.pace = self.desired_speed / view.max_speed  # the action fraction that walks it
        self.distance_field = view.distance_field_direction

    # --- leaders
    def plan(self, planner: RoutePlanner, agent: str, position: np.ndarray) -> Plan:
        """Plan with the widest fire margin that leaves a way out (see RoutePlanner)."""
        v = self.view
        fires = v.fire_rings()
        clearance = v.radius + planner.margin
        base, full = self.fire_margins(planner, agent)
        with planner.clock:
            route, fire_margin = self._widest(planner, fires, position, clearance, (full, base, 0.0))
        cpu = planner.clock.last
        optimal = None
        if planner.measure_gap:
            optimal = plan_evacuation(
                v.scene, fires, position, clearance=clearance, method="optimal",
                fire_margin=fire_margin, exit_margin=v.exit_margin,
            ).length  # fmt: skip
        extra = {"exit": route.exit_name, "fire_margin": fire_margin}
        return Plan(route.path, route.path, route.length, optimal, cpu, planner.lookahead, extra)

    def _widest(self, planner: RoutePlanner, fires, position, clearance, margins) -> tuple:
        """The route with the widest of ``margins`` around the fire that leaves a way out."""
        v = self.view
        tried = []
        for margin in margins:
            if margin in tried:
                continue
            tried.append(margin)
            try:
                route = plan_evacuation(
                    v.scene, fires, position, clearance=clearance, method=planner.method, rng=planner.rng,
                    fire_margin=margin, exit_margin=v.exit_margin,
                )  # fmt: skip
            except PlanError:
                if margin == margins[-1]:
                    raise
                continue
            return route, margin
        raise PlanError(f"fire_margin: no way out with any of {tried} m around the fire")

    def fire_margins(self, planner: RoutePlanner, agent: str) -> tuple[float, float]:
        """(base, full) metres kept from the fire: ``fire_margin``, and that plus the spread in the
        lead time (see RoutePlanner)."""
        v = self.view
        base = planner.fire_margin
        if base is None:
            base = v.fire_near_range
        if not v.fire_spreads:
            return base, base
        lead = planner.fire_lead_time
        if lead is None:
            lead = planner.check_interval
            if planner.leads_column:
                r = v.index[agent]
                column = (v.group == v.group[r]) & (v.rank > v.rank[r]) & v.active
                lead += float(v.spacing[column].sum()) / self.desired_speed
        return base, base + v.fire_spread_rate * lead

    def replan_reason(self, planner: RoutePlanner, agent: str, route: PurePursuit) -> str | None:
        """Why to replan ("fire on route", "fire at exit") once a spreading fire reaches the route or its exit,
        checked every ``check_interval`` s; else None."""
        v = self.view
        if not v.fire_spreads:
            return None
        planner._since_check[agent] += v.dt
        if planner._since_check[agent] < planner.check_interval:
            return None
        planner._since_check[agent] = 0.0
        fires = v.fire_rings()
        last = planner.plans_of(agent)[-1]
        if route_blocked(
            route.remaining(), fires, v.radius + planner.margin + 0.5 * last.get("fire_margin", 0.0)
        ):
            return "fire on route"
        for ex in v.scene.exits:
            if ex.name == last.get("exit") and not exit_open(ex.polygon, fires, v.exit_margin):
                return "fire at exit"
        return None

    def clear_walk(self) -> Callable[[np.ndarray, np.ndarray], bool] | None:
        """None: walls stop a walker where they stop it; the route already keeps clear of them."""
        return None

    def column_pace(self, planner: RoutePlanner, rows: np.ndarray) -> np.ndarray:
        """(n,) action fraction each driven agent walks at: the desired speed's."""
        return np.full(len(rows), self.pace)

    # --- baselines
    def greedy_targets(self, pos: np.ndarray) -> np.ndarray:
        """(n, 2) the centroid of each agent's nearest open exit (of any exit when none is open)."""
        v = self.view
        fires = v.fire_rings()
        exits = [e.polygon for e in v.scene.exits if exit_open(e.polygon, fires, v.exit_margin)]
        if not exits:
            exits = [e.polygon for e in v.scene.exits]
        centres = np.array([[Polygon(p).centroid.x, Polygon(p).centroid.y] for p in exits])
        d = np.hypot(pos[:, None, 0] - centres[None, :, 0], pos[:, None, 1] - centres[None, :, 1])
        return centres[np.argmin(d, axis=1)]

    # --- evaluation
    def count(self, positions: np.ndarray) -> tuple[int, ...]:
        """The per-step counts of ``counters`` for live agents at ``positions``."""
        return ()

    def optimal_length(self, position: np.ndarray, margin: float) -> float | None:
        """m of the shortest way from ``position`` into the nearest open exit, with the clearance
        of a leader of ``margin`` (an agent is out once inside the exit, so the walk is measured to
        there, not to its centre); None when no exit can be reached."""
        v = self.view
        fires = v.fire_rings()
        try:
            route = plan_evacuation(v.scene, fires, position, clearance=v.radius + margin, method="optimal")
        except ValueError:
            return None
        exits = {e.name: e.polygon for e in v.scene.exits}
        return length_into(route.path, exits[route.exit_name])

    def warm_up(self) -> None:
        """Compile (or load) the 2D planners' kernels on the scene, off every planning clock."""
        v = self.view
        rng = np.random.default_rng(0)
        start = np.asarray(v.positions[0], dtype=np.float64)
        for method in ("aco_improved", "aco_plus", "aco_basic", "dijkstra"):
            plan_evacuation(
                v.scene, [f.polygon for f in v.scene.fires], start, clearance=0.5, method=method, rng=rng
            )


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


# The single dispatch from an env's view to its task.
TASKS: dict[type, type] = {EvacuationView: EvacuationTask, MarchView: MarchTask}


def task_of(view: Any) -> EvacuationTask | MarchTask:
    """The task of the env whose view is ``view``; ValueError for a view no task knows."""
    task = TASKS.get(type(view))
    if task is None:
        known = ", ".join(t.__name__ for t in TASKS)
        raise InputError(f"env: no policy task for a {type(view).__name__}; the policies know {known}")
    return task(view)
