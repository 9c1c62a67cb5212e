"""A pygame viewer base: an offscreen canvas for ``rgb_array``, a window only in ``human`` mode.

A subclass draws the static background once per reset (``draw_background``) and the moving
layer on every frame (``draw_frame``). The frame is an ``(H, W, 3)`` uint8 array that a pygame
Surface shares (``pygame.image.frombuffer``), so pygame shapes and numba stamps draw into the
same memory and ``rgb_array`` needs no conversion.

A frame is laid out in three bands (header, scene, legend; see :class:`PygameViewer`).

The helpers below draw what every walking-agent view shows alike: the column, one colour per
group with each leader ringed red (the seed's Fig. 14), the planned paths, the legend's swatches,
labels fitted inside a polygon.

pygame is imported here only, lazily, with an install hint. Without a display (no ``DISPLAY``
or ``WAYLAND_DISPLAY`` on Linux) ``SDL_VIDEODRIVER=dummy`` is set before pygame starts, so
both modes work headless.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from antmarch.envs.common.naming import GroupLayout
from antmarch.envs.common.raster import stamp
from antmarch.planners.errors import InputError

__all__ = [
    "BAND",
    "BAND_TEXT",
    "LEADER_RING",
    "MIN_AGENT_RADIUS_PX",
    "LegendItem",
    "PygameViewer",
    "agent_radius_px",
    "column_colours",
    "import_pygame",
    "inside_polygon",
    "inside_status_text",
    "stamp_column",
]

LEADER_RING = (220, 20, 20)  # the red ring round each leader
_RING = np.array([LEADER_RING], dtype=np.uint8)
_RIM = np.array([[40, 40, 40]], dtype=np.uint8)  # the outline of each body's disc
BAND = (252, 252, 250)  # the header and legend bands
BAND_RULE = (150, 150, 150)  # the line between a band and the scene
BAND_TEXT = (25, 25, 25)
# an agent is drawn at its true radius, but never smaller than this, so it is seen at 480 px
MIN_AGENT_RADIUS_PX = 4.0


def agent_radius_px(radius_m: float, scale: float) -> float:
    """The drawn radius (px) of a body of ``radius_m`` metres at ``scale`` px per metre."""
    return max(MIN_AGENT_RADIUS_PX, float(radius_m) * float(scale))


def inside_status_text(walking: int, inside: int, walking_word: str) -> str:
    """``"<walking_word> N"`` while the episode runs; ``"truncated N"`` once it was cut off with N inside.

    ``walking`` is the count of live agents (``env.agents``), ``inside`` the count of agents that
    have not finished (status 0). After truncation ``env.agents`` is empty while ``inside`` is not.
    """
    if walking == 0 and inside > 0:
        return f"truncated {inside}"
    return f"{walking_word} {walking}"


def inside_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(n,) bool: which of ``points`` (n, 2) lie inside ``polygon`` (m, 2) (even-odd rule)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    x, y = pts[:, 0:1], pts[:, 1:2]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return ((crosses & (x < xc)).sum(axis=1) % 2) == 1


@dataclass(frozen=True)
class LegendItem:
    """One entry of a legend: a swatch of ``kind`` in ``colour`` (outlined in ``edge``), then ``label``.

    kind: ``box`` (a filled square), ``disc``, ``leader`` (a disc ringed red), ``dots`` (one small
    disc per colour of ``colours``), ``line``, ``triangle``, ``square`` (an outline, on a square
    of ``edge``) or ``circle`` (an outline).
    """

    label: str
    kind: str
    colour: tuple[int, int, int] = (0, 0, 0)
    edge: tuple[int, int, int] | None = None
    colours: tuple[tuple[int, int, int], ...] = ()


_KINDS = ("box", "disc", "leader", "dots", "line", "triangle", "square", "circle")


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
    rim: np.ndarray | None = None,
) -> None:
    """Stamp agents ``idx`` as ``disc`` in their group's ``palette`` colour, and ``ring`` round each leader.

    ``rim`` (offsets of each disc's outermost pixels) is drawn dark over all the discs, so that
    people standing closer than a marker's width read as a chain of circles, not one blot.
    """
    if not len(idx):
        return
    colour_of, leaders = column_colours(layout, idx, len(palette))
    stamp(frame, positions, idx, transform, palette, colour_of, disc)
    if rim is not None:
        stamp(frame, positions, idx, transform, _RIM, np.zeros(len(idx), dtype=np.int64), rim)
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


def band_font_size(width: int) -> int:
    """Font size (px) of the header and the legend in a frame ``width`` px wide."""
    return max(11, min(20, width // 30))


class PygameViewer:
    """Offscreen canvas plus an optional window. World coordinates have y up; pixels have y down.

    ``scene_rect`` (x, y, w, h) is where the scene is in the frame; ``to_px`` and ``transform``
    map world points into it. A subclass sets what ``header_text`` and ``legend_items`` read
    before calling ``__init__``, which lays the bands out.

    A frame is laid out in three bands, so that nothing written covers the scene: a header band
    on top (one line of text, :meth:`PygameViewer.header_text`), the scene in the middle (scaled to
    fit, centred), and a legend band at the bottom (:meth:`PygameViewer.legend_items`, wrapped over
    as many rows as it needs). The frame keeps the size it would have without the bands; the scene
    shrinks to make room. Drawing in the scene is clipped to it, and whatever a stamp spills over
    its edge is wiped before the bands are drawn. A frame too small for the bands drops the legend,
    then the header.
    """

    metadata_modes = ("human", "rgb_array")
    fill_scene = False  # True: the scene takes the whole room between the bands, whatever its aspect

    def __init__(
        self,
        bounds: tuple[float, float, float, float],
        size: int,
        render_mode: str,
        fps: int,
        caption: str,
    ) -> None:
        if render_mode not in self.metadata_modes:
            raise InputError(f"render_mode: expected one of {self.metadata_modes}, got {render_mode!r}")
        xmin, ymin, xmax, ymax = bounds
        full = size / max(xmax - xmin, ymax - ymin)
        self.width = max(1, int(round((xmax - xmin) * full)))
        self.height = max(1, int(round((ymax - ymin) * full)))
        self.render_mode = render_mode
        self.fps = fps
        self.caption = caption
        self._background: np.ndarray | None = None
        self._screen = None
        self._clock = None
        self._fonts: dict[int, Any] = {}
        self.band_font = band_font_size(self.width)
        # the band is laid out for every entry the view can have, so its height never changes;
        # each frame then draws the entries of what that frame shows (legend_shown)
        self._legend_items = self.legend_items()
        self._legend_rows = self._layout_legend(self._legend_items)
        line = self.font(self.band_font).get_linesize()
        self.header_height = line + 6
        self.legend_height = len(self._legend_rows) * (line + 4) + 6 if self._legend_rows else 0
        # A frame too small for its bands keeps at least 60 % of its height for the scene.
        if self.header_height + self.legend_height > 0.4 * self.height:
            self._legend_rows, self.legend_height = [], 0
        if self.header_height > 0.4 * self.height:
            self.header_height = 0
        avail = max(1, self.height - self.header_height - self.legend_height)
        self.scale = min(self.width / (xmax - xmin), avail / (ymax - ymin))  # pixels per scene unit
        sw = max(1, min(self.width, int(round((xmax - xmin) * self.scale))))
        sh = max(1, min(avail, int(round((ymax - ymin) * self.scale))))
        if self.fill_scene:
            sw, sh = self.width, avail
        ox = (self.width - sw) // 2
        oy = self.header_height + (avail - sh) // 2
        self.scene_rect = (ox, oy, sw, sh)
        self.transform = np.array(
            [xmin - ox / self.scale, ymax + oy / self.scale, self.scale], dtype=np.float64
        )

    # -- coordinates -------------------------------------------------------------------------
    def to_px(self, xy: np.ndarray) -> np.ndarray:
        """World points ``(n, 2)`` to pixel coordinates ``(n, 2)`` (float) of the frame."""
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

    def fitted_text_size(self, text: str, size: int, width: float, smallest: int = 8) -> int:
        """The largest font size <= ``size`` (and >= ``smallest``) at which ``text`` is at most ``width`` px wide."""
        while size > smallest and self.font(size).size(text)[0] > width:
            size -= 1
        return size

    def clamp_box(self, x: float, y: float, w: float, h: float, pad: float = 2.0) -> tuple[int, int]:
        """Top-left corner of a ``w`` x ``h`` box at (x, y), moved inside the scene by ``pad`` px."""
        ox, oy, sw, sh = self.scene_rect
        x = min(max(x, ox + pad), ox + sw - w - pad)
        y = min(max(y, oy + pad), oy + sh - h - pad)
        return int(round(x)), int(round(y))

    def fit_label_block(
        self, polygon_px: np.ndarray, lines: list[tuple[str, int]], pad: float = 3.0, smallest: int = 9
    ) -> list[tuple[Any, tuple[int, int]]] | None:
        """Place ``lines`` of (text, font size), stacked and centred, wholly inside ``polygon_px``.

        Tries the sizes shrunk step by step to ``smallest``, at the polygon's centroid first and
        then at points inside it nearer the centroid first. Returns each line's rendered image
        and top-left corner, or None if the block fits nowhere.
        """
        poly = np.asarray(polygon_px, dtype=np.float64)
        centre = poly.mean(axis=0)
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 25), np.linspace(lo[1], hi[1], 25))
        grid = np.column_stack([gx.ravel(), gy.ravel()])
        grid = grid[inside_polygon(grid, poly)]
        order = np.argsort(np.hypot(*(grid - centre).T), kind="stable")
        candidates = np.vstack([centre[None, :], grid[order]])
        factor = 1.0
        while True:
            sizes = [max(smallest, int(round(s * factor))) for _, s in lines]
            dims = [self.font(s).size(t) for (t, _), s in zip(lines, sizes)]
            bw = max(d[0] for d in dims) + 2 * pad
            bh = sum(d[1] for d in dims) + 2 * pad
            for cx, cy in candidates:
                x0, y0 = cx - bw / 2, cy - bh / 2
                xs = np.linspace(x0, x0 + bw, 7)
                ys = np.linspace(y0, y0 + bh, 5)
                edge = np.vstack(
                    [
                        np.column_stack([xs, np.full_like(xs, y0)]),
                        np.column_stack([xs, np.full_like(xs, y0 + bh)]),
                        np.column_stack([np.full_like(ys, x0), ys]),
                        np.column_stack([np.full_like(ys, x0 + bw), ys]),
                    ]
                )
                if not inside_polygon(edge, poly).all():
                    continue
                corners_in = (
                    (poly[:, 0] > x0) & (poly[:, 0] < x0 + bw) & (poly[:, 1] > y0) & (poly[:, 1] < y0 + bh)
                )
                if corners_in.any():  # a reflex corner pokes into the box
                    continue
                out, y = [], y0 + pad
                for (t, _), s, (w, h) in zip(lines, sizes, dims):
                    out.append(
                        (self.font(s).render(t, True, BAND_TEXT), (int(round(cx - w / 2)), int(round(y))))
                    )
                    y += h
                return out
            if all(s <= smallest for s in sizes):
                return None
            factor *= 0.9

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

    # -- the bands -----------------------------------------------------------------------------
    def header_text(self) -> str:
        """The line of text in the header band (time and counts); empty by default."""
        return ""

    def legend_items(self) -> list[LegendItem]:
        """The entries of the legend band; none by default."""
        return []

    def legend_shown(self, item: LegendItem) -> bool:
        """Whether the current frame has the mark of ``item`` (a mark that comes and goes, such as
        a casualty, is named only while one is drawn); every entry by default."""
        return True

    def _swatch_size(self) -> int:
        return max(8, int(0.8 * self.font(self.band_font).get_height()))

    def _layout_legend(self, items: list[LegendItem]) -> list[list[tuple[LegendItem, int]]]:
        """Rows of (item, its width in px) that each fit the frame's width."""
        for item in items:
            if item.kind not in _KINDS:
                raise InputError(
                    f"legend item {item.label!r}: kind must be one of {_KINDS}, got {item.kind!r}"
                )
        font = self.font(self.band_font)
        sw = self._swatch_size()
        rows: list[list[tuple[LegendItem, int]]] = [[]]
        used = 6
        for item in items:
            w = sw + 4 + font.size(item.label)[0] + 12
            if rows[-1] and used + w > self.width - 4:
                rows.append([])
                used = 6
            rows[-1].append((item, w))
            used += w
        return [r for r in rows if r]

    def _draw_swatch(self, surface: Any, pygame: Any, item: LegendItem, x: int, y: int, s: int) -> None:
        """Draw ``item``'s swatch in the ``s`` x ``s`` px square with top-left corner (x, y)."""
        cx, cy, r = x + s / 2, y + s / 2, s / 2
        kind = item.kind
        if kind == "box":
            pygame.draw.rect(surface, item.colour, pygame.Rect(x, y, s, s))
            if item.edge is not None:
                pygame.draw.rect(surface, item.edge, pygame.Rect(x, y, s, s), width=1)
        elif kind == "square":
            if item.edge is not None:  # the ground the outline is seen on
                pygame.draw.rect(surface, item.edge, pygame.Rect(x, y, s, s))
            pygame.draw.rect(surface, item.colour, pygame.Rect(x + 2, y + 2, s - 4, s - 4), width=2)
        elif kind == "circle":
            pygame.draw.circle(surface, item.colour, (cx, cy), r - 1, width=2)
            if item.edge is not None:
                pygame.draw.circle(surface, item.edge, (cx, cy), r, width=1)
        elif kind == "disc":
            pygame.draw.circle(surface, item.colour, (cx, cy), r)
            if item.edge is not None:
                pygame.draw.circle(surface, item.edge, (cx, cy), r, width=1)
        elif kind == "leader":
            pygame.draw.circle(surface, LEADER_RING, (cx, cy), r, width=max(2, int(s / 5)))
            pygame.draw.circle(surface, item.colour, (cx, cy), max(2.0, 0.4 * r))
        elif kind == "dots":
            cols = item.colours or (item.colour,)
            k = len(cols)
            rr = max(2.0, min(r * 0.55, s / (2.2 * k) + 1))
            for j, c in enumerate(cols):
                pygame.draw.circle(surface, c, (x + (j + 0.5) * s / k, cy + (j % 2 - 0.5) * 0.5 * r), rr)
        elif kind == "line":
            if item.edge is not None:
                pygame.draw.line(surface, item.edge, (x, cy), (x + s, cy), width=5)
            pygame.draw.line(surface, item.colour, (x, cy), (x + s, cy), width=3)
        elif kind == "triangle":
            pts = [(cx, y), (x, y + s - 1), (x + s, y + s - 1)]
            pygame.draw.polygon(surface, item.colour, pts)
            pygame.draw.polygon(surface, item.edge or (30, 30, 30), pts, width=1)

    def legend_box(self) -> tuple[int, int, int, int] | None:
        """(x, y, w, h) of the legend band in the frame, or None without a legend."""
        if not self._legend_rows:
            return None
        return (0, self.height - self.legend_height, self.width, self.legend_height)

    def _draw_legend(self, surface: Any, pygame: Any) -> None:
        box = self.legend_box()
        if box is None:
            return
        font = self.font(self.band_font)
        line = font.get_linesize()
        s = self._swatch_size()
        pygame.draw.line(surface, BAND_RULE, (0, box[1]), (self.width - 1, box[1]), width=1)
        shown = [item for item in self._legend_items if self.legend_shown(item)]
        rows = self._legend_rows if len(shown) == len(self._legend_items) else self._layout_legend(shown)
        y = box[1] + 4
        for row in rows:
            x = 6
            for item, w in row:
                self._draw_swatch(surface, pygame, item, x, int(y + (line - s) / 2), s)
                surface.blit(font.render(item.label, True, BAND_TEXT), (x + s + 4, y + 1))
                x += w
            y += line + 4

    def _draw_header(self, surface: Any, pygame: Any) -> None:
        if self.header_height == 0:
            return
        text = self.header_text()
        if text:
            size = self.fitted_text_size(text, self.band_font, self.width - 12)
            img = self.font(size).render(text, True, BAND_TEXT)
            surface.blit(img, (6, max(0, (self.header_height - img.get_height()) // 2)))
        pygame.draw.line(
            surface, BAND_RULE, (0, self.header_height - 1), (self.width - 1, self.header_height - 1), width=1
        )

    # -- to be provided by a subclass ----------------------------------------------------------
    def draw_background(self, surface: Any, pygame: Any) -> None:
        """Draw the static layer of the scene (once per reset); drawing is clipped to ``scene_rect``."""
        raise NotImplementedError

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        """Draw the moving layer on ``frame`` (``surface`` shares its memory), within ``scene_rect``."""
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
            canvas.fill(BAND)
            canvas.set_clip(pygame.Rect(*self.scene_rect))
            self.draw_background(canvas, pygame)
            canvas.set_clip(None)
            # surfarray is (W, H); frames are (H, W).
            self._background = np.ascontiguousarray(pygame.surfarray.array3d(canvas).transpose(1, 0, 2))
        frame = self._background.copy()
        surface = pygame.image.frombuffer(frame, (self.width, self.height), "RGB")
        surface.set_clip(pygame.Rect(*self.scene_rect))
        self.draw_frame(frame, surface, pygame)
        surface.set_clip(None)
        # Stamps clip at the frame, not the scene: wipe what spilled into the bands and margins.
        ox, oy, sw, sh = self.scene_rect
        bg = self._background
        frame[:oy] = bg[:oy]
        frame[oy + sh :] = bg[oy + sh :]
        frame[oy : oy + sh, :ox] = bg[oy : oy + sh, :ox]
        frame[oy : oy + sh, ox + sw :] = bg[oy : oy + sh, ox + sw :]
        self._draw_header(surface, pygame)
        self._draw_legend(surface, pygame)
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
