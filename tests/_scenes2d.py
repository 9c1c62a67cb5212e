"""Random 2D scenes for the planner tests: non-overlapping convex polygons, S and T free."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

BOUNDS = (0.0, 0.0, 200.0, 200.0)

PINCHED = {
    # an obstacle with a vertex on the border, one with a vertex in the bounds' corner,
    # and two obstacles touching at a point: the rings pinch there
    "border": [[[80.0, 80.0], [120.0, 80.0], [200.0, 120.0], [80.0, 120.0]]],
    "corner": [[[80.0, 80.0], [120.0, 80.0], [200.0, 200.0], [80.0, 120.0]]],
    "touching": [
        [[40.0, 60.0], [100.0, 100.0], [40.0, 140.0]],
        [[100.0, 100.0], [160.0, 60.0], [160.0, 140.0]],
    ],
}


def random_scene(seed: int, n_obstacles: int) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Up to ``n_obstacles`` random convex polygons 3 m apart, S on the left and T on the right."""
    rng = np.random.default_rng(seed)
    polys: list[np.ndarray] = []
    shapes: list[Polygon] = []
    for _ in range(200):
        if len(polys) >= n_obstacles:
            break
        c = rng.uniform(25, 175, 2)
        r = rng.uniform(10, 35)
        k = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        rad = r * rng.uniform(0.6, 1.0, k)
        shape = Polygon(np.round(c + np.c_[np.cos(ang) * rad, np.sin(ang) * rad], 1)).convex_hull
        if not isinstance(shape, Polygon) or shape.area < 50:
            continue
        if any(shape.distance(o) < 3 for o in shapes):
            continue
        shapes.append(shape)
        polys.append(np.asarray(shape.exterior.coords)[:-1])
    while True:
        s = np.array([rng.uniform(2, 20), rng.uniform(5, 195)])
        t = np.array([rng.uniform(180, 198), rng.uniform(5, 195)])
        if all(o.distance(Point(p)) > 1 for o in shapes for p in (s, t)):
            return polys, s, t


scenes = st.builds(random_scene, st.integers(0, 2**31 - 1), st.integers(1, 6))


def enters_obstacle(path: np.ndarray, polygons: list[np.ndarray], tol: float = 1e-6) -> bool:
    """True when the polyline passes through the interior of a polygon (shapely check).

    Running along an edge or touching a corner is not entering: the interior is taken as
    the polygon shrunk by ``tol``.
    """
    line = LineString(path) if len(path) > 1 else Point(path[0])
    inner = [Polygon(p).buffer(-tol) for p in polygons]
    return any(line.intersection(g).length > tol or g.contains(Point(path[0])) for g in inner)
