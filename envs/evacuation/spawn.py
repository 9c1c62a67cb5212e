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
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box

from antmarch.envs.common.naming import GroupLayout
from antmarch.envs.evacuation.params import SpawnParams
from antmarch.envs.scene import Scene
from antmarch.planners.budget import MAX_GROWTHS, MAX_LANES, check_budget

__all__ = ["Spawner"]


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
        self, scene: Scene, layout: GroupLayout, params: SpawnParams, radius: float, fire_reach: float
    ):
        self.layout = layout
        self.params = params
        keep = radius + params.wall_margin
        free = box(*scene.bounds).buffer(-keep, join_style="mitre")
        blocked = [Polygon(p).buffer(keep) for p in scene.polygons]
        blocked += [Polygon(f.polygon).buffer(keep + fire_reach) for f in scene.fires]
        blocked += [Polygon(e.polygon).buffer(keep) for e in scene.exits]
        if blocked:
            free = free.difference(shapely.union_all(blocked))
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
                        raise ValueError(
                            f"n_groups: {count} groups of {layout.n_followers + 1} need {need:.1f} m of lanes "
                            f"at spacing {hi} m, but the free space of the scene holds {la.length:.1f} m "
                            f"(spawn region {name!r}); lower n_groups or n_followers, or give larger spawn regions"
                        )
            self.regions.append((la, int(count)))

    def positions(self, rng: np.random.Generator, spacing: np.ndarray) -> np.ndarray:
        """(N, 2) start positions; ``spacing`` (N,) is each follower's spacing (0 for leaders)."""
        layout = self.layout
        size = layout.n_followers + 1
        gap = self.params.group_gap
        out = np.empty((layout.n_agents, 2), dtype=np.float64)
        g = 0
        for lanes, count in self.regions:
            groups = range(g, g + count)
            # Arc length from each leader back to each of its followers.
            back = [
                np.concatenate([[0.0], np.cumsum(spacing[q * size + 1 : (q + 1) * size])]) for q in groups
            ]
            used = sum(b[-1] for b in back) + (count - 1) * gap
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
