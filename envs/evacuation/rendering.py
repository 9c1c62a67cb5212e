"""Drawing the station: obstacles A-D, gangways M and N, the fire, the people, planned paths.

The background (floor, spawn regions, obstacles with their labels, exits, a static fire and
S) is drawn once per reset. Each frame adds a spreading fire, the planned paths handed over
by a policy, the agents (one colour per group) at their body radius (at least
``MIN_AGENT_RADIUS_PX``) and a red ring round each leader, as in the paper's Fig. 14. Agents
still inside when the episode is truncated stay drawn. Every label is fitted inside its
polygon (or, for an exit, beside it inside the frame). The header band gives the time and the
counts ("truncated N" once ``max_cycles`` cut the episode off with N people inside); the legend
band names the exit, the blocked exit, the fire, the start area, leader, followers and the
planned route. The renderer only reads the env's state.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from antmarch.envs.common.raster import disc_offsets, ring_offsets
from antmarch.envs.common.viewer import (
    LEADER_RING,
    LegendItem,
    PygameViewer,
    agent_radius_px,
    inside_status_text,
    stamp_column,
)

__all__ = ["LEADER_RING", "EvacuationViewer", "header_text"]

FLOOR = (246, 244, 236)
SPAWN = (222, 232, 246)
OBSTACLE = (176, 168, 156)
OUTLINE = (70, 64, 58)
EXIT_SAFE = (90, 180, 100)
EXIT_BLOCKED = (200, 150, 60)
FIRE = (232, 80, 30)
FIRE_EDGE = (170, 30, 10)
PATH = (40, 90, 220)
TEXT = (30, 30, 30)
# Follower colours by group (tab10 without red, which marks leaders).
GROUP_COLOURS = np.array(
    [
        [31, 119, 180],
        [44, 160, 44],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
        [255, 127, 14],
    ],
    dtype=np.uint8,
)


def header_text(env: Any) -> str:
    """The header line: time, people walking (or truncated), evacuated and dead."""
    evacuated, dead = env.counts()
    inside = int((np.asarray(env.status) == 0).sum())
    walking = inside_status_text(len(env.live_indices), inside, "walking")
    return f"t = {env.time:6.1f} s   {walking}   evacuated {evacuated}   dead {dead}"


class EvacuationViewer(PygameViewer):
    """Viewer of one :class:`~antmarch.envs.evacuation.evacuation.EvacuationEnv`."""

    def __init__(self, env: Any, render_mode: str, size: int) -> None:
        self.env = env
        super().__init__(env.scene.bounds, size, render_mode, env.metadata["render_fps"], "evacuation_v0")
        self.body_px = agent_radius_px(env.config.dynamics.radius, self.scale)
        self._disc = disc_offsets(self.body_px)
        self._ring = ring_offsets(self.body_px + 1.0, self.body_px + 2.5)
        self._rim = ring_offsets(self.body_px - 0.9, self.body_px)

    def header_text(self) -> str:
        return header_text(self.env)

    def legend_items(self) -> list[LegendItem]:
        env = self.env
        items = [LegendItem("exit", "box", EXIT_SAFE, OUTLINE)]
        if len(env.safe_exits) < len(env.scene.exits):
            items.append(LegendItem("blocked exit", "box", EXIT_BLOCKED, OUTLINE))
        if len(env.fire_rings) or env.fire_spreading:
            items.append(LegendItem("fire", "disc", FIRE, FIRE_EDGE))
        items.append(LegendItem("start area", "box", SPAWN, OUTLINE))
        items.append(LegendItem("leader", "leader", tuple(int(c) for c in GROUP_COLOURS[0])))
        if env.layout.n_followers:
            groups = range(min(3, env.layout.n_groups))
            dots = tuple(tuple(int(c) for c in GROUP_COLOURS[g % len(GROUP_COLOURS)]) for g in groups)
            items.append(LegendItem("followers", "dots", colours=dots))
        items.append(LegendItem("planned route", "line", PATH))
        return items

    def _font_size(self, size: int) -> int:
        """``size`` (the font size at the default 700 px frame) scaled with the frame, within 75-130 %."""
        return int(round(size * float(np.clip(self.scale / 3.27, 0.75, 1.3))))

    def _poly(self, pygame: Any, surface: Any, points: np.ndarray, colour, outline=None) -> None:
        px = [tuple(p) for p in self.to_px(points)]
        pygame.draw.polygon(surface, colour, px)
        if outline is not None:
            pygame.draw.polygon(surface, outline, px, width=2)

    def _label(self, surface: Any, text: str, at: np.ndarray, size: int = 22) -> None:
        """``text`` centred on world point ``at``, moved inside the scene if it would cross its edge."""
        size = self._font_size(size)
        img = self.font(size).render(text, True, TEXT)
        x, y = self.to_px(np.asarray(at, dtype=float))
        w, h = img.get_width(), img.get_height()
        surface.blit(img, self.clamp_box(x - w / 2, y - h / 2, w, h))

    def _exit_label(self, surface: Any, ex: Any) -> None:
        """An exit's name just right of it (left if no room), inside the scene."""
        size = self._font_size(24)
        img = self.font(size).render(ex.name, True, TEXT)
        w, h = img.get_width(), img.get_height()
        lo, hi = self.to_px(ex.polygon).min(axis=0), self.to_px(ex.polygon).max(axis=0)
        ox, oy, sw, sh = self.scene_rect
        x = hi[0] + 4 if hi[0] + 4 + w <= ox + sw - 2 else lo[0] - 4 - w
        y = 0.5 * (lo[1] + hi[1]) - h / 2
        surface.blit(img, self.clamp_box(x, y, w, h))

    def _obstacle_label(self, surface: Any, ob: Any) -> None:
        """The obstacle's letter and its label, as large as fits inside its polygon (the letter alone if not both)."""
        poly = self.to_px(ob.polygon)
        name, small = self._font_size(26), self._font_size(16)
        block = None
        if ob.label:
            block = self.fit_label_block(poly, [(ob.name, name), (ob.label, small)], smallest=10)
        if block is None:
            block = self.fit_label_block(poly, [(ob.name, name)], smallest=10)
        for img, at in block or []:
            surface.blit(img, at)

    def draw_background(self, surface: Any, pygame: Any) -> None:
        env = self.env
        scene = env.scene
        surface.fill(FLOOR, pygame.Rect(*self.scene_rect))
        for region in scene.spawn:
            self._poly(pygame, surface, region.polygon, SPAWN)
        for ob in scene.obstacles:
            self._poly(pygame, surface, ob.polygon, OBSTACLE, OUTLINE)
        safe = env.safe_exits
        for ex in scene.exits:
            colour = EXIT_SAFE if ex.name in safe else EXIT_BLOCKED
            self._poly(pygame, surface, ex.polygon, colour, OUTLINE)
        if not env.fire_spreading:
            for ring in env.fire_rings:
                self._poly(pygame, surface, ring, FIRE, FIRE_EDGE)
        # Labels last, so no shape hides them.
        for ob in scene.obstacles:
            self._obstacle_label(surface, ob)
        for ex in scene.exits:
            self._exit_label(surface, ex)
        self._label(surface, "S", scene.start + np.array([-3.0, 3.0]), 20)
        pygame.draw.rect(surface, OUTLINE, pygame.Rect(*self.scene_rect), width=2)

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        env = self.env
        if env.fire_spreading:
            for ring in env.fire_rings:
                self._poly(pygame, surface, ring, FIRE, FIRE_EDGE)
        self.draw_paths(surface, pygame, env.planned_paths.values(), PATH)
        # Everyone still inside: walking, or left standing when max_cycles truncated the episode.
        idx = np.flatnonzero(np.asarray(env.status) == 0)
        stamp_column(
            frame,
            env.positions,
            idx,
            env.layout,
            self.transform,
            GROUP_COLOURS,
            self._disc,
            self._ring,
            self._rim,
        )
