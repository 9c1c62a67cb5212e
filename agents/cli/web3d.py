"""The Web3D replay: one recorded episode as one self-contained HTML page in 3D.

The page is a plotly WebGL 3D scene (plotly.js is embedded, so the page fetches nothing and
plays from disk with the network off) plus a small player of our own: a header with the time
and the counts, play/pause, a timeline, the playback speed, a camera that follows a chosen
group, and toggles for the routes and (on the march) the snipers' viewsheds. Drag to orbit,
scroll to zoom, right-drag (or the mode bar) to pan.

**What is drawn.** The march: the terrain as a lit surface coloured by elevation, with cliff
cells in rock colour; each sniper (a red diamond at eye height) with its range as a ring on
the ground and the ground it sees tinted red; the start and the goal with its radius; each
leader's planned route draped on the ground; followers as dots coloured by group, leaders as
larger diamonds; casualties as black crosses where they fell. The station: the floor, the
obstacles extruded to ``WALL_HEIGHT`` and labelled with their names (A-D) and labels, the
gangways (green when safe, amber when fire blocks them) labelled M and N, the start S, the fire
as an orange volume (its outline extruded to ``FIRE_HEIGHT``) rebuilt whenever it spreads, the
people and the leaders' routes.

**Playing.** The frames are not plotly animation frames: ``Plotly.animate`` and
``Plotly.restyle`` re-run the whole figure (every trace, every text label) on each frame,
seconds per frame in software WebGL. The player decodes a frame's positions and hands them to
the agents' WebGL traces directly, then redraws the scene once. That reaches into plotly.js's
3D scene object (``_fullLayout.scene._scene``: its traces, ``glplot``, camera), checked with
plotly 7.2; the ``web`` extra pins plotly below 8. On software WebGL (SwiftShader) the scene's
context is made without antialiasing.

**Size.** Positions are quantised to 16 bits per coordinate over the map (x and y; on the
march also the height, over the terrain's range), so an error of at most half a step, which
the page reports as ``antmarchReplay.quant``. Frames are dropped by one rule: keep every k-th
capture and always the last, with k the smallest integer >= 1 such that the page holds at
most ``max_frames`` frames and at most ``max_bytes`` bytes of positions. With the defaults
(2000 frames, 9 MB) a rollout of 1000 agents over 1000 steps keeps every step. The static
scene is decimated to at most ``MAX_SURFACE`` nodes a side (cliffs and viewsheds by their
maximum over the dropped nodes, so none disappears).

**The test hook.** ``window.antmarchReplay`` has ``nFrames``, ``frame``, ``times``,
``counts(k)``, ``seek(k)``, ``play()``, ``pause()``, ``recorded(k)`` (the decoded positions of
frame k, one ``[x, y, z]`` per agent), ``shown()`` (the positions drawn now, read back from the
plotted traces; ``null`` for an agent not drawn), ``quant`` and ``measureFps(ms)`` (a promise of
the frames per second from requestAnimationFrame timestamps while every frame draws the next
step).
"""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from antmarch.agents.cli.files import atomic_write
from antmarch.agents.cli.web3d_recorder import Replay

__all__ = [
    "MAX_BYTES",
    "MAX_FRAMES",
    "MAX_SURFACE",
    "WALL_HEIGHT",
    "build_page",
    "check_plotly",
    "frame_stride",
    "kept_frames",
    "quantise",
    "write_replay_html",
]

MAX_FRAMES = 2000  # frames a page holds at most (default)
MAX_BYTES = 9_000_000  # bytes of quantised positions a page holds at most (default), before base64
MAX_SURFACE = 128  # terrain nodes a side at most on the page
WALL_HEIGHT = 4.0  # m, the height the station's obstacles are extruded to
FIRE_HEIGHT = 6.0  # m, the height of the fire volume
PERSON_HEIGHT = 0.9  # m, where a person's marker sits above the station floor
FOLLOWER_COLOURS = {
    # the same colours by group as the pygame views
    "march": [[31, 119, 180], [148, 103, 189], [255, 127, 14], [23, 190, 207], [227, 119, 194],
              [140, 86, 75], [188, 189, 34], [127, 127, 127]],
    "evacuation": [[31, 119, 180], [44, 160, 44], [148, 103, 189], [140, 86, 75], [227, 119, 194],
                   [127, 127, 127], [188, 189, 34], [23, 190, 207], [255, 127, 14]],
}  # fmt: skip
_RAMP = [(0.0, (86, 140, 72)), (0.25, (160, 178, 98)), (0.5, (196, 170, 110)), (0.75, (150, 118, 90)),
         (1.0, (236, 232, 228))]  # fmt: skip
_ROCK = (78, 62, 56)
_SEEN = (235, 30, 30)  # the tint of the ground a sniper sees
_Q = 65535  # the largest 16-bit step


def check_plotly(flag: str = "html") -> None:
    """ValueError naming ``flag`` and the ``web`` extra when plotly is not installed."""
    _plotly(flag)


def _plotly(flag: str = "html"):
    try:
        import plotly.graph_objects as go
        from plotly.offline import get_plotlyjs
    except ImportError:
        raise ValueError(
            f"{flag}: the Web3D replay needs plotly, in the web extra: pip install 'antmarch[web]'"
        ) from None
    return go, get_plotlyjs


# -- frames and quantisation ---------------------------------------------------------------------
def frame_stride(n_captures: int, n_agents: int, dims: int, max_frames: int, max_bytes: int) -> int:
    """The k of the frame rule (see the module docstring): every k-th capture and the last are kept."""
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 2:
        raise ValueError(f"max_frames: expected an integer >= 2, got {max_frames!r}")
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes < 1:
        raise ValueError(f"max_bytes: expected an integer >= 1, got {max_bytes!r}")
    if n_captures < 1:
        raise ValueError("replay: nothing recorded; call reset() first")
    per_frame = n_agents * dims * 2
    if 2 * per_frame > max_bytes and n_captures > 1:
        raise ValueError(
            f"max_bytes: {max_bytes} bytes cannot hold two frames of {n_agents} agents ({per_frame} bytes each)"
        )
    k = max(1, math.ceil((n_captures - 1) / (max_frames - 1)))
    while len(kept_frames(n_captures, k)) * per_frame > max_bytes:
        k += 1
    return k


def kept_frames(n_captures: int, stride: int) -> np.ndarray:
    """Indices of the captures kept with ``stride``: 0, k, 2k, ... and always the last."""
    kept = list(range(0, n_captures, stride))
    if kept[-1] != n_captures - 1:
        kept.append(n_captures - 1)
    return np.asarray(kept, dtype=np.int64)


def quantise(values: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, float]:
    """``values`` as uint16 steps over [lo, hi], and the step (m); the error is at most step / 2."""
    step = (hi - lo) / _Q if hi > lo else 1.0
    q = np.rint((np.asarray(values, dtype=np.float64) - lo) / step)
    return np.clip(q, 0, _Q).astype("<u2"), float(step)


# -- geometry helpers ------------------------------------------------------------------------------
def _ramp_rgb(t: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 colours of heights scaled to [0, 1] on the elevation ramp."""
    t = np.clip(t, 0.0, 1.0)
    at = [a for a, _ in _RAMP]
    return np.rint(np.stack([np.interp(t, at, [c[k] for _, c in _RAMP]) for k in range(3)], axis=-1)).astype(
        np.uint8
    )


def _b64(arr: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(arr, dtype=np.uint8).tobytes()).decode("ascii")


def _rgb(c) -> str:
    return f"rgb({int(c[0])},{int(c[1])},{int(c[2])})"


def _stride(n: int) -> int:
    return max(1, math.ceil((n - 1) / (MAX_SURFACE - 1)))


def _decimate(grid: np.ndarray, s: int, reduce=None) -> np.ndarray:
    """Every s-th node of ``grid`` (and the last row and column); with ``reduce`` (np.max) each kept
    node takes the reduction over the nodes up to the next kept one, so thin features survive."""
    rows = kept_frames(grid.shape[0], s)
    cols = kept_frames(grid.shape[1], s)
    if reduce is None:
        return grid[np.ix_(rows, cols)]
    out = np.empty((len(rows), len(cols)), dtype=grid.dtype)
    for i, r in enumerate(rows):
        r1 = rows[i + 1] if i + 1 < len(rows) else r + 1
        for j, c in enumerate(cols):
            c1 = cols[j + 1] if j + 1 < len(cols) else c + 1
            out[i, j] = reduce(grid[r : max(r1, r + 1), c : max(c1, c + 1)])
    return out


def _densify(path: np.ndarray, step: float) -> np.ndarray:
    """Points along ``path`` (k, 2) at most ``step`` apart, so a route can follow the ground."""
    pts = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / step)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        pts.extend(a + t * (b - a))
    return np.asarray(pts)


def _prism(rings: list[np.ndarray], z0: float, z1: float) -> dict[str, list]:
    """One mesh (x, y, z, i, j, k) of every ring (k, 2) extruded from z0 to z1, walls and top."""
    import shapely
    from shapely.geometry import Polygon

    xs: list[float] = []
    ys: list[float] = []
    zs: list[float] = []
    ii: list[int] = []
    jj: list[int] = []
    kk: list[int] = []
    for ring in rings:
        ring = np.asarray(ring, dtype=np.float64)
        if len(ring) >= 2 and np.allclose(ring[0], ring[-1]):
            ring = ring[:-1]
        n = len(ring)
        if n < 3:
            continue
        base = len(xs)
        for z in (z0, z1):
            xs.extend(ring[:, 0].tolist())
            ys.extend(ring[:, 1].tolist())
            zs.extend([z] * n)
        for a in range(n):
            b = (a + 1) % n
            ii += [base + a, base + b]
            jj += [base + b, base + n + b]
            kk += [base + n + a, base + n + a]
        poly = Polygon(ring)
        if not poly.is_valid:
            poly = poly.buffer(0)
        tris = shapely.constrained_delaunay_triangles(poly)
        for tri in getattr(tris, "geoms", []):
            coords = np.asarray(tri.exterior.coords)[:3]
            top = len(xs)
            xs.extend(coords[:, 0].tolist())
            ys.extend(coords[:, 1].tolist())
            zs.extend([z1] * 3)
            ii.append(top)
            jj.append(top + 1)
            kk.append(top + 2)
    r = 3
    return {
        "x": [round(v, r) for v in xs],
        "y": [round(v, r) for v in ys],
        "z": [round(v, r) for v in zs],
        "i": ii,
        "j": jj,
        "k": kk,
    }


def _lines(paths: list[np.ndarray], z_of) -> tuple[list, list, list]:
    """x, y, z lists of polylines separated by None (plotly's gaps)."""
    xs: list = []
    ys: list = []
    zs: list = []
    for p in paths:
        z = z_of(p)
        xs.extend(np.round(p[:, 0], 2).tolist() + [None])
        ys.extend(np.round(p[:, 1], 2).tolist() + [None])
        zs.extend(np.round(z, 2).tolist() + [None])
    return xs, ys, zs


# -- the scenes --------------------------------------------------------------------------------------
class _Scene:
    """The static traces, the axes and how to place routes and fires, of one env kind."""

    def __init__(self, rep: Replay) -> None:
        self.rep = rep
        self.traces: list[dict] = []
        self.legend: list[tuple[str, str, str]] = []  # (label, css colour, shape)
        self.toggles: dict[str, list[int]] = {}  # toggle name -> trace indices

    def add(self, trace: dict, toggle: str | None = None) -> int:
        self.traces.append(trace)
        if toggle is not None:
            self.toggles.setdefault(toggle, []).append(len(self.traces) - 1)
        return len(self.traces) - 1


class _MarchScene(_Scene):
    def __init__(self, rep: Replay) -> None:
        super().__init__(rep)
        u = rep.env
        t = u.terrain
        self.terrain = t
        h = np.asarray(t.heights, dtype=np.float64)
        s = _stride(max(h.shape))
        xs = t.origin[0] + kept_frames(h.shape[1], s) * t.cell_size
        ys = t.origin[1] + kept_frames(h.shape[0], s) * t.cell_size
        xs[-1], ys[-1] = t.extent[2], t.extent[3]
        hd = _decimate(h, s)
        self._grid = (np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64), hd)
        cliff = _decimate(np.asarray(u.world.cliff, dtype=np.uint8), s, np.max).astype(bool)
        self.lo, hi = float(h.min()), float(h.max())
        span = max(hi - self.lo, 1e-6)
        self.z_range = (self.lo, hi)
        self.lift = 0.006 * span + 2.0  # m drawn above the ground, so lines are not hidden in it
        rgb = _ramp_rgb((hd - self.lo) / span)
        rgb[cliff] = _ROCK
        # the terrain is a lit mesh filled in by the page from this grid (see _PLAYER's terrainMesh)
        self.grid = {"xs": np.round(xs, 1).tolist(), "ys": np.round(ys, 1).tolist(),
                     "z": np.round(hd, 1).ravel().tolist(), "rgb": _b64(rgb), "rgbSeen": None}  # fmt: skip
        self.terrain_trace = self.add(
            {"type": "mesh3d", "name": "terrain", "x": [], "y": [], "z": [], "i": [], "j": [], "k": [],
             "vertexcolor": [], "hoverinfo": "skip", "flatshading": False,
             "lighting": {"ambient": 0.5, "diffuse": 0.8, "specular": 0.04, "roughness": 0.9, "fresnel": 0.05},
             "lightposition": {"x": -5e4, "y": 5e4, "z": 1e5}}
        )  # fmt: skip
        self.legend.append(("low ground", _rgb(_RAMP[0][1]), "box"))
        self.legend.append(("high ground", _rgb(_RAMP[-2][1]), "box"))
        if cliff.any():
            self.legend.append(("cliff", _rgb(_ROCK), "box"))
        threats = list(u.threats)
        if threats:
            seen = _decimate(np.asarray(u.world.damage_rate) > 0, s, np.max)
            tinted = rgb.astype(np.float64)
            tinted[seen] = 0.55 * tinted[seen] + 0.45 * np.array(_SEEN)
            self.grid["rgbSeen"] = _b64(np.rint(tinted).astype(np.uint8))
            self.toggles["viewsheds"] = []
            rings = []
            for th in threats:
                a = np.linspace(0.0, 2 * np.pi, 97)
                ring = np.column_stack(
                    [th.position[0] + th.range * np.cos(a), th.position[1] + th.range * np.sin(a)]
                )
                rings.extend(self._clip(ring))
            x, y, z = _lines(rings, self.ground)
            self.add(
                {"type": "scatter3d", "mode": "lines", "name": "sniper range", "x": x, "y": y, "z": z,
                 "line": {"color": "rgb(200,20,20)", "width": 4}, "hoverinfo": "skip"},
                toggle="viewsheds",
            )  # fmt: skip
            pos = np.array([th.position for th in threats], dtype=np.float64)
            eye = self.ground(pos) + np.array([th.eye_height for th in threats]) + 4 * self.lift
            self.add(
                {"type": "scatter3d", "mode": "markers", "name": "sniper",
                 "x": pos[:, 0].round(1).tolist(), "y": pos[:, 1].round(1).tolist(), "z": eye.round(1).tolist(),
                 "text": [th.name for th in threats], "hoverinfo": "text",
                 "marker": {"symbol": "diamond", "size": 9, "color": "rgb(215,25,25)",
                            "line": {"color": "rgb(30,30,30)", "width": 1}}}
            )  # fmt: skip
            self.legend.append(("sniper", "rgb(215,25,25)", "diamond"))
            self.legend.append(("sniper's range and view", "rgba(230,30,30,0.45)", "box"))
        goal = np.asarray(u.goal, dtype=np.float64)
        a = np.linspace(0.0, 2 * np.pi, 49)
        ring = np.column_stack([goal[0] + u.goal_radius * np.cos(a), goal[1] + u.goal_radius * np.sin(a)])
        x, y, z = _lines(self._clip(ring), self.ground)
        self.add(
            {"type": "scatter3d", "mode": "lines", "name": "goal radius", "x": x, "y": y, "z": z,
             "line": {"color": "rgb(250,210,40)", "width": 6}, "hoverinfo": "skip"}
        )  # fmt: skip
        ends = np.array([np.asarray(u.start, dtype=np.float64), goal])
        self.add(
            {"type": "scatter3d", "mode": "markers+text", "name": "start and goal",
             "x": ends[:, 0].tolist(), "y": ends[:, 1].tolist(), "z": (self.ground(ends) + 6 * self.lift).tolist(),
             "text": ["start", "goal"], "textposition": "top center", "textfont": {"size": 14, "color": "rgb(20,20,20)"},
             "marker": {"symbol": "square", "size": 7, "color": ["rgb(255,255,255)", "rgb(250,210,40)"],
                        "line": {"color": "rgb(30,30,30)", "width": 1}}, "hoverinfo": "text"}
        )  # fmt: skip
        self.legend.append(("goal", "rgb(250,210,40)", "box"))
        x0, y0, x1, y1 = t.extent
        ar_z = 0.35
        self.axes = {"x": (x0, x1), "y": (y0, y1), "z": (self.lo, hi + 0.15 * span)}
        side = max(x1 - x0, y1 - y0)
        self.aspect = {"x": (x1 - x0) / side, "y": (y1 - y0) / side, "z": ar_z}
        self.route_step = t.cell_size
        self.eye = {"x": -0.35, "y": -0.85, "z": 0.62}
        self.marker = 5  # px, a follower's dot
        self.route_colour = "rgb(255,255,255)"
        self.route_width = 5
        self.time_unit = "h"
        self.out_word = "arrived"
        self.dead_word = "casualties"
        self.walking_word = "marching"

    def _clip(self, ring: np.ndarray) -> list[np.ndarray]:
        """The parts of a polyline inside the terrain."""
        inside = np.asarray(self.terrain.contains(ring[:, 0], ring[:, 1]), dtype=bool)
        parts, cur = [], []
        for p, ok in zip(ring, inside):
            if ok:
                cur.append(p)
            elif cur:
                parts.append(np.asarray(cur))
                cur = []
        if cur:
            parts.append(np.asarray(cur))
        return [p for p in parts if len(p) >= 2]

    def ground(self, pts: np.ndarray) -> np.ndarray:
        """The height to draw at points (k, 2): above both the terrain and the coarser mesh on the page."""
        pts = np.asarray(pts, dtype=np.float64)
        return self.draw_height(pts[:, 0], pts[:, 1], None)

    def draw_height(self, x: np.ndarray, y: np.ndarray, true_h: np.ndarray | None) -> np.ndarray:
        """max(true height, the page's mesh there) + lift, so nothing drawn sinks into the mesh."""
        x0, y0, x1, y1 = self.terrain.extent
        x = np.clip(np.asarray(x, dtype=np.float64), x0, x1)
        y = np.clip(np.asarray(y, dtype=np.float64), y0, y1)
        if true_h is None:
            true_h = np.asarray(self.terrain.height_at(x, y), dtype=np.float64)
        xs, ys, hd = self._grid
        i = np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2)
        j = np.clip(np.searchsorted(ys, y) - 1, 0, len(ys) - 2)
        tx = np.clip((x - xs[i]) / (xs[i + 1] - xs[i]), 0.0, 1.0)
        ty = np.clip((y - ys[j]) / (ys[j + 1] - ys[j]), 0.0, 1.0)
        mesh = (
            hd[j, i] * (1 - tx) * (1 - ty) + hd[j, i + 1] * tx * (1 - ty)
            + hd[j + 1, i] * (1 - tx) * ty + hd[j + 1, i + 1] * tx * ty
        )  # fmt: skip
        return np.maximum(true_h, mesh) + self.lift

    def agent_z_bounds(self) -> tuple[float, float]:
        return self.z_range


class _StationScene(_Scene):
    def __init__(self, rep: Replay) -> None:
        super().__init__(rep)
        u = rep.env
        scene = u.scene
        x0, y0, x1, y1 = scene.bounds
        self.add(
            {"type": "mesh3d", "name": "floor", "x": [x0, x1, x1, x0], "y": [y0, y0, y1, y1], "z": [0, 0, 0, 0],
             "i": [0, 0], "j": [1, 2], "k": [2, 3], "color": "rgb(246,244,236)", "hoverinfo": "skip",
             "lighting": {"ambient": 1.0, "diffuse": 0.0, "specular": 0.0}, "flatshading": True}
        )  # fmt: skip
        if scene.spawn:
            m = _prism([r.polygon for r in scene.spawn], 0.0, 0.02)
            self.add(
                {"type": "mesh3d", "name": "start area", **m, "color": "rgb(205,220,244)", "hoverinfo": "skip",
                 "lighting": {"ambient": 1.0, "diffuse": 0.0, "specular": 0.0}, "flatshading": True}
            )  # fmt: skip
            self.legend.append(("start area", "rgb(205,220,244)", "box"))
        m = _prism([o.polygon for o in scene.obstacles], 0.0, WALL_HEIGHT)
        self.add(
            {"type": "mesh3d", "name": "obstacles", **m, "color": "rgb(176,168,156)", "flatshading": True,
             "lighting": {"ambient": 0.5, "diffuse": 0.8, "specular": 0.05, "roughness": 0.9},
             "lightposition": {"x": -300, "y": 500, "z": 800}, "hoverinfo": "skip"}
        )  # fmt: skip
        edges = []
        for o in scene.obstacles:
            ring = np.vstack([o.polygon, o.polygon[:1]])
            edges.append(np.column_stack([ring, np.full(len(ring), WALL_HEIGHT)]))
        x, y, z = _lines([e[:, :2] for e in edges], lambda p: np.full(len(p), WALL_HEIGHT + 0.02))
        self.add(
            {"type": "scatter3d", "mode": "lines", "name": "walls", "x": x, "y": y, "z": z,
             "line": {"color": "rgb(70,64,58)", "width": 3}, "hoverinfo": "skip"}
        )  # fmt: skip
        safe = set(rep.safe_exits)
        for ok, colour, word in (
            (True, "rgb(90,180,100)", "exit"),
            (False, "rgb(215,150,50)", "blocked exit"),
        ):
            polys = [e.polygon for e in scene.exits if (e.name in safe) == ok]
            if polys:
                m = _prism(polys, 0.0, 0.3)
                self.add(
                    {"type": "mesh3d", "name": word, **m, "color": colour, "flatshading": True, "hoverinfo": "skip",
                     "lighting": {"ambient": 0.9, "diffuse": 0.2, "specular": 0.0}}
                )  # fmt: skip
                self.legend.append((word, colour, "box"))
        labels, lx, ly, lz = [], [], [], []
        for o in scene.obstacles:
            c = np.asarray(o.polygon).mean(axis=0)
            labels.append(f"<b>{html.escape(o.name)}</b> {html.escape(o.label)}".strip())
            lx.append(float(c[0]))
            ly.append(float(c[1]))
            lz.append(WALL_HEIGHT + 1.5)
        for e in scene.exits:
            c = np.asarray(e.polygon).mean(axis=0)
            labels.append(f"<b>{html.escape(e.name)}</b>")
            lx.append(float(c[0]))
            ly.append(float(c[1]))
            lz.append(3.0)
        labels.append("<b>S</b>")
        lx.append(float(scene.start[0]))
        ly.append(float(scene.start[1]))
        lz.append(2.5)
        self.add(
            {"type": "scatter3d", "mode": "text", "name": "labels", "x": lx, "y": ly, "z": lz, "text": labels,
             "textfont": {"size": 16, "color": "rgb(25,25,25)"}, "hoverinfo": "skip"}
        )  # fmt: skip
        if rep.fires:
            self.legend.append(("fire", "rgb(232,80,30)", "box"))
        self.axes = {"x": (x0, x1), "y": (y0, y1), "z": (0.0, 3 * WALL_HEIGHT)}
        side = max(x1 - x0, y1 - y0)
        # walls drawn twice their height against the floor, so that they read as walls from afar
        self.aspect = {"x": (x1 - x0) / side, "y": (y1 - y0) / side, "z": 6 * WALL_HEIGHT / side}
        self.route_step = None
        self.eye = {"x": -0.34, "y": -0.92, "z": 0.86}
        self.marker = 6
        self.route_colour = "rgb(40,90,220)"
        self.route_width = 5
        self.time_unit = "s"
        self.out_word = "evacuated"
        self.dead_word = "dead"
        self.walking_word = "walking"

    def ground(self, pts: np.ndarray) -> np.ndarray:
        return np.full(len(pts), 0.08)


# -- the page ------------------------------------------------------------------------------------------
def build_page(
    replay: Replay,
    *,
    max_frames: int = MAX_FRAMES,
    max_bytes: int = MAX_BYTES,
    title: str | None = None,
    validate: bool = False,
) -> str:
    """The HTML text of the replay page (see the module docstring)."""
    go, get_plotlyjs = _plotly()
    rep = replay
    if not isinstance(rep, Replay):
        raise ValueError(f"replay: expected a Replay (ReplayRecorder.replay), got {type(rep).__name__}")
    n_cap = rep.n_captures
    n = len(rep.agents)
    scene: _Scene = _MarchScene(rep) if rep.kind == "march" else _StationScene(rep)
    dims = 3 if rep.kind == "march" else 2
    stride = frame_stride(n_cap, n, dims, max_frames, max_bytes)
    kept = kept_frames(n_cap, stride)
    pos = np.stack([rep.positions[i] for i in kept])  # (F, N, 2)
    (x0, x1), (y0, y1) = scene.axes["x"], scene.axes["y"]
    qx, dx = quantise(pos[..., 0], x0, x1)
    qy, dy = quantise(pos[..., 1], y0, y1)
    cols = [qx, qy]
    quant = {"x0": x0, "dx": dx, "y0": y0, "dy": dy}
    if dims == 3:
        zlo, zhi = scene.agent_z_bounds()
        true_h = np.stack([rep.heights[i] for i in kept]).astype(np.float64)
        hz = scene.draw_height(pos[..., 0], pos[..., 1], true_h)
        qz, dz = quantise(hz, zlo, zhi + scene.lift)
        cols.append(qz)
        quant.update({"z0": zlo, "dz": dz})
    else:
        quant.update({"z0": PERSON_HEIGHT, "dz": 0.0})
    packed = np.stack(cols, axis=-1).astype("<u2")  # (F, N, dims)
    status = np.stack([rep.status[i] for i in kept]).astype(np.int64)  # (F, N)
    codes = rep.outcome_codes
    finish = np.full(n, -1, dtype=np.int64)
    outcome = np.zeros(n, dtype=np.int64)
    done = status != 0
    any_done = done.any(axis=0)
    finish[any_done] = done.argmax(axis=0)[any_done]
    for a in np.flatnonzero(any_done):
        code = int(status[finish[a], a])
        outcome[a] = codes.index(code) + 1 if code in codes else 1
    counts = []
    for f, cap in enumerate(kept):
        c = rep.counts[cap]
        inside = int((status[f] == 0).sum())
        last = f == len(kept) - 1
        trunc = inside if (last and rep.truncated) else 0
        counts.append([inside - trunc, int(c[0]), int(sum(c[1:])), trunc])
    # leaders' routes, one version each time one changes (in kept-frame numbers)
    leaders = {name for name, lead in zip(rep.agents, rep.leaders) if lead}
    current: dict[str, np.ndarray] = {}
    versions: list[dict] = []
    for cap, name, path in rep.paths:
        if name not in leaders:
            continue
        f = int(np.searchsorted(kept, cap))
        if path is None:
            current.pop(name, None)
        else:
            p = np.asarray(path, dtype=np.float64)[:, :2]
            current[name] = _densify(p, scene.route_step) if scene.route_step else p
        x, y, z = _lines(list(current.values()), scene.ground)
        v = {"frame": f, "x": x, "y": y, "z": z}
        if versions and versions[-1]["frame"] == f:
            versions[-1] = v
        else:
            versions.append(v)
    fires = []
    for cap, rings in rep.fires:
        f = int(np.searchsorted(kept, cap))
        m = _prism(rings, 0.0, FIRE_HEIGHT)
        m["frame"] = f
        if fires and fires[-1]["frame"] == f:
            fires[-1] = m
        else:
            fires.append(m)
    palette = FOLLOWER_COLOURS[rep.kind]
    colour = [_rgb(palette[g % len(palette)]) for g in rep.groups]
    lead_idx = np.flatnonzero(rep.leaders)
    foll_idx = np.flatnonzero(~rep.leaders)
    big = n > 300
    t_routes = scene.add(
        {"type": "scatter3d", "mode": "lines", "name": "planned route", "x": [], "y": [], "z": [],
         "line": {"color": scene.route_colour, "width": scene.route_width}, "hoverinfo": "skip"},
        toggle="routes",
    )  # fmt: skip
    t_fire = None
    if rep.kind == "evacuation" and fires:
        t_fire = scene.add(
            {"type": "mesh3d", "name": "fire", "x": [], "y": [], "z": [], "i": [], "j": [], "k": [],
             "color": "rgb(235,85,30)", "flatshading": True, "hoverinfo": "skip",
             "lighting": {"ambient": 0.85, "diffuse": 0.35, "specular": 0.0}}
        )  # fmt: skip
    t_foll = scene.add(
        {"type": "scatter3d", "mode": "markers", "name": "followers", "x": [], "y": [], "z": [],
         "marker": {"size": scene.marker - (1 if big else 0), "color": [colour[i] for i in foll_idx], "line": {"width": 0}},
         "hoverinfo": "skip"}
    )  # fmt: skip
    t_lead = scene.add(
        {"type": "scatter3d", "mode": "markers", "name": "leaders", "x": [], "y": [], "z": [],
         "marker": {"symbol": "diamond", "size": scene.marker + 4, "color": [colour[i] for i in lead_idx],
                    "line": {"color": "rgb(220,20,20)", "width": 2}},
         "text": [rep.agents[i] for i in lead_idx], "hoverinfo": "text"}
    )  # fmt: skip
    t_dead = scene.add(
        {"type": "scatter3d", "mode": "markers", "name": scene.dead_word, "x": [], "y": [], "z": [],
         "marker": {"symbol": "x", "size": 4, "color": "rgb(20,20,20)"}, "hoverinfo": "skip"}
    )  # fmt: skip
    scene.legend.append(("leader", _rgb(palette[0]), "diamond"))
    scene.legend.append(("followers by group", _rgb(palette[0]), "dot"))
    scene.legend.append(("planned route", scene.route_colour, "line"))
    scene.legend.append((scene.dead_word, "rgb(20,20,20)", "cross"))
    ax = scene.axes
    axis = {
        "showbackground": False,
        "showspikes": False,
        "title": {"text": ""},
        "gridcolor": "rgb(215,215,215)",
    }
    layout = {
        "margin": {"l": 0, "r": 0, "t": 0, "b": 0},
        "showlegend": False,
        "paper_bgcolor": "rgb(250,250,248)",
        "uirevision": "replay",
        "scene": {
            "xaxis": {**axis, "range": list(ax["x"]), "title": {"text": "x (m)"}},
            "yaxis": {**axis, "range": list(ax["y"]), "title": {"text": "y (m)"}},
            "zaxis": {
                **axis,
                "range": list(ax["z"]),
                "title": {"text": "z (m)"},
                "visible": rep.kind == "march",
            },
            "aspectmode": "manual",
            "aspectratio": scene.aspect,
            "camera": {"eye": scene.eye, "center": {"x": 0, "y": 0, "z": -0.08}},
            "dragmode": "orbit",
        },
    }
    fig = {"data": scene.traces, "layout": layout}
    if validate:
        go.Figure(fig)  # plotly's own check of every attribute (the tests run it)
    config = {"displaylogo": False, "responsive": True, "scrollZoom": True, "plotGlPixelRatio": 1}
    data = {
        "kind": rep.kind,
        "agents": rep.agents,
        "n": n,
        "dims": dims,
        "frames": len(kept),
        "stride": stride,
        "captures": kept.tolist(),
        "times": [round(rep.times[i], 3) for i in kept],
        "counts": counts,
        "quant": quant,
        "finish": finish.tolist(),
        "outcome": outcome.tolist(),
        "groups": rep.groups.tolist(),
        "nGroups": int(rep.groups.max()) + 1 if n else 0,
        "leaders": lead_idx.tolist(),
        "followers": foll_idx.tolist(),
        "traces": {
            "routes": t_routes,
            "fire": t_fire,
            "followers": t_foll,
            "leaders": t_lead,
            "dead": t_dead,
        },
        "toggles": scene.toggles,
        "routes": versions,
        "fires": fires,
        "axes": ax,
        "aspect": scene.aspect,
        "timeUnit": scene.time_unit,
        "words": {"walking": scene.walking_word, "out": scene.out_word, "dead": scene.dead_word},
        "truncated": rep.truncated,
        "terrain": {"trace": scene.terrain_trace, **scene.grid} if rep.kind == "march" else None,
    }
    b64 = base64.b64encode(packed.tobytes()).decode("ascii")
    heading = title or ("Mountain march" if rep.kind == "march" else "Station evacuation")
    legend = "".join(
        f'<span class="lg"><i class="sw {shape}" style="--c:{css}"></i>{html.escape(label)}</span>'
        for label, css, shape in scene.legend
    )
    toggles = "".join(
        f'<label><input type="checkbox" data-toggle="{name}" checked> {name}</label>'
        for name in scene.toggles
    )
    groups = "".join(f'<option value="{g}">group {g}</option>' for g in range(data["nGroups"]))
    return _TEMPLATE.format(
        title=html.escape(heading),
        plotlyjs=get_plotlyjs(),
        figure=_json({**fig, "config": config}),
        data=_json(data),
        positions=b64,
        legend=legend,
        toggles=toggles,
        groups=groups,
        player=_PLAYER,
    )


def _json(obj: Any) -> str:
    """JSON to embed in a <script> element (no "</" inside)."""
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def write_replay_html(
    replay: Replay,
    path: str | Path,
    *,
    max_frames: int = MAX_FRAMES,
    max_bytes: int = MAX_BYTES,
    title: str | None = None,
    validate: bool = False,
) -> Path:
    """Write the replay page of ``replay`` to ``path`` (``.html``), whole or not at all."""
    from antmarch.agents.cli.files import check_output

    path = check_output(path, "html", (".html", ".htm"))
    text = build_page(replay, max_frames=max_frames, max_bytes=max_bytes, title=title, validate=validate)
    atomic_write(path, text.encode("utf-8"))
    return path


_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title} - antmarch replay</title>
<style>
html, body {{ margin: 0; height: 100%; font: 14px/1.35 system-ui, sans-serif; color: #1a1a1a; background: #fafaf8; }}
#head {{ padding: 6px 10px 4px; border-bottom: 1px solid #bbb; background: #fcfcfa; }}
#head h1 {{ font-size: 16px; margin: 0 12px 0 0; display: inline; }}
#status {{ font-variant-numeric: tabular-nums; font-weight: 600; }}
#controls {{ margin-top: 4px; display: flex; flex-wrap: wrap; gap: 6px 14px; align-items: center; }}
#controls input[type=range] {{ width: 280px; }}
#legend {{ margin-top: 3px; font-size: 12px; color: #333; }}
.lg {{ margin-right: 12px; white-space: nowrap; }}
.sw {{ display: inline-block; width: 11px; height: 11px; margin-right: 4px; vertical-align: -1px; background: var(--c); border: 1px solid #444; }}
.sw.dot {{ border-radius: 50%; border: 0; }}
.sw.diamond {{ transform: rotate(45deg) scale(0.8); border-color: #dc1414; border-width: 2px; }}
.sw.line {{ height: 3px; width: 16px; vertical-align: 3px; border: 1px solid #555; }}
.sw.cross {{ background: none; border: 0; width: auto; height: auto; }}
.sw.cross::before {{ content: "\\2715"; color: var(--c); font-style: normal; font-weight: 700; }}
#antmarch-scene {{ position: absolute; left: 0; right: 0; bottom: 0; top: 90px; }}
</style></head>
<body>
<div id="head">
 <h1>{title}</h1><span id="status">loading</span>
 <div id="controls">
  <button id="play" type="button">&#9654; play</button>
  <input id="timeline" type="range" min="0" max="0" value="0" step="1" aria-label="timeline">
  <label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option><option>4</option><option>8</option></select>x</label>
  <label>camera <select id="follow"><option value="-1">free</option>{groups}</select></label>
  {toggles}
 </div>
 <div id="legend">{legend}</div>
</div>
<div id="antmarch-scene"><div id="antmarch-plot"></div></div>
<script>{plotlyjs}</script>
<script type="application/json" id="antmarch-figure">{figure}</script>
<script type="application/json" id="antmarch-data">{data}</script>
<script type="text/plain" id="antmarch-positions">{positions}</script>
<script>{player}</script>
</body></html>
"""

_PLAYER = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("antmarch-data").textContent);
  var raw = atob(document.getElementById("antmarch-positions").textContent.trim());
  var bytes = new Uint8Array(raw.length);
  for (var b = 0; b < raw.length; b++) bytes[b] = raw.charCodeAt(b);
  var Q = new Uint16Array(bytes.buffer);
  var N = D.n, F = D.frames, DIMS = D.dims, q = D.quant, T = D.traces;
  var holder = document.getElementById("antmarch-scene");
  var gd = document.getElementById("antmarch-plot");
  var FIG = JSON.parse(document.getElementById("antmarch-figure").textContent);
  var head = document.getElementById("head");
  var statusEl = document.getElementById("status");
  var playBtn = document.getElementById("play");
  var timeline = document.getElementById("timeline");
  var speedSel = document.getElementById("speed");
  var followSel = document.getElementById("follow");
  var BASE_FPS = 30;  // frames shown per second at speed 1
  var frame = 0, playing = false, acc = 0, last = null, routeV = -2, fireV = -2, follow = -1;
  var measuring = null;
  timeline.max = String(F - 1);

  function layoutHolder() {
    holder.style.top = head.offsetHeight + "px";
    gd.style.height = (window.innerHeight - head.offsetHeight) + "px";
    gd.style.width = "100%";
  }
  function coord(f, a, out) {
    var o = (f * N + a) * DIMS;
    out[0] = q.x0 + Q[o] * q.dx;
    out[1] = q.y0 + Q[o + 1] * q.dy;
    out[2] = DIMS === 3 ? q.z0 + Q[o + 2] * q.dz : q.z0;
    return out;
  }
  function stateAt(f, a) {  // 0 inside, 1 out (evacuated / arrived), 2 dead
    var fin = D.finish[a];
    return fin >= 0 && f >= fin ? D.outcome[a] : 0;
  }
  function version(list, f) {
    var v = -1;
    for (var i = 0; i < list.length && list[i].frame <= f; i++) v = i;
    return v;
  }
  function fill(idx, f, wantDead) {
    var n = idx.length, x = new Float64Array(n), y = new Float64Array(n), z = new Float64Array(n), c = [0, 0, 0];
    for (var i = 0; i < n; i++) {
      var a = idx[i], s = stateAt(f, a);
      var show = wantDead ? s === 2 : s === 0;
      if (!show) { x[i] = NaN; y[i] = NaN; z[i] = NaN; continue; }
      coord(wantDead ? D.finish[a] : f, a, c);
      x[i] = c[0]; y[i] = c[1]; z[i] = c[2];
    }
    return [x, y, z];
  }
  var ALL = []; for (var a0 = 0; a0 < N; a0++) ALL.push(a0);
  function header(f) {
    var c = D.counts[f], t = D.times[f];
    var ts = D.timeUnit === "h" ? "t = " + (t / 3600).toFixed(2) + " h" : "t = " + t.toFixed(1) + " s";
    var s = ts + "   " + D.words.walking + " " + c[0] + "   " + D.words.out + " " + c[1] + "   " + D.words.dead + " " + c[2];
    if (c[3] > 0) s += "   truncated " + c[3];
    statusEl.textContent = s + "   (frame " + (f + 1) + " of " + F + ")";
  }
  function toScene(axis, v) {
    // data -> the camera's (model) coordinates, through the scene's own scale and model matrix
    var i = {x: 0, y: 1, z: 2}[axis], sc = scene3d(), M = sc.glplot.cameraParams.model;
    return M[5 * i] * v * sc.dataScale[i] + M[12 + i];
  }
  function cameraFor(f) {
    if (follow < 0) return null;
    var sx = 0, sy = 0, sz = 0, k = 0, c = [0, 0, 0];
    for (var a = 0; a < N; a++) {
      if (D.groups[a] !== follow || stateAt(f, a) !== 0) continue;
      coord(f, a, c); sx += c[0]; sy += c[1]; sz += c[2]; k++;
    }
    if (!k) return null;
    var cam = scene3d().getCamera();
    var eye = cam.eye, ctr = cam.center;
    var n = {x: toScene("x", sx / k), y: toScene("y", sy / k), z: toScene("z", sz / k)};
    return {up: cam.up, center: n,
            eye: {x: n.x + eye.x - ctr.x, y: n.y + eye.y - ctr.y, z: n.z + eye.z - ctr.z}};
  }
  function scene3d() { return gd._fullLayout.scene._scene; }
  function seed(ti, props) {
    // a trace drawn from no points gets no WebGL object, so each starts with at least one
    var tr = FIG.data[ti];
    for (var key in props) tr[key] = props[key];
    if (!tr.x.length) { tr.x = [NaN]; tr.y = [NaN]; tr.z = [NaN]; }
  }
  function put(ti, props) {
    // Set a trace's arrays and hand them to its WebGL object directly: Plotly.restyle would
    // re-run the whole figure (every trace, the text labels) on every frame.
    var full = gd._fullData[ti], user = gd.data[ti];
    if (!props.x.length) { props.x = [NaN]; props.y = [NaN]; props.z = [NaN]; }
    for (var key in props) { full[key] = props[key]; user[key] = props[key]; }
    full._length = full.x.length;
    var obj = scene3d().traces[full.uid];
    if (obj) obj.update(full);
  }
  function render(f) {
    frame = f;
    var fo = fill(D.followers, f, false), le = fill(D.leaders, f, false), de = fill(ALL, f, true);
    put(T.followers, {x: fo[0], y: fo[1], z: fo[2]});
    put(T.leaders, {x: le[0], y: le[1], z: le[2]});
    put(T.dead, {x: de[0], y: de[1], z: de[2]});
    var rv = version(D.routes, f);
    if (rv !== routeV) {
      routeV = rv;
      var r = rv >= 0 ? D.routes[rv] : {x: [], y: [], z: []};
      put(T.routes, {x: r.x.slice(), y: r.y.slice(), z: r.z.slice()});
    }
    if (T.fire !== null) {
      var fv = version(D.fires, f);
      if (fv !== fireV) {
        fireV = fv;
        var m = fv >= 0 ? D.fires[fv] : {x: [], y: [], z: [], i: [], j: [], k: []};
        m = {x: m.x.slice(), y: m.y.slice(), z: m.z.slice(), i: m.i, j: m.j, k: m.k};
        put(T.fire, {x: m.x, y: m.y, z: m.z, i: m.i, j: m.j, k: m.k});
      }
    }
    var cam = cameraFor(f);
    if (cam) {
      var sc = scene3d();
      sc.camera.lookAt([cam.eye.x, cam.eye.y, cam.eye.z], [cam.center.x, cam.center.y, cam.center.z],
                       [cam.up.x, cam.up.y, cam.up.z]);
    }
    scene3d().glplot.redraw();
    timeline.value = String(f);
    header(f);
  }
  function setPlaying(p) {
    playing = p && F > 1;
    if (playing && frame >= F - 1) render(0);
    playBtn.innerHTML = playing ? "&#10074;&#10074; pause" : "&#9654; play";
    last = null; acc = 0;
  }
  function tick(ts) {
    if (measuring) {
      measuring.stamps.push(ts);
      render((frame + 1) % F);
      if (ts - measuring.stamps[0] >= measuring.ms) {
        var m = measuring; measuring = null;
        var s = m.stamps, fps = (s.length - 1) * 1000 / (s[s.length - 1] - s[0]);
        m.resolve({fps: fps, frames: s.length - 1, ms: s[s.length - 1] - s[0]});
      }
    } else if (playing) {
      if (last !== null) {
        acc += (ts - last) / 1000 * BASE_FPS * parseFloat(speedSel.value);
        var k = Math.floor(acc);
        if (k >= 1) {
          acc -= k;
          var f = Math.min(frame + k, F - 1);
          render(f);
          if (f >= F - 1) setPlaying(false);
        }
      }
      last = ts;
    }
    requestAnimationFrame(tick);
  }
  playBtn.addEventListener("click", function () { setPlaying(!playing); });
  timeline.addEventListener("input", function () { render(parseInt(timeline.value, 10)); });
  followSel.addEventListener("change", function () { follow = parseInt(followSel.value, 10); render(frame); });
  Array.prototype.forEach.call(document.querySelectorAll("input[data-toggle]"), function (box) {
    box.addEventListener("change", function () { setToggle(box.getAttribute("data-toggle"), box.checked); });
  });
  window.addEventListener("resize", function () { layoutHolder(); Plotly.Plots.resize(gd); });

  window.antmarchReplay = {
    nFrames: F, agents: D.agents, times: D.times, quant: q, stride: D.stride, captures: D.captures,
    get frame() { return frame; },
    get playing() { return playing; },
    counts: function (k) { return D.counts[k]; },
    seek: function (k) { render(Math.max(0, Math.min(F - 1, k | 0))); return frame; },
    play: function () { setPlaying(true); },
    pause: function () { setPlaying(false); },
    recorded: function (k) {
      var out = [];
      for (var a = 0; a < N; a++) out.push(coord(k, a, [0, 0, 0]));
      return out;
    },
    shown: function () {
      var out = new Array(N).fill(null);
      [[T.followers, D.followers], [T.leaders, D.leaders], [T.dead, ALL]].forEach(function (p) {
        var t = gd.data[p[0]];
        for (var i = 0; i < p[1].length; i++) {
          if (!isNaN(t.x[i])) out[p[1][i]] = [t.x[i], t.y[i], t.z[i]];
        }
      });
      return out;
    },
    measureFps: function (ms) {
      setPlaying(false);
      return new Promise(function (resolve) { measuring = {ms: ms || 2000, stamps: [], resolve: resolve}; });
    },
    software: null,
    ready: false,
  };
  function unpack(b64) {
    var s = atob(b64), out = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  function colours(b64) {
    var c = unpack(b64), out = new Array(c.length / 3);
    for (var i = 0; i < out.length; i++) out[i] = "rgb(" + c[3 * i] + "," + c[3 * i + 1] + "," + c[3 * i + 2] + ")";
    return out;
  }
  var terrainColours = null;
  function terrainMesh(t) {
    // the terrain grid as one mesh: a vertex per node, two triangles per cell
    var nx = t.xs.length, ny = t.ys.length, x = [], y = [], ii = [], jj = [], kk = [];
    for (var r = 0; r < ny; r++) for (var c = 0; c < nx; c++) { x.push(t.xs[c]); y.push(t.ys[r]); }
    for (r = 0; r < ny - 1; r++) for (c = 0; c < nx - 1; c++) {
      var a = r * nx + c;
      ii.push(a, a); jj.push(a + 1, a + nx + 1); kk.push(a + nx + 1, a + nx);
    }
    terrainColours = {plain: colours(t.rgb), seen: t.rgbSeen ? colours(t.rgbSeen) : null};
    var tr = FIG.data[t.trace];
    tr.x = x; tr.y = y; tr.z = t.z; tr.i = ii; tr.j = jj; tr.k = kk;
    tr.vertexcolor = terrainColours.seen || terrainColours.plain;
  }
  function setToggle(name, on) {
    var idx = D.toggles[name] || [];
    if (idx.length) Plotly.restyle(gd, {visible: on}, idx);
    if (name === "viewsheds" && terrainColours && terrainColours.seen) {
      var full = gd._fullData[D.terrain.trace];
      full.vertexcolor = gd.data[D.terrain.trace].vertexcolor = on ? terrainColours.seen : terrainColours.plain;
      scene3d().traces[full.uid].update(full);
      scene3d().glplot.redraw();
    }
  }
  // Software WebGL (SwiftShader, as in headless browsers without a GPU) pays for antialiasing on
  // every pixel of every frame; there the scene's context is made without it.
  var software = (function () {
    try {
      var g = document.createElement("canvas").getContext("webgl");
      var ext = g && g.getExtension("WEBGL_debug_renderer_info");
      return !!ext && /swiftshader|llvmpipe|software/i.test(String(g.getParameter(ext.UNMASKED_RENDERER_WEBGL)));
    } catch (e) { return false; }
  })();
  window.antmarchReplay.software = software;
  if (software) {
    var getContext = HTMLCanvasElement.prototype.getContext;
    HTMLCanvasElement.prototype.getContext = function (type, attrs) {
      if (/webgl/.test(String(type))) attrs = Object.assign({}, attrs || {}, {antialias: false});
      return getContext.call(this, type, attrs);
    };
  }
  if (D.terrain) terrainMesh(D.terrain);
  (function () {
    var fo = fill(D.followers, 0, false), le = fill(D.leaders, 0, false), de = fill(ALL, 0, true);
    seed(T.followers, {x: fo[0], y: fo[1], z: fo[2]});
    seed(T.leaders, {x: le[0], y: le[1], z: le[2]});
    seed(T.dead, {x: de[0], y: de[1], z: de[2]});
    seed(T.routes, {x: [], y: [], z: []});
    if (T.fire !== null) {
      var m = D.fires[0];
      seed(T.fire, {x: m.x, y: m.y, z: m.z, i: m.i, j: m.j, k: m.k});
      fireV = D.fires[0].frame === 0 ? 0 : -2;
    }
  })();
  layoutHolder();
  Plotly.newPlot(gd, FIG.data, FIG.layout, FIG.config).then(function () {
    render(0);
    window.antmarchReplay.ready = true;
    requestAnimationFrame(tick);
  });
})();
"""
