"""Where the groups start: columns laid along a serpentine in the spawn regions.

Each spawn region (the scene's, or a square around S when it has none) is cut, inside the
free space, into horizontal lanes ``lane_spacing`` apart, walked left to right, then right to
left, and so on: a serpentine. A group is a stretch of it: the leader at the front and each
follower behind the one before at its own spacing along the lanes. Bodies on one lane are at
least the least spacing apart and lanes are ``lane_spacing`` apart, so no two overlap.

Groups are shared among the regions in proportion to their lane length. A region whose lanes
are too short for its groups at the largest spacings grows by ``grow_step`` (within the free
space) until they fit; if the whole free space is too small, that is an error. At reset the
lane length left over is shared out at random between the gaps in front of each group, so
the groups' places are drawn from the env's generator.

``reset(options=...)`` may place the people instead (see the env's docstring):
:func:`check_positions` validates explicit positions, and :func:`random_positions` draws them
uniformly over given regions at a least separation, from the env's generator. An inflow
source lets each person in at a random free spot of its region (:func:`inflow_spot`).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box

from antmarch.envs.common.naming import GroupLayout
from antmarch.envs.crowd.seams import seam_offset
from antmarch.envs.evacuation.params import SpawnParams
from antmarch.envs.scene import Scene, number_array
from antmarch.planners.budget import MAX_GROWTHS, MAX_LANES, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit

__all__ = ["Spawner", "check_positions", "free_space", "inflow_spot", "random_positions"]

# Candidate points drawn per round of random placement, per person still to place.
_DRAWS_PER_PERSON = 8
# Rounds of random placement before the crowd is declared not to fit.
_ROUNDS = 400
# m: columns this much longer than their lanes still fit (rounding of the arc lengths)
_LANE_EPS = 1e-9
# Random spots tried per step for a person an inflow source lets in.
_INFLOW_TRIES = 50
# Random sequential placement jams when the discs of diameter sep cover this fraction of the
# plane (Feder 1980).
_JAM_COVERAGE = 0.547
# A crowd more than this many times the jam estimate of its regions is refused before any
# placement: the placement itself has reached at most 1.05 times the estimate (a strip thinner
# than sep, where the people line up), and about 0.9 to 1 times it in squares and corridors.
_JAM_MARGIN = 1.25
# A piece of the regions smaller than this many discs of diameter sep is counted at what it
# could hold at all (its discs cannot overlap), not at the jam estimate: a speck holds one person.
_SMALL_PIECE = 20.0


def free_space(scene: Scene, keep: float, fire_reach: float, fires=None, exits=None):
    """Where a body's centre may start: the bounds less ``keep``, without the obstacles, the fires
    (``fires``, default the scene's, grown by ``fire_reach`` too) and the exits (default the
    scene's), each grown by ``keep``."""
    fires = scene.fires if fires is None else fires
    exits = scene.exits if exits is None else exits
    free = box(*scene.bounds).buffer(-keep, join_style="mitre")
    blocked = [Polygon(p).buffer(keep) for p in scene.polygons]
    blocked += [Polygon(f.polygon).buffer(keep + fire_reach) for f in fires]
    blocked += [Polygon(e.polygon).buffer(keep) for e in exits]
    if blocked:
        free = free.difference(shapely.union_all(blocked))
    return free


@njit(cache=True, error_model="numpy")
def _closest_pair_below(pts, d):
    """Indices (i, j) of a pair of points closer than ``d``, or (-1, -1): a sweep along x."""
    order = np.argsort(pts[:, 0], kind="mergesort")
    n = pts.shape[0]
    d2 = d * d
    for a in range(n):
        i = order[a]
        for b in range(a + 1, n):
            j = order[b]
            dx = pts[j, 0] - pts[i, 0]
            if dx >= d:
                break
            dy = pts[j, 1] - pts[i, 1]
            if dx * dx + dy * dy < d2:
                return min(i, j), max(i, j)
    return -1, -1


@njit(cache=True, error_model="numpy")
def _accept(cand, placed, m, need, sep, x0, y0, nx, ny, head, nxt):
    """Dart throwing: take the points of ``cand`` in order that are ``sep`` clear of every placed
    one (``placed[:m]``, hashed in a grid of cell ``sep``: ``head`` per cell, ``nxt`` per point),
    until ``need`` are placed; returns the new count."""
    sep2 = sep * sep
    for c in range(cand.shape[0]):
        if m >= need:
            break
        x = cand[c, 0]
        y = cand[c, 1]
        cx = min(max(int((x - x0) / sep), 0), nx - 1)
        cy = min(max(int((y - y0) / sep), 0), ny - 1)
        ok = True
        for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                q = head[gy * nx + gx]
                while q >= 0:
                    dx = placed[q, 0] - x
                    dy = placed[q, 1] - y
                    if dx * dx + dy * dy < sep2:
                        ok = False
                        break
                    q = nxt[q]
                if not ok:
                    break
            if not ok:
                break
        if ok:
            placed[m, 0] = x
            placed[m, 1] = y
            nxt[m] = head[cy * nx + cx]
            head[cy * nx + cx] = m
            m += 1
    return m


def _room(area, sep: float) -> float:
    """How many people random placement can put ``sep`` apart in ``area``, at most (an estimate
    with a margin): the discs of diameter sep around the centres lie in the area grown by
    sep / 2, without overlapping; a large piece holds _JAM_MARGIN times the jam estimate of that
    grown area, a small one as many discs as would cover it."""
    pieces = np.asarray(getattr(area, "geoms", [area]), dtype=object)
    discs = shapely.area(shapely.buffer(pieces, 0.5 * sep)) / (np.pi * sep * sep / 4)
    return float(np.where(discs < _SMALL_PIECE, discs, _JAM_MARGIN * _JAM_COVERAGE * discs).sum())


def random_positions(rng: np.random.Generator, area, n: int, sep: float, what: str) -> np.ndarray:
    """(n, 2) points uniform over ``area`` (a shapely geometry), each ``sep`` from the others.

    Candidates are drawn from ``rng`` uniformly over the area's bounding box, those outside it
    dropped, and taken in order if clear of those placed (random sequential placement). A crowd
    well beyond what the area holds when the placement jams is refused before any draw, and one
    that does not fit after many draws too: an InputError naming ``what``, the option at fault.
    """
    if area.is_empty or area.area <= 0:
        raise InputError(f"{what}: the regions hold no free space a body can start in")
    room = _room(area, sep)
    if n > room:
        density = _JAM_COVERAGE / (np.pi * sep * sep / 4)
        raise InputError(
            f"{what}: only up to about {room:.0f} of {n} people fit at min_separation {sep} m in {area.area:.4g} m² "
            f"of free space in the regions (random placement jams near {density:.3g} P/m²); give larger "
            "regions, a smaller min_separation, or explicit positions"
        )
    xmin, ymin, xmax, ymax = area.bounds
    nx = max(1, int((xmax - xmin) / sep) + 1)
    ny = max(1, int((ymax - ymin) / sep) + 1)
    check_budget(
        nx * ny,
        4_000_000,
        f"min_separation: {sep} m over regions {xmax - xmin:.4g} x {ymax - ymin:.4g} m",
        "grid cells",
    )
    head = np.full(nx * ny, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    placed = np.empty((n, 2))
    m = 0
    for _ in range(_ROUNDS):
        if m >= n:
            break
        k = _DRAWS_PER_PERSON * (n - m) + 16
        cand = np.column_stack([rng.uniform(xmin, xmax, k), rng.uniform(ymin, ymax, k)])
        cand = np.ascontiguousarray(cand[shapely.contains_xy(area, cand[:, 0], cand[:, 1])])
        m = _accept(cand, placed, m, n, sep, xmin, ymin, nx, ny, head, nxt)
    if m < n:
        raise InputError(
            f"{what}: only {m} of {n} people fit at min_separation {sep} m in {area.area:.4g} m² of free "
            f"space in the regions (random placement jams near {0.547 / (np.pi * sep * sep / 4):.3g} P/m²); "
            "give larger regions, a smaller min_separation, or explicit positions"
        )
    return placed


def _nearest(pts: np.ndarray, pt: np.ndarray, period: tuple[float, float] | None) -> float:
    """The distance (m) from ``pt`` to the nearest of ``pts``, across the seams when periodic."""
    dx = pts[:, 0] - pt[0]
    if period is not None:
        dx = seam_offset(dx, period)
    return float(np.hypot(dx, pts[:, 1] - pt[1]).min())


def inflow_spot(
    rng: np.random.Generator, area, walking: np.ndarray, sep: float, period: tuple[float, float] | None
) -> np.ndarray | None:
    """Where an inflow source lets the next person in: a uniform random spot of ``area`` at least
    ``sep`` (m) from every one of ``walking`` (k, 2), across the seams of the periodic corridor
    ``period`` (x0, x1) if there is one; None if none of its ``_INFLOW_TRIES`` (50) draws is free."""
    x0, y0, x1, y1 = area.bounds
    for _ in range(_INFLOW_TRIES):
        pt = rng.uniform((x0, y0), (x1, y1))
        if shapely.contains_xy(area, pt[0], pt[1]) and (
            not len(walking) or _nearest(walking, pt, period) >= sep
        ):
            return pt
    return None


def check_positions(scene: Scene, positions, n: int, radius: float, names: list[str]) -> np.ndarray:
    """Explicit start positions, (n, 2), checked: finite, a radius inside the bounds and clear of
    the obstacles, and no two bodies overlapping (centres at least 2 radii apart)."""
    # numbers only: numpy would read "20", True and 2+0j as numbers; the checks of non-finite
    # values below name the agent
    pts = number_array(positions, "positions", depth=2, finite=False)
    if pts.shape != (n, 2):
        raise InputError(
            f"positions: expected an ({n}, 2) array, one [x, y] per agent, got shape {pts.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
    if len(bad):
        raise InputError(f"positions[{bad[0]}] ({names[bad[0]]}): not finite, got {pts[bad[0]].tolist()}")
    b = scene.bounds
    out = (pts[:, 0] < b[0] + radius) | (pts[:, 0] > b[2] - radius)
    out |= (pts[:, 1] < b[1] + radius) | (pts[:, 1] > b[3] - radius)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise InputError(
            f"positions[{i}] ({names[i]}): {pts[i].tolist()} is not a radius ({radius} m) inside the bounds {list(b)}"
        )
    if scene.obstacles:
        walls = shapely.union_all([Polygon(p) for p in scene.polygons])
        d = shapely.distance(shapely.points(pts), walls)
        hit = np.flatnonzero(d < radius - 1e-9)
        if len(hit):
            i = int(hit[0])
            raise InputError(
                f"positions[{i}] ({names[i]}): {pts[i].tolist()} is {d[i]:.3g} m from an obstacle, "
                f"less than the body radius {radius} m"
            )
    i, j = _closest_pair_below(pts, 2.0 * radius - 1e-9)
    if i >= 0:
        raise InputError(
            f"positions[{j}] ({names[j]}): {pts[j].tolist()} overlaps positions[{i}] ({names[i]}) "
            f"{pts[i].tolist()}: centres {float(np.hypot(*(pts[j] - pts[i]))):.3g} m apart, bodies need "
            f"2 * radius = {2 * radius} m"
        )
    return pts


class _Lanes:
    """The serpentine of one region: segments (m, 2, 2) walked in order, and their arc lengths."""

    def __init__(self, area, lane: float) -> None:
        segments = []
        if not area.is_empty:
            xmin, ymin, xmax, ymax = area.bounds
            check_budget(
                (ymax - ymin) / lane,
                MAX_LANES,
                f"spawn.lane_spacing: {lane} m across a region {ymax - ymin:.4g} m high",
                "lanes",
            )
            # As many lanes as fit, centred; one in the middle of a region thinner than a lane.
            n_lanes = max(1, int((ymax - ymin) / lane + 1e-9))
            for row in range(n_lanes):
                y = ymin + 0.5 * (ymax - ymin - (n_lanes - 1) * lane) + row * lane
                cut = area.intersection(LineString([(xmin - 1.0, y), (xmax + 1.0, y)]))
                pieces = []
                for g in getattr(cut, "geoms", [cut]):
                    if g.geom_type == "LineString" and g.length > 1e-9:
                        xs = sorted(c[0] for c in g.coords)
                        pieces.append((xs[0], xs[-1]))
                pieces.sort()
                if row % 2:
                    pieces = [(b, a) for a, b in reversed(pieces)]
                segments += [((a, y), (b, y)) for a, b in pieces]
        self.segments = np.array(segments, dtype=np.float64).reshape(-1, 2, 2)
        lengths = np.abs(self.segments[:, 1, 0] - self.segments[:, 0, 0])
        self.cum = np.concatenate([[0.0], np.cumsum(lengths)])
        self.length = float(self.cum[-1])

    def points(self, s: np.ndarray) -> np.ndarray:
        """Points at arc lengths ``s`` (each within [0, length])."""
        k = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, len(self.segments) - 1)
        t = (s - self.cum[k]) / np.maximum(self.cum[k + 1] - self.cum[k], 1e-12)
        a = self.segments[k, 0]
        b = self.segments[k, 1]
        return a + (b - a) * np.clip(t, 0.0, 1.0)[:, None]


class Spawner:
    """Lays the groups of ``layout`` out in the scene's spawn regions."""

    def __init__(
        self,
        scene: Scene,
        layout: GroupLayout,
        params: SpawnParams,
        radius: float,
        fire_reach: float,
        spacing_field: str = "spawn.follower_spacing",
    ):
        """``spacing_field`` names where ``params.follower_spacing`` came from, for the error
        when the lanes cannot hold the columns."""
        self.layout = layout
        self.params = params
        self.spacing_field = spacing_field
        free = free_space(scene, radius + params.wall_margin, fire_reach)
        self.free = free
        if scene.spawn:
            regions = [Polygon(r.polygon) for r in scene.spawn]
            names = [r.name for r in scene.spawn]
        else:
            half = 0.5 * params.region_side
            sx, sy = scene.start
            regions = [box(sx - half, sy - half, sx + half, sy + half)]
            names = ["around S"]
        lo, hi = params.follower_spacing
        column = layout.n_followers * hi  # longest a column can be
        lanes = [_Lanes(r.intersection(free), params.lane_spacing) for r in regions]
        total = sum(la.length for la in lanes)
        if total <= 0:
            share = np.full(len(regions), 1.0 / len(regions))
        else:
            share = np.array([la.length / total for la in lanes])
        # Largest remainder: group counts in proportion to lane length.
        raw = share * layout.n_groups
        counts = np.floor(raw).astype(int)
        for q in np.argsort(-(raw - counts), kind="stable")[: layout.n_groups - counts.sum()]:
            counts[q] += 1
        self.regions: list[tuple[_Lanes, int]] = []
        for region, la, count, name in zip(regions, lanes, counts, names):
            if count == 0:
                continue
            need = count * column + (count - 1) * params.group_gap
            grown = 0.0
            if la.length < max(need, 1e-9):
                check_budget(
                    2 * max(scene.width, scene.height) / params.grow_step,
                    MAX_GROWTHS,
                    f"spawn.grow_step: {params.grow_step} m to grow region {name!r} up to twice the scene's "
                    f"{max(scene.width, scene.height):.4g} m",
                    "growth steps",
                )
            while la.length < max(need, 1e-9):
                grown += params.grow_step
                bigger = region.buffer(grown, join_style="mitre").intersection(free)
                la = _Lanes(bigger, params.lane_spacing)
                if bigger.equals(free) or grown > 2 * max(scene.width, scene.height):
                    if la.length < max(need, 1e-9):
                        raise self._short_of_lanes(count, column, need, la.length, name)
            self.regions.append((la, int(count)))

    def _short_of_lanes(self, count: int, column: float, need: float, have: float, name: str) -> InputError:
        """The error for lanes too short, naming the parameter that takes the most of them."""
        p = self.params
        columns = count * column
        gaps = (count - 1) * p.group_gap
        hi = p.follower_spacing[1]
        size = self.layout.n_followers + 1
        if gaps >= columns:
            field, knob = "spawn.group_gap", "group_gap"
            why = f"{gaps:.1f} m of it the {count - 1} gaps of group_gap {p.group_gap} m between groups"
            if columns:
                why += f", {columns:.1f} m the columns at follower_spacing up to {hi} m"
        else:
            field, knob = self.spacing_field, "follower_spacing"
            why = (
                f"{columns:.1f} m of it the columns of {self.layout.n_followers} followers at follower_spacing "
                f"up to {hi} m, {gaps:.1f} m the gaps of group_gap {p.group_gap} m"
            )
        return InputError(
            f"{field}: n_groups={count} groups of {size} need {need:.1f} m of lanes ({why}), but the free "
            f"space of the scene holds {have:.1f} m of lanes at lane_spacing {p.lane_spacing} m (spawn region "
            f"{name!r}); lower {knob}, lane_spacing, n_groups or n_followers, or place the people "
            "with reset(options={'positions': ...} or {'spawn_regions': ...})"
        )

    def _columns(self, spacing: np.ndarray) -> list[tuple[list[np.ndarray], float]]:
        """Per region: the arc length from each leader back to each of its followers, and the
        length of lane its columns and gaps take."""
        size = self.layout.n_followers + 1
        out = []
        g = 0
        for _, count in self.regions:
            back = [
                np.concatenate([[0.0], np.cumsum(spacing[q * size + 1 : (q + 1) * size])])
                for q in range(g, g + count)
            ]
            out.append((back, sum(b[-1] for b in back) + (count - 1) * self.params.group_gap))
            g += count
        return out

    def fits(self, spacing: np.ndarray) -> bool:
        """Whether columns at ``spacing`` (N,) fit on the lanes of every region."""
        return all(
            used <= lanes.length + _LANE_EPS
            for (lanes, _), (_, used) in zip(self.regions, self._columns(spacing))
        )

    def positions(self, rng: np.random.Generator, spacing: np.ndarray) -> np.ndarray:
        """(N, 2) start positions; ``spacing`` (N,) is each follower's spacing (0 for leaders).

        Columns longer than the lanes (spacings beyond those the lanes were laid for) are an
        InputError: they would be bunched at the lanes' end, bodies on top of each other."""
        layout = self.layout
        size = layout.n_followers + 1
        gap = self.params.group_gap
        columns = self._columns(spacing)
        for (lanes, count), (_, used) in zip(self.regions, columns):
            if used > lanes.length + _LANE_EPS:
                raise InputError(
                    f"{self.spacing_field}: columns of {count} group(s) at the spacings drawn take "
                    f"{used:.1f} m of lanes, more than the {lanes.length:.1f} m laid for spacings up "
                    f"to {self.params.follower_spacing[1]} m"
                )
        out = np.empty((layout.n_agents, 2), dtype=np.float64)
        g = 0
        for (lanes, count), (back, used) in zip(self.regions, columns):
            groups = range(g, g + count)
            slack = max(lanes.length - used, 0.0)
            extra = rng.dirichlet(np.ones(count + 1)) * slack
            s = 0.0
            for q, b, e in zip(groups, back, extra):
                s += e + (gap if q > groups[0] else 0.0)
                head = s + b[-1]  # the leader walks at the front
                out[q * size : (q + 1) * size] = lanes.points(head - b)
                s = head
            g += count
        return out
