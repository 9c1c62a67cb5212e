"""The paper's leader: it plans the route once with an ant colony, then the column follows it.

"When we calculate the path of a leader agent, other agents would follow the leader. By this
way, it can improve the computational efficiency in the large-scale scene" (Yan 2017).

In evacuation an :class:`ACOLeader` plans with the improved 2D ACO on the scene, keeping a
clearance of the body radius plus ``margin`` from walls, around fire (kept at the range within
which it hurts, and for a spreading fire also at the spread while the column passes), to the
nearest exit that fire does not block. Every ``check_interval`` seconds it tests whether the
fire now reaches its remaining route, or its exit; then it replans from where it stands. It
also replans when it made no progress for ``stuck_time`` seconds (at least three env steps, so
a step of ``dt`` seconds is never itself a stall). In a mountain march it plans with ACO3D's
``march`` model over the terrain and the sniper zones, at most as steep as the env's own cliff
limit; it steers so that the straight walk to its aim point enters no cliff cell, and walks at
the pace of the slowest soldier of its column, so that the column keeps up. In both it steers
along the waypoints by pure pursuit, and hands its path to the env for rendering.

The other planning leaders are the same class with ``method="aco_plus"`` (our stronger
colony), ``"aco_basic"``, ``"dijkstra"`` or ``"optimal"`` (the exact optimum: an oracle); each
name runs its own planner in both envs (agents/policies/routes.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from antmarch.agents.policies.base import Policy, to_actions
from antmarch.agents.policies.routes import METHODS, exit_open, plan_evacuation, plan_march, route_blocked
from antmarch.agents.policies.steering import PurePursuit
from antmarch.planners import PlanError
from antmarch.planners.plane_lattice import MarchModel
from antmarch.planners.terrain import segment_hits_mask

__all__ = ["ACOLeader", "RoutePlanner"]


class RoutePlanner(Policy):
    """Plans one route per driven agent and steers along it (shared by leaders and independents).

    method: ``aco_improved`` (default), ``aco_plus``, ``aco_basic``, ``dijkstra`` or ``optimal``.
    margin: metres kept from walls on top of the body radius (the planning clearance).
    fire_margin: metres the fire zones are grown by as obstacles; None = the env's range within
        which a fire still hurts (1 m when the env says nothing).
    fire_lead_time: seconds of fire spread a route keeps clear of, on top of ``fire_margin``;
        None = the time the agent's column takes to pass a point (its followers' spacings at
        the desired speed) plus ``check_interval``, so the fire that grows onto the trail
        after the leader passed does not reach the followers still walking it. The route is
        checked every ``check_interval`` and replanned once the fire has eaten half of
        that margin.
    lookahead: metres of pure-pursuit lookahead (evacuation); march uses ``march_lookahead``.
    march_lookahead: metres of lookahead on a march; None = two env steps of the fastest walker.
    check_interval: seconds between checks of the route against the fire.
    stuck_time: seconds without progress along the route after which the agent replans (at
        least three env steps).
    measure_gap: also solve the exact optimum of each planning problem (off the planning clock).
    march_model: the march move and cost model (default ``MarchModel()``); its cliff limit and
        target height are taken from the env when the env's are stricter or differ.
    health_value: metres of walking that one agent's whole health is worth, on a march past
        snipers; None = the straight distance from the env's start to its goal (a life is
        worth a whole march). Each sniper is planned around with an exposure cost (its
        ``hinder_strength``) of ``health_value`` times the health it takes per metre walked in
        its view, so a route in view for long enough to kill costs more than any detour.
    """

    name = "planner"
    #: True: a planner leads a column and walks at the pace of its slowest member (march)
    leads_column = True

    def __init__(
        self,
        method: str = "aco_improved",
        *,
        margin: float = 0.25,
        fire_margin: float | None = None,
        fire_lead_time: float | None = None,
        lookahead: float = 2.0,
        march_lookahead: float | None = None,
        check_interval: float = 1.0,
        stuck_time: float = 5.0,
        measure_gap: bool = True,
        march_model: MarchModel | None = None,
        health_value: float | None = None,
    ) -> None:
        super().__init__()
        if method not in METHODS:
            raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
        for field, value in (
            ("margin", margin),
            ("fire_margin", 0.0 if fire_margin is None else fire_margin),
            ("fire_lead_time", 0.0 if fire_lead_time is None else fire_lead_time),
            ("lookahead", lookahead),
            ("check_interval", check_interval),
            ("stuck_time", stuck_time),
        ):
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise ValueError(f"{field}: must be a number >= 0, got {value!r}")
        if lookahead <= 0:
            raise ValueError(f"lookahead: must be > 0 m, got {lookahead!r}")
        if health_value is not None and not (
            isinstance(health_value, int | float) and np.isfinite(health_value) and health_value >= 0
        ):
            raise ValueError(f"health_value: must be a number >= 0 m or None, got {health_value!r}")
        if march_lookahead is not None and not (
            isinstance(march_lookahead, int | float) and np.isfinite(march_lookahead) and march_lookahead > 0
        ):
            raise ValueError(f"march_lookahead: must be a number > 0 m or None, got {march_lookahead!r}")
        self.method = method
        self.margin = float(margin)
        self.fire_margin = None if fire_margin is None else float(fire_margin)
        self.fire_lead_time = None if fire_lead_time is None else float(fire_lead_time)
        self.lookahead = float(lookahead)
        self.march_lookahead = march_lookahead
        self.check_interval = float(check_interval)
        self.stuck_time = float(stuck_time)
        self.measure_gap = bool(measure_gap)
        self.march_model = march_model
        self.health_value = health_value

    def reset(self, env: Any, seed: int | None = None) -> None:
        super().reset(env, seed)
        self.routes: dict[str, PurePursuit] = {}
        self.plans: list[dict] = []  # one record per planning call
        self._since_check: dict[str, float] = {}
        self._last_progress: dict[str, tuple[float, float]] = {}
        self._t = 0.0

    # ------------------------------------------------------------------ planning
    def _plan(self, agent: str, position: np.ndarray, reason: str) -> None:
        w = self.world
        if w.kind == "evacuation":
            fires = w.fire_polygons()
            clearance = w.radius + self.margin
            base, full = self._fire_margins(agent)
            with self.clock:
                route, fire_margin = self._plan_evacuation(fires, position, clearance, (full, base, 0.0))
            cpu = self.clock.last
            optimal = None
            if self.measure_gap:
                optimal = plan_evacuation(
                    w.u.scene, fires, position, clearance=clearance, method="optimal",
                    fire_margin=fire_margin, exit_margin=w.exit_margin,
                ).length  # fmt: skip
            path, length = route.path, route.length
            extra = {"exit": route.exit_name, "fire_margin": fire_margin}
            lookahead = self.lookahead
        else:
            model = self._march_model()
            with self.clock:
                path3, length, optimal = plan_march(
                    w.u.terrain, position, w.goal, self._planning_threats(), method=self.method, rng=self.rng,
                    model=model,
                    with_optimum=self.measure_gap,
                )  # fmt: skip
            cpu = self.clock.last
            path, extra = path3[:, :2], {}
            lookahead = self.march_lookahead or 2.0 * w.step_length
        self.routes[agent] = PurePursuit(path, lookahead)
        self.plans.append(
            {"agent": agent, "time_s": self._t, "reason": reason, "length": length, "optimal": optimal,
             "cpu_s": cpu, **extra}
        )  # fmt: skip
        self._since_check[agent] = 0.0
        self._last_progress[agent] = (0.0, self._t)
        w.set_planned_path(agent, path3 if w.kind == "march" else path)

    def _plan_evacuation(self, fires, position, clearance, margins) -> tuple:
        """The route with the widest of ``margins`` around the fire that leaves a way out."""
        w = self.world
        tried = []
        for margin in margins:
            if margin in tried:
                continue
            tried.append(margin)
            try:
                route = plan_evacuation(
                    w.u.scene, fires, position, clearance=clearance, method=self.method, rng=self.rng,
                    fire_margin=margin, exit_margin=w.exit_margin,
                )  # fmt: skip
            except PlanError:
                if margin == margins[-1]:
                    raise
                continue
            return route, margin
        raise PlanError(f"fire_margin: no way out with any of {tried} m around the fire")

    def _fire_margins(self, agent: str) -> tuple[float, float]:
        """(base, full) metres kept from the fire: ``fire_margin``, and that plus the spread in the
        lead time (see the class docstring)."""
        w = self.world
        base = self.fire_margin
        if base is None:
            base = w.fire_near_range if w.fire_near_range is not None else 1.0
        if not w.fire_spreads:
            return base, base
        lead = self.fire_lead_time
        if lead is None:
            lead = self.check_interval
            if self.leads_column:
                r = w.index[agent]
                column = (w.group == w.group[r]) & (w.rank > w.rank[r]) & w.active
                lead += float(w.spacing[column].sum()) / w.desired_speed
        return base, base + w.fire_spread_rate * lead

    def _march_model(self) -> MarchModel:
        """The march model, never more permissive on slopes than the env's cliff limit, with the
        height the env's snipers aim at."""
        w = self.world
        model = self.march_model or MarchModel()
        limit = min(model.cliff_slope_deg, w.cliff_slope_deg)
        target = w.target_height if w.target_height is not None else model.target_height
        return replace(model, cliff_slope_deg=limit, target_height=target)

    def _planning_threats(self) -> tuple:
        """The env's snipers, each with the exposure cost its damage deserves (see ``health_value``)."""
        w = self.world
        threats = w.threats
        rates = w.sniper_damage_rate
        if not threats or rates is None:
            return threats
        value = self.health_value
        if value is None:
            value = float(np.hypot(*(w.goal - np.asarray(w.u.start, dtype=np.float64)[:2])))
        per_metre = np.asarray(rates, dtype=np.float64) / w.march_speed
        return tuple(replace(t, hinder_strength=float(value * r)) for t, r in zip(threats, per_metre))

    @property
    def stuck_window(self) -> float:
        """Seconds without progress that count as stuck: ``stuck_time``, at least three steps."""
        return max(self.stuck_time, 3.0 * self.world.dt)

    def _needs_replan(self, agent: str, route: PurePursuit) -> str | None:
        w = self.world
        prog, t_prog = self._last_progress[agent]
        if route.progress > prog + 0.5:
            self._last_progress[agent] = (route.progress, self._t)
        elif self.stuck_time > 0 and self._t - t_prog >= self.stuck_window:
            return "stuck"
        if w.kind != "evacuation" or not w.fire_spreads:
            return None
        self._since_check[agent] += w.dt
        if self._since_check[agent] < self.check_interval:
            return None
        self._since_check[agent] = 0.0
        fires = w.fire_polygons()
        planned = self.plans_of(agent)[-1].get("fire_margin", 0.0)
        if route_blocked(route.remaining(), fires, w.radius + self.margin + 0.5 * planned):
            return "fire on route"
        exit_name = self.plans_of(agent)[-1].get("exit")
        for ex in w.u.scene.exits:
            if ex.name == exit_name and not exit_open(ex.polygon, fires, w.exit_margin):
                return "fire at exit"
        return None

    def plans_of(self, agent: str) -> list[dict]:
        return [p for p in self.plans if p["agent"] == agent]

    # ------------------------------------------------------------------ acting
    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> list:
        w = self.world
        if not agents:
            return []
        pos = w.positions
        rows = np.fromiter((w.index[a] for a in agents), dtype=np.int64, count=len(agents))
        speed = self._pace(rows)
        clear = self._clear_walk() if w.kind == "march" else None
        out = np.zeros((len(agents), 2))
        for n, agent in enumerate(agents):
            p = pos[rows[n]]
            route = self.routes.get(agent)
            reason = "start" if route is None else self._needs_replan(agent, route)
            if reason is not None:
                try:
                    self._plan(agent, p, reason)
                except (PlanError, ValueError):
                    # no way from here (e.g. pressed to a cliff edge): keep the route it has,
                    # and wait a whole stuck window before trying again
                    if route is None:
                        raise
                    self._last_progress[agent] = (route.progress, self._t)
                route = self.routes[agent]
            out[n] = route.steer(p, speed[n], clear)
        self._t += w.dt  # one call per env step
        return to_actions(out, w.action_space(agents[0]))

    def _pace(self, rows: np.ndarray) -> np.ndarray:
        """(n,) action fraction each driven agent walks at.

        Evacuation: the env's desired speed. March: the pace fraction of the slowest live
        soldier of the agent's group (fitness), so that its column can keep up with it.
        """
        w = self.world
        pace = np.full(len(rows), w.pace)
        if w.kind != "march" or not self.leads_column:
            return pace
        active = w.active
        fit_all = w.fitness_of(np.arange(len(w.names)))
        own = fit_all[rows]
        for n, r in enumerate(rows):
            members = (w.group == w.group[r]) & active
            members[r] = True
            pace[n] *= float(fit_all[members].min()) / float(own[n])
        return pace

    def _clear_walk(self):
        """``clear(a, b)``: the straight walk a -> b enters no cliff cell of the env."""
        t = self.world.u.terrain
        mask = t.cliff_mask(self.world.cliff_slope_deg)
        x0, y0 = t.origin
        cell = t.cell_size

        def clear(a: np.ndarray, b: np.ndarray) -> bool:
            return not segment_hits_mask(
                mask, cell, x0, y0, float(a[0]), float(a[1]), float(b[0]), float(b[1])
            )

        return clear


class ACOLeader(RoutePlanner):
    """The leader of each group: plans with the ant colony (or ``method``) and steers along it."""

    name = "aco_leader"
