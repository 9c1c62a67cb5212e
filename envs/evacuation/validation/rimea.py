"""The RiMEA scenes and their runs: each scene as the scene JSON of DESIGN.md, and each test's run
of it, its crowd walking down the exit distance field at the desired speed (``walk_to_exits``).

- :func:`corridor_scene`: RiMEA 1, a 2 m wide corridor, lines 40 m apart;
- :func:`bottleneck_scene`: a 10 m x 10 m room whose only way out is a corridor ``width`` wide
  and ``length`` long, with a measurement line across its middle (Seyfried's bottleneck);
- :func:`rimea9_scene`: RiMEA 9, a 30 m x 20 m room with four 1 m doors, two in each short
  wall (``L1``, ``L2`` west, ``R1``, ``R2`` east), walls 0.5 m deep, a line across each door;
- :func:`rimea10_scene`, :func:`rimea11_scene`, :func:`corner_scene` (RiMEA 6 and 15) and
  :func:`rimea12_scene`, each described where it is built.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from antmarch.envs import evacuation_v0
from antmarch.envs.evacuation import EVACUATED, random_positions, walk_to_exits
from antmarch.planners.errors import InputError

__all__ = [
    "bottleneck_scene",
    "corner_scene",
    "corridor_scene",
    "crowd_env",
    "flow_of",
    "rect",
    "rimea10_people",
    "rimea10_scene",
    "rimea11_people",
    "rimea11_scene",
    "rimea12_scene",
    "rimea9_people",
    "rimea9_scene",
    "run_bottleneck",
    "run_corner",
    "run_rimea1",
    "run_rimea10",
    "run_rimea11",
    "run_rimea12",
    "run_rimea7",
    "run_rimea9",
]


def rect(x0, y0, x1, y1):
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
        "exits": [{"name": "end", "polygon": rect(w - 0.5, 0, w, 2)}],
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
        "obstacles": [{"polygon": rect(10, 0, 10 + length, lo)}, {"polygon": rect(10, hi, 10 + length, 10)}],
        "start": [5, 5],
        "goal": [end - 0.25, 5],
        "exits": [{"name": "out", "polygon": rect(end - 0.5, 0, end, 10)}],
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
            obstacles.append({"polygon": rect(x0, a, x1, b)})
        for name, (s, y) in RIMEA9_DOORS.items():
            if s != side:
                continue
            exits.append({"name": name, "polygon": rect(out[0], y - 0.5, out[1], y + 0.5)})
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


def crowd_env(scene: dict, n: int, **kw: Any):
    return evacuation_v0.parallel_env(scene=scene, n_groups=n, n_followers=0, **kw)


def run_rimea1(length: float = 40.0, **dynamics: Any) -> float:
    """RiMEA 1: seconds one person takes from rest to walk ``length`` m of corridor (``dynamics``:
    overrides of the env's, e.g. ``model="speed"``)."""
    env = crowd_env(corridor_scene(length), 1, max_cycles=2000, dynamics=dynamics)
    env.reset(seed=0, options={"positions": [[0.3, 1.0]]})
    walk_to_exits(env)
    return float(env.unwrapped.crossings("end")["time"][0])


def run_bottleneck(
    width: float = 1.0, length: float = 4.0, n: int = 150, seed: int = 0, **dynamics: Any
) -> dict:
    """The bottleneck: ``n`` people placed at random in the room walk out; the flow through the
    line in the corridor while the crowd stands before it (crossings 10 %..90 %). Returns the
    flow (P/s) and specific flow (P/(m s))."""
    env = crowd_env(bottleneck_scene(width, length), n, max_cycles=6000, dynamics=dynamics)
    env.reset(seed=seed, options={"spawn_regions": [rect(0, 0, 10, 10)]})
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
    env = crowd_env(rimea9_scene(), len(people), max_cycles=max_cycles, dynamics=dynamics)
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
        "flow": flow_of(exit_times),
        "doors": {name: m[name]["forward"] for name in RIMEA9_DOORS},
        "wall": wall,
        "agent_steps": agent_steps,
        "sim_seconds": float(u.time),
    }


def flow_of(times: list[float]) -> float:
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
            obstacles.append({"polygon": rect(a, y0, b, y1)})
    # the walls between the rooms and the ends beside the corridor; obstacles may not touch,
    # so each stops 5 cm short of the next, a gap no body fits through
    for x in (6.0, 11.0, 16.0, 21.0, 26.0):
        obstacles += [
            {"polygon": rect(x - 0.1, 0, x + 0.1, 4.95)},
            {"polygon": rect(x - 0.1, 7.85, x + 0.1, 12.8)},
        ]
    for x0, x1 in ((0.0, 0.95), (31.05, 32.0)):
        obstacles += [{"polygon": rect(x0, 0, x1, 5.4)}, {"polygon": rect(x0, 7.4, x1, 12.8)}]
    return {
        "name": "RiMEA 10",
        "bounds": [0, 0, 32, 12.8],
        "obstacles": obstacles,
        "start": [3.5, 2.5],
        "goal": [0.25, 6.4],
        "exits": [
            {"name": "main", "polygon": rect(0, 5.4, 0.5, 7.4)},
            {"name": "secondary", "polygon": rect(31.5, 5.4, 32, 7.4)},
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
    env = crowd_env(rimea10_scene(), len(pos), max_cycles=max_cycles, dynamics=dynamics)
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
    obstacles = [{"polygon": rect(a, 20.0, b, 20.5)} for a, b in zip(edges[::2], edges[1::2])]
    exits, measure = [], []
    for name, x in RIMEA11_EXITS.items():
        exits.append({"name": name, "polygon": rect(x - 0.5, 20.5, x + 0.5, 21.0)})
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
    env = crowd_env(rimea11_scene(), len(pos), max_cycles=max_cycles, dynamics=dynamics)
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
        "exits": [{"name": "top", "polygon": rect(l1, w1 + l2 - 0.5, l1 + w2, w1 + l2)}],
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
    env = crowd_env(scene, c["n"], max_cycles=max_cycles, dynamics=dynamics)
    env.reset(seed=c["seed"], options={"spawn_regions": [rect(0, 0, *c["spawn"])]})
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
        "exits": [{"name": "end", "polygon": rect(44.5, 0, 45, n + 1)}],
        "measure": [
            {"name": "from", "line": [[10, 0], [10, n + 1]]},
            {"name": "to", "line": [[40, 0], [40, n + 1]]},
        ],
    }
    speeds = np.random.default_rng(7).uniform(0.6, 1.6, n)
    env = crowd_env(scene, n, max_cycles=1000, dynamics=dynamics)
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
        {"polygon": rect(10, 0, 15, 4.5)},
        {"polygon": rect(10, 5.5, 15, 10)},
        {"polygon": rect(25, 0, 25.5, 4.5)},
        {"polygon": rect(25, 5.5, 25.5, 10)},
    ]
    return {
        "bounds": [0, 0, 26.5, 10],
        "obstacles": obstacles,
        "start": [5, 5],
        "goal": [26.25, 5],
        "exits": [{"name": "out", "polygon": rect(26, 0, 26.5, 10)}],
        "measure": [
            {"name": "before 1", "polygon": rect(8, 3.5, 10, 6.5)},
            {"name": "before 2", "polygon": rect(23, 3.5, 25, 6.5)},
            {"name": "corridor end", "line": [[15, 5.5], [15, 4.5]]},
            {"name": "exit door", "line": [[25.25, 5.5], [25.25, 4.5]]},
        ],
    }


def run_rimea12(n: int = 150, **dynamics: Any) -> dict:
    """RiMEA 12: ``n`` people placed at random in room 1 walk out down the exit field. Returns
    the ``evacuated`` count, the density series (P/m², per step) before the corridor (``first``)
    and before the exit (``second``), and the flows (P/s) out of the corridor and through the
    exit door (``corridor_flow``, ``exit_flow``)."""
    env = crowd_env(rimea12_scene(), n, max_cycles=6000, dynamics=dynamics)
    env.reset(seed=0, options={"spawn_regions": [rect(0, 0, 10, 10)]})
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
