"""2D scenes for the planner tests: the library's generated scenes as a hypothesis strategy, pinched rings."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from antmarch.planners.random_scenes import random_scene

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


# (polygons, bounds, start, goal): up to six convex obstacles 3 m apart in 200 m x 200 m, S left, T right
scenes = st.builds(random_scene, st.integers(0, 2**31 - 1), st.integers(1, 6))


def enters_obstacle(path: np.ndarray, polygons: list[np.ndarray], tol: float = 1e-6) -> bool:
    """True when the polyline passes through the interior of a polygon (shapely check).

    Running along an edge or touching a corner is not entering: the interior is taken as
    the polygon shrunk by ``tol``.
    """
    line = LineString(path) if len(path) > 1 else Point(path[0])
    inner = [Polygon(p).buffer(-tol) for p in polygons]
    return any(line.intersection(g).length > tol or g.contains(Point(path[0])) for g in inner)
