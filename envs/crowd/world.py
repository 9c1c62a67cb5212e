"""The crowd engine's static world: walls, exits and their cell lists, packed for the kernels.

The obstacle polygons become wall segments ``(E, 6)``: ``x1, y1, x2, y2`` and the outward unit
normal (polygons are counter-clockwise, so the outside is on the right of each edge). The
scene bounds are not segments: the kernels clamp to them and intersect rays with them
analytically.

Two cell lists (CSR: ``start`` of length ncell + 1, ``items``) over a uniform grid list, per
cell, the walls that can matter there: ``near`` those within a body radius plus one step of the
cell (for collisions), ``far`` those within the ray range (for the ray kernel). Most cells of
an open floor list none, so an agent in the open pays nothing for walls.

The kernel convention (the same in every env; the pattern for the next one):

- the env's ``params.py`` builds a ``KernelParams`` (a :class:`typing.NamedTuple` of scalars,
  with units) once from the frozen parameter dataclasses, by one function (the evacuation's
  :func:`~antmarch.envs.evacuation.params.kernel_params`);
- ``world.py`` (this module) packs the world's arrays into a ``KernelWorld`` (a NamedTuple of
  arrays) by one function (:func:`kernel_world`);
- the step kernels (the engine's :mod:`.social_force`, the env's own step and observation
  kernels) take the state arrays, then ``p: KernelParams`` and ``w: KernelWorld`` as one
  argument each, and read them by field name (``p.dt``, ``w.walls``), never by position.

numba types a NamedTuple by its fields, so the kernels compile once per env configuration and
a field read costs what a local variable does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from antmarch.envs.crowd.seams import seam_images
from antmarch.envs.scene import Scene
from antmarch.planners.budget import MAX_WORK, check_budget
from antmarch.planners.jit import njit

__all__ = ["Geometry", "KernelWorld", "kernel_world", "point_in_polygon", "segment_distance"]


@njit(cache=True, error_model="numpy", inline="always")
def segment_distance(px, py, x1, y1, x2, y2):
    """Distance from (px, py) to segment (x1, y1)-(x2, y2), and the closest point on it."""
    dx = x2 - x1
    dy = y2 - y1
    len2 = dx * dx + dy * dy
    t = 0.0
    if len2 > 0.0:
        t = ((px - x1) * dx + (py - y1) * dy) / len2
        t = min(max(t, 0.0), 1.0)
    cx = x1 + t * dx
    cy = y1 + t * dy
    ex = px - cx
    ey = py - cy
    return np.sqrt(ex * ex + ey * ey), cx, cy


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def point_in_polygon(px, py, edges, first, last):
    """Even-odd test of (px, py) against the closed ring of segments ``edges[first:last]``."""
    inside = False
    for e in range(first, last):
        x1 = edges[e, 0]
        y1 = edges[e, 1]
        x2 = edges[e, 2]
        y2 = edges[e, 3]
        if (y1 > py) != (y2 > py):
            xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
            if px < xc:
                inside = not inside
    return inside


@njit(cache=True, error_model="numpy")
def _cell_lists(walls, x0, y0, cell, nx, ny, reach):
    """CSR lists of the walls within ``reach`` of each cell (cell centre distance - half diagonal)."""
    half_diag = cell * np.sqrt(0.5)
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    hits = []
    for cy in range(ny):
        for cx in range(nx):
            px = x0 + (cx + 0.5) * cell
            py = y0 + (cy + 0.5) * cell
            c = cy * nx + cx
            for e in range(walls.shape[0]):
                d, _, _ = segment_distance(px, py, walls[e, 0], walls[e, 1], walls[e, 2], walls[e, 3])
                if d <= reach + half_diag:
                    hits.append((c, e))
                    counts[c + 1] += 1
    for c in range(nx * ny):
        counts[c + 1] += counts[c]
    items = np.empty(len(hits), dtype=np.int64)
    fill = counts[:-1].copy()
    for k in range(len(hits)):
        c, e = hits[k]
        items[fill[c]] = e
        fill[c] += 1
    return counts, items


def _segments(polygons: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Segments ``(E, 6)`` with outward normals of CCW polygons, and ``(P + 1,)`` offsets."""
    rows = []
    offsets = [0]
    for poly in polygons:
        nxt = np.roll(poly, -1, axis=0)
        d = nxt - poly
        length = np.hypot(d[:, 0], d[:, 1])
        normal = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]
        rows.append(np.column_stack([poly, nxt, normal]))
        offsets.append(offsets[-1] + len(poly))
    if not rows:
        return np.zeros((0, 6)), np.zeros(1, dtype=np.int64)
    return np.ascontiguousarray(np.vstack(rows)), np.asarray(offsets, dtype=np.int64)


@dataclass(frozen=True)
class Geometry:
    """The static walls and exits of a scene, packed for the kernels."""

    bounds: np.ndarray  # (4,) xmin, ymin, xmax, ymax
    walls: np.ndarray  # (E, 6) segments of the obstacles, with outward normals
    wall_offsets: np.ndarray  # (P + 1,) first segment of each obstacle polygon
    exits: np.ndarray  # (X, 6) segments of the exit polygons
    exit_offsets: np.ndarray  # (nX + 1,)
    exit_boxes: np.ndarray  # (nX, 4) bounding boxes of the exits
    grid: np.ndarray  # (5,) x0, y0, cell, nx, ny of the wall cell lists
    near_start: np.ndarray
    near_items: np.ndarray
    far_start: np.ndarray
    far_items: np.ndarray

    @classmethod
    def build(
        cls, scene: Scene, near_reach: float, far_reach: float, period: tuple[float, float] | None = None
    ) -> Geometry:
        """Pack ``scene``; ``near_reach`` / ``far_reach`` (m) size the two wall cell lists. With
        ``period`` (x0, x1) m, the walls also hold the obstacles' images across the seams of the
        periodic corridor (:func:`~antmarch.envs.crowd.seams.seam_images`)."""
        polygons = scene.polygons
        if period is not None:
            polygons = polygons + seam_images(polygons, period, far_reach)
        walls, wall_offsets = _segments(polygons)
        exits, exit_offsets = _segments([e.polygon for e in scene.exits])
        boxes = np.array(
            [[*e.polygon.min(axis=0), *e.polygon.max(axis=0)] for e in scene.exits], dtype=np.float64
        ).reshape(-1, 4)
        xmin, ymin, xmax, ymax = scene.bounds
        # About 64 x 64 cells, but never finer than the near reach (lists stay short).
        cell = max(max(xmax - xmin, ymax - ymin) / 64.0, near_reach)
        nx = int(np.ceil((xmax - xmin) / cell))
        ny = int(np.ceil((ymax - ymin) / cell))
        check_budget(
            float(nx * ny) * len(walls),
            MAX_WORK,
            f"scene: {len(walls)} wall segments over {nx} x {ny} cells of the wall lists",
            "cell-wall tests",
        )
        near_start, near_items = _cell_lists(walls, xmin, ymin, cell, nx, ny, near_reach)
        far_start, far_items = _cell_lists(walls, xmin, ymin, cell, nx, ny, far_reach)
        grid = np.array([xmin, ymin, cell, nx, ny], dtype=np.float64)
        return cls(
            bounds=np.array(scene.bounds, dtype=np.float64),
            walls=walls,
            wall_offsets=wall_offsets,
            exits=exits,
            exit_offsets=exit_offsets,
            exit_boxes=boxes,
            grid=grid,
            near_start=near_start,
            near_items=near_items,
            far_start=far_start,
            far_items=far_items,
        )


class KernelWorld(NamedTuple):
    """The world's arrays as the kernels take them (one argument), read by name (``w.walls``).

    The static part comes from :class:`Geometry`; the fire and the exit field change during an
    episode (a spreading fire, a recomputed field), and :func:`kernel_world` packs them anew.
    """

    bounds: np.ndarray  # (4,) m, xmin, ymin, xmax, ymax
    # (4,) m, the bounds a body is stopped at: the bounds, with x open (-inf, inf) when periodic
    move_bounds: np.ndarray
    period: np.ndarray  # (2,) m, x0, x1 of a periodic corridor (x1 - x0 <= 0: not periodic)
    walls: np.ndarray  # (E, 6) wall segments x1, y1, x2, y2 (m) and outward unit normal
    wall_offsets: np.ndarray  # (P + 1,) first segment of each obstacle polygon
    wall_grid: np.ndarray  # (5,) x0, y0 (m), cell (m), nx, ny of the wall cell lists
    near_start: np.ndarray  # (ncell + 1,) CSR starts: walls within a radius plus a step
    near_items: np.ndarray  # wall indices of the near lists
    far_start: np.ndarray  # (ncell + 1,) CSR starts: walls within the ray range
    far_items: np.ndarray  # wall indices of the far lists
    exits: np.ndarray  # (X, 6) segments of the exit polygons
    exit_offsets: np.ndarray  # (nX + 1,) first segment of each exit
    exit_boxes: np.ndarray  # (nX, 4) m, bounding box of each exit
    fire_edges: np.ndarray  # (F, 4) m, segments of the fire outlines
    fire_offsets: np.ndarray  # (nF + 1,) first segment of each fire
    fire_circles: np.ndarray  # (nF, 3) m, bounding circle (x, y, r) of each fire
    field_t: np.ndarray  # (ny, nx) m, geodesic distance to the nearest safe exit (inf: none)
    field_d: np.ndarray  # (ny, nx, 2) unit direction of steepest descent
    field_meta: np.ndarray  # (5,) x0, y0 (m), cell (m), nx, ny of the field grid


def kernel_world(
    geo: Geometry, fire_arrays: tuple, field_arrays: tuple, period: tuple[float, float] | None = None
) -> KernelWorld:
    """The kernels' world from the geometry, the fire's ``arrays()`` and the exit field's ``arrays()``;
    ``period`` (x0, x1) m makes the strip x0 <= x < x1 periodic in x."""
    fire_edges, fire_offsets, fire_circles = fire_arrays
    field_t, field_d, field_meta = field_arrays
    move_bounds = geo.bounds
    per = np.zeros(2)
    if period is not None:
        per = np.array(period, dtype=np.float64)
        move_bounds = np.array([-np.inf, geo.bounds[1], np.inf, geo.bounds[3]])
    return KernelWorld(
        bounds=geo.bounds,
        move_bounds=move_bounds,
        period=per,
        walls=geo.walls,
        wall_offsets=geo.wall_offsets,
        wall_grid=geo.grid,
        near_start=geo.near_start,
        near_items=geo.near_items,
        far_start=geo.far_start,
        far_items=geo.far_items,
        exits=geo.exits,
        exit_offsets=geo.exit_offsets,
        exit_boxes=geo.exit_boxes,
        fire_edges=fire_edges,
        fire_offsets=fire_offsets,
        fire_circles=fire_circles,
        field_t=field_t,
        field_d=field_d,
        field_meta=field_meta,
    )
