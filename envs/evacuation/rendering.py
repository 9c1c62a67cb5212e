"""Drawing the station: obstacles A-D, gangways M and N, the fire, the people, planned paths.

The background (floor, spawn regions, obstacles with their labels, exits, a static fire and
S) is drawn once per reset. Each frame adds a spreading fire, the planned paths handed over
by a policy, the agents (one colour per group) and a red ring round each leader, as in the
paper's Fig. 14. The renderer only reads the env's state.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from antmarch.envs.common.raster import disc_offsets, ring_offsets
from antmarch.envs.common.viewer import LEADER_RING, PygameViewer, stamp_column

__all__ = ["LEADER_RING", "EvacuationViewer"]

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


class EvacuationViewer(PygameViewer):
    """Viewer of one :class:`~antmarch.envs.evacuation.evacuation.EvacuationEnv`."""

    def __init__(self, env: Any, render_mode: str, size: int) -> None:
        super().__init__(env.scene.bounds, size, render_mode, env.metadata["render_fps"], "evacuation_v0")
        self.env = env
        body = max(2.0, env.config.dynamics.radius * self.scale)
        self._disc = disc_offsets(body)
        self._ring = ring_offsets(body + 2.0, body + 3.5)

    def _poly(self, pygame: Any, surface: Any, points: np.ndarray, colour, outline=None) -> None:
        px = [tuple(p) for p in self.to_px(points)]
        pygame.draw.polygon(surface, colour, px)
        if outline is not None:
            pygame.draw.polygon(surface, outline, px, width=2)

    def _label(self, surface: Any, text: str, at: np.ndarray, size: int = 22) -> None:
        img = self.font(size).render(text, True, TEXT)
        x, y = self.to_px(np.asarray(at, dtype=float))
        surface.blit(img, (int(x - img.get_width() / 2), int(y - img.get_height() / 2)))

    def draw_background(self, surface: Any, pygame: Any) -> None:
        env = self.env
        scene = env.scene
        surface.fill(FLOOR)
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
            centre = ob.polygon.mean(axis=0)
            self._label(surface, ob.name, centre, 26)
            if ob.label:
                self._label(surface, ob.label, centre - np.array([0.0, 5.0 / self.scale * 3.5]), 16)
        for ex in scene.exits:
            lo = ex.polygon.min(axis=0)
            hi = ex.polygon.max(axis=0)
            self._label(surface, ex.name, np.array([hi[0] + 14.0 / self.scale, 0.5 * (lo[1] + hi[1])]), 24)
        self._label(surface, "S", scene.start + np.array([-3.0, 3.0]), 20)
        pygame.draw.rect(surface, OUTLINE, surface.get_rect(), width=2)

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        env = self.env
        if env.fire_spreading:
            for ring in env.fire_rings:
                self._poly(pygame, surface, ring, FIRE, FIRE_EDGE)
        self.draw_paths(surface, pygame, env.planned_paths.values(), PATH)
        idx = env.live_indices
        stamp_column(
            frame, env.positions, idx, env.layout, self.transform, GROUP_COLOURS, self._disc, self._ring
        )
        evacuated, dead = env.counts()
        text = f"t = {env.time:6.1f} s   walking {len(idx)}   evacuated {evacuated}   dead {dead}"
        self.text(surface, text, (8, 6), 20, TEXT)
