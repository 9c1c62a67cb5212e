"""Threat zones (the seed's sniper fire), line of sight over a terrain, and exposure.

A :class:`Threat` sees a point when the point lies within its horizontal ``range`` and the
straight sight line from the sniper's eye (ground + ``eye_height``) to the target (ground
+ ``target_height``) stays above the bilinear ground everywhere in between. The line is
sampled every ``spacing`` metres (half a cell by default), which resolves every ridge the
heightmap can represent.

Exposure at a point is ``sum_k hinder_strength_k * visible_k``: an extra cost per metre
walked in view. The hinder factor of eq. 6 is ``Z = 1 / (1 + exposure)``, so ``Z = 1``
where no threat sees the point (the seed's "w4 = 0 where there are no threats").

Viewshed rasters (every node of a terrain) are cached per (terrain, threat, target height).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit
from antmarch.planners.terrain import Terrain, bilinear_height

__all__ = [
    "DEFAULT_TARGET_HEIGHT_M",
    "Threat",
    "ThreatError",
    "exposure",
    "exposure_kernel",
    "exposure_raster",
    "hinder_factor",
    "line_of_sight",
    "los_clear",
    "threats_array",
    "viewshed",
    "visible",
]

# Height above the ground of what a sniper must see: a standing soldier's chest/head (m).
DEFAULT_TARGET_HEIGHT_M = 1.7


class ThreatError(InputError):
    """A threat zone that is not valid; the message names the field."""


@dataclass(frozen=True)
class Threat:
    """A sniper zone: where it is, how far it reaches and how strongly it hinders."""

    position: tuple[float, float]  # world (x, y) of the sniper, metres
    range: float  # horizontal reach in metres, > 0
    hinder_strength: float  # extra cost per metre walked in view (dimensionless), >= 0
    eye_height: float = 2.0  # sniper's eye above the ground, metres, >= 0
    name: str = ""

    def __post_init__(self) -> None:
        try:
            px, py = (float(v) for v in self.position)
        except (TypeError, ValueError):
            raise ThreatError(f"position: expected (x, y) in metres, got {self.position!r}") from None
        if not (math.isfinite(px) and math.isfinite(py)):
            raise ThreatError(f"position: must be finite, got {self.position!r}")
        object.__setattr__(self, "position", (px, py))
        for field, lo, strict in (
            ("range", 0.0, True),
            ("hinder_strength", 0.0, False),
            ("eye_height", 0.0, False),
        ):
            raw = getattr(self, field)
            try:
                v = float(raw)
            except (TypeError, ValueError):
                raise ThreatError(f"{field}: not a number: {raw!r}") from None
            if not math.isfinite(v) or (v <= lo if strict else v < lo):
                need = "> 0" if strict else ">= 0"
                raise ThreatError(f"{field}: must be finite and {need}, got {raw!r}")
            object.__setattr__(self, field, v)

    def check_on(self, terrain: Terrain) -> None:
        """Raise :class:`ThreatError` unless the sniper stands on ``terrain``."""
        if not bool(terrain.contains(self.position[0], self.position[1])):
            raise ThreatError(f"position: {self.position} lies outside the terrain extent {terrain.extent}")


def threats_array(terrain: Terrain, threats: Sequence[Threat]) -> np.ndarray:
    """(k, 5) float64 rows ``x, y, eye_z, range, hinder_strength`` for the kernels (eye_z absolute, m)."""
    out = np.empty((len(threats), 5))
    for i, t in enumerate(threats):
        t.check_on(terrain)
        ground = bilinear_height(terrain.heights, terrain.cell_size, *terrain.origin, *t.position)
        out[i] = (t.position[0], t.position[1], ground + t.eye_height, t.range, t.hinder_strength)
    return out


def _spacing(terrain: Terrain, spacing: float | None) -> float:
    s = 0.5 * terrain.cell_size if spacing is None else float(spacing)
    if not (math.isfinite(s) and s > 0):
        raise ThreatError(f"spacing: must be a positive number of metres, got {spacing!r}")
    return s


def line_of_sight(
    terrain: Terrain, a: Sequence[float], b: Sequence[float], spacing: float | None = None
) -> bool:
    """True when the straight line between world points ``a`` and ``b`` (x, y, z absolute, m) clears the ground."""
    terrain._check_points([a[0], b[0]], [a[1], b[1]])
    return bool(
        los_clear(
            terrain.heights,
            terrain.cell_size,
            *terrain.origin,
            *map(float, a),
            *map(float, b),
            _spacing(terrain, spacing),
        )
    )


def visible(
    terrain: Terrain,
    threat: Threat,
    x: np.ndarray,
    y: np.ndarray,
    target_height: float = DEFAULT_TARGET_HEIGHT_M,
    spacing: float | None = None,
) -> np.ndarray:
    """Bool per world point: within ``threat.range`` and in its line of sight."""
    x, y = terrain._check_points(x, y)
    arr = threats_array(terrain, [threat])
    arr[0, 4] = 1.0
    e = exposure_kernel(
        terrain.heights, terrain.cell_size, *terrain.origin, arr, x.ravel(), y.ravel(), float(target_height),
        _spacing(terrain, spacing),
    )  # fmt: skip
    return (e > 0.0).reshape(x.shape)


def exposure(
    terrain: Terrain,
    threats: Sequence[Threat],
    x: np.ndarray,
    y: np.ndarray,
    target_height: float = DEFAULT_TARGET_HEIGHT_M,
    spacing: float | None = None,
) -> np.ndarray:
    """Exposure per world point, ``sum_k hinder_strength_k * visible_k`` (exact line of sight)."""
    x, y = terrain._check_points(x, y)
    if not threats:
        return np.zeros(x.shape)
    arr = threats_array(terrain, threats)
    e = exposure_kernel(
        terrain.heights, terrain.cell_size, *terrain.origin, arr, x.ravel(), y.ravel(), float(target_height),
        _spacing(terrain, spacing),
    )  # fmt: skip
    return e.reshape(x.shape)


def hinder_factor(exposure_values: np.ndarray) -> np.ndarray:
    """Z of eq. 6 from exposure: 1 where nothing sees the point, smaller the more it is seen."""
    return 1.0 / (1.0 + np.asarray(exposure_values, dtype=np.float64))


_VIEWSHEDS: weakref.WeakKeyDictionary[Terrain, dict] = weakref.WeakKeyDictionary()


def viewshed(terrain: Terrain, threat: Threat, target_height: float = DEFAULT_TARGET_HEIGHT_M) -> np.ndarray:
    """(H, W) bool, read-only: the grid nodes ``threat`` sees. Cached per terrain, threat and target height."""
    per_terrain = _VIEWSHEDS.setdefault(terrain, {})
    key = (threat, float(target_height))
    vs = per_terrain.get(key)
    if vs is None:
        h, w = terrain.shape
        rows, cols = np.divmod(np.arange(h * w), w)
        xs, ys = terrain.node_xy(rows, cols)
        vs = visible(terrain, threat, xs, ys, target_height).reshape(h, w)
        vs.setflags(write=False)
        per_terrain[key] = vs
    return vs


def exposure_raster(
    terrain: Terrain, threats: Sequence[Threat], target_height: float = DEFAULT_TARGET_HEIGHT_M
) -> np.ndarray:
    """(H, W) exposure per grid node from the cached viewsheds; bilinear-sample it for a fast field."""
    out = np.zeros(terrain.shape)
    for t in threats:
        out += t.hinder_strength * viewshed(terrain, t, target_height)
    return out


# ---------------------------------------------------------------------- kernels
@njit(cache=True)
def los_clear(heights, cell, x0, y0, ax, ay, az, bx, by, bz, spacing):
    """Line of sight between two absolute 3D points: False if the ground rises above the line."""
    d = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2)
    n = int(math.ceil(d / spacing))
    for i in range(1, n):
        t = i / n
        z = az + t * (bz - az)
        if bilinear_height(heights, cell, x0, y0, ax + t * (bx - ax), ay + t * (by - ay)) > z:
            return False
    return True


@njit(cache=True)
def exposure_kernel(heights, cell, x0, y0, threats, xs, ys, target_height, spacing):
    """Exposure at points (xs, ys) on the ground: sum of hinder strengths of the threats that see them.

    ``threats`` is the (k, 5) array of :func:`threats_array`.
    """
    out = np.zeros(xs.shape[0])
    for i in range(xs.shape[0]):
        tz = bilinear_height(heights, cell, x0, y0, xs[i], ys[i]) + target_height
        for k in range(threats.shape[0]):
            sx = threats[k, 0]
            sy = threats[k, 1]
            if (xs[i] - sx) ** 2 + (ys[i] - sy) ** 2 > threats[k, 3] ** 2:
                continue
            if los_clear(heights, cell, x0, y0, sx, sy, threats[k, 2], xs[i], ys[i], tz, spacing):
                out[i] += threats[k, 4]
    return out
