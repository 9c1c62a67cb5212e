"""The planning problems of a leader: a scene with its fire, or a terrain with its snipers.

:func:`plan_evacuation` plans on a scene with the 2D planner of each method's name, around
the fire; :func:`plan_march` plans over the ``march`` lattice of a terrain and its threats,
each name its own 3D planner. Each says how.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box
from shapely.ops import nearest_points

from antmarch.planners import PlanError, PlanResult, free_space, prepare_2d
from antmarch.planners.aco3d import ACO3D, ACO3DParams
from antmarch.planners.dp3d import solve_dp
from antmarch.planners.errors import InputError
from antmarch.planners.ksp import dijkstra_sparse
from antmarch.planners.plane_lattice import MarchModel, PlaneLattice, march_lattice, march_path_cost

__all__ = [
    "EvacuationRoute",
    "blocked_polygons",
    "exit_open",
    "length_into",
    "plan_evacuation",
    "plan_march",
    "route_blocked",
]

METHODS = ("aco_improved", "aco_plus", "aco_basic", "dijkstra", "optimal")

# The march colony: ACO3D's weights with a stronger pull to cheap steps (w1) and a milder local
# decay (eq. 4), then the band polish of the best route (planners/polish3d.py, ours), all chosen
# on generated maps 1-5. 10 ants x 60 iterations with the polish end closer to the DP optimum
# than the seed's 20 x 120 without it, in half the time; examples/bench_plan3d.py measures each
# of these choices on held-out maps.
MARCH_PARAMS = ACO3DParams(w_distance=16.0, local_decay=0.2, n_ants=10, n_iterations=60, polish_width=2)
DIJKSTRA_COARSENING = 4  # lattice coarsening of the mountain ``dijkstra`` planner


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
