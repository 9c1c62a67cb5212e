"""The evacuation's planning: the leader's problem on a scene with its fire, and the env's task
(:mod:`antmarch.envs.common.planning`): reach the nearest exit that fire does not block, around
the fire. The evacuation's registry entry names the task (``antmarch.envs.evacuation.spec``).

:func:`plan_evacuation` plans on a scene with the 2D planner of each method's name
(:data:`~antmarch.envs.common.planning.METHODS`), around the fire. The march's planning is in
its own package, so that a 2D rollout loads no 3D planner.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box
from shapely.ops import nearest_points

from antmarch.envs.common.planning import METHODS, Plan
from antmarch.planners import PlanError, PlanResult, free_space, prepare_2d
from antmarch.planners.errors import InputError

if TYPE_CHECKING:
    from antmarch.envs.evacuation.view import EvacuationView

__all__ = [
    "EvacuationRoute",
    "EvacuationTask",
    "blocked_polygons",
    "exit_open",
    "length_into",
    "plan_evacuation",
    "route_blocked",
]


@dataclass(frozen=True)
class EvacuationRoute:
    """A planned escape: the path, the exit it leads to, and the problem's exact optimum."""

    path: np.ndarray  # (n, 2) scene units, from the agent's position to the exit's target point
    length: float  # == path_length(path)
    exit_name: str
    result: PlanResult
    optimal_length: float | None  # visibility optimum of the same problem (same clearance), if asked


def blocked_polygons(scene, fires: list[np.ndarray], fire_margin: float) -> list[np.ndarray]:
    """Obstacles and grown fire zones as disjoint simple polygons inside the bounds."""
    shapes = [Polygon(p) for p in scene.polygons]
    shapes += [Polygon(f).buffer(fire_margin, quad_segs=4) for f in fires if len(f) >= 3]
    merged = shapely.union_all(shapes).intersection(box(*scene.bounds))
    parts = getattr(merged, "geoms", [merged])
    out = []
    for part in parts:
        if isinstance(part, Polygon) and part.area > 1e-9:
            ring = shapely.geometry.polygon.orient(Polygon(part.exterior), 1.0)
            out.append(np.asarray(ring.exterior.coords, dtype=np.float64)[:-1])
    return out


def exit_open(exit_polygon: np.ndarray, fires: list[np.ndarray], exit_margin: float) -> bool:
    """True when no fire zone comes within ``exit_margin`` of the exit."""
    ex = Polygon(exit_polygon)
    return all(ex.distance(Polygon(f)) > exit_margin for f in fires if len(f) >= 3)


def _target(exit_polygon: np.ndarray, region) -> np.ndarray | None:
    ex = Polygon(exit_polygon)
    c = ex.centroid
    inside = ex.intersection(region)
    if inside.is_empty:
        return None
    if inside.covers(c):
        return np.array([c.x, c.y])
    p = nearest_points(inside, c)[0]
    # step a little into the exit, so reaching the target means being inside it
    q = nearest_points(inside.buffer(-1e-3) if not inside.buffer(-1e-3).is_empty else inside, p)[0]
    return np.array([q.x, q.y])


def _free_start(free, start: np.ndarray) -> np.ndarray:
    """``start``, or the nearest free point when a wall or the fire margin pushed it out."""
    if free.contains(start):
        return start
    inner = free.region.buffer(-1e-6 * max(1.0, free.region.length))
    target = inner if not inner.is_empty else free.region
    p = nearest_points(target, Point(start))[0]
    return np.array([p.x, p.y])


def plan_evacuation(
    scene,
    fires: list[np.ndarray],
    start: np.ndarray,
    *,
    clearance: float,
    method: str = "aco_improved",
    rng: np.random.Generator | None = None,
    fire_margin: float = 1.0,
    exit_margin: float = 2.0,
    with_optimum: bool = False,
) -> EvacuationRoute:
    """Plan from ``start`` to the nearest open exit, around obstacles and fire.

    Each method is the 2D planner of that name (planners/plan2d.py). The obstacles are the
    scene's polygons plus the fire zones grown by ``fire_margin``. Fire may overlap obstacles or
    run past the border, so the union of all of them is taken and clipped to the bounds
    (shapely) before the 2D planners see simple, disjoint polygons. The goal is the nearest exit
    (by the exact geodesic length) that no fire reaches within ``exit_margin``; its target point
    is the exit's centroid, or the free point of the exit nearest to it.

    Raises PlanError when every exit is blocked by fire or out of reach.
    """
    if method not in METHODS:
        raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    start = np.asarray(start, dtype=np.float64)[:2]
    polys = blocked_polygons(scene, fires, fire_margin)
    free = free_space(polys, scene.bounds, clearance)
    origin = _free_start(free, start)
    best = None
    for ex in scene.exits:
        if not exit_open(ex.polygon, fires, exit_margin):
            continue
        goal = _target(ex.polygon, free.region)
        if goal is None:
            continue
        try:
            problem = prepare_2d(polys, scene.bounds, origin, goal, clearance=clearance)
            opt = problem.optimal
        except PlanError:
            continue
        if best is None or opt.length < best[2].length:
            best = (ex.name, problem, opt)
    if best is None:
        raise PlanError(f"exits: every exit of scene {scene.name!r} is blocked by fire or out of reach")
    name, problem, opt = best
    result = opt if method == "optimal" else problem.solve(method, rng=rng, with_optimum=False)
    path = result.path
    if not np.allclose(origin, start):
        path = np.vstack([start, path])
    d = np.diff(path, axis=0)
    length = float(np.sum(np.hypot(d[:, 0], d[:, 1])))
    return EvacuationRoute(path, length, name, result, opt.length if with_optimum else None)


def length_into(path: np.ndarray, region: np.ndarray) -> float:
    """Arc length of ``path`` (n, 2) up to where it first enters the polygon ``region`` (k, 2);
    the whole length when it never does."""
    path = np.asarray(path, dtype=np.float64)[:, :2]
    line = shapely.LineString(path)
    hit = line.intersection(Polygon(region))
    if hit.is_empty:
        return float(line.length)
    coords = shapely.get_coordinates(hit)
    return float(min(line.project(Point(c)) for c in coords))


def route_blocked(remaining: np.ndarray, fires: list[np.ndarray], clearance: float) -> bool:
    """True when a fire zone, grown by ``clearance``, touches the remaining route."""
    if len(remaining) < 2 or not fires:
        return False
    line = shapely.LineString(remaining)
    return any(line.distance(Polygon(f)) < clearance for f in fires if len(f) >= 3)


class EvacuationTask:
    """The evacuation: plan to the nearest open exit around the fire, replan when fire nears."""

    counters: tuple[str, ...] = ()  # per-step counts the metrics keep (none here)

    def __init__(self, view: EvacuationView) -> None:
        self.view = view
        self.desired_speed = view.desired_speed  # m/s
        self.pace = self.desired_speed / view.max_speed  # the action fraction that walks it
        self.distance_field = view.distance_field_direction

    # --- leaders
    def plan(self, planner: Any, agent: str, position: np.ndarray) -> Plan:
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

    def _widest(self, planner: Any, fires, position, clearance, margins) -> tuple:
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

    def fire_margins(self, planner: Any, agent: str) -> tuple[float, float]:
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

    def replan_reason(self, planner: Any, agent: str, route: Any) -> str | None:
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

    def column_pace(self, planner: Any, rows: np.ndarray) -> np.ndarray:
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
