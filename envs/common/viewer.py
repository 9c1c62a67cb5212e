"""A pygame viewer base: an offscreen canvas for ``rgb_array``, a window only in ``human`` mode.

A subclass draws the static background once per reset (``draw_background``) and the moving
layer on every frame (``draw_frame``). The frame is an ``(H, W, 3)`` uint8 array that a pygame
Surface shares (``pygame.image.frombuffer``), so pygame shapes and numba stamps draw into the
same memory and ``rgb_array`` needs no conversion.

The helpers below draw what every walking-agent view shows alike: the column, one colour per
group with each leader ringed red (the seed's Fig. 14), the planned paths, a line of text.

pygame is imported here only, lazily, with an install hint. Without a display (no ``DISPLAY``
or ``WAYLAND_DISPLAY`` on Linux) ``SDL_VIDEODRIVER=dummy`` is set before pygame starts, so
both modes work headless.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from antmarch.envs.common.naming import GroupLayout
from antmarch.envs.common.raster import stamp

__all__ = ["LEADER_RING", "PygameViewer", "column_colours", "import_pygame", "stamp_column"]

LEADER_RING = (220, 20, 20)  # the red ring round each leader
_RING = np.array([LEADER_RING], dtype=np.uint8)


def column_colours(layout: GroupLayout, idx: np.ndarray, n_colours: int) -> tuple[np.ndarray, np.ndarray]:
    """The palette entry (by group) of each agent ``idx[k]``, and the leaders among ``idx``."""
    colour_of = (layout.group[idx] % n_colours).astype(np.int64)
    leaders = np.ascontiguousarray(idx[layout.rank[idx] == 0])
    return colour_of, leaders


def stamp_column(
    frame: np.ndarray,
    positions: np.ndarray,
    idx: np.ndarray,
    layout: GroupLayout,
    transform: np.ndarray,
    palette: np.ndarray,
    disc: np.ndarray,
    ring: np.ndarray,
) -> None:
    """Stamp agents ``idx`` as ``disc`` in their group's ``palette`` colour, and ``ring`` round each leader."""
    if not len(idx):
        return
    colour_of, leaders = column_colours(layout, idx, len(palette))
    stamp(frame, positions, idx, transform, palette, colour_of, disc)
    stamp(frame, positions, leaders, transform, _RING, np.zeros(len(leaders), dtype=np.int64), ring)


def _headless() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def import_pygame() -> Any:
    """Import pygame (setting the dummy video driver when there is no display)."""
    if _headless():
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:  # pragma: no cover - pygame-ce is a dependency
        raise DependencyNotInstalled('rendering needs pygame: run `pip install "pygame-ce>=2.5"`') from exc
    return pygame


class PygameViewer:
    """Offscreen canvas plus an optional window. World coordinates have y up; pixels have y down."""

    metadata_modes = ("human", "rgb_array")

    def __init__(
        self,
        bounds: tuple[float, float, float, float],
        size: int,
        render_mode: str,
        fps: int,
        caption: str,
    ) -> None:
        if render_mode not in self.metadata_modes:
            raise ValueError(f"render_mode: expected one of {self.metadata_modes}, got {render_mode!r}")
        xmin, ymin, xmax, ymax = bounds
        self.scale = size / max(xmax - xmin, ymax - ymin)  # pixels per scene unit
        self.width = max(1, int(round((xmax - xmin) * self.scale)))
        self.height = max(1, int(round((ymax - ymin) * self.scale)))
        self.transform = np.array([xmin, ymax, self.scale], dtype=np.float64)
        self.render_mode = render_mode
        self.fps = fps
        self.caption = caption
        self._background: np.ndarray | None = None
        self._screen = None
        self._clock = None
        self._fonts: dict[int, Any] = {}

    # -- coordinates -------------------------------------------------------------------------
    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """World points ``(n, 2)`` to pixel coordinates ``(n, 2)`` (float)."""
        xy = np.asarray(xy, dtype=np.float64)
        out = np.empty_like(xy)
        out[..., 0] = (xy[..., 0] - self.transform[0]) * self.scale
        out[..., 1] = (self.transform[1] - xy[..., 1]) * self.scale
        return out

    def font(self, size: int) -> Any:
        pygame = import_pygame()
        if size not in self._fonts:
            if not pygame.font.get_init():
                pygame.font.init()
            self._fonts[size] = pygame.font.Font(None, size)
        return self._fonts[size]

    def text(self, surface: Any, text: str, at: tuple[float, float], size: int, colour: Any) -> None:
        """Draw ``text`` with its top-left corner at pixel ``at``."""
        surface.blit(self.font(size).render(text, True, colour), at)

    def draw_paths(
        self, surface: Any, pygame: Any, paths: Any, colour: Any, width: int = 2, edge: Any = None
    ) -> None:
        """Draw each world path (k, 2) of ``paths`` as a line, on a line 2 px wider in ``edge`` if given."""
        for path in paths:
            if len(path) >= 2:
                pts = [tuple(p) for p in self.to_px(path)]
                if edge is not None:
                    pygame.draw.lines(surface, edge, False, pts, width=width + 2)
                pygame.draw.lines(surface, colour, False, pts, width=width)

    # -- to be provided by a subclass ----------------------------------------------------------
    def draw_background(self, surface: Any, pygame: Any) -> None:
        """Draw the static layer (once per reset)."""
        raise NotImplementedError

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        """Draw the moving layer on ``frame`` (``surface`` shares its memory)."""
        raise NotImplementedError

    # -- frames --------------------------------------------------------------------------------
    def invalidate(self) -> None:
        """Redraw the background on the next frame (after a reset)."""
        self._background = None

    def frame(self) -> np.ndarray:
        """A fresh ``(H, W, 3)`` uint8 frame of the current state."""
        pygame = import_pygame()
        if self._background is None:
            canvas = pygame.Surface((self.width, self.height))
            self.draw_background(canvas, pygame)
            # surfarray is (W, H); frames are (H, W).
            self._background = np.ascontiguousarray(pygame.surfarray.array3d(canvas).transpose(1, 0, 2))
        frame = self._background.copy()
        surface = pygame.image.frombuffer(frame, (self.width, self.height), "RGB")
        self.draw_frame(frame, surface, pygame)
        self._last_surface = surface
        return frame

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the frame. ``human``: show it in the window and pump events; None."""
        frame = self.frame()
        if self.render_mode == "rgb_array":
            return frame
        pygame = import_pygame()
        if self._screen is None:
            pygame.display.init()
            pygame.display.set_caption(self.caption)
            self._screen = pygame.display.set_mode((self.width, self.height))
            self._clock = pygame.time.Clock()
        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                self.close()
                return None
        self._screen.blit(self._last_surface, (0, 0))
        pygame.display.flip()
        self._clock.tick(self.fps)
        return None

    def close(self) -> None:
        if self._screen is not None:
            pygame = import_pygame()
            pygame.display.quit()
            self._screen = None
            self._clock = None

    def __getstate__(self) -> dict:
        # pygame objects do not pickle; they are made again on the next frame.
        state = self.__dict__.copy()
        state.update(_screen=None, _clock=None, _fonts={}, _background=None)
        state.pop("_last_surface", None)
        return state
