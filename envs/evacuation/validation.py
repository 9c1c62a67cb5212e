"""``antmarch bench --crowd``: the RiMEA scenes, their runs, and JuPedSim beside antmarch.

The crowd scenes of the RiMEA suite (tests/test_rimea.py, examples/rimea.py) are built here, so
the tests, the example and the bench share one definition:

- :func:`corridor_scene`: RiMEA 1, a 2 m wide corridor, lines 40 m apart;
- :func:`bottleneck_scene`: a 10 m x 10 m room whose only way out is a corridor ``width`` wide
  and ``length`` long, with a measurement line across its middle (Seyfried's bottleneck);
- :func:`rimea9_scene`: RiMEA 9, a 30 m x 20 m room with four 1 m doors, two in each short
  wall (``L1``, ``L2`` west, ``R1``, ``R2`` east), walls 0.5 m deep, a line across each door;
- :func:`fd_corridor_scene`: a 40 m x 4 m corridor with a 10 m measurement area in its middle;
  :func:`run_fundamental_diagram` makes it periodic (``reset(options={"periodic": ...})``) and
  fills it on a lattice at each density, which the corridor then holds, to read speed against
  density (RiMEA 4) beside Weidmann's curve.

The crowd in each walks down the exit distance field at the desired speed (``walk_to_exits``).
``bench --crowd`` runs RiMEA 9 (``--counts`` people, 200 by default, drawn once, the same start
positions for all) with all doors open and with L1 and L2 closed, in antmarch (each operational
model) and in JuPedSim's
CollisionFreeSpeedModel (each person walking to its nearest open door, dt 0.01 s against
antmarch's 0.1 s), in this process, and prints the evacuation times, the flow out of the room
(P/s: (n - 1) over the span of the exit times), agent-steps/s (medians over the runs) and the
ratio of simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from typing import Any

import numpy as np

from antmarch.envs import evacuation_v0
from antmarch.envs.crowd.params import PedestrianParams
from antmarch.envs.evacuation import EVACUATED, random_positions, walk_to_exits
from antmarch.planners.errors import InputError

__all__ = [
    "bottleneck_scene",
    "corridor_lattice",
    "corner_scene",
    "corridor_scene",
    "fd_corridor_scene",
    "rimea9_people",
    "rimea10_people",
    "rimea10_scene",
    "rimea11_people",
    "rimea11_scene",
    "rimea12_scene",
    "rimea9_scene",
    "print_bench",
    "run",
    "run_bench",
    "run_bottleneck",
    "run_corner",
    "run_fundamental_diagram",
    "run_periodic",
    "run_rimea1",
    "run_rimea9",
    "run_rimea10",
    "run_rimea11",
    "run_rimea12",
    "run_rimea7",
    "run_single_file",
    "seyfried_single_file_speed",
    "sfpe_speed",
    "weidmann_speed",
]


def _box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def corridor_scene(length: float = 40.0) -> dict:
    """RiMEA 1: a corridor 2 m wide; a person starting at x = 0.3 crosses ``end`` after ``length`` m."""
    w = length + 1.5
    return {
        "name": f"RiMEA 1 corridor {length:g} m",
        "bounds": [0, 0, w, 2],
        "obstacles": [],
        "start": [0.3, 1.0],
        "goal": [w - 0.25, 1.0],
        "exits": [{"name": "end", "polygon": _box(w - 0.5, 0, w, 2)}],
        "measure": [{"name": "end", "line": [[0.3 + length, 0], [0.3 + length, 2]]}],
    }


def bottleneck_scene(width: float = 1.0, length: float = 4.0) -> dict:
    """A 10 m x 10 m room, out through a corridor ``width`` wide and ``length`` long."""
    lo, hi = 5.0 - width / 2, 5.0 + width / 2
    end = 10.0 + length + 3.0
    mid = 10.0 + length / 2
    return {
        "name": f"bottleneck {width:g} m x {length:g} m",
        "bounds": [0, 0, end, 10],
        "obstacles": [{"polygon": _box(10, 0, 10 + length, lo)}, {"polygon": _box(10, hi, 10 + length, 10)}],
        "start": [5, 5],
        "goal": [end - 0.25, 5],
        "exits": [{"name": "out", "polygon": _box(end - 0.5, 0, end, 10)}],
        "measure": [{"name": "bottleneck", "line": [[mid, lo], [mid, hi]]}],
    }


RIMEA9_DOORS = {"L1": (0, 5.0), "L2": (0, 15.0), "R1": (1, 5.0), "R2": (1, 15.0)}


def rimea9_scene() -> dict:
    """RiMEA 9: the room x in [1, 31], y in [0, 20], doors 1 m wide centred at y = 5 and 15 in the
    west and east walls (0.5 m deep), exits just beyond them, a measurement line across each door
    at the room's face (drawn so that leaving counts forward)."""
    obstacles, exits, measure = [], [], []
    for side, (x0, x1, face, out) in enumerate(
        ((0.5, 1.0, 1.0, (0.0, 0.5)), (31.0, 31.5, 31.0, (31.5, 32.0)))
    ):
        ys = sorted(y for s, y in RIMEA9_DOORS.values() if s == side)
        edges = [0.0]
        for y in ys:
            edges += [y - 0.5, y + 0.5]
        edges.append(20.0)
        for a, b in zip(edges[::2], edges[1::2]):
            obstacles.append({"polygon": _box(x0, a, x1, b)})
        for name, (s, y) in RIMEA9_DOORS.items():
            if s != side:
                continue
            exits.append({"name": name, "polygon": _box(out[0], y - 0.5, out[1], y + 0.5)})
            line = [[face, y - 0.5], [face, y + 0.5]] if side == 0 else [[face, y + 0.5], [face, y - 0.5]]
            measure.append({"name": name, "line": line})
    return {
        "name": "RiMEA 9",
        "bounds": [0, 0, 32, 20],
        "obstacles": obstacles,
        "start": [16, 10],
        "goal": [0.25, 5],
        "exits": exits,
        "measure": measure,
    }


def rimea9_people(n: int = 1000, seed: int = 0, separation: float = 0.55) -> np.ndarray:
    """(n, 2) start positions spread uniformly over the room (0.35 m clear of its walls), drawn
    from ``np.random.default_rng(seed)``: the same people for antmarch and JuPedSim."""
    from shapely.geometry import box

    area = box(1.35, 0.35, 30.65, 19.65)
    return random_positions(np.random.default_rng(seed), area, n, separation, "rimea9_people")


def fd_corridor_scene(length: float = 40.0, width: float = 4.0) -> dict:
    """A corridor ``length`` x ``width`` m, exit at the east end, a 10 m area in the middle."""
    mid = length / 2
    return {
        "name": "fundamental diagram corridor",
        "bounds": [0, 0, length + 1.0, width],
        "obstacles": [],
        "start": [1, width / 2],
        "goal": [length + 0.75, width / 2],
        "exits": [{"name": "end", "polygon": _box(length + 0.5, 0, length + 1.0, width)}],
        "measure": [{"name": "middle", "polygon": _box(mid - 5, 0, mid + 5, width)}],
    }


def weidmann_speed(density):
    """Weidmann's (1993) speed-density relation, m/s: v0 (1 - exp(-gamma (1/rho - 1/rho_max)))
    with v0 = 1.34 m/s, gamma = 1.913 P/m², rho_max = 5.4 P/m²."""
    rho = np.asarray(density, dtype=np.float64)
    with np.errstate(divide="ignore"):
        v = 1.34 * (1.0 - np.exp(-1.913 * (1.0 / rho - 1.0 / 5.4)))
    return np.clip(v, 0.0, None)


def sfpe_speed(density):
    """The SFPE handbook's speed-density relation for level walkways, m/s: k (1 - a rho) with
    k = 1.40 m/s and a = 0.266 m²/P, at most 0.85 k (its free speed, below 0.54 P/m²), 0 from
    1 / a = 3.76 P/m² on."""
    rho = np.asarray(density, dtype=np.float64)
    return np.clip(1.40 * (1.0 - 0.266 * rho), 0.0, 0.85 * 1.40)


def _env(scene: dict, n: int, **kw: Any):
    return evacuation_v0.parallel_env(scene=scene, n_groups=n, n_followers=0, **kw)


def run_rimea1(length: float = 40.0, **dynamics: Any) -> float:
    """RiMEA 1: seconds one person takes from rest to walk ``length`` m of corridor (``dynamics``:
    overrides of the env's, e.g. ``model="speed"``)."""
    env = _env(corridor_scene(length), 1, max_cycles=2000, dynamics=dynamics)
    env.reset(seed=0, options={"positions": [[0.3, 1.0]]})
    walk_to_exits(env)
    return float(env.unwrapped.crossings("end")["time"][0])


def run_bottleneck(
    width: float = 1.0, length: float = 4.0, n: int = 150, seed: int = 0, **dynamics: Any
) -> dict:
    """The bottleneck: ``n`` people placed at random in the room walk out; the flow through the
    line in the corridor while the crowd stands before it (crossings 10 %..90 %). Returns the
    flow (P/s) and specific flow (P/(m s))."""
    env = _env(bottleneck_scene(width, length), n, max_cycles=6000, dynamics=dynamics)
    env.reset(seed=seed, options={"spawn_regions": [_box(0, 0, 10, 10)]})
    walk_to_exits(env)
    t = env.unwrapped.crossings("bottleneck")["time"]
    a, b = int(0.1 * len(t)), int(0.9 * len(t))
    flow = (b - a) / (t[b] - t[a])
    return {"flow": float(flow), "specific_flow": float(flow / width), "crossed": len(t)}


def run_rimea9(
    people: np.ndarray, closed: tuple[str, ...] = (), max_cycles: int = 20000, **dynamics: Any
) -> dict:
    """RiMEA 9 in antmarch with the people at ``people``: evacuation time (s, the last to leave),
    the flow out of the room (P/s), the people through each door, wall time and agent-steps."""
    env = _env(rimea9_scene(), len(people), max_cycles=max_cycles, dynamics=dynamics)
    env.reset(seed=0, options={"positions": people, "closed_exits": list(closed)})
    u = env.unwrapped
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    exit_times: list[float] = []
    agent_steps = 0
    t0 = time.perf_counter()
    while u.agents:
        agent_steps += len(u.agents)
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        idx = u.live_indices.copy()
        _, _, done, _ = u.step_arrays((d * frac).astype(np.float32))
        left = idx[done]
        exit_times += [u.time] * int((u.status[left] == EVACUATED).sum())
    wall = time.perf_counter() - t0
    m = u.measurements()["lines"]
    return {
        "time": float(u.time),
        "evacuated": len(exit_times),
        "flow": _flow(exit_times),
        "doors": {name: m[name]["forward"] for name in RIMEA9_DOORS},
        "wall": wall,
        "agent_steps": agent_steps,
        "sim_seconds": float(u.time),
    }


def _flow(times: list[float]) -> float:
    t = np.sort(np.asarray(times))
    return float((len(t) - 1) / (t[-1] - t[0])) if len(t) >= 2 and t[-1] > t[0] else math.nan


def rimea10_scene() -> dict:
    """RiMEA 10 (assigned exits), as we build it: a corridor 2 m wide and 32 m long (y 5.4-7.4)
    with six rooms of 5 m x 5 m on each side (x 1-31), each opening into it by a 1 m door in
    its middle; the main exit at the corridor's west end (``main``), the secondary one at its
    east end (``secondary``), a measurement line across the corridor before each."""
    obstacles = []
    for y0, y1 in ((5.0, 5.4), (7.4, 7.8)):  # the corridor's walls, with a door per room
        edges = [1.0]
        for k in range(6):
            c = 3.5 + 5 * k
            edges += [c - 0.5, c + 0.5]
        edges.append(31.0)
        for a, b in zip(edges[::2], edges[1::2]):
            obstacles.append({"polygon": _box(a, y0, b, y1)})
    # the walls between the rooms and the ends beside the corridor; obstacles may not touch,
    # so each stops 5 cm short of the next, a gap no body fits through
    for x in (6.0, 11.0, 16.0, 21.0, 26.0):
        obstacles += [
            {"polygon": _box(x - 0.1, 0, x + 0.1, 4.95)},
            {"polygon": _box(x - 0.1, 7.85, x + 0.1, 12.8)},
        ]
    for x0, x1 in ((0.0, 0.95), (31.05, 32.0)):
        obstacles += [{"polygon": _box(x0, 0, x1, 5.4)}, {"polygon": _box(x0, 7.4, x1, 12.8)}]
    return {
        "name": "RiMEA 10",
        "bounds": [0, 0, 32, 12.8],
        "obstacles": obstacles,
        "start": [3.5, 2.5],
        "goal": [0.25, 6.4],
        "exits": [
            {"name": "main", "polygon": _box(0, 5.4, 0.5, 7.4)},
            {"name": "secondary", "polygon": _box(31.5, 5.4, 32, 7.4)},
        ],
        "measure": [
            {"name": "main", "line": [[0.75, 5.4], [0.75, 7.4]]},
            {"name": "secondary", "line": [[31.25, 5.4], [31.25, 7.4]]},
        ],
    }


def rimea10_people() -> tuple[np.ndarray, list[str]]:
    """RiMEA 10's 23 people, two in each room but one (room 12 holds one), and the exit each is
    assigned: those of the two westmost rooms on each side (nearest the main exit) go to the
    secondary exit, everyone else to the main one. Rooms are numbered west to east, south
    (1-6) then north (7-12)."""
    pos, exits = [], []
    for side, yc in ((0, 2.5), (1, 10.3)):
        for k in range(6):
            xc = 3.5 + 5 * k
            room = 6 * side + k + 1
            for dx in (-1.0, 1.0) if room != 12 else (0.0,):
                pos.append([xc + dx, yc])
                exits.append("secondary" if k < 2 else "main")
    return np.array(pos), exits


def run_rimea10(max_cycles: int = 3000, **dynamics: Any) -> dict:
    """RiMEA 10: the 23 people walk to their assigned exits (``walk_assigned``). Returns, per
    person, the ``assigned`` exit and the one it ``left`` by (the measurement line it crossed
    last; None if none), the ``evacuated`` count and the ``time`` (s)."""
    from antmarch.envs.crowd.routing import walk_assigned

    pos, exits = rimea10_people()
    env = _env(rimea10_scene(), len(pos), max_cycles=max_cycles, dynamics=dynamics)
    env.reset(seed=0, options={"positions": pos})
    t = walk_assigned(env, exits)
    u = env.unwrapped
    left: list[str | None] = [None] * len(pos)
    events = []
    for name in ("main", "secondary"):
        c = u.crossings(name)
        events += [(float(tt), int(a), name) for tt, a in zip(c["time"], c["agent"])]
    for _, a, name in sorted(events):
        left[a] = name
    return {
        "assigned": exits,
        "left": left,
        "evacuated": int((u.status == EVACUATED).sum()),
        "time": float(t),
    }


RIMEA11_EXITS = {"exit 1": 5.0, "exit 2": 29.0}  # m, x of each 1 m door in the north wall


def rimea11_scene() -> dict:
    """RiMEA 11 (exit choice), as we build it: a 30 m x 20 m room with two 1 m doors in its
    north wall (0.5 m deep), ``exit 1`` at x = 5 m and ``exit 2`` at x = 29 m, an exit just
    beyond each and a measurement line across each door at the room's face."""
    edges = [0.0]
    for x in sorted(RIMEA11_EXITS.values()):
        edges += [x - 0.5, x + 0.5]
    edges.append(30.0)
    obstacles = [{"polygon": _box(a, 20.0, b, 20.5)} for a, b in zip(edges[::2], edges[1::2])]
    exits, measure = [], []
    for name, x in RIMEA11_EXITS.items():
        exits.append({"name": name, "polygon": _box(x - 0.5, 20.5, x + 0.5, 21.0)})
        measure.append({"name": name, "line": [[x - 0.5, 20.0], [x + 0.5, 20.0]]})
    return {
        "name": "RiMEA 11",
        "bounds": [0, 0, 30, 21],
        "obstacles": obstacles,
        "start": [5, 10],
        "goal": [5, 20.75],
        "exits": exits,
        "measure": measure,
    }


def rimea11_people(n: int = 1000, density: float = 2.5) -> np.ndarray:
    """(n, 2) people on a triangular lattice at ``density`` P/m², filling the room from its west
    wall east (the n lattice points of least x), rows a body radius and more clear of the walls."""
    a = math.sqrt(2.0 / (math.sqrt(3.0) * density))
    dy = a * math.sqrt(3.0) / 2.0
    rows = int((19.4 - 0.3) / dy) + 1
    pts = [
        (0.35 + (c + 0.5 * (r % 2)) * a, 0.35 + r * dy)
        for r in range(rows)
        for c in range(int(29.0 / a))
        if 0.35 + (c + 0.5 * (r % 2)) * a < 29.65
    ]
    pts = np.array(sorted(pts, key=lambda p: (p[0], p[1])))
    if len(pts) < n:
        raise InputError(f"n: {n} people do not fit the room at {density} P/m²")
    return pts[:n]


def run_rimea11(n: int = 1000, choice: bool = True, max_cycles: int = 12000, **dynamics: Any) -> dict:
    """RiMEA 11: ``n`` people (:func:`rimea11_people`) leave by the exit the exit-choice rule
    (:class:`~antmarch.envs.crowd.routing.ExitChoice`) gives them, or, with ``choice=False``, by
    the nearest exit. Returns the people through each exit, the ``evacuated`` count and the
    ``time`` (s)."""
    from antmarch.envs.crowd.routing import walk_choosing

    pos = rimea11_people(n)
    env = _env(rimea11_scene(), len(pos), max_cycles=max_cycles, dynamics=dynamics)
    env.reset(seed=0, options={"positions": pos})
    if choice:
        walk_choosing(env)
    else:
        walk_to_exits(env)
    u = env.unwrapped
    m = u.measurements()["lines"]
    return {
        "doors": {name: m[name]["forward"] for name in RIMEA11_EXITS},
        "evacuated": int((u.status == EVACUATED).sum()),
        "time": float(u.time),
    }


def corner_scene(east: tuple[float, float], north: tuple[float, float], start: tuple[float, float]) -> dict:
    """A corridor that turns left: ``east`` = (length, width) m along y in [0, width], then
    ``north`` = (length, width) m up x in [east length, + width] (the block inside the turn is
    solid); the exit is the top of the north leg, ``start`` the scene's start point."""
    (l1, w1), (l2, w2) = east, north
    block = [[0, w1], [l1, w1], [l1, w1 + l2], [0, w1 + l2]]
    return {
        "bounds": [0, 0, l1 + w2, w1 + l2],
        "obstacles": [{"polygon": block}],
        "start": list(start),
        "goal": [l1 + w2 / 2, w1 + l2 - 0.25],
        "exits": [{"name": "top", "polygon": _box(l1, w1 + l2 - 0.5, l1 + w2, w1 + l2)}],
    }


# RiMEA 6: 20 people round a left corner of a 2 m corridor, 12 m and 12 m; RiMEA 15: 500 people
# from a 25 m x 10 m start area round a left corner into a corridor 4 m wide and 24 m long.
CORNERS = {
    "rimea6": {"n": 20, "east": (12, 2), "north": (12, 2), "start": (1, 1), "spawn": (6, 2), "seed": 3},
    "rimea15": {"n": 500, "east": (30, 10), "north": (24, 4), "start": (2, 5), "spawn": (25, 10), "seed": 0},
}


def run_corner(which: str, max_cycles: int = 4000, **dynamics: Any) -> dict:
    """RiMEA 6 or 15 (``which``: a key of ``CORNERS``): the people placed at random in the
    start area walk round the corner down the exit field. Returns the ``evacuated`` count, the
    ``closest`` any body came to the block inside the turn (m) and the body ``radius`` (m)."""
    import shapely
    from shapely.geometry import Polygon

    c = CORNERS[which]
    scene = corner_scene(c["east"], c["north"], c["start"])
    env = _env(scene, c["n"], max_cycles=max_cycles, dynamics=dynamics)
    env.reset(seed=c["seed"], options={"spawn_regions": [_box(0, 0, *c["spawn"])]})
    u = env.unwrapped
    wall = Polygon(scene["obstacles"][0]["polygon"])
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    closest = math.inf
    while u.agents:
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        live = u.live_indices
        if len(live):
            closest = min(closest, float(shapely.distance(shapely.points(u.positions[live]), wall).min()))
    return {
        "evacuated": int((u.status == EVACUATED).sum()),
        "people": c["n"],
        "closest": closest,
        "radius": u.config.dynamics.radius,
    }


def run_rimea7(n: int = 50, **dynamics: Any) -> dict:
    """RiMEA 7: ``n`` people with walking speeds spread over 0.6-1.6 m/s (seeded), each in its own
    lane 1 m apart, walk 45 m east; their speeds between lines at 10 m and 40 m. Returns the
    ``assigned`` and ``walked`` speeds (m/s)."""
    scene = {
        "bounds": [0, 0, 45, n + 1],
        "obstacles": [],
        "start": [0.5, 1],
        "goal": [44.75, 1],
        "exits": [{"name": "end", "polygon": _box(44.5, 0, 45, n + 1)}],
        "measure": [
            {"name": "from", "line": [[10, 0], [10, n + 1]]},
            {"name": "to", "line": [[40, 0], [40, n + 1]]},
        ],
    }
    speeds = np.random.default_rng(7).uniform(0.6, 1.6, n)
    env = _env(scene, n, max_cycles=1000, dynamics=dynamics)
    env.reset(seed=0, options={"positions": [[0.5, 1.0 + i] for i in range(n)]})
    u = env.unwrapped
    act = np.zeros((n, 2), dtype=np.float32)
    act[:, 0] = speeds / u.config.dynamics.max_speed
    while u.agents:
        u.step_arrays(act[u.live_indices])
    a, b = u.crossings("from"), u.crossings("to")
    t_from = np.full(n, np.nan)
    t_to = np.full(n, np.nan)
    t_from[a["agent"]] = a["time"]
    t_to[b["agent"]] = b["time"]
    return {"assigned": speeds, "walked": 30.0 / (t_to - t_from)}


def rimea12_scene() -> dict:
    """RiMEA 12: room 1 (10 m x 10 m) opens into a corridor 1 m wide and 5 m long, which leads into
    room 2 (10 m x 10 m), whose exit is a door as wide (the guideline's room, corridor and room,
    with the dimensions of JuPedSim's RiMEA 12 test); an area of 2 m x 3 m before the corridor
    and before the exit, a line at the corridor's end and one in the exit door."""
    obstacles = [
        {"polygon": _box(10, 0, 15, 4.5)},
        {"polygon": _box(10, 5.5, 15, 10)},
        {"polygon": _box(25, 0, 25.5, 4.5)},
        {"polygon": _box(25, 5.5, 25.5, 10)},
    ]
    return {
        "bounds": [0, 0, 26.5, 10],
        "obstacles": obstacles,
        "start": [5, 5],
        "goal": [26.25, 5],
        "exits": [{"name": "out", "polygon": _box(26, 0, 26.5, 10)}],
        "measure": [
            {"name": "before 1", "polygon": _box(8, 3.5, 10, 6.5)},
            {"name": "before 2", "polygon": _box(23, 3.5, 25, 6.5)},
            {"name": "corridor end", "line": [[15, 5.5], [15, 4.5]]},
            {"name": "exit door", "line": [[25.25, 5.5], [25.25, 4.5]]},
        ],
    }


def run_rimea12(n: int = 150, **dynamics: Any) -> dict:
    """RiMEA 12: ``n`` people placed at random in room 1 walk out down the exit field. Returns
    the ``evacuated`` count, the density series (P/m², per step) before the corridor (``first``)
    and before the exit (``second``), and the flows (P/s) out of the corridor and through the
    exit door (``corridor_flow``, ``exit_flow``)."""
    env = _env(rimea12_scene(), n, max_cycles=6000, dynamics=dynamics)
    env.reset(seed=0, options={"spawn_regions": [_box(0, 0, 10, 10)]})
    walk_to_exits(env)
    u = env.unwrapped
    lines = u.measurements()["lines"]
    return {
        "evacuated": int((u.status == EVACUATED).sum()),
        "first": u.area_series("before 1")["density"],
        "second": u.area_series("before 2")["density"],
        "corridor_flow": lines["corridor end"]["flow"],
        "exit_flow": lines["exit door"]["flow"],
    }


FD_PERIOD = (0.5, 40.5)  # m, the periodic strip of fd_corridor_scene (a radius clear of its ends)


def corridor_lattice(
    density: float, period: tuple[float, float] = FD_PERIOD, width: float = 4.0, body: float = 0.5
) -> np.ndarray:
    """(n, 2) people on a triangular lattice over the periodic strip ``period`` x [0, ``width``] at
    ``density`` P/m² (to the rounding of whole people), rows a radius clear of the side walls;
    ``body`` (m) is the closest two centres may be (2 radius)."""
    length = period[1] - period[0]
    a = math.sqrt(2.0 / (math.sqrt(3.0) * density))  # spacing of a triangular lattice at the density
    rows = max(int(width / (a * math.sqrt(3.0) / 2.0)), 1)
    dy = width / rows
    if dy < body:
        raise InputError(
            f"density: {density} P/m² needs rows {dy:.3g} m apart, closer than a body ({body:g} m)"
        )
    ncol = max(int(round(length * density * dy)), 1)
    dx = length / ncol
    if dx < body:
        raise InputError(
            f"density: {density} P/m² needs people {dx:.3g} m apart in a row, closer than a body ({body:g} m)"
        )
    pts = np.array([((c + 0.5 * (r % 2)) * dx, (r + 0.5) * dy) for r in range(rows) for c in range(ncol)])
    pts[:, 0] = period[0] + np.mod(pts[:, 0], length)
    return pts


def run_periodic(density: float, warmup: float = 10.0, window: float = 20.0, **dynamics: Any) -> dict:
    """One held density: the 40 m x 4 m corridor, periodic in x, filled on a lattice, everyone
    walking east at the desired speed for ``warmup`` + ``window`` s. Returns the area's reading
    over the window (``density`` P/m², unsigned ``speed`` and signed ``velocity`` m/s), the mean
    x-velocity of everyone over the window read from their positions (``vx``, m/s, signed), the
    worst overlap of two bodies (m) seen at the end of a step and the ``people``."""
    length = FD_PERIOD[1] - FD_PERIOD[0]
    steps = int(round((warmup + window) / 0.1))
    radius = PedestrianParams(**dynamics).radius
    pts = corridor_lattice(density, body=2 * radius)
    env = _env(fd_corridor_scene(), len(pts), max_cycles=steps + 1, dynamics=dynamics)
    env.reset(seed=0, options={"positions": pts, "periodic": list(FD_PERIOD)})
    u = env.unwrapped
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    worst = 0.0
    x = u.positions[:, 0].copy()
    walked = np.zeros(len(x))  # m east, across the seam as walked
    at_warmup = walked
    for step in range(steps):
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        worst = max(worst, _worst_overlap(u.positions[u.live_indices], radius, length))
        jump = u.positions[:, 0] - x
        walked = walked + jump - length * np.round(jump / length)
        x = u.positions[:, 0].copy()
        if step + 1 == int(round(warmup / 0.1)):
            at_warmup = walked
    s = u.measurements(warmup, warmup + window)["areas"]["middle"]
    return {
        "set": density,
        "density": s["density"],
        "speed": s["speed"],
        "velocity": s["velocity"],
        "vx": float((walked - at_warmup).mean() / window),
        "overlap": worst,
        "people": len(pts),
    }


def run_fundamental_diagram(
    densities=(0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0), warmup: float = 10.0, window: float = 20.0, **dynamics
) -> list[dict]:
    """Speed against density (RiMEA 4) at held densities (:func:`run_periodic` at each): read in
    the 10 m area in the corridor's middle over ``window`` s after ``warmup`` s. Returns per
    density the set and measured density (P/m²), speed (m/s, unsigned), velocity along the
    walking direction (m/s, signed) and specific flow (density x velocity, P/(m s)), and the
    worst overlap of two bodies (m) seen at the end of a step."""
    out = []
    for rho in densities:
        r = run_periodic(rho, warmup, window, **dynamics)
        r["specific_flow"] = r["density"] * r["velocity"]
        out.append(r)
    return out


def seyfried_single_file_speed(density):
    """Seyfried et al. (2005, J. Stat. Mech. P10002) single file: the length a person needs,
    1 / rho (m), grows linearly with its speed, 1 / rho = 0.36 m + 1.06 s * v; so
    v = (1 / rho - 0.36) / 1.06 m/s (``density`` in P/m), at most the free speed 1.34 m/s."""
    rho = np.asarray(density, dtype=np.float64)
    return np.clip((1.0 / rho - 0.36) / 1.06, 0.0, 1.34)


SINGLE_FILE = {"length": 20.0, "width": 0.7}  # m: a ring too narrow to pass in (RiMEA 16's 1D case)


def run_single_file(
    density: float, warmup: float = 20.0, window: float = 30.0, seed: int = 0, **dynamics: Any
) -> dict:
    """RiMEA 16's one-dimensional ring, as far as it is built without its data files: a corridor
    20 m long and 0.7 m wide, periodic in x, so narrow that nobody passes anyone, holds
    ``density`` P/m of people spaced evenly (seeded jitter of up to 2 cm), everyone walking east
    at the desired speed. Returns the ``density`` (P/m), the mean speed (``velocity``, m/s,
    signed, read from the positions over ``window`` s after ``warmup`` s), the ``people`` and
    whether they are still in their starting order round the ring (``order_kept``)."""
    length, width = SINGLE_FILE["length"], SINGLE_FILE["width"]
    period = (0.5, 0.5 + length)
    n = int(round(density * length))
    radius = PedestrianParams(**dynamics).radius
    gap = length / n
    if gap < 2 * radius + 0.04:
        raise InputError(
            f"density: {density} P/m puts people {gap:.3g} m apart, less than a body and the jitter"
        )
    jitter = np.random.default_rng(seed).uniform(-0.02, 0.02, n)
    pts = np.column_stack([period[0] + (np.arange(n) + 0.5) * gap + jitter, np.full(n, width / 2)])
    steps = int(round((warmup + window) / 0.1))
    env = _env(fd_corridor_scene(length, width), n, max_cycles=steps + 1, dynamics=dynamics)
    env.reset(seed=seed, options={"positions": pts, "periodic": list(period)})
    u = env.unwrapped
    act = np.zeros((n, 2), dtype=np.float32)
    act[:, 0] = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    x = u.positions[:, 0].copy()
    walked = np.zeros(n)
    at_warmup = walked
    for step in range(steps):
        u.step_arrays(act)
        jump = u.positions[:, 0] - x
        walked = walked + jump - length * np.round(jump / length)
        x = u.positions[:, 0].copy()
        if step + 1 == int(round(warmup / 0.1)):
            at_warmup = walked
    order = np.argsort(np.mod(u.positions[:, 0] - period[0], length))
    return {
        "density": n / length,
        "velocity": float((walked - at_warmup).mean() / window),
        "people": n,
        # the people round the ring in the order they started in (no one passed anyone)
        "order_kept": bool(np.all(np.mod(np.diff(order), n) == 1)),
    }


def _worst_overlap(pos: np.ndarray, radius: float, period: float | None = None) -> float:
    """The largest overlap 2 radius - d (m) of two bodies at ``pos`` (x periodic over ``period``),
    over all pairs (a check independent of the env's neighbour grid)."""
    worst = 0.0
    for a in range(0, len(pos), 256):  # blocks of rows against all, so memory stays small
        d = pos[a : a + 256, None, :] - pos[None, :, :]
        if period is not None:
            d[..., 0] -= period * np.round(d[..., 0] / period)
        d2 = (d * d).sum(axis=2)
        rows = np.arange(a, min(a + 256, len(pos)))
        d2[rows - a, rows] = np.inf  # not a body against itself
        worst = max(worst, 2 * radius - float(np.sqrt(d2.min())))
    return worst


# -- JuPedSim ------------------------------------------------------------------------------------
# JuPedSim's people: the speed model's body (0.2 m) and JuPedSim's own default time gap (1 s,
# fitted to single-file walking). With the speed model's 0.55 s JuPedSim's crowd of 1000 locks
# in the doors as ours did under the same rule for who is ahead (docs/crowd.md), so it keeps its own.
JUPEDSIM_PERSON = {"radius": 0.2, "time_gap": 1.0}


def jupedsim_rimea9(
    people: np.ndarray,
    closed: tuple[str, ...] = (),
    radius: float = JUPEDSIM_PERSON["radius"],
    time_gap: float = JUPEDSIM_PERSON["time_gap"],
) -> dict:
    """RiMEA 9 in JuPedSim's CollisionFreeSpeedModel (dt 0.01 s, the step its documentation
    asks to keep), the same room and people, each walking to its nearest open door's exit at
    1.34 m/s with the body ``radius`` (m) and ``time_gap`` (s)."""
    import jupedsim as jps
    import shapely
    from shapely.geometry import Polygon, box

    scene = rimea9_scene()
    walk = box(*scene["bounds"]).difference(
        shapely.union_all([Polygon(o["polygon"]) for o in scene["obstacles"]])
    )
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(), geometry=walk, dt=0.01)
    targets = {}
    for e in scene["exits"]:
        if e["name"] in closed:
            continue
        sid = sim.add_exit_stage(e["polygon"])
        targets[e["name"]] = (sid, sim.add_journey(jps.JourneyDescription([sid])))
    names = list(targets)
    centres = np.array([[0.25 if RIMEA9_DOORS[k][0] == 0 else 31.75, RIMEA9_DOORS[k][1]] for k in names])
    for p in people:
        k = names[int(np.hypot(*(centres - p).T).argmin())]
        sid, jid = targets[k]
        sim.add_agent(
            jps.CollisionFreeSpeedModelAgentParameters(
                journey_id=jid,
                stage_id=sid,
                position=(float(p[0]), float(p[1])),
                radius=radius,
                desired_speed=1.34,
                time_gap=time_gap,
            )
        )
    exit_times: list[float] = []
    agent_steps = 0
    t0 = time.perf_counter()
    while sim.agent_count() > 0 and sim.elapsed_time() < 2000:
        agent_steps += sim.agent_count()
        sim.iterate()
        gone = len(sim.removed_agents())
        if gone:
            exit_times += [sim.elapsed_time()] * gone
    wall = time.perf_counter() - t0
    return {
        "time": float(sim.elapsed_time()),
        "evacuated": len(exit_times),
        "flow": _flow(exit_times),
        "wall": wall,
        "agent_steps": agent_steps,
        "sim_seconds": float(sim.elapsed_time()),
    }


SIMS = {
    "antmarch social force": {"model": "social_force"},
    "antmarch speed": {"model": "speed"},
}


def run_bench(n: int = 1000, runs: int = 3, seed: int = 0) -> dict:
    """RiMEA 9 in antmarch (each operational model) and JuPedSim, open and with L1 and L2
    closed: medians over ``runs``, the sims taking turns run by run."""
    try:
        import jupedsim  # noqa: F401
    except ImportError:
        raise InputError("--crowd: JuPedSim is not installed; pip install 'antmarch[crowd]'") from None
    people = rimea9_people(n, seed)
    out: dict = {"n": n, "runs": runs, "cases": {}}
    sims = [(name, lambda p, c, d=dyn: run_rimea9(p, c, **d)) for name, dyn in SIMS.items()]
    sims.append(("JuPedSim", jupedsim_rimea9))
    for label, closed in (("4 doors", ()), ("L1, L2 closed", ("L1", "L2"))):
        case = {}
        runs_of: dict[str, list[dict]] = {name: [] for name, _ in sims}
        # the sims take turns, run by run, so a change in the machine's load falls on each alike
        for k in range(runs):
            for name, fn in sims:
                r = fn(people, closed)
                runs_of[name].append(r)
                # progress on stderr: a long bench shows each run as it ends
                print(
                    f"{label}, {name}, run {k + 1}/{runs}: evacuated {r['evacuated']} in {r['time']:.1f} s "
                    f"(wall {r['wall']:.1f} s)",
                    file=sys.stderr,
                    flush=True,
                )
        for name, rs in runs_of.items():
            case[name] = {
                "time": statistics.median(r["time"] for r in rs),
                "flow": statistics.median(r["flow"] for r in rs),
                "evacuated": rs[0]["evacuated"],
                "agent_steps_per_s": statistics.median(r["agent_steps"] / r["wall"] for r in rs),
                "sim_s_per_wall_s": statistics.median(r["sim_seconds"] / r["wall"] for r in rs),
            }
            if name in SIMS:
                case[name]["doors"] = rs[0]["doors"]
        out["cases"][label] = case
    return out


def print_bench(result: dict) -> None:
    import jupedsim

    print(
        f"RiMEA 9: {result['n']} people in a 30 m x 20 m room, four 1 m doors; medians of {result['runs']} runs. "
        "antmarch evacuation_v0 (dt 0.1 s; social force: r 0.25 m; speed model: r 0.2 m, 2 substeps) vs "
        f"JuPedSim {jupedsim.__version__} CollisionFreeSpeedModel (dt 0.01 s, r {JUPEDSIM_PERSON['radius']} m, "
        f"time gap {JUPEDSIM_PERSON['time_gap']} s, JuPedSim's default), same start positions, "
        "same process."
    )
    print(
        "| case | sim | evacuated | evacuation time (s) | flow out (P/s) | agent-steps/s | sim s per wall s |"
    )
    print("|---|---|---|---|---|---|---|")
    for label, case in result["cases"].items():
        for name, r in case.items():
            print(
                f"| {label} | {name} | {r['evacuated']} | {r['time']:.1f} | {r['flow']:.2f} | "
                f"{r['agent_steps_per_s']:,.0f} | {r['sim_s_per_wall_s']:.1f} |"
            )
    cases = list(result["cases"].values())
    for name in cases[0]:
        print(
            f"{name}: t(L1, L2 closed) / t(4 doors) = {cases[1][name]['time'] / cases[0][name]['time']:.2f}"
        )
    for name in SIMS:
        ratios = [c[name]["sim_s_per_wall_s"] / c["JuPedSim"]["sim_s_per_wall_s"] for c in cases]
        print(
            f"{name} / JuPedSim, simulated seconds per wall second: "
            + ", ".join(f"{r:.1f}x" for r in ratios)
            + " (agent-steps are not the same unit: JuPedSim takes 10 steps per antmarch step)"
        )
    for name in SIMS:
        print(
            f"{name} people per door (4 doors): "
            + ", ".join(f"{k} {v}" for k, v in cases[0][name]["doors"].items())
        )


# The crowd bench's defaults, kept within a few minutes: JuPedSim's cost grows with the square of
# the people (more of them, and a longer evacuation); --counts 1000 is the full RiMEA 9.
DEFAULT_PEOPLE = 200
DEFAULT_RUNS = 3


def run(args: argparse.Namespace) -> dict:
    """``antmarch bench --crowd``: people from the last of ``--counts`` (default
    ``DEFAULT_PEOPLE``), ``--runs`` runs (default ``DEFAULT_RUNS``)."""
    runs = getattr(args, "runs", None)
    runs = DEFAULT_RUNS if runs is None else runs
    if runs < 3:
        raise InputError(f"--runs: medians need at least 3 runs, got {runs}")
    counts = getattr(args, "counts", None) or [DEFAULT_PEOPLE]
    if counts[-1] < 2:
        raise InputError(f"--counts: the crowd bench needs at least 2 people, got {counts[-1]}")
    return run_bench(n=int(counts[-1]), runs=runs, seed=getattr(args, "seed", 0))


# -- the RiMEA table (examples/rimea.py measures it, docs/crowd.md shows it) ---------------------
RIMEA_MODELS = ("social_force", "speed")


def _within(v: float, lo: float, hi: float) -> bool:
    return bool(lo <= v <= hi)


def rimea_checks(model: str, fd_rows: list[dict] | None = None) -> list[dict]:
    """Every check of tests/test_rimea.py for one operational ``model``, measured: rows of
    ``test``, ``criterion``, ``measured`` (text) and ``passed`` (bool). ``fd_rows``: the
    fundamental diagram at 0.5-4 P/m² (:func:`run_fundamental_diagram`), measured if None."""
    dyn = {"model": model}
    rows = []

    def row(test: str, criterion: str, measured: str, passed: bool) -> None:
        rows.append({"test": test, "criterion": criterion, "measured": measured, "passed": bool(passed)})

    t40, t20 = run_rimea1(40.0, **dyn), run_rimea1(20.0, **dyn)
    row("RiMEA 1: 40 m of corridor", "26-34 s", f"{t40:.2f} s (20 m: {t20:.2f} s)", _within(t40, 26, 34))
    fd = fd_rows if fd_rows is not None else run_fundamental_diagram(model=model)
    dens = np.array([r["density"] for r in fd])
    v = np.array([r["velocity"] for r in fd])
    gap = np.abs(v - weidmann_speed(dens))
    if model == "speed":
        worst = float(gap.max())
        row(
            "RiMEA 4: speed against density",
            "within 0.10 m/s of Weidmann at 0.5-4 P/m², never rising",
            f"worst {worst:.3f} m/s",
            worst <= 0.10 and bool(np.all(np.diff(v) <= 1e-9)),
        )
    else:
        low = dens <= 2.05
        worst = float(gap[low].max())
        row(
            "RiMEA 4: speed against density",
            "within 0.35 m/s of Weidmann at 0.5-2 P/m², falling",
            f"worst {worst:.3f} m/s (0.5-2 P/m²); {v[-1]:.3f} m/s at {dens[-1]:.1f} P/m²",
            worst <= 0.35 and bool(np.all(np.diff(v[low]) < 0)),
        )
    for which, test in (
        ("rimea6", "RiMEA 6: 20 people round a corner"),
        ("rimea15", "RiMEA 15: 500 round a corner"),
    ):
        r = run_corner(which, max_cycles=600 if which == "rimea6" else 4000, **dyn)
        row(
            test,
            "all out; no body nearer the wall than its radius",
            f"{r['evacuated']}/{r['people']} out; closest {r['closest']:.3f} m (radius {r['radius']} m)",
            r["evacuated"] == r["people"] and r["closest"] >= r["radius"] - 1e-9,
        )
    r7 = run_rimea7(50, **dyn)
    err = float(np.abs(r7["walked"] - r7["assigned"]).max())
    row(
        "RiMEA 7: speeds by age group",
        "each walks its own speed within 0.02 m/s",
        f"worst {err:.4f} m/s",
        err <= 0.02,
    )
    for length, what in ((4.0, "1 m x 4 m corridor"), (0.5, "1 m x 0.5 m door")):
        r = run_bottleneck(1.0, length, **dyn)
        row(
            f"bottleneck, {what}, 150 people",
            "specific flow 1.3-1.9 P/(m s) (Seyfried 2009: 1.6-1.9)",
            f"{r['specific_flow']:.2f} P/(m s)",
            _within(r["specific_flow"], 1.3, 1.9) and r["crossed"] == 150,
        )
    people = rimea9_people(1000, seed=0)
    a, b = run_rimea9(people, **dyn), run_rimea9(people, closed=("L1", "L2"), **dyn)
    ratio = b["time"] / a["time"]
    row(
        "RiMEA 9: 1000 people, 4 doors, then 2 closed",
        "t_B / t_A about 2 (1.7-2.3)",
        f"{a['time']:.1f} s / {b['time']:.1f} s: {ratio:.2f}",
        _within(ratio, 1.7, 2.3) and a["evacuated"] == b["evacuated"] == 1000,
    )
    r10 = run_rimea10(**dyn)
    wrong = sum(x != y for x, y in zip(r10["assigned"], r10["left"]))
    row(
        "RiMEA 10: 23 people, assigned exits",
        "everyone leaves by its assigned exit",
        f"{r10['evacuated']}/23 out, {wrong} by another exit",
        r10["evacuated"] == 23 and wrong == 0,
    )
    c, nr = run_rimea11(**dyn), run_rimea11(choice=False, **dyn)
    d1, d2 = c["doors"]["exit 1"], c["doors"]["exit 2"]
    row(
        "RiMEA 11: 1000 people, exit choice (ours)",
        "exit 1 preferred, exit 2 used (>= 100)",
        f"exit 1 {d1}, exit 2 {d2}, out in {c['time']:.1f} s (all to the nearest: {nr['doors']['exit 1']}, "
        f"{nr['doors']['exit 2']}, {nr['evacuated']}/1000 out in {nr['time']:.1f} s)",
        c["evacuated"] == 1000 and d1 > d2 >= 100,
    )
    r12 = run_rimea12(**dyn)
    share, top = float((r12["first"] > 2.0).mean()), float(r12["second"].max())
    row(
        "RiMEA 12: a corridor between two rooms, 150 people",
        "queue before the corridor (> 2 P/m² most of the run), never 2 P/m² before the exit",
        f"corridor above 2 P/m² {100 * share:.0f} % of the run; exit at most {top:.2f} P/m² "
        f"(above 2 for {100 * float((r12['second'] > 2.0).mean()):.0f} %); flows "
        f"{r12['corridor_flow']:.2f} P/s out of the corridor, {r12['exit_flow']:.2f} P/s out of the exit",
        r12["evacuated"] == 150 and share > 0.5 and top < 2.0,
    )
    sf = [run_single_file(rho, **dyn) for rho in (1.0, 1.5, 1.8)]
    ref = [float(seyfried_single_file_speed(r["density"])) for r in sf]
    row(
        "RiMEA 16: single-file ring (1D)",
        "within 0.15 m/s of Seyfried (2005) at 1.0, 1.5, 1.8 P/m",
        ", ".join(f"{r['velocity']:.3f}" for r in sf) + " m/s against " + ", ".join(f"{x:.3f}" for x in ref),
        all(abs(r["velocity"] - x) <= 0.15 for r, x in zip(sf, ref)),
    )
    return rows


def rimea_cells(data: dict) -> tuple[list[str], list[list[str]]]:
    """The RiMEA table of ``data`` (``{"models": [...], "rows": {model: rimea_checks(model)}}``):
    its columns, and one row per check with the measured figure and yes / NO for each model."""
    models = data["models"]
    rows = []
    for k, r in enumerate(data["rows"][models[0]]):
        cells = [
            f"{data['rows'][m][k]['measured']}: {'yes' if data['rows'][m][k]['passed'] else 'NO'}"
            for m in models
        ]
        criteria = [data["rows"][m][k]["criterion"] for m in models]
        # a criterion that differs between the models (RiMEA 4: what each claims) names each
        criterion = (
            criteria[0]
            if len(set(criteria)) == 1
            else "; ".join(f"{m}: {c}" for m, c in zip(models, criteria))
        )
        rows.append([r["test"], criterion, *cells])
    return ["check", "criterion", *models], rows
