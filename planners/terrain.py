"""Terrain: a heightmap in metres on a regular grid, with slope, cliffs and the safety factor.

Conventions (used by every 3D planner and env):

- ``heights[r, c]`` is the ground height in metres at the grid node ``(r, c)``; row ``r``
  runs along world y, column ``c`` along world x.
- Node ``(r, c)`` sits at world ``(x0 + c * cell_size, y0 + r * cell_size)``, with
  ``origin = (x0, y0)``. The map covers ``[x0, x0 + (W-1)*cell] x [y0, y0 + (H-1)*cell]``.
- Between nodes the ground is the bilinear interpolation of the four surrounding nodes.
- A *cell* is the square of side ``cell_size`` centred on a node; the cliff mask and the
  safety factor are given per cell (that is, per node).

The ``@njit`` kernels at the bottom of this module (``bilinear_height``,
``bilinear_heights``, ``segment_hits_mask``) take plain arrays and scalars, so that
other kernels (envs, planners) can call them inside their own fused loops. They clamp
queries to the map; the :class:`Terrain` methods validate and raise instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from antmarch.planners.budget import MAX_CELLS, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit
from antmarch.planners.validation import is_number

__all__ = [
    "DEFAULT_CLIFF_SLOPE_DEG",
    "Terrain",
    "TerrainError",
    "bilinear_height",
    "bilinear_heights",
    "segment_hits_mask",
]

# Slope above which a cell is a cliff that a marching column cannot cross (degrees).
DEFAULT_CLIFF_SLOPE_DEG = 35.0


class TerrainError(InputError):
    """A terrain, or a query on it, that is not valid; the message names the field."""


@dataclass(frozen=True, eq=False)
class Terrain:
    """A heightmap with its grid geometry.

    Identity is by object (``eq=False``), so a Terrain can key caches such as the
    viewshed rasters of :mod:`antmarch.planners.threats`.
    """

    heights: np.ndarray  # (H, W) float64, metres above datum; row = y, column = x
    cell_size: float  # metres between neighbouring grid nodes, > 0
    origin: tuple[float, float] = (0.0, 0.0)  # world (x, y) of node [0, 0], metres
    name: str = ""

    def __post_init__(self) -> None:
        try:
            h = np.array(self.heights, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TerrainError(f"heights: not a numeric array ({exc})") from None
        if h.ndim != 2:
            raise TerrainError(f"heights: expected a 2D (H, W) array, got shape {h.shape}")
        if h.shape[0] < 2 or h.shape[1] < 2:
            raise TerrainError(f"heights: need at least 2x2 nodes, got shape {h.shape}")
        bad = ~np.isfinite(h)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise TerrainError(
                f"heights: {int(bad.sum())} non-finite values (NaN/inf), first at row {r}, column {c}: {h[r, c]}"
            )
        check_budget(h.size, MAX_CELLS, f"heights: {h.shape[0]} x {h.shape[1]} nodes", "nodes", verb="is")
        # numbers are numbers: "100" or True is not a cell size
        if not (is_number(self.cell_size) and self.cell_size > 0):
            raise TerrainError(f"cell_size: must be a positive number of metres, got {self.cell_size!r}")
        cell = float(self.cell_size)
        try:
            ox, oy = self.origin
        except (TypeError, ValueError):
            raise TerrainError(f"origin: expected (x0, y0) in metres, got {self.origin!r}") from None
        if not (is_number(ox) and is_number(oy)):
            raise TerrainError(f"origin: expected two finite numbers (x0, y0) in metres, got {self.origin!r}")
        ox, oy = float(ox), float(oy)
        far = max(abs(ox), abs(oy)) + max(h.shape) * cell
        if not math.isfinite(far) or 64 * float(np.spacing(far)) > 1e-4 * cell:
            # node positions must resolve far below a cell wherever they are
            raise TerrainError(
                f"cell_size: {cell:.4g} m cells out to {far:.3g} m from (0, 0) are not resolved by float64 "
                f"(steps of {float(np.spacing(far)):.2g} m there); use a nearer origin"
            )
        h = np.ascontiguousarray(h)
        h.setflags(write=False)
        object.__setattr__(self, "heights", h)
        object.__setattr__(self, "cell_size", cell)
        object.__setattr__(self, "origin", (ox, oy))
        object.__setattr__(self, "name", str(self.name))

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        """(H, W): the number of grid rows (y) and columns (x)."""
        return self.heights.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) in metres: the box spanned by the grid nodes."""
        x0, y0 = self.origin
        h, w = self.shape
        return (x0, y0, x0 + (w - 1) * self.cell_size, y0 + (h - 1) * self.cell_size)

    def node_xy(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) in metres of grid nodes given by row and column indices."""
        x0, y0 = self.origin
        return (
            x0 + np.asarray(cols, dtype=np.float64) * self.cell_size,
            y0 + np.asarray(rows, dtype=np.float64) * self.cell_size,
        )

    def nearest_node(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the cells containing world points (validated to lie on the map)."""
        x, y = self._check_points(x, y)
        x0, y0 = self.origin
        h, w = self.shape
        cols = np.clip(np.floor((x - x0) / self.cell_size + 0.5).astype(np.int64), 0, w - 1)
        rows = np.clip(np.floor((y - y0) / self.cell_size + 0.5).astype(np.int64), 0, h - 1)
        return rows, cols

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean mask: which world points lie on the map (borders included)."""
        xmin, ymin, xmax, ymax = self.extent
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        return (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)

    def _check_points(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if x.shape != y.shape:
            raise TerrainError(f"x, y: shapes differ: {x.shape} vs {y.shape}")
        if not (np.isfinite(x).all() and np.isfinite(y).all()):
            raise TerrainError("x, y: contain NaN or inf")
        inside = self.contains(x, y)
        if not inside.all():
            i = int(np.argmin(inside.ravel()))
            raise TerrainError(
                f"x, y: point ({x.ravel()[i]}, {y.ravel()[i]}) lies outside the terrain extent {self.extent}"
            )
        return x, y

    # ------------------------------------------------------------------ height and slope
    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear ground height (m) at world points; arrays of any equal shape."""
        x, y = self._check_points(x, y)
        out = bilinear_heights(
            self.heights, self.cell_size, self.origin[0], self.origin[1], x.ravel(), y.ravel()
        )
        return out.reshape(x.shape)

    @cached_property
    def gradient(self) -> tuple[np.ndarray, np.ndarray]:
        """(dz/dx, dz/dy) per node (dimensionless), by central differences (one-sided at the border)."""
        gy, gx = np.gradient(self.heights, self.cell_size)
        gx.setflags(write=False)
        gy.setflags(write=False)
        return gx, gy

    @cached_property
    def slope_deg(self) -> np.ndarray:
        """Slope angle per node in degrees, from :attr:`gradient`."""
        gx, gy = self.gradient
        s = np.degrees(np.arctan(np.hypot(gx, gy)))
        s.setflags(write=False)
        return s

    def slope_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Slope in degrees at world points, bilinear in the per-node slope raster."""
        x, y = self._check_points(x, y)
        out = bilinear_heights(
            self.slope_deg, self.cell_size, self.origin[0], self.origin[1], x.ravel(), y.ravel()
        )
        return out.reshape(x.shape)

    def cliff_mask(self, limit_deg: float = DEFAULT_CLIFF_SLOPE_DEG) -> np.ndarray:
        """(H, W) bool: cells whose slope exceeds ``limit_deg`` degrees (read-only, cached per limit)."""
        limit = float(limit_deg)
        if not (0.0 < limit <= 90.0):
            raise TerrainError(f"limit_deg: must be in (0, 90] degrees, got {limit_deg!r}")
        cache = self.__dict__.setdefault("_cliff_cache", {})
        mask = cache.get(limit)
        if mask is None:
            mask = self.slope_deg > limit
            mask.setflags(write=False)
            cache[limit] = mask
        return mask

    def cliff_at(
        self, x: np.ndarray, y: np.ndarray, limit_deg: float = DEFAULT_CLIFF_SLOPE_DEG
    ) -> np.ndarray:
        """Bool per world point: does it lie in a cliff cell."""
        rows, cols = self.nearest_node(x, y)
        return self.cliff_mask(limit_deg)[rows, cols]

    def segment_crosses_cliff(
        self, a: np.ndarray, b: np.ndarray, limit_deg: float = DEFAULT_CLIFF_SLOPE_DEG
    ) -> bool:
        """True when the straight step from world (x, y) ``a`` to ``b`` enters or crosses a cliff cell."""
        (ax, bx), (ay, by) = self._check_points([a[0], b[0]], [a[1], b[1]])
        mask = self.cliff_mask(limit_deg)
        return bool(segment_hits_mask(mask, self.cell_size, self.origin[0], self.origin[1], ax, ay, bx, by))

    def safety_factor(self, radius_cells: int = 2, limit_deg: float = DEFAULT_CLIFF_SLOPE_DEG) -> np.ndarray:
        """Eq. 8, S = (Num - Unum) / Num, per cell.

        The visual area of a cell is the square window of ``radius_cells`` cells around it,
        cut to the map: Num counts its cells, Unum its cliff cells. A cliff cell itself has
        S = 0, as the paper asks. Planners that move plane by plane use the same ratio over
        their own moves (see :mod:`antmarch.planners.aco3d`).
        """
        r = int(radius_cells)
        if r < 1:
            raise TerrainError(f"radius_cells: must be >= 1, got {radius_cells!r}")
        cliff = self.cliff_mask(limit_deg)
        free = np.pad((~cliff).astype(np.int64), r)
        ones = np.pad(np.ones(cliff.shape, np.int64), r)

        def window_sum(a: np.ndarray) -> np.ndarray:
            c = np.pad(a.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
            k = 2 * r + 1
            return c[k:, k:] - c[:-k, k:] - c[k:, :-k] + c[:-k, :-k]

        num = window_sum(ones)
        s = window_sum(free) / num
        s[cliff] = 0.0
        return s

    def downsample(self, factor: int) -> Terrain:
        """A coarser terrain keeping every ``factor``-th node (the last row/column always kept)."""
        f = int(factor)
        if f < 1:
            raise TerrainError(f"factor: must be >= 1, got {factor!r}")
        h, w = self.shape
        rows = np.unique(np.r_[np.arange(0, h, f), h - 1])
        cols = np.unique(np.r_[np.arange(0, w, f), w - 1])
        if (h - 1) % f or (w - 1) % f:
            raise TerrainError(f"factor: {f} does not divide the grid spans ({h - 1}, {w - 1}) cells")
        return Terrain(self.heights[np.ix_(rows, cols)], self.cell_size * f, self.origin, f"{self.name}/{f}")


# ---------------------------------------------------------------------- kernels
@njit(cache=True)
def bilinear_height(heights, cell, x0, y0, x, y):
    """Bilinear height at one world point; clamps to the map (validate outside kernels)."""
    nr, nc = heights.shape
    fx = (x - x0) / cell
    fy = (y - y0) / cell
    fx = min(max(fx, 0.0), nc - 1.0)
    fy = min(max(fy, 0.0), nr - 1.0)
    c = min(int(fx), nc - 2)
    r = min(int(fy), nr - 2)
    tx = fx - c
    ty = fy - r
    h00 = heights[r, c]
    h01 = heights[r, c + 1]
    h10 = heights[r + 1, c]
    h11 = heights[r + 1, c + 1]
    return (h00 * (1.0 - tx) + h01 * tx) * (1.0 - ty) + (h10 * (1.0 - tx) + h11 * tx) * ty


@njit(cache=True)
def bilinear_heights(heights, cell, x0, y0, xs, ys):
    """Bilinear heights at many world points (1D arrays)."""
    out = np.empty(xs.shape[0])
    for i in range(xs.shape[0]):
        out[i] = bilinear_height(heights, cell, x0, y0, xs[i], ys[i])
    return out


@njit(cache=True, inline="always")
def _mask_at(mask, r, c):
    nr, nc = mask.shape
    if r < 0 or c < 0 or r >= nr or c >= nc:
        return True  # off the map counts as blocked
    return mask[r, c]


# Called per agent and per push by the march: _nrt=False spares the atomic reference counting of
# the mask on every call; it allocates nothing.
@njit(cache=True, _nrt=False)
def segment_hits_mask(mask, cell, x0, y0, ax, ay, bx, by):
    """Does the segment a->b touch any True cell of ``mask`` (cells centred on nodes)?

    An exact supercover walk (Amanatides-Woo): every cell the segment passes through is
    visited, and at an exact corner crossing both side cells count as touched.
    """
    gx0 = (ax - x0) / cell + 0.5
    gy0 = (ay - y0) / cell + 0.5
    gx1 = (bx - x0) / cell + 0.5
    gy1 = (by - y0) / cell + 0.5
    ix = int(math.floor(gx0))
    iy = int(math.floor(gy0))
    ex = int(math.floor(gx1))
    ey = int(math.floor(gy1))
    if _mask_at(mask, iy, ix):
        return True
    dx = gx1 - gx0
    dy = gy1 - gy0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    inf = 1e300
    if dx != 0.0:
        tmx = ((ix + (1 if dx > 0 else 0)) - gx0) / dx
        tdx = abs(1.0 / dx)
    else:
        tmx = inf
        tdx = inf
    if dy != 0.0:
        tmy = ((iy + (1 if dy > 0 else 0)) - gy0) / dy
        tdy = abs(1.0 / dy)
    else:
        tmy = inf
        tdy = inf
    n = abs(ex - ix) + abs(ey - iy)
    for _ in range(n):
        if tmx < tmy:
            ix += sx
            tmx += tdx
        elif tmy < tmx:
            iy += sy
            tmy += tdy
        else:
            # The segment passes exactly through a corner: both side cells are touched.
            if _mask_at(mask, iy, ix + sx) or _mask_at(mask, iy + sy, ix):
                return True
            ix += sx
            iy += sy
            tmx += tdx
            tmy += tdy
        if _mask_at(mask, iy, ix):
            return True
        if ix == ex and iy == ey:
            break
    return False
