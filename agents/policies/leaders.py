"""The paper's leader: it plans the route once with an ant colony, then the column follows it.

"When we calculate the path of a leader agent, other agents would follow the leader. By this
way, it can improve the computational efficiency in the large-scale scene" (Yan 2017).

In evacuation an :class:`ACOLeader` plans with the improved 2D ACO on the scene, keeping a
clearance of the body radius plus ``margin`` from walls, around fire (grown by ``fire_margin``),
to the nearest exit that fire does not block. Every ``check_interval`` seconds it tests whether
the fire now reaches its remaining route, or its exit; then it replans from where it stands. It
also replans when it made no progress for ``stuck_time`` seconds. In a mountain march it plans
with ACO3D's ``march`` model over the terrain and the sniper zones. In both it steers along the
waypoints by pure pursuit, and hands its path to the env for rendering.

The other planning leaders are the same class with ``method="aco_basic"``, ``"dijkstra"`` or
``"optimal"`` (the exact optimum: an oracle).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from antmarch.agents.policies.base import Policy, to_actions
from antmarch.agents.policies.routes import METHODS, exit_open, plan_evacuation, plan_march, route_blocked
from antmarch.agents.policies.steering import PurePursuit
from antmarch.planners import PlanError
from antmarch.planners.plane_lattice import MarchModel

__all__ = ["ACOLeader", "RoutePlanner"]


class RoutePlanner(Policy):
    """Plans one route per driven agent and steers along it (shared by leaders and independents).

    method: ``aco_improved`` (default), ``aco_basic``, ``dijkstra`` or ``optimal``.
    margin: metres kept from walls on top of the body radius (the planning clearance).
    fire_margin: metres the fire zones are grown by as obstacles.
    lookahead: metres of pure-pursuit lookahead (evacuation); march uses ``march_lookahead``.
    check_interval: seconds between checks of the route against the fire.
    stuck_time: seconds without progress along the route after which the agent replans.
    measure_gap: also solve the exact optimum of each planning problem (off the planning clock).
    """

    name = "planner"

    def __init__(
        self,
        method: str = "aco_improved",
        *,
        margin: float = 0.25,
        fire_margin: float = 1.0,
        lookahead: float = 2.0,
        march_lookahead: float | None = None,
        check_interval: float = 1.0,
        stuck_time: float = 5.0,
        measure_gap: bool = True,
        march_model: MarchModel | None = None,
    ) -> None:
        super().__init__()
        if method not in METHODS:
            raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
        for field, value in (
            ("margin", margin),
            ("fire_margin", fire_margin),
            ("lookahead", lookahead),
            ("check_interval", check_interval),
            ("stuck_time", stuck_time),
        ):
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise ValueError(f"{field}: must be a number >= 0, got {value!r}")
        if lookahead <= 0:
            raise ValueError(f"lookahead: must be > 0 m, got {lookahead!r}")
        self.method = method
        self.margin = float(margin)
        self.fire_margin = float(fire_margin)
        self.lookahead = float(lookahead)
        self.march_lookahead = march_lookahead
        self.check_interval = float(check_interval)
        self.stuck_time = float(stuck_time)
        self.measure_gap = bool(measure_gap)
        self.march_model = march_model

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
            with self.clock:
                route = plan_evacuation(
                    w.u.scene, fires, position, clearance=clearance, method=self.method, rng=self.rng,
                    fire_margin=self.fire_margin, exit_margin=w.exit_margin,
                )  # fmt: skip
            cpu = self.clock.last
            optimal = None
            if self.measure_gap:
                optimal = plan_evacuation(
                    w.u.scene, fires, position, clearance=clearance, method="optimal",
                    fire_margin=self.fire_margin, exit_margin=w.exit_margin,
                ).length  # fmt: skip
            path, length, extra = route.path, route.length, {"exit": route.exit_name}
            lookahead = self.lookahead
        else:
            model = self.march_model or MarchModel(cliff_slope_deg=w.cliff_slope_deg)
            with self.clock:
                path3, length, optimal = plan_march(
                    w.u.terrain, position, w.goal, w.threats, method=self.method, rng=self.rng, model=model,
                    with_optimum=self.measure_gap,
                )  # fmt: skip
            cpu = self.clock.last
            path, extra = path3[:, :2], {}
            lookahead = self.march_lookahead or w.u.terrain.cell_size
        self.routes[agent] = PurePursuit(path, lookahead)
        self.plans.append(
            {"agent": agent, "time_s": self._t, "reason": reason, "length": length, "optimal": optimal,
             "cpu_s": cpu, **extra}
        )  # fmt: skip
        self._since_check[agent] = 0.0
        self._last_progress[agent] = (0.0, self._t)
        w.set_planned_path(agent, path3 if w.kind == "march" else path)

    def _needs_replan(self, agent: str, route: PurePursuit) -> str | None:
        w = self.world
        prog, t_prog = self._last_progress[agent]
        if route.progress > prog + 0.5:
            self._last_progress[agent] = (route.progress, self._t)
        elif self._t - t_prog >= self.stuck_time and self.stuck_time > 0:
            return "stuck"
        if w.kind != "evacuation" or not w.fire_spreads:
            return None
        self._since_check[agent] += w.dt
        if self._since_check[agent] < self.check_interval:
            return None
        self._since_check[agent] = 0.0
        fires = w.fire_polygons()
        if route_blocked(route.remaining(), fires, w.radius + self.margin):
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
        speed = w.desired_speed / w.max_speed
        out = np.zeros((len(agents), 2))
        for n, agent in enumerate(agents):
            p = pos[w.index[agent]]
            route = self.routes.get(agent)
            reason = "start" if route is None else self._needs_replan(agent, route)
            if reason is not None:
                try:
                    self._plan(agent, p, reason)
                except (PlanError, ValueError):
                    # no way from here (e.g. pressed to a cliff edge): keep the route it has
                    if route is None:
                        raise
                route = self.routes[agent]
            out[n] = route.steer(p, speed)
        self._t += w.dt  # one call per env step
        return to_actions(out, w.action_space(agents[0]))


class ACOLeader(RoutePlanner):
    """The leader of each group: plans with the ant colony (or ``method``) and steers along it."""

    name = "aco_leader"
