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
name runs its own planner in both envs (the ``planning.py`` of each env package).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from antmarch.agents.policies.base import Policy, to_actions
from antmarch.agents.policies.steering import PurePursuit
from antmarch.envs.common.planning import METHODS
from antmarch.planners import PlanError
from antmarch.planners.errors import InputError

if TYPE_CHECKING:
    from antmarch.planners.plane_lattice import MarchModel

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
    reads_observations = False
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
            raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
        for field, value in (
            ("margin", margin),
            ("fire_margin", 0.0 if fire_margin is None else fire_margin),
            ("fire_lead_time", 0.0 if fire_lead_time is None else fire_lead_time),
            ("lookahead", lookahead),
            ("check_interval", check_interval),
            ("stuck_time", stuck_time),
        ):
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise InputError(f"{field}: must be a number >= 0, got {value!r}")
        if lookahead <= 0:
            raise InputError(f"lookahead: must be > 0 m, got {lookahead!r}")
        if health_value is not None and not (
            isinstance(health_value, int | float) and np.isfinite(health_value) and health_value >= 0
        ):
            raise InputError(f"health_value: must be a number >= 0 m or None, got {health_value!r}")
        if march_lookahead is not None and not (
            isinstance(march_lookahead, int | float) and np.isfinite(march_lookahead) and march_lookahead > 0
        ):
            raise InputError(f"march_lookahead: must be a number > 0 m or None, got {march_lookahead!r}")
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
        plan = self.task.plan(self, agent, position)
        self.routes[agent] = PurePursuit(plan.path, plan.lookahead)
        self.plans.append(
            {"agent": agent, "time_s": self._t, "reason": reason, "length": plan.length,
             "optimal": plan.optimal, "cpu_s": plan.cpu_s, **plan.extra}
        )  # fmt: skip
        self._since_check[agent] = 0.0
        self._last_progress[agent] = (0.0, self._t)
        self.world.set_planned_path(agent, plan.drawn)

    @property
    def stuck_window(self) -> float:
        """Seconds without progress that count as stuck: ``stuck_time``, at least three steps."""
        return max(self.stuck_time, 3.0 * self.world.dt)

    def _needs_replan(self, agent: str, route: PurePursuit) -> str | None:
        prog, t_prog = self._last_progress[agent]
        if route.progress > prog + 0.5:
            self._last_progress[agent] = (route.progress, self._t)
        elif self.stuck_time > 0 and self._t - t_prog >= self.stuck_window:
            return "stuck"
        return self.task.replan_reason(self, agent, route)

    def check_due(self, agent: str, dt: float) -> bool:
        """Count ``dt`` s since ``agent``'s last check (or plan); True, and the count restarts,
        once ``check_interval`` has passed: a task's periodic replanning check is due."""
        self._since_check[agent] = self._since_check.get(agent, 0.0) + dt
        if self._since_check[agent] < self.check_interval:
            return False
        self._since_check[agent] = 0.0
        return True

    def plans_of(self, agent: str) -> list[dict]:
        return [p for p in self.plans if p["agent"] == agent]

    # ------------------------------------------------------------------ acting
    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray | list:
        w = self.world
        if not agents:
            return []
        pos = w.positions
        rows = np.fromiter((w.index[a] for a in agents), dtype=np.int64, count=len(agents))
        speed = self.task.column_pace(self, rows)
        clear = self.task.clear_walk()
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


class ACOLeader(RoutePlanner):
    """The leader of each group: plans with the ant colony (or ``method``) and steers along it."""

    name = "aco_leader"
