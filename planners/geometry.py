"""Geometry of the 2D free space: the region a path may use, and numba tests on it.

The free space is the bounds (shrunk by the clearance) minus the obstacles (grown by the
clearance). It is stored as flat rings (``ring_xy`` with offsets ``ring_off``), oriented
so that the free region lies to the left of every edge. A point is free when it lies on
the boundary or inside an odd number of rings (even-odd rule), which handles holes and
disconnected parts alike. Segments are tested by splitting them where they meet the
boundary and testing the middle of every piece; a piece that runs along an edge or
touches a vertex is free, a piece inside an obstacle is not.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import ArrayLike
from shapely.geometry import MultiPolygon, Point, Polygon, box

from antmarch.planners.jit import njit
from antmarch.planners.result import PlanError
from antmarch.planners.rings import _disjoint_rings, _point_segment_distance
from antmarch.planners.validation import is_number

__all__ = [
    "CLEARANCE_JOINS",
    "CLEARANCE_QUAD_SEGS",
    "MAX_SPAN",
    "MITRE_LIMIT",
    "REL_TOL",
    "coordinate_tolerance",
    "FreeSpace",
    "build_free_space",
    "check_bounds",
    "check_span",
    "check_point",
    "check_polygons",
    "free_space",
    "path_length",
    "point_free",
    "segment_clear",
    "segment_free",
    "segments_free",
]

# A clearance buffer is approximated by a polygon with this many segments per quarter
# circle, grown so that its edges (not only its vertices) keep the clearance.
CLEARANCE_QUAD_SEGS = 4
# The joins a clearance buffer may have: "round" (above: about 5 vertices per corner) or
# "mitre" (edges moved out by the clearance, corners sharp, one vertex per convex corner; a
# corner sharper than MITRE_LIMIT is cut square MITRE_LIMIT x clearance from it, so the
# buffer still holds the clearance's disk around every corner).
CLEARANCE_JOINS = ("round", "mitre")
MITRE_LIMIT = 2.0
# The default join: "mitre" keeps the whole clearance (the round polygon's chords cut into it at
# corners) with one vertex per corner, so a grown scene plans about as fast as a bare one.
DEFAULT_CLEARANCE_JOIN = "mitre"

# Length tolerance of the geometry tests, relative to the scene's scale (see coordinate_tolerance).
REL_TOL = 1e-9
# Coordinates must resolve the scene to this fraction of its scale, or it is refused.
_MIN_RESOLUTION = 1e-7
_ULPS = 64  # float64 steps of the largest coordinate that the tolerance is never below
# The largest span of a scene's bounds: its squares (areas, squared distances) stay below 1e300.
MAX_SPAN = 1e150


def coordinate_tolerance(
    bounds: Sequence[float], arrays: Sequence[ArrayLike], units: str = "m", field: str = "bounds"
) -> float:
    """The length tolerance of a scene, in its units; ValueError if float64 cannot resolve it.

    The scale ``L`` is the span of the bounds, but at most 1000 times the span of the
    geometry (``arrays``: polygons and points), so that a vast floor around small obstacles
    does not make the tolerance as large as they are. The tolerance is ``REL_TOL * L``,
    and never below 64 float64 steps of the largest coordinate, so that it does not depend
    on where the origin is. A span past :data:`MAX_SPAN` is a ``ValueError`` naming ``field``: its
    areas and squared distances would overflow. Coordinates so far from the origin that those steps exceed
    ``1e-7 * L`` cannot hold the scene's geometry (the station 1e12 m from the origin is
    stepped by 1.2e-4 m): that is a ``ValueError`` naming ``field``.
    """
    b = np.asarray(bounds, dtype=np.float64)
    span = _span(b)
    if not math.isfinite(span):
        raise PlanError(f"{field}: the span of the bounds {b.tolist()} overflows float64")
    pts = [np.asarray(a, dtype=np.float64).reshape(-1, 2) for a in arrays]
    pts = [p for p in pts if len(p)]
    mag = float(np.abs(b).max())
    scale = span
    if pts:
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        with np.errstate(over="ignore", invalid="ignore"):
            g = float((hi - lo).max())
        if math.isfinite(g) and g > 0:
            scale = min(span, 1e3 * g)
        mag = max(mag, float(np.abs(allp).max()))
    step = _ULPS * float(np.spacing(mag))
    if not math.isfinite(step) or step > _MIN_RESOLUTION * scale:
        reach = _MIN_RESOLUTION * scale / (_ULPS * np.finfo(np.float64).eps)
        raise PlanError(
            f"{field}: coordinates reach {mag:.3g} {units}, where float64 steps by {np.spacing(mag):.2g} {units}; "
            f"a scene of scale {scale:.3g} {units} needs them within about {reach:.2g} {units} of the origin "
            "(move the origin into the scene)"
        )
    _refuse_past_max_span(span, b, units, field)
    return max(REL_TOL * scale, step)


def _span(b: np.ndarray) -> float:
    """The longer side of bounds ``b`` (float64 [xmin, ymin, xmax, ymax]); inf when it overflows."""
    with np.errstate(over="ignore", invalid="ignore"):
        return float(max(b[2] - b[0], b[3] - b[1]))


def check_span(bounds: Sequence[float], units: str = "m", field: str = "bounds") -> None:
    """ValueError naming ``field`` when the span of ``bounds`` is past :data:`MAX_SPAN`, where the
    scene's areas and squared distances overflow float64 (geometry built on them goes wrong
    without a word: a buffer comes out empty, a polygon self-intersecting)."""
    b = np.asarray(bounds, dtype=np.float64)
    _refuse_past_max_span(_span(b), b, units, field)


def _refuse_past_max_span(span: float, b: np.ndarray, units: str, field: str) -> None:
    if not span <= MAX_SPAN:  # also true for inf and NaN
        raise PlanError(
            f"{field}: the span of the bounds {b.tolist()} is past {MAX_SPAN:g} {units}, "
            "where areas and squared distances overflow float64"
        )


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """The closed region a path may use, with flat rings for the numba kernels."""

    bounds: tuple[float, float, float, float]  # scene bounds [xmin, ymin, xmax, ymax]
    clearance: float  # distance kept from obstacles and border, scene units
    ring_xy: np.ndarray  # (N, 2) float64, ring vertices, free region on the left
    ring_off: np.ndarray  # (R + 1,) int64, ring r is ring_xy[ring_off[r]:ring_off[r + 1]]
    eps: float  # length tolerance, scene units
    _region: list = field(default_factory=list, repr=False)  # shapely region, built on first use

    @property
    def region(self) -> Polygon | MultiPolygon:
        """The free region as a shapely geometry."""
        if not self._region:
            rings = [
                self.ring_xy[self.ring_off[r] : self.ring_off[r + 1]] for r in range(len(self.ring_off) - 1)
            ]
            # the fast path's rings are the border (first) and disjoint holes
            self._region.append(Polygon(rings[0], rings[1:]))
        return self._region[0]

    def contains(self, point: np.ndarray) -> bool:
        """True when ``point`` lies in the closed free region."""
        p = np.asarray(point, dtype=np.float64)
        return bool(point_free(p[0], p[1], self.ring_xy, self.ring_off, self.eps))

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the segment ``a``-``b`` enters no obstacle interior."""
        (ax, ay), (bx, by) = (map(float, a), map(float, b))
        buf = np.empty(2 * len(self.ring_xy) + 2)
        return bool(segment_free(ax, ay, bx, by, self.ring_xy, self.ring_off, self.eps, buf))

    def path_free(self, path: np.ndarray) -> bool:
        """True when every leg of ``path`` ((n, 2)) stays in the free region."""
        path = np.asarray(path, dtype=np.float64)
        if len(path) == 1:
            return self.contains(path[0])
        ok = segments_free(path[:-1], path[1:], self.ring_xy, self.ring_off, self.eps)
        return bool(np.all(ok))

    def reflex_vertices(self) -> np.ndarray:
        """Indices into ``ring_xy`` of the vertices where the free angle exceeds 180 deg.

        These are the obstacle corners a shortest path can bend around.
        """
        return _reflex_vertices(self.ring_xy, self.ring_off, self.eps)


def check_polygons(polygons: Sequence[ArrayLike]) -> list[np.ndarray]:
    """Validate obstacle polygons: each a finite (k, 2) array with k >= 3 (float64)."""
    out = []
    for i, poly in enumerate(polygons):
        try:
            arr = np.asarray(poly, dtype=np.float64)
        except (TypeError, ValueError):
            raise PlanError(f"polygons[{i}]: expected a (k, 2) array of numbers, got {poly!r}") from None
        if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 3:
            raise PlanError(f"polygons[{i}]: expected a (k, 2) array with k >= 3, got shape {arr.shape}")
        # a sum is finite only if every term is (a huge but finite one then takes the exact test)
        if not math.isfinite(arr.sum()) and not np.isfinite(arr).all():
            raise PlanError(f"polygons[{i}]: coordinates must be finite")
        out.append(arr)
    return out


def check_bounds(bounds: Sequence[float]) -> tuple[float, float, float, float]:
    """Validate ``bounds`` ``[xmin, ymin, xmax, ymax]``."""
    try:
        b = np.asarray(bounds, dtype=np.float64)
    except (TypeError, ValueError):
        raise PlanError(f"bounds: expected finite [xmin, ymin, xmax, ymax], got {bounds!r}") from None
    if b.shape != (4,) or not np.all(np.isfinite(b)) or not (b[2] > b[0] and b[3] > b[1]):
        raise PlanError(f"bounds: expected finite [xmin, ymin, xmax, ymax] with max > min, got {bounds!r}")
    if not math.isfinite(_span(b)):
        raise PlanError(f"bounds: the span of {b.tolist()} overflows float64")
    return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))


def check_point(value: ArrayLike, field_name: str) -> np.ndarray:
    """Validate a 2D point; returns a writable float64 copy."""
    try:
        p = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise PlanError(f"{field_name}: expected a finite [x, y], got {value!r}") from None
    if p.shape != (2,) or not (math.isfinite(p[0]) and math.isfinite(p[1])):
        raise PlanError(f"{field_name}: expected a finite [x, y], got {value!r}")
    return p


def free_space(
    polygons: Sequence[ArrayLike],
    bounds: Sequence[float],
    clearance: float = 0.0,
    keep: Sequence[ArrayLike] = (),
    join: str = DEFAULT_CLEARANCE_JOIN,
) -> FreeSpace:
    """Build the free space of ``polygons`` inside ``bounds`` for a body of radius ``clearance``.

    ``join`` shapes the grown corners (``CLEARANCE_JOINS``): "mitre" (the default) keeps one
    vertex per convex corner, so the MAKLINK graph has about as many links as without a
    clearance (a round corner's vertices each add links), at the cost of a wider berth round
    sharp corners;
    "round" approximates the round buffer.

    With ``clearance > 0`` the obstacles are grown by it and the bounds shrunk by it. The
    "round" polygon keeps a little less than the clearance at corners (GEOS spreads the arc
    over its own segments); "mitre" keeps all of it. The points in ``keep`` (start and goal) must stay
    reachable: one that lies at ``>= clearance`` from the obstacles but inside the polygonal
    approximation of the buffer is joined to the free region by a small disk reaching the
    nearest free point (there the clearance may drop by the approximation error).
    """
    return build_free_space(check_polygons(polygons), check_bounds(bounds), clearance, keep, join)


def build_free_space(
    polys: list[np.ndarray],
    bounds: tuple[float, float, float, float],
    clearance: float,
    keep: Sequence[ArrayLike],
    join: str = DEFAULT_CLEARANCE_JOIN,
) -> FreeSpace:
    """:func:`free_space` on polygons and bounds already checked by ``check_polygons``/``check_bounds``."""
    if not (is_number(clearance) and clearance >= 0):
        raise PlanError(f"clearance: expected a number >= 0, got {clearance!r}")
    if join not in CLEARANCE_JOINS:
        raise PlanError(f"clearance_join: expected one of {', '.join(CLEARANCE_JOINS)}, got {join!r}")
    xmin, ymin, xmax, ymax = bounds
    c = float(clearance)
    eps = coordinate_tolerance(bounds, [*polys, *keep])
    if 2 * c >= min(xmax - xmin, ymax - ymin):
        raise PlanError(f"clearance: {c} leaves no room inside the bounds {list(bounds)}")
    if c == 0:
        fast = _disjoint_rings(polys, bounds, eps)
        if fast is not None:
            return FreeSpace(bounds, c, fast[0], fast[1], eps)
    outer = box(xmin + c, ymin + c, xmax - c, ymax - c)
    shapes = [Polygon(p) for p in polys]
    for i, s in enumerate(shapes):
        if not s.is_valid or s.area <= 0:
            raise PlanError(f"polygons[{i}]: not a simple polygon ({shapely.is_valid_reason(s)})")
    if c > 0:
        blocked = shapely.union_all([_grow(s, c, join) for s in shapes])
    else:
        blocked = shapely.union_all(shapes) if shapes else Polygon()
    region = outer.difference(blocked) if not blocked.is_empty else outer
    for p in keep:
        pt = Point(p)
        if c > 0 and region.distance(pt) > 0:
            exact = min((s.distance(pt) for s in shapes), default=math.inf)
            if exact >= c * (1 - 1e-9) and outer.covers(pt):
                reach = region.distance(pt)
                region = region.union(pt.buffer(reach * 1.01 + eps, quad_segs=8).intersection(outer))
    region = shapely.normalize(shapely.make_valid(region))
    ring_xy, ring_off = _rings(region)
    return FreeSpace(bounds, c, ring_xy, ring_off, eps, [region])


def _grow(shape: Polygon, c: float, join: str) -> Polygon:
    """``shape`` grown by the clearance ``c`` (``join``: round or mitre corners)."""
    if join == "mitre":
        return shape.buffer(c, join_style="mitre", mitre_limit=MITRE_LIMIT)
    return shape.buffer(c / math.cos(math.pi / (4 * CLEARANCE_QUAD_SEGS)), quad_segs=CLEARANCE_QUAD_SEGS)


def _rings(region) -> tuple[np.ndarray, np.ndarray]:
    parts = list(region.geoms) if hasattr(region, "geoms") else [region]
    pieces = []
    for part in parts:
        if not isinstance(part, Polygon) or part.is_empty:
            continue
        part = shapely.geometry.polygon.orient(part, sign=1.0)  # exterior CCW, holes CW: free on the left
        for ring in [part.exterior, *part.interiors]:
            xy = np.asarray(ring.coords, dtype=np.float64)[:-1]
            pieces.append(xy)
    if not pieces:
        raise PlanError("free space: the obstacles cover the whole bounds")
    off = np.zeros(len(pieces) + 1, dtype=np.int64)
    off[1:] = np.cumsum([len(p) for p in pieces])
    return np.ascontiguousarray(np.vstack(pieces)), off


def path_length(path: np.ndarray) -> float:
    """Sum of the Euclidean lengths of the legs of ``path`` ((n, 2))."""
    path = np.asarray(path, dtype=np.float64)
    if len(path) < 2:
        return 0.0
    d = np.diff(path, axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


@njit(cache=True)
def point_free(px, py, ring_xy, ring_off, eps):
    """True when (px, py) is on the boundary or inside the free region (even-odd rule)."""
    inside = False
    for r in range(len(ring_off) - 1):
        s = ring_off[r]
        e = ring_off[r + 1]
        n = e - s
        for k in range(n):
            ax = ring_xy[s + k, 0]
            ay = ring_xy[s + k, 1]
            bx = ring_xy[s + (k + 1) % n, 0]
            by = ring_xy[s + (k + 1) % n, 1]
            near = (
                min(ax, bx) - eps <= px <= max(ax, bx) + eps and min(ay, by) - eps <= py <= max(ay, by) + eps
            )
            if near and _point_segment_distance(px, py, ax, ay, bx, by) <= eps:
                return True
            if (ay > py) != (by > py):
                x = ax + (py - ay) * (bx - ax) / (by - ay)
                if x > px:
                    inside = not inside
    return inside


@njit(cache=True)
def _split_params(ax, ay, bx, by, ring_xy, ring_off, eps, buf):
    """Parameters t in [0, 1] where segment a-b meets the boundary, sorted, in buf[:count].

    Returns -1 as soon as the segment crosses an edge at an inner point of both: it then
    passes into an obstacle, and nothing else needs testing.
    """
    dx = bx - ax
    dy = by - ay
    ll = dx * dx + dy * dy
    count = 0
    buf[count] = 0.0
    count += 1
    buf[count] = 1.0
    count += 1
    if ll <= 0.0:
        return count
    lab = math.sqrt(ll)
    lox = min(ax, bx) - eps
    hix = max(ax, bx) + eps
    loy = min(ay, by) - eps
    hiy = max(ay, by) + eps
    for r in range(len(ring_off) - 1):
        s = ring_off[r]
        e = ring_off[r + 1]
        n = e - s
        for k in range(n):
            px = ring_xy[s + k, 0]
            py = ring_xy[s + k, 1]
            qx = ring_xy[s + (k + 1) % n, 0]
            qy = ring_xy[s + (k + 1) % n, 1]
            if max(px, qx) < lox or min(px, qx) > hix or max(py, qy) < loy or min(py, qy) > hiy:
                continue  # the boxes do not meet
            # signed distances of the edge's ends from the segment's line
            sp = (dx * (py - ay) - dy * (px - ax)) / lab
            sq = (dx * (qy - ay) - dy * (qx - ax)) / lab
            if (sp > eps and sq > eps) or (sp < -eps and sq < -eps):
                continue  # the edge lies wholly on one side
            ex = qx - px
            ey = qy - py
            lpq = math.sqrt(ex * ex + ey * ey)
            if lpq > 0.0 and abs(sp) > eps and abs(sq) > eps:
                sa = (ex * (ay - py) - ey * (ax - px)) / lpq
                sb = (ex * (by - py) - ey * (bx - px)) / lpq
                if (sa > eps and sb < -eps) or (sa < -eps and sb > eps):
                    return -1  # a proper crossing
            # a vertex on the segment splits it (touching, or the start of a collinear run)
            if abs(sp) <= eps and _point_segment_distance(px, py, ax, ay, bx, by) <= eps:
                buf[count] = min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / ll))
                count += 1
            den = dx * ey - dy * ex
            if den != 0.0:
                t = ((px - ax) * ey - (py - ay) * ex) / den
                u = ((px - ax) * dy - (py - ay) * dx) / den
                if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                    buf[count] = t
                    count += 1
    # insertion sort: few contacts, and numba's sort would cost seconds of compiling
    for i in range(1, count):
        t = buf[i]
        j = i - 1
        while j >= 0 and buf[j] > t:
            buf[j + 1] = buf[j]
            j -= 1
        buf[j + 1] = t
    return count


@njit(cache=True)
def segment_free(ax, ay, bx, by, ring_xy, ring_off, eps, buf):
    """True when segment a-b stays in the closed free region (may touch or follow walls).

    ``buf`` is scratch space of at least ``2 * len(ring_xy) + 2`` floats.
    """
    count = _split_params(ax, ay, bx, by, ring_xy, ring_off, eps, buf)
    if count < 0:
        return False
    if ax == bx and ay == by:
        return point_free(ax, ay, ring_xy, ring_off, eps)
    # between two boundary contacts a piece lies wholly in or out: its middle tells
    for i in range(count - 1):
        t0 = buf[i]
        t1 = buf[i + 1]
        if t1 - t0 <= 1e-12:
            continue
        tm = 0.5 * (t0 + t1)
        if not point_free(ax + tm * (bx - ax), ay + tm * (by - ay), ring_xy, ring_off, eps):
            return False
    return True


@njit(cache=True)
def segment_clear(ax, ay, bx, by, ring_xy, ring_off, eps, buf):
    """True when the open segment a-b lies in the interior of the free region.

    The end points may lie on the boundary; nothing between them may touch it. MAKLINK
    free links must pass this test.
    """
    dx = bx - ax
    dy = by - ay
    length = math.sqrt(dx * dx + dy * dy)
    if length <= 2.0 * eps:
        return False
    count = _split_params(ax, ay, bx, by, ring_xy, ring_off, eps, buf)
    if count < 0:
        return False
    tol = 2.0 * eps / length
    for i in range(count):
        if tol < buf[i] < 1.0 - tol:
            return False
    mx = 0.5 * (ax + bx)
    my = 0.5 * (ay + by)
    if not point_free(mx, my, ring_xy, ring_off, eps):
        return False
    # the middle must be strictly inside, not along a wall
    for r in range(len(ring_off) - 1):
        s = ring_off[r]
        e = ring_off[r + 1]
        n = e - s
        for k in range(n):
            d = _point_segment_distance(
                mx,
                my,
                ring_xy[s + k, 0],
                ring_xy[s + k, 1],
                ring_xy[s + (k + 1) % n, 0],
                ring_xy[s + (k + 1) % n, 1],
            )
            if d <= eps:
                return False
    return True


def segments_free(
    a: ArrayLike, b: ArrayLike, ring_xy: np.ndarray, ring_off: np.ndarray, eps: float
) -> np.ndarray:
    """``segment_free`` for each row pair of ``a`` and ``b`` ((n, 2) each); (n,) bool."""
    # one array type for the kernel, whatever views come in, so it is compiled once
    a = np.require(a, np.float64, ["C", "W"])
    b = np.require(b, np.float64, ["C", "W"])
    return _segments_free(a, b, ring_xy, ring_off, float(eps))


@njit(cache=True)
def _segments_free(a, b, ring_xy, ring_off, eps):
    n = a.shape[0]
    out = np.empty(n, dtype=np.bool_)
    buf = np.empty(2 * ring_xy.shape[0] + 2)
    for i in range(n):
        out[i] = segment_free(a[i, 0], a[i, 1], b[i, 0], b[i, 1], ring_xy, ring_off, eps, buf)
    return out


@njit(cache=True)
def _reflex_vertices(ring_xy, ring_off, eps):
    out = np.empty(ring_xy.shape[0], dtype=np.int64)
    count = 0
    for r in range(len(ring_off) - 1):
        s = ring_off[r]
        e = ring_off[r + 1]
        n = e - s
        for k in range(n):
            i_prev = s + (k - 1 + n) % n
            i = s + k
            i_next = s + (k + 1) % n
            d1x = ring_xy[i, 0] - ring_xy[i_prev, 0]
            d1y = ring_xy[i, 1] - ring_xy[i_prev, 1]
            d2x = ring_xy[i_next, 0] - ring_xy[i, 0]
            d2y = ring_xy[i_next, 1] - ring_xy[i, 1]
            cross = d1x * d2y - d1y * d2x
            norm = math.sqrt(d1x * d1x + d1y * d1y) * math.sqrt(d2x * d2x + d2y * d2y)
            # free region on the left: a right turn is a corner that juts into it
            if cross < -1e-12 * norm:
                out[count] = i
                count += 1
    return out[:count]
