"""The planning problem of a leader on a scene with its fire (the march's is in
:mod:`.march_routes`, so that a 2D rollout loads no 3D planner).

:func:`plan_evacuation` plans on a scene with the 2D planner of each method's name, around
the fire. :data:`METHODS` are the planner names every planning leader takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box
from shapely.ops import nearest_points

from antmarch.planners import PlanError, PlanResult, free_space, prepare_2d
from antmarch.planners.errors import InputError

__all__ = [
    "EvacuationRoute",
    "blocked_polygons",
    "exit_open",
    "length_into",
    "plan_evacuation",
    "route_blocked",
]

METHODS = ("aco_improved", "aco_plus", "aco_basic", "dijkstra", "optimal")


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
