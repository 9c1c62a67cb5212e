"""The perspective view: the terrain mesh in 3D with the column on it, in numpy, numba and pygame.

No OpenGL: the mesh (the walking terrain, thinned to at most ``mesh_nodes`` per side) is cut
into triangles, each flat-shaded (Lambert, light from the north-west, hypsometric colour, a
little haze with distance) and rasterised by a numba kernel into a z-buffer. The camera stands
behind the start, looking toward the middle of the map along the map's axis nearest the march's
heading (so the map's near edge runs across the view), with heights
exaggerated so that the relief reads at map scale. The mesh image and its z-buffer are the
background, drawn once per reset; each frame projects the agents, the snipers and the planned
paths with the same camera and draws only what the z-buffer says is in sight.

The view sits between a header band (time and counts, as in the top-down view) and a legend
band (leader, followers, planned route, sniper, goal). The camera's zoom and centre are fitted
to the mesh once, so that the terrain spans the view's width (or its height) and its near
edge sits on the bottom of the view: no empty band of sky below the ground.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from antmarch.envs.common.raster import disc_offsets, ring_offsets
from antmarch.envs.common.viewer import LEADER_RING, LegendItem, PygameViewer, agent_radius_px, column_colours
from antmarch.envs.mountain_march.rendering import (
    GOAL,
    GROUP_COLOURS,
    PATH,
    PATH_EDGE,
    absent_marks,
    draw_sniper,
    march_legend,
    status_text,
    terrain_colours,
)
from antmarch.planners.jit import njit
from antmarch.planners.terrain import bilinear_heights

__all__ = ["Camera", "PerspectiveViewer", "rasterise_mesh"]

SKY_TOP = np.array([120, 160, 210], dtype=np.float64)
SKY_LOW = np.array([214, 226, 238], dtype=np.float64)


@njit(cache=True)
def project(cam, pts, out):
    """Project world points ``pts`` (n, 3) with camera ``cam``; ``out`` (n, 3) gets px, py, depth.

    ``cam`` = eye (3), right (3), up (3), forward (3), focal length (px), half width, half height.
    Depth <= 0 marks a point behind the camera.
    """
    for k in range(pts.shape[0]):
        dx = pts[k, 0] - cam[0]
        dy = pts[k, 1] - cam[1]
        dz = pts[k, 2] - cam[2]
        cx = dx * cam[3] + dy * cam[4] + dz * cam[5]
        cy = dx * cam[6] + dy * cam[7] + dz * cam[8]
        cz = dx * cam[9] + dy * cam[10] + dz * cam[11]
        out[k, 2] = cz
        if cz > 1e-6:
            out[k, 0] = cam[13] + cam[12] * cx / cz
            out[k, 1] = cam[14] - cam[12] * cy / cz
        else:
            out[k, 0] = -1e9
            out[k, 1] = -1e9


@njit(cache=True)
def rasterise_mesh(img, zbuf, scr, tris, colours, near):
    """Z-buffered fill of triangles ``tris`` (m, 3) of projected vertices ``scr`` (px, py, depth).

    Depth is interpolated as 1/z (perspective-correct). Triangles with a vertex nearer than
    ``near`` are skipped.
    """
    h = img.shape[0]
    w = img.shape[1]
    for t in range(tris.shape[0]):
        a = tris[t, 0]
        b = tris[t, 1]
        c = tris[t, 2]
        za = scr[a, 2]
        zb = scr[b, 2]
        zc = scr[c, 2]
        if za < near or zb < near or zc < near:
            continue
        ax = scr[a, 0]
        ay = scr[a, 1]
        bx = scr[b, 0]
        by = scr[b, 1]
        cx = scr[c, 0]
        cy = scr[c, 1]
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if abs(area) < 1e-12:
            continue
        x_lo = max(int(math.floor(min(ax, bx, cx))), 0)
        x_hi = min(int(math.ceil(max(ax, bx, cx))), w - 1)
        y_lo = max(int(math.floor(min(ay, by, cy))), 0)
        y_hi = min(int(math.ceil(max(ay, by, cy))), h - 1)
        if x_lo > x_hi or y_lo > y_hi:
            continue
        inv = 1.0 / area
        ia = 1.0 / za
        ib = 1.0 / zb
        ic = 1.0 / zc
        r = colours[t, 0]
        g = colours[t, 1]
        bl = colours[t, 2]
        for py in range(y_lo, y_hi + 1):
            sy = py + 0.5
            for px in range(x_lo, x_hi + 1):
                sx = px + 0.5
                w0 = ((bx - sx) * (cy - sy) - (by - sy) * (cx - sx)) * inv
                w1 = ((cx - sx) * (ay - sy) - (cy - sy) * (ax - sx)) * inv
                w2 = 1.0 - w0 - w1
                if w0 < -1e-9 or w1 < -1e-9 or w2 < -1e-9:
                    continue
                depth = 1.0 / (w0 * ia + w1 * ib + w2 * ic)
                if depth < zbuf[py, px]:
                    zbuf[py, px] = depth
                    img[py, px, 0] = r
                    img[py, px, 1] = g
                    img[py, px, 2] = bl


@njit(cache=True)
def stamp_visible(frame, zbuf, scr, idx, colours, colour_of, offsets, tolerance):
    """Stamp ``offsets`` at projected points ``scr[idx[k]]`` that the terrain does not hide."""
    h = frame.shape[0]
    w = frame.shape[1]
    for k in range(idx.shape[0]):
        i = idx[k]
        depth = scr[i, 2]
        if depth <= 0.0:
            continue
        x = int(math.floor(scr[i, 0]))
        y = int(math.floor(scr[i, 1]))
        if x < 0 or y < 0 or x >= w or y >= h:
            continue
        if depth > zbuf[y, x] * (1.0 + tolerance):
            continue
        c = colour_of[k]
        for o in range(offsets.shape[0]):
            px = x + offsets[o, 0]
            py = y + offsets[o, 1]
            if 0 <= px < w and 0 <= py < h:
                frame[py, px, 0] = colours[c, 0]
                frame[py, px, 1] = colours[c, 1]
                frame[py, px, 2] = colours[c, 2]


class Camera:
    """A pinhole camera looking from ``eye`` at ``target``, z up."""

    def __init__(self, eye: np.ndarray, target: np.ndarray, width: int, height: int, fov_deg: float) -> None:
        f = np.asarray(target, float) - np.asarray(eye, float)
        f /= np.linalg.norm(f)
        r = np.cross(f, [0.0, 0.0, 1.0])
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        focal = 0.5 * width / math.tan(math.radians(0.5 * fov_deg))
        self.eye = np.asarray(eye, float)
        self.packed = np.concatenate([self.eye, r, u, f, [focal, 0.5 * width, 0.5 * height]])

    def project(self, pts: np.ndarray) -> np.ndarray:
        pts = np.ascontiguousarray(pts, dtype=np.float64).reshape(-1, 3)
        out = np.empty_like(pts)
        project(self.packed, pts, out)
        return out

    def fit(self, pts: np.ndarray, width: int, height: int, margin: float = 0.02) -> None:
        """Zoom and move the image centre so that ``pts`` (in front of the camera) span the view.

        The points' projection is scaled to the view's width or height, whichever is reached
        first (less ``margin`` of it), centred across, and its lowest point put on the bottom row.
        """
        scr = self.project(pts)
        scr = scr[scr[:, 2] > 0]
        if not len(scr):
            return
        lo, hi = scr[:, :2].min(axis=0), scr[:, :2].max(axis=0)
        span = np.maximum(hi - lo, 1e-9)
        k = min(width * (1.0 - margin) / span[0], height * (1.0 - margin) / span[1])
        cx, cy = self.packed[13], self.packed[14]
        self.packed[12] *= k
        # After zooming about (cx, cy): centre across, lowest point on the bottom row.
        self.packed[13] = 0.5 * width - k * (0.5 * (lo[0] + hi[0]) - cx)
        self.packed[14] = (height - 0.5) - k * (hi[1] - cy)


class PerspectiveViewer(PygameViewer):
    """Perspective viewer of one :class:`~antmarch.envs.mountain_march.mountain_march.MountainMarchEnv`."""

    mesh_nodes = 160  # at most this many mesh vertices per side
    pitch_deg = 32.0  # camera elevation above the horizontal
    fov_deg = 55.0  # horizontal field of view
    lift = 12.0  # m (before exaggeration) agents are drawn above the ground, so slopes do not hide them

    fill_scene = True  # the camera takes whatever room the bands leave

    def __init__(self, env: Any, render_mode: str, size: int) -> None:
        self.env = env
        height = max(32, int(round(0.75 * size)))
        super().__init__(
            (0.0, 0.0, float(size), float(height)),
            size,
            render_mode,
            env.metadata["render_fps"],
            "mountain_march_v0",
        )
        w = env.world
        t = w.terrain
        xmin, ymin, xmax, ymax = t.extent
        h = t.heights
        span = max(xmax - xmin, ymax - ymin)
        relief = max(float(np.ptp(h)), 1.0)
        # Relief of about an eighth of the map's span reads well at this pitch.
        self.exaggeration = float(np.clip(0.12 * span / relief, 1.0, 10.0))
        d = w.goal - w.start
        # Along the map's axis nearest the march's heading: the map's near edge then runs across
        # the bottom of the view instead of pointing a corner at the camera.
        ahead = np.zeros(2)
        axis = int(np.argmax(np.abs(d)))
        ahead[axis] = 1.0 if d[axis] >= 0 else -1.0
        centre = np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax), float(h.mean()) * self.exaggeration])
        dist = 1.25 * span
        pitch = math.radians(self.pitch_deg)
        eye = centre + np.array(
            [-ahead[0] * dist * math.cos(pitch), -ahead[1] * dist * math.cos(pitch), dist * math.sin(pitch)]
        )
        ox, oy, vw, vh = self.scene_rect
        self.view_size = (vw, vh)  # px of the 3D view; the camera works in the view's own pixels
        self.camera = Camera(eye, centre, vw, vh, self.fov_deg)
        self.camera.fit(self._mesh_vertices()[0], vw, vh)
        self.near = 1e-3 * span
        self._zbuf: np.ndarray | None = None
        body = agent_radius_px(0.5 * env.config.dynamics.min_separation, 0.0)  # metres are sub-pixel here
        self._disc = disc_offsets(body)
        self._ring = ring_offsets(body + 1.0, body + 2.5)

    def _ground(self, xy: np.ndarray) -> np.ndarray:
        """World (n, 2) to exaggerated 3D points on the ground plus the lift."""
        t = self.env.world.terrain
        xmin, ymin, xmax, ymax = t.extent
        x = np.clip(xy[:, 0], xmin, xmax)
        y = np.clip(xy[:, 1], ymin, ymax)
        z = bilinear_heights(t.heights, t.cell_size, t.origin[0], t.origin[1], x, y)
        return np.column_stack([x, y, (z + self.lift) * self.exaggeration])

    def header_text(self) -> str:
        return status_text(self.env)

    def legend_items(self) -> list[LegendItem]:
        return march_legend(self.env, topdown=False)

    def legend_shown(self, item: LegendItem) -> bool:
        return item.label not in absent_marks(self.env)

    def _mesh_vertices(self) -> tuple[np.ndarray, np.ndarray]:
        """The mesh's exaggerated 3D vertices and its triangles (two per grid cell)."""
        t = self.env.world.terrain
        nr, nc = t.shape
        step = max(1, math.ceil(max(nr, nc) / self.mesh_nodes))
        rows = np.unique(np.r_[np.arange(0, nr, step), nr - 1])
        cols = np.unique(np.r_[np.arange(0, nc, step), nc - 1])
        hh = t.heights[np.ix_(rows, cols)]
        gx, gy = np.meshgrid(t.origin[0] + cols * t.cell_size, t.origin[1] + rows * t.cell_size)
        verts = np.column_stack([gx.ravel(), gy.ravel(), hh.ravel() * self.exaggeration])
        m, k = len(rows), len(cols)
        base = (np.arange(m - 1)[:, None] * k + np.arange(k - 1)[None, :]).ravel()
        tris = np.concatenate(
            [np.column_stack([base, base + 1, base + k + 1]), np.column_stack([base, base + k + 1, base + k])]
        ).astype(np.int64)
        return verts, tris

    def _mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.env.world
        t = w.terrain
        verts, tris = self._mesh_vertices()
        # Flat shade per triangle: Lambert from the north-west, the ramp colour, haze with distance.
        p0, p1, p2 = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
        n = np.cross(p1 - p0, p2 - p0)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        n[n[:, 2] < 0] *= -1.0
        light = np.array([-0.5, 0.5, math.sqrt(0.5)])
        shade = np.clip(n @ light, 0.0, 1.0)
        mean_h = (p0[:, 2] + p1[:, 2] + p2[:, 2]) / (3.0 * self.exaggeration)
        lo, span = float(t.heights.min()), float(max(np.ptp(t.heights), 1.0))
        rgb = terrain_colours(mean_h, lo, span) * (0.3 + 0.7 * shade)[:, None]
        centre = (p0 + p1 + p2) / 3.0
        dist = np.linalg.norm(centre - self.camera.eye, axis=1)
        haze = np.clip((dist - dist.min()) / max(np.ptp(dist), 1e-9), 0.0, 1.0)[:, None] * 0.35
        rgb = (1.0 - haze) * rgb + haze * SKY_LOW
        return verts, tris, np.clip(rgb, 0, 255).astype(np.uint8)

    def draw_background(self, surface: Any, pygame: Any) -> None:
        w, h = self.view_size
        ox, oy = self.scene_rect[:2]
        t = np.linspace(0.0, 1.0, h)[:, None]
        sky = (1.0 - t) * SKY_TOP + t * SKY_LOW
        img = np.ascontiguousarray(np.broadcast_to(sky[:, None, :], (h, w, 3)).astype(np.uint8))
        zbuf = np.full((h, w), np.inf)
        verts, tris, colours = self._mesh()
        rasterise_mesh(img, zbuf, self.camera.project(verts), tris, colours, self.near)
        self._zbuf = zbuf
        surface.blit(pygame.surfarray.make_surface(img.transpose(1, 0, 2)), (ox, oy))
        env = self.env
        for threat in env.threats:
            p = self.camera.project(self._ground(np.array([threat.position])))[0]
            if self._visible(p):
                draw_sniper(pygame, surface, p[0] + ox, p[1] + oy, 6.0)
        g = self.camera.project(self._ground(np.array([env.goal])))[0]
        if g[2] > 0:
            g = (g[0] + ox, g[1] + oy)
            top = (g[0], g[1] - 18)
            pygame.draw.line(surface, PATH_EDGE, (g[0], g[1]), top, width=2)
            pygame.draw.polygon(surface, GOAL, [top, (top[0] + 10, top[1] + 4), (top[0], top[1] + 8)])

    def _visible(self, p: np.ndarray, tolerance: float = 0.02) -> bool:
        if p[2] <= 0 or self._zbuf is None:
            return False
        x, y = int(math.floor(p[0])), int(math.floor(p[1]))
        if not (0 <= x < self.view_size[0] and 0 <= y < self.view_size[1]):
            return False
        return bool(p[2] <= self._zbuf[y, x] * (1.0 + tolerance))

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        env = self.env
        ox, oy, vw, vh = self.scene_rect
        shift = np.array([ox, oy], dtype=np.float64)
        for path in env.planned_paths.values():
            if len(path) < 2:
                continue
            seg = np.hypot(*np.diff(path, axis=0).T)
            arc = np.concatenate([[0.0], np.cumsum(seg)])
            s = np.linspace(0.0, arc[-1], max(2, int(arc[-1] / env.terrain.cell_size) + 2))
            dense = np.column_stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])])
            scr = self.camera.project(self._ground(dense))
            vis = [self._visible(p) for p in scr]
            for a in range(len(scr) - 1):
                if vis[a] and vis[a + 1]:
                    pygame.draw.line(surface, PATH, scr[a, :2] + shift, scr[a + 1, :2] + shift, width=2)
        scr = self.camera.project(self._ground(np.asarray(env.positions)))
        idx = np.flatnonzero(env.status != 2)
        if len(idx) and self._zbuf is not None:
            view = frame[oy : oy + vh, ox : ox + vw]  # whole rows (the view spans the frame's width)
            colour_of, leaders = column_colours(env.layout, idx, len(GROUP_COLOURS))
            stamp_visible(view, self._zbuf, scr, idx, GROUP_COLOURS, colour_of, self._disc, 0.02)
            red = np.array([LEADER_RING], dtype=np.uint8)
            stamp_visible(
                view, self._zbuf, scr, leaders, red, np.zeros(len(leaders), np.int64), self._ring, 0.02
            )

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_zbuf"] = None
        return state
