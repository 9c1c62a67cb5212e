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
people and the leaders' routes. People not yet in the world (the env's ``waiting_status``, as at
an evacuation's inflow source) are grey rings where they wait, counted as "waiting" in the
header, until they enter; only an outcome of the env (evacuated, dead, ...) is drawn as one.

**Playing.** The frames are not plotly animation frames: ``Plotly.animate`` and
``Plotly.restyle`` re-run the whole figure (every trace, every text label) on each frame,
seconds per frame in software WebGL. The player decodes a frame's positions and hands them to
the agents' WebGL traces directly, then redraws the scene once. That reaches into plotly.js's
3D scene object (``_fullLayout.scene._scene``: its traces, ``glplot``, camera), checked with
plotly 7.2; the ``web`` extra pins plotly below 8. On software WebGL (SwiftShader) the scene's
context is made without antialiasing. What a frame costs there, and what the page does about it:
the meshes' per-pixel Cook-Torrance shader was most of it, so every mesh is lit per vertex with
the same ambient and diffuse terms (no specular highlight); plotly redraws every object into its
pick buffer whenever one changes, so picking is off while the replay plays (hover works when
paused); a 3D marker is its symbol's glyph in triangles, so followers are squares (6 triangles,
a circle is 19); the casualties' trace is rebuilt only when someone falls. The page holds two
plotly scenes in the same place with one camera: below, the static scene (terrain, walls, snipers,
routes, the casualties, the axes), drawn again only when the camera, a toggle or its contents
change; above it, on a transparent canvas, the agents (and the fire), the only scene drawn every
frame. So that a ridge or a wall still hides an agent behind it, the scene above first writes the
depth, no colour, of a coarse copy of the terrain (every 4th node, each the lowest of the real
nodes around it, so it lies nowhere above the real ground) and of the walls; an agent just behind
a crest that the coarse copy lowers can show through it.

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
from pathlib import Path
from typing import Any

import numpy as np

from antmarch.agents.output.files import atomic_write, check_output
from antmarch.agents.replay.episode import Replay
from antmarch.agents.replay.frames import MAX_BYTES, MAX_FRAMES, frame_stride, kept_frames, quantise
from antmarch.agents.replay.player import PLAYER, TEMPLATE
from antmarch.agents.replay.scenes import (
    FIRE_HEIGHT,
    MAX_SURFACE,
    PERSON_HEIGHT,
    WALL_HEIGHT,
    _densify,
    _lines,
    _prism,
    _rgb,
    _Scene,
    scene_of,
)
from antmarch.planners.errors import InputError

__all__ = [
    "HTML_SUFFIXES",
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

HTML_SUFFIXES = (".html", ".htm")  # the files write_replay_html writes
WAITING_WORD = "waiting"  # the header's and the legend's word for those waiting to enter
WAITING_COLOUR = "rgb(130,130,130)"
# plotly draws a 3D marker as its symbol's glyph in triangles: a circle is 19, a square 6, so a
# crowd of squares costs a third of the vertices (at a follower's few pixels the two look alike)
FOLLOWER_SYMBOL = "square"


def check_plotly(flag: str = "html") -> None:
    """ValueError naming ``flag`` and the ``web`` extra when plotly is not installed."""
    _plotly(flag)


def _plotly(flag: str = "html"):
    try:
        import plotly.graph_objects as go
        from plotly.offline import get_plotlyjs
    except ImportError:
        raise InputError(
            f"{flag}: the Web3D replay needs plotly, in the web extra: pip install 'antmarch[web]'"
        ) from None
    return go, get_plotlyjs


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
        raise InputError(f"replay: expected a Replay (ReplayRecorder.replay), got {type(rep).__name__}")
    scene = scene_of(rep)
    dims = scene.dims
    stride = frame_stride(rep.n_captures, len(rep.agents), dims, max_frames, max_bytes)
    kept = kept_frames(rep.n_captures, stride)
    packed, quant = _packed_positions(rep, scene, kept, dims)
    status = np.stack([rep.status[i] for i in kept]).astype(np.int64)  # (F, N)
    finish, outcome = _outcomes(rep, status)
    entered, waiting = _waiting(rep, status)
    traces = _add_traces(rep, scene, has_fire=bool(rep.fires), has_waiting=bool(waiting.any()))
    fig = {"data": scene.traces, "layout": _layout(rep, scene)}
    if validate:
        go.Figure(fig)  # plotly's own check of every attribute (the tests run it)
    config = {"displaylogo": False, "responsive": True, "scrollZoom": True, "plotGlPixelRatio": 1}
    n = len(rep.agents)
    data = {
        "kind": scene.kind,
        "agents": rep.agents,
        "n": n,
        "dims": dims,
        "frames": len(kept),
        "stride": stride,
        "captures": kept.tolist(),
        "times": [round(rep.times[i], 3) for i in kept],
        "counts": _counts(rep, status, kept),
        "quant": quant,
        "finish": finish.tolist(),
        "outcome": outcome.tolist(),
        "entered": entered.tolist(),
        "waiting": waiting.tolist(),
        "groups": rep.groups.tolist(),
        "nGroups": int(rep.groups.max()) + 1 if n else 0,
        "leaders": np.flatnonzero(rep.leaders).tolist(),
        "followers": np.flatnonzero(~rep.leaders).tolist(),
        "traces": traces,
        "toggles": scene.toggles,
        "routes": _route_versions(rep, scene, kept),
        "fires": _fire_versions(rep, kept),
        "axes": scene.axes,
        "aspect": scene.aspect,
        "timeUnit": scene.time_unit,
        "words": {
            "walking": scene.walking_word,
            "out": scene.out_word,
            "dead": scene.dead_word,
            "waiting": WAITING_WORD,
        },
        "truncated": rep.truncated,
        "terrain": {"trace": scene.terrain_trace, **scene.grid} if scene.shows_height else None,
        "layers": True,
    }
    return _html(rep, scene, title, get_plotlyjs(), {**fig, "config": config}, data, packed)


def _packed_positions(rep: Replay, scene: _Scene, kept: np.ndarray, dims: int) -> tuple[np.ndarray, dict]:
    """The kept frames' positions quantised to uint16, ``(F, N, dims)``, and the quantisation."""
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
    return np.stack(cols, axis=-1).astype("<u2"), quant


def _outcomes(rep: Replay, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each agent's first kept frame out of the walk (-1: never) and its outcome (index + 1 into
    ``rep.outcome_codes``; 0 while walking)."""
    n = status.shape[1]
    codes = rep.outcome_codes
    finish = np.full(n, -1, dtype=np.int64)
    outcome = np.zeros(n, dtype=np.int64)
    done = np.isin(status, codes)  # waiting to enter is no outcome
    any_done = done.any(axis=0)
    finish[any_done] = done.argmax(axis=0)[any_done]
    for a in np.flatnonzero(any_done):
        code = int(status[finish[a], a])
        outcome[a] = codes.index(code) + 1 if code in codes else 1
    return finish, outcome


def _waiting(rep: Replay, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each agent's first kept frame in the world (0: never waited; the frame count: still
    waiting at the end), and how many wait at each kept frame (cut off at the last frame of a
    truncated episode, where they count as truncated)."""
    n_frames, n = status.shape
    if rep.waiting_code is None:
        return np.zeros(n, dtype=np.int64), np.zeros(n_frames, dtype=np.int64)
    waits = status == rep.waiting_code
    entered = np.where(waits.all(axis=0), n_frames, (~waits).argmax(axis=0)).astype(np.int64)
    per_frame = waits.sum(axis=1).astype(np.int64)
    if rep.truncated and n_frames:
        per_frame[-1] = 0
    return entered, per_frame


def _counts(rep: Replay, status: np.ndarray, kept: np.ndarray) -> list[list[int]]:
    """The header's counts per kept frame: walking, out, dead, truncated (those waiting to enter
    are in ``_waiting``; at the end of a truncated episode they count as truncated)."""
    counts = []
    for f, cap in enumerate(kept):
        c = rep.counts[cap]
        walking = int((status[f] == 0).sum())
        trunc = 0
        if f == len(kept) - 1 and rep.truncated:
            waiting = 0 if rep.waiting_code is None else int((status[f] == rep.waiting_code).sum())
            walking, trunc = 0, walking + waiting
        counts.append([walking, int(c[0]), int(sum(c[1:])), trunc])
    return counts


def _route_versions(rep: Replay, scene: _Scene, kept: np.ndarray) -> list[dict]:
    """The leaders' routes, one version each time one changes (in kept-frame numbers)."""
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
    return versions


def _fire_versions(rep: Replay, kept: np.ndarray) -> list[dict]:
    """The fire's prisms, one version each time it grows (in kept-frame numbers)."""
    fires: list[dict] = []
    for cap, rings in rep.fires:
        f = int(np.searchsorted(kept, cap))
        m = _prism(rings, 0.0, FIRE_HEIGHT)
        m["frame"] = f
        if fires and fires[-1]["frame"] == f:
            fires[-1] = m
        else:
            fires.append(m)
    return fires


def _add_traces(rep: Replay, scene: _Scene, has_fire: bool, has_waiting: bool = False) -> dict:
    """Add the traces the player fills frame by frame, and their legend rows; their indices by role."""
    palette = scene.palette
    colour = [_rgb(palette[g % len(palette)]) for g in rep.groups]
    lead_idx = np.flatnonzero(rep.leaders)
    foll_idx = np.flatnonzero(~rep.leaders)
    big = len(rep.agents) > 300
    t_routes = scene.add(
        {"type": "scatter3d", "mode": "lines", "name": "planned route", "x": [], "y": [], "z": [],
         "line": {"color": scene.route_colour, "width": scene.route_width}, "hoverinfo": "skip"},
        toggle="routes",
    )  # fmt: skip
    t_fire = None
    if scene.draws_fire and has_fire:
        t_fire = scene.add(
            {"type": "mesh3d", "name": "fire", "x": [], "y": [], "z": [], "i": [], "j": [], "k": [],
             "color": "rgb(235,85,30)", "flatshading": True, "hoverinfo": "skip",
             "lighting": {"ambient": 0.85, "diffuse": 0.35, "specular": 0.0}}
        )  # fmt: skip
    t_foll = scene.add(
        {"type": "scatter3d", "mode": "markers", "name": "followers", "x": [], "y": [], "z": [],
         "marker": {"symbol": FOLLOWER_SYMBOL, "size": scene.marker - (1 if big else 0),
                    "color": [colour[i] for i in foll_idx], "line": {"width": 0}},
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
    t_wait = None
    if has_waiting:
        t_wait = scene.add(
            {"type": "scatter3d", "mode": "markers", "name": WAITING_WORD, "x": [], "y": [], "z": [],
             "marker": {"symbol": "circle-open", "size": scene.marker, "color": WAITING_COLOUR},
             "hoverinfo": "skip"}
        )  # fmt: skip
    scene.legend.append(("leader", _rgb(palette[0]), "diamond"))
    scene.legend.append(("followers by group", _rgb(palette[0]), "box"))
    scene.legend.append(("planned route", scene.route_colour, "line"))
    scene.legend.append((scene.dead_word, "rgb(20,20,20)", "cross"))
    if has_waiting:
        scene.legend.append((WAITING_WORD, WAITING_COLOUR, "ring"))
    return {
        "routes": t_routes,
        "fire": t_fire,
        "followers": t_foll,
        "leaders": t_lead,
        "dead": t_dead,
        "waiting": t_wait,
    }


def _layout(rep: Replay, scene: _Scene) -> dict:
    """The plotly layout: one 3D scene over the axes' ranges, orbiting, seen from ``scene.eye``."""
    ax = scene.axes
    axis = {
        "showbackground": False,
        "showspikes": False,
        "title": {"text": ""},
        # no grid: with the camera near the ground (following a group) plotly draws the grid of a
        # box face between the camera and the terrain, a line across the view; the ticks stay
        "showgrid": False,
    }
    return {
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
                "visible": scene.shows_height,
            },
            "aspectmode": "manual",
            "aspectratio": scene.aspect,
            "camera": {"eye": scene.eye, "center": {"x": 0, "y": 0, "z": -0.08}},
            "dragmode": "orbit",
        },
    }


def _html(
    rep: Replay, scene: _Scene, title: str | None, plotlyjs: str, figure: dict, data: dict, packed
) -> str:
    """The page's HTML: plotly's script, the figure, the replay's data and packed positions, the player."""
    b64 = base64.b64encode(packed.tobytes()).decode("ascii")
    heading = title or scene.heading
    legend = "".join(
        f'<span class="lg"><i class="sw {shape}" style="--c:{css}"></i>{html.escape(label)}</span>'
        for label, css, shape in scene.legend
    )
    toggles = "".join(
        f'<label><input type="checkbox" data-toggle="{name}" checked> {name}</label>'
        for name in scene.toggles
    )
    groups = "".join(f'<option value="{g}">group {g}</option>' for g in range(data["nGroups"]))
    return TEMPLATE.format(
        title=html.escape(heading),
        plotlyjs=plotlyjs,
        figure=_json(figure),
        data=_json(data),
        positions=b64,
        legend=legend,
        toggles=toggles,
        groups=groups,
        player=PLAYER,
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
    path = check_output(path, "html", HTML_SUFFIXES)
    text = build_page(replay, max_frames=max_frames, max_bytes=max_bytes, title=title, validate=validate)
    atomic_write(path, text.encode("utf-8"))
    return path
