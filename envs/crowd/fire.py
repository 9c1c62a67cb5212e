"""Fire zones and the exit distance field that depends on them.

A fire is the scene's polygon (a circle is a 32-gon) grown by an offset. A static fire (the
paper's case) keeps offset 0. A spreading fire grows every ``update_interval`` seconds by
``spread_rate * update_interval * u``, with ``u ~ U(1 - spread_jitter, 1 + spread_jitter)``
drawn from the env's generator, so the same seed gives the same fire.

An exit is blocked while a fire lies within ``exit_margin`` of it (the station's fire at M
reaches into gangway M). The distance field leads to the safe exits only; if fire blocks
all of them it leads to all of them, the least bad choice.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from antmarch.envs.crowd.field import (
    blocked_cells,
    blocked_cells_work,
    direction_field,
    fast_marching,
    field_query_many,
    polygon_cells,
)
from antmarch.envs.crowd.params import FireParams
from antmarch.envs.crowd.world import Geometry
from antmarch.envs.scene import Scene
from antmarch.planners.budget import MAX_CELLS, MAX_WORK, check_budget, grid_size

__all__ = ["ExitField", "FireState"]

_QUAD_SEGS = 4  # arc segments per quarter circle when a fire polygon is grown


def _ring_segments(rings: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments (E, 4), offsets (F + 1,) and bounding circles (F, 3) of closed rings."""
    rows = []
    offsets = [0]
    circles = []
    for ring in rings:
        nxt = np.roll(ring, -1, axis=0)
        rows.append(np.column_stack([ring, nxt]))
        offsets.append(offsets[-1] + len(ring))
        centre = ring.mean(axis=0)
        circles.append([*centre, float(np.hypot(*(ring - centre).T).max())])
    if not rows:
        return np.zeros((0, 4)), np.zeros(1, dtype=np.int64), np.zeros((0, 3))
    return (
        np.ascontiguousarray(np.vstack(rows)),
        np.asarray(offsets, dtype=np.int64),
        np.asarray(circles, dtype=np.float64),
    )


class FireState:
    """The current fire polygons, grown from the scene's as time passes."""

    def __init__(self, scene: Scene, params: FireParams, spread_rate: float | None) -> None:
        self.params = params
        self._bounds = box(*scene.bounds)
        self._base = [Polygon(f.polygon) for f in scene.fires]
        self.rates = np.array(
            [f.spread_rate if spread_rate is None else spread_rate for f in scene.fires], dtype=np.float64
        )
        self.spreading = bool((self.rates > 0).any())
        self.reset()

    def reset(self) -> None:
        self.offsets = np.zeros(len(self._base))
        self._clock = 0.0
        self._rebuild()

    def _rebuild(self) -> None:
        rings = []
        self.polygons: list[Polygon] = []
        for base, off in zip(self._base, self.offsets):
            shape = base if off <= 0 else base.buffer(off, quad_segs=_QUAD_SEGS).intersection(self._bounds)
            if shape.geom_type == "MultiPolygon":
                shape = max(shape.geoms, key=lambda g: g.area)
            self.polygons.append(shape)
            ring = np.asarray(shape.exterior.coords, dtype=np.float64)[:-1]
            rings.append(ring)
        self.rings = rings
        self.edges, self.edge_offsets, self.circles = _ring_segments(rings)

    def advance(self, dt: float, rng: np.random.Generator) -> bool:
        """Let ``dt`` seconds pass; True if the fire grew."""
        if not self.spreading:
            return False
        self._clock += dt
        interval = self.params.update_interval
        grew = False
        while self._clock >= interval - 1e-9:
            self._clock -= interval
            jitter = self.params.spread_jitter
            u = rng.uniform(1.0 - jitter, 1.0 + jitter, size=len(self.rates))
            self.offsets = self.offsets + self.rates * interval * u
            grew = True
        if grew:
            self._rebuild()
        return grew

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(edges, edge offsets, bounding circles) for the kernels."""
        return self.edges, self.edge_offsets, self.circles

    def blocked(self, exit_polygons: list[np.ndarray]) -> np.ndarray:
        """(nX,) bool: exits with a fire within ``exit_margin``."""
        if not self.polygons:
            return np.zeros(len(exit_polygons), dtype=bool)
        fire = shapely.union_all(self.polygons)
        margin = self.params.exit_margin
        return np.array([fire.distance(Polygon(p)) <= margin for p in exit_polygons], dtype=bool)


class ExitField:
    """The geodesic distance to the nearest safe exit, on a grid of ``cell`` metres."""

    def __init__(
        self, scene: Scene, geometry: Geometry, radius: float, cell: float, fire_cost: float
    ) -> None:
        xmin, ymin, xmax, ymax = scene.bounds
        nx, ny = grid_size(xmax - xmin, cell), grid_size(ymax - ymin, cell)
        check_budget(
            nx * ny,
            MAX_CELLS,
            f"sensors.field_cell: {cell} m over a {scene.width:.4g} x {scene.height:.4g} m scene",
            "cells of the exit distance field",
        )
        # blocked_cells tests each cell near an obstacle against that obstacle's walls
        check_budget(
            blocked_cells_work(geometry.walls, geometry.wall_offsets, xmin, ymin, cell, nx, ny, radius),
            MAX_WORK,
            f"sensors.field_cell: {cell} m with {len(geometry.walls)} wall segments",
            "cell-wall tests",
        )
        self.cell = cell
        self.nx = int(nx)
        self.ny = int(ny)
        self.meta = np.array([xmin, ymin, cell, self.nx, self.ny], dtype=np.float64)
        self.fire_cost = fire_cost
        self.exit_polygons = [e.polygon for e in scene.exits]
        self.exit_names = [e.name for e in scene.exits]
        self.blocked = blocked_cells(
            geometry.bounds, geometry.walls, geometry.wall_offsets, xmin, ymin, cell, self.nx, self.ny, radius
        )
        self._exit_cells = []
        for q in range(len(scene.exits)):
            cells = polygon_cells(
                geometry.exits, geometry.exit_offsets, np.array([q]), xmin, ymin, cell, self.nx, self.ny
            )
            cells &= ~self.blocked
            if not cells.any():
                # An exit narrower than a cell: seed the free cell nearest its centre.
                centre = scene.exits[q].polygon.mean(axis=0)
                cy, cx = np.nonzero(~self.blocked)
                if len(cx):
                    d = np.hypot(xmin + (cx + 0.5) * cell - centre[0], ymin + (cy + 0.5) * cell - centre[1])
                    cells[cy[d.argmin()], cx[d.argmin()]] = True
            self._exit_cells.append(cells)
        self.safe = np.ones(len(scene.exits), dtype=bool)
        self.t = np.full((self.ny, self.nx), np.inf)
        self.d = np.zeros((self.ny, self.nx, 2))

    def compute(self, fire: FireState) -> None:
        """Recompute the field for the current fire."""
        blocked_exits = fire.blocked(self.exit_polygons)
        safe = ~blocked_exits
        if not safe.any():
            safe = np.ones_like(safe)
        self.safe = safe
        sources = np.zeros((self.ny, self.nx), dtype=bool)
        for q in np.flatnonzero(safe):
            sources |= self._exit_cells[q]
        cost = np.ones((self.ny, self.nx))
        if fire.edges.shape[0]:
            in_fire = polygon_cells(
                fire.edges,
                fire.edge_offsets,
                np.arange(len(fire.rings)),
                self.meta[0],
                self.meta[1],
                self.cell,
                self.nx,
                self.ny,
            )
            cost[in_fire] = self.fire_cost
        self.t = fast_marching(self.blocked, cost, sources, self.cell)
        self.d = direction_field(self.t, self.cell)

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The field as it is now (distances, directions, safe exits), for :meth:`restore`."""
        return self.t, self.d, self.safe

    def restore(self, snapshot: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
        """Put back the field of a :meth:`snapshot` (as at reset, after a spreading fire moved it);
        :meth:`compute` replaces the arrays and never writes into them, so a snapshot stays valid."""
        self.t, self.d, self.safe = snapshot

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.t, self.d, self.meta

    def query(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(directions (n, 2), distances (n,)) at ``positions`` (n, 2); inf where unreachable."""
        positions = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2)
        dirs = np.empty_like(positions)
        dists = np.empty(len(positions))
        field_query_many(self.t, self.d, self.meta, positions, dirs, dists)
        return dirs, dists
