"""The seams of a periodic corridor (``reset(options={"periodic": [x0, x1]})``): the obstacles
seen across them, and the checks that keep bodies out of obstacles and apart across them.

The corridor is the strip x0 <= x < x1 closed on itself in x, so distances are taken to the
nearest image (the minimum-image metric). An obstacle of the strip near x0 is felt by a body
just left of x1, and the other way round: the kernels' walls hold, beside the obstacles, their
copies shifted by the period L = x1 - x0 (:func:`seam_images`), so a body is stopped at an
obstacle across the seam as at any other, and the wrap (x >= x1 comes back at x - L) never
lands it inside one. An obstacle across a seam, or outside the strip within a body's reach of
a seam (it would be felt from one side of the seam only), is refused (:func:`check_seams`).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box

from antmarch.planners.errors import InputError

__all__ = ["check_seam_start", "check_seams", "seam_clear_area", "seam_images", "seam_offset"]


def seam_images(polygons: list[np.ndarray], period: tuple[float, float], reach: float) -> list[np.ndarray]:
    """The copies, shifted by +L or -L, of the strip's obstacles that come within ``reach`` (m)
    of the strip: a copy lies wholly beyond a seam, so it is felt only across it."""
    x0, x1 = period
    length = x1 - x0
    out = []
    for poly in polygons:
        lo, hi = float(poly[:, 0].min()), float(poly[:, 0].max())
        if lo < x0 or hi > x1:
            continue  # outside the strip: check_seams refuses one near a seam, and none reaches the rest
        for shift in (length, -length):
            if lo + shift <= x1 + reach and hi + shift >= x0 - reach:
                out.append(np.ascontiguousarray(poly + np.array([shift, 0.0])))
    return out


def check_seams(scene, period: tuple[float, float], reach: float) -> None:
    """InputError naming ``periodic[i]`` if an obstacle crosses the seam x = ``period[i]``, or
    lies outside the strip within ``reach`` (m) of it."""
    ymin, ymax = scene.bounds[1], scene.bounds[3]
    for i, x in enumerate(period):
        seam = LineString([(x, ymin), (x, ymax)])
        for o in scene.obstacles:
            poly = Polygon(o.polygon)
            if poly.intersects(seam):
                raise InputError(f"periodic[{i}]: the seam x = {x} crosses obstacle {o.name!r}")
            lo, hi = float(o.polygon[:, 0].min()), float(o.polygon[:, 0].max())
            outside = hi <= period[0] or lo >= period[1]
            if outside and poly.distance(seam) < reach:
                raise InputError(
                    f"periodic[{i}]: obstacle {o.name!r} lies outside the corridor {poly.distance(seam):.3g} m "
                    f"from the seam x = {x}, within a body's reach ({reach:.3g} m): it would be felt on one "
                    f"side of the seam only; move the seam or the obstacle"
                )


def seam_offset(dx: np.ndarray, period: tuple[float, float]) -> np.ndarray:
    """x offsets (m) as the shortest across the seam (the minimum image)."""
    length = period[1] - period[0]
    return dx - length * np.round(dx / length)


def check_seam_start(
    pts: np.ndarray, polygons: list[np.ndarray], period: tuple[float, float], radius: float, names: list[str]
) -> None:
    """InputError naming ``periodic`` and the agent if a start position, measured across a seam,
    is less than ``radius`` from an obstacle or less than 2 ``radius`` from another body."""
    images = seam_images(polygons, period, 2.0 * radius)
    if images:
        d = shapely.distance(shapely.points(pts), shapely.union_all([Polygon(p) for p in images]))
        hit = np.flatnonzero(d < radius - 1e-9)
        if len(hit):
            i = int(hit[0])
            raise InputError(
                f"periodic: {names[i]!r} starts at {pts[i].tolist()}, {d[i]:.3g} m across the seam from an "
                f"obstacle, less than the body radius {radius} m"
            )
    x0, x1 = period
    west = np.flatnonzero(pts[:, 0] < x0 + 2.0 * radius)
    east = np.flatnonzero(pts[:, 0] >= x1 - 2.0 * radius)
    for i in west:
        dx = seam_offset(pts[east, 0] - pts[i, 0], period)
        d = np.hypot(dx, pts[east, 1] - pts[i, 1])
        # pairs not across the seam are measured where the positions are placed
        across = np.abs(pts[east, 0] - pts[i, 0]) > 0.5 * (x1 - x0)
        bad = np.flatnonzero(across & (d < 2.0 * radius - 1e-9))
        if len(bad):
            j = int(east[bad[0]])
            raise InputError(
                f"periodic: {names[j]!r} at {pts[j].tolist()} overlaps {names[i]!r} at {pts[i].tolist()} "
                f"across the seam: centres {d[bad[0]]:.3g} m apart, bodies need 2 * radius = {2 * radius} m"
            )


def seam_clear_area(area, polygons: list[np.ndarray], period: tuple[float, float], keep: float, sep: float):
    """``area`` (shapely) less the obstacles across the seams grown by ``keep`` (m) and less a
    strip of ``sep`` / 2 (m) along each seam, so that points of it ``sep`` apart within the
    area are ``sep`` apart across the seams too."""
    x0, x1 = period
    _, ymin, _, ymax = area.bounds if not area.is_empty else (0.0, 0.0, 0.0, 0.0)
    out = area.intersection(box(x0 + 0.5 * sep, ymin - 1.0, x1 - 0.5 * sep, ymax + 1.0))
    images = seam_images(polygons, period, keep + sep)
    if images:
        out = out.difference(shapely.union_all([Polygon(p).buffer(keep) for p in images]))
    return out
