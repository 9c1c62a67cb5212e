"""The perspective view: the terrain mesh in 3D with the column on it, in numpy, numba and pygame.

No OpenGL: the mesh (the walking terrain, thinned to at most ``mesh_nodes`` per side) is cut
into triangles, each flat-shaded (Lambert, light from the north-west, hypsometric colour, a
little haze with distance) and rasterised by a numba kernel into a z-buffer. The camera stands
behind the start, looking along the march toward the middle of the map, with heights
exaggerated so that the relief reads at map scale. The mesh image and its z-buffer are the
background, drawn once per reset; each frame projects the agents, the snipers and the planned
paths with the same camera and draws only what the z-buffer says is in sight.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from antmarch.envs.common.raster import disc_offsets, ring_offsets
from antmarch.envs.common.viewer import LEADER_RING, PygameViewer, column_colours
from antmarch.envs.mountain_march.render_topdown import (
    GOAL,
    GROUP_COLOURS,
    PATH,
    PATH_EDGE,
    TEXT,
    draw_sniper,
    status_text,
    terrain_colours,
    text_size,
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


class PerspectiveViewer(PygameViewer):
    """Perspective viewer of one :class:`~antmarch.envs.mountain_march.mountain_march.MountainMarchEnv`."""

    mesh_nodes = 160  # at most this many mesh vertices per side
    pitch_deg = 32.0  # camera elevation above the horizontal
    fov_deg = 55.0  # horizontal field of view
    lift = 12.0  # m (before exaggeration) agents are drawn above the ground, so slopes do not hide them

    def __init__(self, env: Any, render_mode: str, size: int) -> None:
        height = max(32, int(round(0.75 * size)))
        super().__init__(
            (0.0, 0.0, float(size), float(height)),
            size,
            render_mode,
            env.metadata["render_fps"],
            "mountain_march_v0",
        )
        self.env = env
        w = env.world
        t = w.terrain
        xmin, ymin, xmax, ymax = t.extent
        h = t.heights
        span = max(xmax - xmin, ymax - ymin)
        relief = max(float(np.ptp(h)), 1.0)
        # Relief of about an eighth of the map's span reads well at this pitch.
        self.exaggeration = float(np.clip(0.12 * span / relief, 1.0, 10.0))
        d = w.goal - w.start
        ahead = d / np.hypot(*d)
        centre = np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax), float(h.mean()) * self.exaggeration])
        dist = 1.25 * span
        pitch = math.radians(self.pitch_deg)
        eye = centre + np.array(
            [-ahead[0] * dist * math.cos(pitch), -ahead[1] * dist * math.cos(pitch), dist * math.sin(pitch)]
        )
        self.camera = Camera(eye, centre, self.width, self.height, self.fov_deg)
        self.near = 1e-3 * span
        self._zbuf: np.ndarray | None = None
        self._disc = disc_offsets(1.5)
        self._ring = ring_offsets(3.0, 4.5)

    def _ground(self, xy: np.ndarray) -> np.ndarray:
        """World (n, 2) to exaggerated 3D points on the ground plus the lift."""
        t = self.env.world.terrain
        xmin, ymin, xmax, ymax = t.extent
        x = np.clip(xy[:, 0], xmin, xmax)
        y = np.clip(xy[:, 1], ymin, ymax)
        z = bilinear_heights(t.heights, t.cell_size, t.origin[0], t.origin[1], x, y)
        return np.column_stack([x, y, (z + self.lift) * self.exaggeration])

    def _mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.env.world
        t = w.terrain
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
        h, w = self.height, self.width
        t = np.linspace(0.0, 1.0, h)[:, None]
        sky = (1.0 - t) * SKY_TOP + t * SKY_LOW
        img = np.ascontiguousarray(np.broadcast_to(sky[:, None, :], (h, w, 3)).astype(np.uint8))
        zbuf = np.full((h, w), np.inf)
        verts, tris, colours = self._mesh()
        rasterise_mesh(img, zbuf, self.camera.project(verts), tris, colours, self.near)
        self._zbuf = zbuf
        pygame.surfarray.blit_array(surface, img.transpose(1, 0, 2))
        env = self.env
        for threat in env.threats:
            p = self.camera.project(self._ground(np.array([threat.position])))[0]
            if self._visible(p):
                draw_sniper(pygame, surface, p[0], p[1], 6.0)
        g = self.camera.project(self._ground(np.array([env.goal])))[0]
        if g[2] > 0:
            top = (g[0], g[1] - 18)
            pygame.draw.line(surface, PATH_EDGE, (g[0], g[1]), top, width=2)
            pygame.draw.polygon(surface, GOAL, [top, (top[0] + 10, top[1] + 4), (top[0], top[1] + 8)])

    def _visible(self, p: np.ndarray, tolerance: float = 0.02) -> bool:
        if p[2] <= 0 or self._zbuf is None:
            return False
        x, y = int(math.floor(p[0])), int(math.floor(p[1]))
        if not (0 <= x < self.width and 0 <= y < self.height):
            return False
        return bool(p[2] <= self._zbuf[y, x] * (1.0 + tolerance))

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        env = self.env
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
                    pygame.draw.line(surface, PATH, scr[a, :2], scr[a + 1, :2], width=2)
        scr = self.camera.project(self._ground(np.asarray(env.positions)))
        idx = np.flatnonzero(env.status != 2)
        if len(idx) and self._zbuf is not None:
            colour_of, leaders = column_colours(env.layout, idx, len(GROUP_COLOURS))
            stamp_visible(frame, self._zbuf, scr, idx, GROUP_COLOURS, colour_of, self._disc, 0.02)
            red = np.array([LEADER_RING], dtype=np.uint8)
            stamp_visible(
                frame, self._zbuf, scr, leaders, red, np.zeros(len(leaders), np.int64), self._ring, 0.02
            )
        self.text(surface, status_text(env), (6, 4), text_size(self.width), TEXT)

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_zbuf"] = None
        return state
