"""The march's rendering (top-down view): a hillshade with contours, cliffs, sniper zones, the column, paths.

The background is drawn once per reset: the terrain hillshaded (light from the north-west)
in hypsometric colours, contour lines, cliff cells in dark rock, the ground each sniper sees
tinted red, and each sniper as a red triangle with its range circle (the seed's Fig. 11-12),
the start and the goal region. Each frame adds the planned paths handed over by a policy, the
agents (one colour per group, casualties in black) with a red ring round each leader (the
seed's Fig. 14), and an inset that zooms on the head of the column, where the spacing of a
few metres shows. Agents are drawn at half the least separation (their body), at least
``MIN_AGENT_RADIUS_PX``; those still out when the episode is truncated stay drawn. The header
band gives the time and the counts ("truncated N" once ``max_cycles`` cut the march off with N
still out); the legend band names leader, followers, casualties, the planned route, sniper,
the ground a sniper sees, cliff, start and goal (each only when the map has it). The renderer
only reads the env's state.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from antmarch.envs.common.raster import disc_offsets, ring_offsets, stamp
from antmarch.envs.common.viewer import (
    LegendItem,
    PygameViewer,
    agent_radius_px,
    inside_status_text,
    stamp_column,
)
from antmarch.planners.terrain import bilinear_heights

__all__ = [
    "GROUP_COLOURS",
    "TopDownViewer",
    "draw_sniper",
    "hillshade",
    "absent_marks",
    "march_legend",
    "status_text",
    "terrain_colours",
]

SNIPER = (215, 25, 25)
PATH = (255, 255, 255)
PATH_EDGE = (30, 30, 30)
TEXT = (20, 20, 20)
GOAL = (250, 210, 40)
CASUALTY = np.array([[20, 20, 20]], dtype=np.uint8)
# Follower colours by group (tab10 without red, which marks leaders and snipers).
GROUP_COLOURS = np.array(
    [
        [31, 119, 180],
        [148, 103, 189],
        [255, 127, 14],
        [23, 190, 207],
        [227, 119, 194],
        [140, 86, 75],
        [188, 189, 34],
        [127, 127, 127],
    ],
    dtype=np.uint8,
)
# Hypsometric ramp from low to high ground.
_RAMP_AT = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_RAMP = np.array(
    [[86, 140, 72], [160, 178, 98], [196, 170, 110], [150, 118, 90], [236, 232, 228]], dtype=np.float64
)
_ROCK = np.array([78, 62, 56], dtype=np.float64)
_SEEN = np.array([230.0, 30.0, 30.0])  # the tint of the ground a sniper sees
START = (255, 255, 255)
_BAND = 64  # pixel rows of terrain shaded at once


def terrain_colours(h: np.ndarray, lo: float, span: float) -> np.ndarray:
    """(..., 3) float RGB of heights ``h`` on the ramp, ``lo`` the lowest and ``span`` the range (m)."""
    t = np.clip((h - lo) / span, 0.0, 1.0)
    return np.stack([np.interp(t, _RAMP_AT, _RAMP[:, c]) for c in range(3)], axis=-1)


def hillshade(gx: np.ndarray, gy: np.ndarray, exaggeration: float = 2.0) -> np.ndarray:
    """Lambert shade in [0, 1] of ground with gradient (gx, gy), light from the north-west at 45 deg."""
    ex, ey = exaggeration * gx, exaggeration * gy
    light = np.array([-np.sqrt(0.25), np.sqrt(0.25), np.sqrt(0.5)])  # toward the light: NW and up
    return np.clip((-ex * light[0] - ey * light[1] + light[2]) / np.sqrt(1.0 + ex * ex + ey * ey), 0.0, 1.0)


def draw_sniper(pygame: Any, surface: Any, cx: float, cy: float, r: float) -> None:
    """A sniper as a red triangle (the seed's Fig. 11-12) of circumradius ``r`` px round pixel (cx, cy)."""
    pts = [(cx, cy - r), (cx - 0.87 * r, cy + 0.5 * r), (cx + 0.87 * r, cy + 0.5 * r)]
    pygame.draw.polygon(surface, SNIPER, pts)
    pygame.draw.polygon(surface, PATH_EDGE, pts, width=1)


def status_text(env: Any) -> str:
    """The line of march time and counts that both views print ("truncated N" after a cut-off)."""
    arrived, fallen = env.counts()
    inside = int((np.asarray(env.status) == 0).sum())
    marching = inside_status_text(len(env.live_indices), inside, "marching")
    return f"t = {env.time / 3600.0:5.2f} h   {marching}   arrived {arrived}   casualties {fallen}"


def march_legend(env: Any, topdown: bool) -> list[LegendItem]:
    """The legend of a march view: what the map has, of column, route, snipers, cliffs, start, goal."""
    items = [LegendItem("leader", "leader", tuple(int(c) for c in GROUP_COLOURS[0]))]
    if env.layout.n_followers:
        groups = range(min(3, env.layout.n_groups))
        items.append(
            LegendItem(
                "followers", "dots", colours=tuple(tuple(int(c) for c in GROUP_COLOURS[g]) for g in groups)
            )
        )
    if topdown and env.threats:
        items.append(LegendItem("casualty", "disc", tuple(int(c) for c in CASUALTY[0])))
    items.append(LegendItem("planned route", "line", PATH, PATH_EDGE))
    if env.threats:
        items.append(LegendItem("sniper", "triangle", SNIPER, PATH_EDGE))
        if topdown:
            seen = tuple(int(c) for c in 0.72 * np.array([196.0, 170.0, 110.0]) + 0.28 * _SEEN)
            items.append(LegendItem("sniper's view", "box", seen, SNIPER))
    if topdown and bool(np.asarray(env.world.cliff).any()):
        items.append(LegendItem("cliff", "box", tuple(int(c) for c in _ROCK), PATH_EDGE))
    if topdown:
        items.append(LegendItem("start", "square", START, (120, 120, 100)))
    items.append(LegendItem("goal", "circle" if topdown else "box", GOAL, PATH_EDGE))
    return items


def absent_marks(env: Any) -> set[str]:
    """The labels of :func:`march_legend` whose marks the current state does not draw."""
    absent = set()
    if not (np.asarray(env.status) == 2).any():
        absent.add("casualty")
    if not any(len(path) >= 2 for path in env.planned_paths.values()):
        absent.add("planned route")
    return absent


def _contour_interval(span: float) -> float:
    raw = span / 12.0
    base = 10.0 ** np.floor(np.log10(raw))
    for step in (1.0, 2.0, 5.0, 10.0):
        if base * step >= raw:
            return float(base * step)
    return float(base * 10.0)


class TopDownViewer(PygameViewer):
    """Top-down viewer of one :class:`~antmarch.envs.mountain_march.mountain_march.MountainMarchEnv`."""

    def __init__(self, env: Any, render_mode: str, size: int) -> None:
        self.env = env
        super().__init__(env.world.extent, size, render_mode, env.metadata["render_fps"], "mountain_march_v0")
        body = 0.5 * env.config.dynamics.min_separation  # m
        self.body_px = agent_radius_px(body, self.scale)
        self._disc = disc_offsets(self.body_px)
        self._ring = ring_offsets(self.body_px + 1.0, self.body_px + 2.5)
        self.inset_size = max(48, min(self.scene_rect[2], self.scene_rect[3]) // 3)  # px
        self.inset_span = 300.0  # m shown across the inset
        inset_body = agent_radius_px(body, self.inset_size / self.inset_span)
        self._inset_disc = disc_offsets(inset_body)
        self._inset_ring = ring_offsets(inset_body + 1.0, inset_body + 2.5)

    def header_text(self) -> str:
        return status_text(self.env)

    def legend_items(self) -> list[LegendItem]:
        return march_legend(self.env, topdown=True)

    def legend_shown(self, item: LegendItem) -> bool:
        return item.label not in absent_marks(self.env)

    # -- terrain images ------------------------------------------------------------------------
    def _terrain_image(self, x: np.ndarray, y: np.ndarray, tint: bool) -> np.ndarray:
        """(h, w, 3) uint8 shaded terrain at world sample points ``x``, ``y`` (each (h, w))."""
        w = self.env.world
        t = w.terrain
        args = (t.cell_size, t.origin[0], t.origin[1], x.ravel(), y.ravel())
        h = bilinear_heights(t.heights, *args).reshape(x.shape)
        gx = bilinear_heights(w.grad_x, *args).reshape(x.shape)
        gy = bilinear_heights(w.grad_y, *args).reshape(x.shape)
        lo, span = float(t.heights.min()), float(max(np.ptp(t.heights), 1.0))
        rgb = terrain_colours(h, lo, span) * (0.35 + 0.65 * hillshade(gx, gy))[..., None]
        level = np.floor(h / _contour_interval(span))
        edge = np.zeros(x.shape, dtype=bool)
        edge[:, :-1] |= level[:, 1:] != level[:, :-1]
        edge[:-1, :] |= level[1:, :] != level[:-1, :]
        rgb[edge] *= 0.62
        cols = np.clip(np.floor((x - t.origin[0]) / t.cell_size + 0.5).astype(np.int64), 0, t.shape[1] - 1)
        rows = np.clip(np.floor((y - t.origin[1]) / t.cell_size + 0.5).astype(np.int64), 0, t.shape[0] - 1)
        cliff = w.cliff[rows, cols]
        rgb[cliff] = 0.3 * rgb[cliff] + 0.7 * _ROCK
        if tint:
            seen = bilinear_heights(w.damage_rate, *args).reshape(x.shape) > 0
            rgb[seen] = 0.72 * rgb[seen] + 0.28 * _SEEN
        return np.clip(rgb, 0, 255).astype(np.uint8)

    def _pixel_grid(self, width: int, rows: range, x0: float, y_top: float, scale: float):
        """World points (x, y), each (len(rows), width), at the centres of pixel ``rows``."""
        px = (np.arange(width) + 0.5) / scale + x0
        py = y_top - (np.arange(rows.start, rows.stop) + 0.5) / scale
        gx, gy = np.meshgrid(px, py)
        xmin, ymin, xmax, ymax = self.env.world.extent
        return np.clip(gx, xmin, xmax), np.clip(gy, ymin, ymax)

    def _terrain_picture(self, width: int, height: int, x0: float, y_top: float, scale: float) -> np.ndarray:
        """(height, width, 3) uint8 shaded terrain, ``_BAND`` rows at a time to bound the temporaries.

        Each band takes one row more than it keeps, so that the contours between two bands are
        found as within one.
        """
        out = np.empty((height, width, 3), dtype=np.uint8)
        for r0 in range(0, height, _BAND):
            r1 = min(r0 + _BAND, height)
            x, y = self._pixel_grid(width, range(r0, min(r1 + 1, height)), x0, y_top, scale)
            out[r0:r1] = self._terrain_image(x, y, tint=True)[: r1 - r0]
        return out

    # -- layers ----------------------------------------------------------------------------------
    def draw_background(self, surface: Any, pygame: Any) -> None:
        env = self.env
        ox, oy, sw, sh = self.scene_rect
        x0, y_top = self.transform[0] + ox / self.scale, self.transform[1] - oy / self.scale
        img = self._terrain_picture(sw, sh, x0, y_top, self.scale)
        surface.blit(pygame.surfarray.make_surface(img.transpose(1, 0, 2)), (ox, oy))
        for threat in env.threats:
            cx, cy = self.to_px(np.array(threat.position))
            pygame.draw.circle(surface, SNIPER, (cx, cy), max(2.0, threat.range * self.scale), width=1)
            draw_sniper(pygame, surface, cx, cy, 7)
        # Start and goal markers are kept whole inside the map (moved by at most their half-size).
        sx, sy = self.clamp_box(*(self.to_px(env.start) - 4.5), 9, 9, pad=0)
        sx, sy = sx + 4.5, sy + 4.5
        pygame.draw.rect(surface, START, pygame.Rect(sx - 4, sy - 4, 9, 9), width=2)
        radius = max(5.0, env.goal_radius * self.scale)
        gx, gy = self.clamp_box(*(self.to_px(env.goal) - radius - 1.5), 2 * radius + 3, 2 * radius + 3, pad=0)
        gx, gy = gx + radius + 1.5, gy + radius + 1.5
        pygame.draw.circle(surface, GOAL, (gx, gy), radius, width=3)
        pygame.draw.circle(surface, PATH_EDGE, (gx, gy), radius + 1.5, width=1)
        pygame.draw.rect(surface, PATH_EDGE, pygame.Rect(*self.scene_rect), width=1)

    def _agents(self, frame: np.ndarray, transform: np.ndarray, disc: np.ndarray, ring: np.ndarray) -> None:
        env = self.env
        pos = env.positions
        fallen = np.flatnonzero(env.status == 2)
        if len(fallen):
            stamp(frame, pos, fallen, transform, CASUALTY, np.zeros(len(fallen), np.int64), disc)
        # Agents marching, or truncated, or arrived at the goal; casualties were drawn above.
        idx = np.flatnonzero(env.status != 2)
        stamp_column(frame, pos, idx, env.layout, transform, GROUP_COLOURS, disc, ring)

    def _focus(self) -> np.ndarray:
        env = self.env
        idx = np.flatnonzero(env.status == 0)
        if len(idx) == 0:
            idx = np.flatnonzero(env.status != 2)
        if len(idx) == 0:
            return np.asarray(env.goal, dtype=np.float64)
        leaders = idx[env.layout.rank[idx] == 0]
        return np.array(env.positions[leaders[0] if len(leaders) else idx[0]], dtype=np.float64)

    def _inset(self, frame: np.ndarray, pygame: Any, surface: Any) -> None:
        ox, oy, sw, sh = self.scene_rect
        size = min(self.inset_size, sw - 8, sh - 8)
        if size < 16:  # no room for an inset in so small a view
            return
        scale = size / self.inset_span
        cx, cy = self._focus()
        x0 = cx - 0.5 * self.inset_span
        y_top = cy + 0.5 * self.inset_span
        sub = self._terrain_picture(size, size, x0, y_top, scale)
        transform = np.array([x0, y_top, scale])
        self._agents(sub, transform, self._inset_disc, self._inset_ring)
        left, top = ox + sw - size - 4, oy + 4
        frame[top : top + size, left : left + size] = sub
        pygame.draw.rect(surface, PATH_EDGE, pygame.Rect(left - 1, top - 1, size + 2, size + 2), width=1)
        # Where the inset is, on the map.
        px, py = self.to_px(np.array([cx, cy]))
        half = max(2.0, 0.5 * self.inset_span * self.scale)
        pygame.draw.rect(
            surface, (255, 255, 255), pygame.Rect(px - half, py - half, 2 * half, 2 * half), width=1
        )

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        env = self.env
        self.draw_paths(surface, pygame, env.planned_paths.values(), PATH, edge=PATH_EDGE)
        self._agents(frame, self.transform, self._disc, self._ring)
        self._inset(frame, pygame, surface)
