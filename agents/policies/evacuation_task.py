"""The evacuation's task (:mod:`antmarch.agents.policies.tasks`): reach the nearest exit that fire
does not block, around the fire. The evacuation's registry entry names it
(``antmarch.envs.evacuation.spec``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from shapely.geometry import Polygon

from antmarch.agents.policies.routes import exit_open, length_into, plan_evacuation, route_blocked
from antmarch.agents.policies.tasks import Plan
from antmarch.planners import PlanError

if TYPE_CHECKING:
    from antmarch.agents.policies.leaders import RoutePlanner
    from antmarch.agents.policies.steering import PurePursuit
    from antmarch.envs.evacuation.view import EvacuationView

__all__ = ["EvacuationTask"]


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
        if not planner.check_due(agent, v.dt):
            return None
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
