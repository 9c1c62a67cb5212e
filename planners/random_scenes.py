"""Generated 2D planning scenes for the measurements of the colonies and the scaling benchmark.

* :func:`random_scene`: up to ``n_obstacles`` random convex polygons (3 m apart) in the
  station's 200 m x 200 m square, S on the left edge and T on the right.
* :func:`grid_scene`: ``n_obstacles`` random convex polygons, one in each 20 m cell of a
  grid about as wide as it is tall, S left and T right: the obstacle count grows without
  the obstacles crowding, so planning time can be measured against it.

Each is a pure function of its seed.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Point, Polygon

__all__ = ["grid_scene", "random_scene"]

BOUNDS = (0.0, 0.0, 200.0, 200.0)


def random_scene(seed: int, n_obstacles: int = 6) -> tuple[list[np.ndarray], tuple, np.ndarray, np.ndarray]:
    """(polygons, bounds, start, goal): up to ``n_obstacles`` convex polygons in 200 m x 200 m."""
    rng = np.random.default_rng(seed)
    polys: list[np.ndarray] = []
    shapes: list[Polygon] = []
    for _ in range(400):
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
            return polys, BOUNDS, s, t


def grid_scene(
    n_obstacles: int, seed: int = 0, cell: float = 20.0
) -> tuple[list[np.ndarray], tuple, np.ndarray, np.ndarray]:
    """(polygons, bounds, start, goal): one convex polygon (3 to 6 corners, 4-7.5 m radius) per grid cell."""
    rng = np.random.default_rng(seed)
    cols = max(1, math.ceil(math.sqrt(n_obstacles)))
    rows = max(1, math.ceil(n_obstacles / cols))
    width = (cols + 2) * cell  # a free column on each side for S and T
    height = rows * cell
    polys = []
    for k in range(n_obstacles):
        r, c = divmod(k, cols)
        cx = (c + 1.5) * cell + rng.uniform(-2, 2)
        cy = (r + 0.5) * cell + rng.uniform(-2, 2)
        m = int(rng.integers(3, 7))
        ang = np.sort(rng.uniform(0, 2 * np.pi, m))
        rad = rng.uniform(4.0, 7.5, m)
        shape = Polygon(np.round(np.c_[cx + np.cos(ang) * rad, cy + np.sin(ang) * rad], 2)).convex_hull
        polys.append(np.asarray(shape.exterior.coords)[:-1])
    s = np.array([0.5 * cell, rng.uniform(0.1, 0.9) * height])
    t = np.array([width - 0.5 * cell, rng.uniform(0.1, 0.9) * height])
    return polys, (0.0, 0.0, width, height), s, t
