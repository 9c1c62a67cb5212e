"""What the Web3D replay page draws of an env: the static scene (terrain or floor plan, obstacles,
snipers, exits, fire) and its legend, built from a recorded :class:`Replay` (see :mod:`antmarch.agents.replay.page`).

The scenes are kinds of world, not envs: an env's registry entry names its kind
(``EnvSpec.web3d_scene``), and what the page says and colours differently for it (its heading,
the followers' palette, the words for walking and for the dead, the time unit) in
``EnvSpec.web3d_style`` (:data:`STYLE_KEYS`). Each kind reads its world from the unwrapped env:

- ``floor-plan``: a 2D floor plan with hazards. The env's ``scene``
  (:class:`~antmarch.envs.scene.Scene`: bounds, obstacle polygons, exits, spawn regions, start),
  its ``fire_rings`` (the fire outlines, recorded as they change) and ``safe_exits`` (the exits
  no fire blocks, at reset).
- ``terrain``: a heightmap. The env's ``terrain`` (heights, origin, cell size, extent), ``world``
  (``cliff`` and ``damage_rate`` grids), ``threats`` (snipers), ``start``, ``goal`` and
  ``goal_radius``, and each agent's ground height (``elevations``, recorded every step).
- ``plane``: an open floor of the env's ``bounds``, with its ``goal`` disc where it has one.
"""

from __future__ import annotations

import base64
import html
import math
from typing import Any

import numpy as np

from antmarch.agents.replay.episode import Replay
from antmarch.agents.replay.frames import kept_frames
from antmarch.planners.errors import InputError

MAX_SURFACE = 64  # terrain nodes a side at most on the page
WALL_HEIGHT = 4.0  # m, the height the station's obstacles are extruded to
FIRE_HEIGHT = 6.0  # m, the height of the fire volume
PERSON_HEIGHT = 0.9  # m, where a person's marker sits above the floor
# The followers' colours by group where the env's style names none (tab10 without red, which marks leaders).
FOLLOWER_COLOURS = [[31, 119, 180], [44, 160, 44], [148, 103, 189], [140, 86, 75], [227, 119, 194],
                    [127, 127, 127], [188, 189, 34], [23, 190, 207], [255, 127, 14]]  # fmt: skip
# What an env's EnvSpec.web3d_style may set: the page's title when none is given, the followers'
# colours by group (a list of RGB, or a "module:attribute" naming one, as the env's pygame view's),
# the words of the header and legend, and the unit the clock shows ("s" or "h").
STYLE_KEYS = ("heading", "palette", "walking_word", "out_word", "dead_word", "time_unit")
_TIME_UNITS = ("s", "h")
_RAMP = [(0.0, (86, 140, 72)), (0.25, (160, 178, 98)), (0.5, (196, 170, 110)), (0.75, (150, 118, 90)),
         (1.0, (236, 232, 228))]  # fmt: skip
_ROCK = (78, 62, 56)
_SEEN = (235, 30, 30)  # the tint of the ground a sniper sees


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
def _floor_view(page_scene: Any, bounds) -> None:
    """Axes, aspect, camera, marker and route style of a page over a floor plan within ``bounds``."""
    x0, y0, x1, y1 = bounds
    page_scene.axes = {"x": (x0, x1), "y": (y0, y1), "z": (0.0, 3 * WALL_HEIGHT)}
    side = max(x1 - x0, y1 - y0)
    # walls drawn twice their height against the floor, so that they read as walls from afar
    page_scene.aspect = {"x": (x1 - x0) / side, "y": (y1 - y0) / side, "z": 6 * WALL_HEIGHT / side}
    page_scene.route_step = None
    page_scene.eye = {"x": -0.34, "y": -0.92, "z": 0.86}
    page_scene.marker = 6
    page_scene.route_colour = "rgb(40,90,220)"
    page_scene.route_width = 5
    page_scene.time_unit = "s"


class _Scene:
    """The static traces, the axes and how to place routes and fires, of one kind of world.

    What differs between the kinds' pages is here, in the subclass of each kind (chosen once, by
    :func:`scene_of`); the page code asks the scene and never the kind. What differs between envs
    of one kind is their style (:data:`STYLE_KEYS`), applied by :meth:`apply_style`.
    """

    kind = ""  # Replay.kind of the envs the scene draws (EnvSpec.web3d_scene)
    heading = ""  # the page's title when none is given
    dims = 2  # coordinates stored per agent and frame: 2 (x, y) or 3 (x, y, z; the recorder keeps elevations)
    palette: list = FOLLOWER_COLOURS  # the followers' colours by group
    shows_height = False  # whether the z axis is drawn
    draws_fire = False  # whether the env has fire to draw (the recorder keeps its fire_rings)
    marks_safe_exits = False  # whether exits are drawn safe or blocked (the recorder keeps safe_exits)
    walking_word = "walking"
    time_unit = "s"

    def __init__(self, rep: Replay) -> None:
        self.rep = rep
        self.traces: list[dict] = []
        self.legend: list[tuple[str, str, str]] = []  # (label, css colour, shape)
        self.toggles: dict[str, list[int]] = {}  # toggle name -> trace indices
        names = rep.outcome_names
        self.out_word = names[0] if names else "out"
        self.dead_word = names[1] if len(names) > 1 else "lost"

    def apply_style(self, style: Any) -> None:
        """Set what the env's ``EnvSpec.web3d_style`` gives; InputError naming a key not in
        :data:`STYLE_KEYS` or a value of the wrong form."""
        for key, value in dict(style).items():
            field = f"EnvSpec.web3d_style[{key!r}]"
            if key not in STYLE_KEYS:
                raise InputError(
                    f"EnvSpec.web3d_style: unknown key {key!r}; expected one of {', '.join(STYLE_KEYS)}"
                )
            if key == "palette":
                value = _palette(value, field)
            elif not isinstance(value, str) or not value:
                raise InputError(f"{field}: expected a non-empty string, got {value!r}")
            elif key == "time_unit" and value not in _TIME_UNITS:
                raise InputError(f"{field}: expected one of {', '.join(_TIME_UNITS)}, got {value!r}")
            setattr(self, key, value)

    def add(self, trace: dict, toggle: str | None = None) -> int:
        self.traces.append(trace)
        if toggle is not None:
            self.toggles.setdefault(toggle, []).append(len(self.traces) - 1)
        return len(self.traces) - 1


class TerrainScene(_Scene):
    """A heightmap with its cliffs, snipers and goal (see the module docstring)."""

    kind = "terrain"
    heading = "March over terrain"
    dims = 3
    shows_height = True
    time_unit = "h"

    def __init__(self, rep: Replay) -> None:
        super().__init__(rep)
        u = rep.env
        t = u.terrain
        self.terrain = t
        rgb, s = self._add_terrain(u)
        if list(u.threats):
            self._add_snipers(u, rgb, s)
        self._add_goal(u)
        self._set_view(t)

    def _add_terrain(self, u: Any) -> tuple[np.ndarray, int]:
        """The terrain mesh's grid (decimated by the stride returned) and colours; its legend rows."""
        t = self.terrain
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
        return rgb, s

    def _add_snipers(self, u: Any, rgb: np.ndarray, s: int) -> None:
        """Each sniper's range ring and marker, and the ground it sees tinted (toggle: viewsheds)."""
        threats = list(u.threats)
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

    def _add_goal(self, u: Any) -> None:
        """The goal's radius on the ground, and the start and goal marked."""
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

    def _set_view(self, t: Any) -> None:
        """Axes, aspect, camera and the sizes the page uses over a terrain."""
        lo, hi = self.z_range
        span = max(hi - lo, 1e-6)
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


class FloorPlanScene(_Scene):
    """A floor plan: obstacle polygons raised as walls, exits (safe or blocked), the start area
    and the fire (see the module docstring)."""

    kind = "floor-plan"
    heading = "Floor plan"
    draws_fire = True
    marks_safe_exits = True

    def __init__(self, rep: Replay) -> None:
        super().__init__(rep)
        scene = rep.env.scene
        self._add_floor(scene)
        self._add_walls(scene)
        self._add_exits(scene, set(rep.safe_exits))
        self._add_labels(scene)
        if rep.fires:
            self.legend.append(("fire", "rgb(232,80,30)", "box"))
        _floor_view(self, scene.bounds)

    def _add_floor(self, scene: Any) -> None:
        """The floor, and the start area on it."""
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

    def _add_walls(self, scene: Any) -> None:
        """The obstacles extruded to the wall height, with their top edges drawn."""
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

    def _add_exits(self, scene: Any, safe: set) -> None:
        """The exits: safe ones green, blocked ones orange."""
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

    def _add_labels(self, scene: Any) -> None:
        """The obstacles' and exits' names above them, and S at the start."""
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

    def ground(self, pts: np.ndarray) -> np.ndarray:
        return np.full(len(pts), 0.08)


class PlaneScene(_Scene):
    """An open floor: the env's ``bounds`` (xmin, ymin, xmax, ymax, m), and its ``goal`` disc
    (``goal``, ``goal_radius``) where it has one. The scene of an env whose world is a plane."""

    kind = "plane"
    heading = "Walk on a plane"

    def __init__(self, rep: Replay) -> None:
        super().__init__(rep)
        u = rep.env
        x0, y0, x1, y1 = (float(v) for v in u.bounds)
        self.add(
            {"type": "mesh3d", "name": "floor", "x": [x0, x1, x1, x0], "y": [y0, y0, y1, y1], "z": [0, 0, 0, 0],
             "i": [0, 0], "j": [1, 2], "k": [2, 3], "color": "rgb(246,244,236)", "hoverinfo": "skip",
             "lighting": {"ambient": 1.0, "diffuse": 0.0, "specular": 0.0}, "flatshading": True}
        )  # fmt: skip
        if getattr(u, "goal", None) is not None:
            goal = np.asarray(u.goal, dtype=np.float64)
            a = np.linspace(0.0, 2 * np.pi, 49)
            r = float(getattr(u, "goal_radius", 0.0))
            ring = np.column_stack([goal[0] + r * np.cos(a), goal[1] + r * np.sin(a)])
            x, y, z = _lines([ring], self.ground)
            self.add(
                {"type": "scatter3d", "mode": "lines", "name": "goal", "x": x, "y": y, "z": z,
                 "line": {"color": "rgb(40,160,40)", "width": 6}, "hoverinfo": "skip"}
            )  # fmt: skip
            self.legend.append(("goal", "rgb(40,160,40)", "box"))
        _floor_view(self, (x0, y0, x1, y1))

    def ground(self, pts: np.ndarray) -> np.ndarray:
        return np.full(len(pts), 0.08)


_SCENES = {scene.kind: scene for scene in (TerrainScene, FloorPlanScene, PlaneScene)}


def _palette(value: Any, field: str) -> list[list[int]]:
    """RGB colours as lists of ints, from a list of colours or a ``"module:attribute"`` naming one."""
    if isinstance(value, str):
        from antmarch.envs.registry import load_attr

        value = load_attr(value)
    colours = np.asarray(value)
    if colours.ndim != 2 or colours.shape[1] != 3 or len(colours) == 0 or colours.dtype.kind not in "iu":
        raise InputError(f"{field}: expected RGB colours as integers, (n, 3), got {value!r}")
    if colours.min() < 0 or colours.max() > 255:
        raise InputError(f"{field}: expected colours in 0..255, got {value!r}")
    return colours.astype(int).tolist()


def scene_class(kind: str) -> type[_Scene]:
    """The scene class of a kind: one of this module's (``floor-plan``, ``terrain``, ``plane``),
    or a ``module:Class`` an env's spec names (a subclass of its ``_Scene``); InputError naming
    ``EnvSpec.web3d_scene`` for another."""
    if ":" in kind:
        from antmarch.envs.registry import load_attr

        cls = load_attr(kind)
        if not (isinstance(cls, type) and issubclass(cls, _Scene)):
            raise InputError(f"EnvSpec.web3d_scene: {kind!r} is not a Web3D scene class")
        return cls
    cls = _SCENES.get(kind)
    if cls is None:
        raise InputError(
            f"EnvSpec.web3d_scene: unknown kind {kind!r}; expected one of {', '.join(_SCENES)} or module:Class"
        )
    return cls


def scene_of(rep: Replay) -> _Scene:
    """The scene of the replay's kind (:func:`scene_class`), in the style of its env."""
    scene = scene_class(rep.kind)(rep)
    scene.apply_style(rep.style)
    return scene
