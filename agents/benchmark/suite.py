"""The benchmark's tasks: frozen, versioned, each cited by its id (``station-static-v0``).

A :class:`BenchTask` fixes everything an episode depends on: the env and its kwargs, the maps
(scenes or terrains) it trains and is evaluated on, how each episode's start is drawn, who is
exposed to the evaluated policy, the training and the evaluation seeds (disjoint), the primary
score and the metrics reported beside it. :meth:`BenchTask.episode` turns an evaluation (or
training) seed into the env kwargs, the reset options and the reset seed of one episode, as a
pure function of the task and the seed.

Starts are drawn per seed (a spawn region placed at random in the free space of the station,
a start and goal jittered on the terrain), so no open-loop policy can score.

A task's *behaviour digest* (:func:`behaviour_digest`) hashes its definition and a short seeded
rollout of random actions on its first evaluation episode. Changing what a task does (the
dynamics, the scene, the spawn, the rewards) changes the digest; ``tests/test_benchmark.py``
holds the committed digests of suite ``v0`` and fails when one changes without its version.

The primary score of every task is the *time to safety*: each agent's time to leave (evacuate
or arrive), with an agent that never leaves (dead, or still walking at the episode's end)
counted at the episode's length, averaged over the agents. Lower is better;
:mod:`antmarch.agents.benchmark.scores` normalises it to 0 for the random team and 1 for the
task's reference team (``optimal``, the leaders following the exact shortest route, unless
the task names another).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from antmarch.planners.errors import InputError

__all__ = [
    "SUITES",
    "BenchTask",
    "behaviour_digest",
    "get_task",
    "register_task",
    "suite_tasks",
    "task_ids",
]

PRIMARY = "time_to_safety_s"
REFERENCE_TEAM = "optimal"
RANDOM_TEAM = "random"


@dataclass(frozen=True)
class BenchTask:
    """One benchmark task; see the module docstring.

    name, version: the task's id is ``f"{name}-v{version}"``.
    env: the registered env name (``evacuation``, ``mountain-march`` or one registered later).
    env_kwargs: the env's keyword arguments, the map aside.
    map_kwarg: the kwarg the map goes into (``scene`` or ``terrain``); ``None`` for one map.
    train_maps, eval_maps: the maps of training and of evaluation (a held-out task's differ).
    starts: how each episode's start is drawn: ``"spawn-region"`` (a region placed at random
        in the scene's free space), ``"start-goal"`` (start and goal jittered on the terrain) or
        ``"env"`` (the env's own seeded draw).
    exposed: the agent pattern the evaluated policy drives; the rest follow the scripted
        defaults (leaders plan with ACO, followers keep their spacing).
    train_seeds, eval_seeds: disjoint reset seeds.
    max_cycles: the episode's length in steps (the episode budget).
    spawn_area_m2: the spawn region's area per person (``starts="spawn-region"``).
    spawn_far: the least distance from the spawn region to every exit, a share of the scene's
        diagonal.
    closures: exits closed at each reset, drawn from the seed (RiMEA 9's kind of test).
    level: easy, medium or hard.
    quick: part of ``--quick``.
    reference: the team whose mean time to safety scores 1 (``optimal``: the leaders follow the
        exact shortest route; an env without planners names a heuristic).
    """

    name: str
    version: int
    env: str
    summary: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    map_kwarg: str | None = None
    train_maps: tuple = ()
    eval_maps: tuple = ()
    starts: str = "env"
    exposed: str = "leader_*"
    train_seeds: tuple[int, ...] = tuple(range(0, 100))
    eval_seeds: tuple[int, ...] = tuple(range(10_000, 10_020))
    max_cycles: int = 3000
    spawn_area_m2: float = 4.0
    spawn_far: float = 0.25
    closures: int = 0
    level: str = "easy"
    quick: bool = False
    reference: str = REFERENCE_TEAM
    metrics: tuple[str, ...] = ("success_pct", "casualties", "mean_time_s", "collisions")

    def __post_init__(self) -> None:
        if set(self.train_seeds) & set(self.eval_seeds):
            raise InputError(f"{self.id}: training and evaluation seeds overlap")
        if self.starts not in ("env", "spawn-region", "start-goal"):
            raise InputError(f"{self.id}: starts: unknown {self.starts!r}")
        if self.map_kwarg is not None and not (self.train_maps and self.eval_maps):
            raise InputError(f"{self.id}: a task with maps needs training and evaluation maps")

    @property
    def id(self) -> str:
        return f"{self.name}-v{self.version}"

    @property
    def held_out(self) -> bool:
        """Whether the evaluation maps are maps the task never trains on."""
        return bool(self.eval_maps) and not set(map(_key, self.eval_maps)) & set(map(_key, self.train_maps))

    def episode(self, seed: int, *, train: bool = False) -> tuple[dict, dict | None]:
        """(env kwargs, reset options) of the episode reset with ``seed``.

        An evaluation seed takes evaluation map ``k % len(eval_maps)``, ``k`` its index among
        the evaluation seeds; a training seed, training map ``seed % len(train_maps)``.
        """
        seeds = self.train_seeds if train else self.eval_seeds
        if seed not in seeds:
            kind = "training" if train else "evaluation"
            raise InputError(f"seed: {seed} is not one of {self.id}'s {kind} seeds")
        kwargs = dict(self.env_kwargs)
        kwargs["max_cycles"] = self.max_cycles
        if self.map_kwarg is not None:
            maps = self.train_maps if train else self.eval_maps
            k = seed % len(maps) if train else seeds.index(seed) % len(maps)
            kwargs.update(resolve_map(self.env, self.map_kwarg, maps[k]))
        rng = np.random.default_rng([_stable(self.id), int(seed)])
        options: dict | None = None
        if self.starts == "spawn-region":
            options = {"spawn_regions": [_spawn_region(kwargs, rng, self.spawn_area_m2, self.spawn_far)]}
        elif self.starts == "start-goal":
            kwargs.update(_start_goal(kwargs, rng))
        if self.closures:
            from antmarch.envs.scene import load_scene

            names = [e.name for e in load_scene(kwargs["scene"]).exits]
            shut = rng.choice(len(names), size=self.closures, replace=False)
            options = {**(options or {}), "closed_exits": sorted(names[i] for i in shut)}
        return kwargs, options

    def describe(self) -> dict[str, Any]:
        """The task as JSON-able data (what ``antmarch benchmark list --json`` prints); ``spawn_far``
        only where a task sets it (it came after the first tasks' digests)."""
        extra = {"spawn_far": self.spawn_far} if self.spawn_far != BenchTask.spawn_far else {}
        return extra | {
            "id": self.id,
            "env": self.env,
            "level": self.level,
            "summary": self.summary,
            "env_kwargs": _plain(dict(self.env_kwargs)),
            "max_cycles": self.max_cycles,
            "map_kwarg": self.map_kwarg,
            "train_maps": [_key(m) for m in self.train_maps],
            "eval_maps": [_key(m) for m in self.eval_maps],
            "held_out": self.held_out,
            "starts": self.starts,
            "spawn_area_m2": self.spawn_area_m2,
            "closures": self.closures,
            "exposed": self.exposed,
            "train_seeds": [min(self.train_seeds), max(self.train_seeds), len(self.train_seeds)],
            "eval_seeds": list(self.eval_seeds),
            "primary": PRIMARY,
            "metrics": list(self.metrics),
            "quick": self.quick,
            "reference": self.reference,
        }


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    return x


def _stable(text: str) -> int:
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")


def _key(m: Any) -> str:
    """A map's name: a string as it is, a generated map by its generator and seed."""
    return m if isinstance(m, str) else json.dumps(m, sort_keys=True)


# ---- maps -------------------------------------------------------------------------------------

# Map generators by prefix: "generated-station:SEED" -> a scene dict.
MAP_GENERATORS: dict[str, Callable[[int], Any]] = {}


def resolve_map(env: str, kwarg: str, m: Any) -> dict[str, Any]:
    """The env kwargs of map ``m``: a generated map is built here; any other name goes through
    the env's own option for ``kwarg`` (``--scene station-spreading``, ``--terrain paper-snipers``)."""
    if isinstance(m, str):
        prefix, _, rest = m.partition(":")
        if prefix in MAP_GENERATORS:
            return {kwarg: MAP_GENERATORS[prefix](rest)}
        from antmarch.envs.registry import get as get_spec

        spec = get_spec(env)
        if spec.kwargs_from_options is not None:
            return dict(spec.kwargs_from_options({kwarg: m}))
    return {kwarg: m}


def generated_station(seed: int | str) -> dict:
    """A station-like floor 120 m x 80 m: pillars and kiosks (convex polygons at least 4 m
    apart) placed from ``seed``, two exits on the east wall, a fire in front of one of them (so
    the way out is the other), people starting on the west side. A pure function of ``seed``."""
    from shapely.geometry import Point, Polygon, box

    rng = np.random.default_rng([_stable("generated-station"), int(seed)])
    w, h = 120.0, 80.0
    exits_y = (20.0, 60.0)
    blocked_exit = int(rng.integers(2))
    exits = [
        {"name": f"E{k + 1}", "polygon": [[w - 3, y - 3], [w, y - 3], [w, y + 3], [w - 3, y + 3]]}
        for k, y in enumerate(exits_y)
    ]
    fy = exits_y[blocked_exit]
    fire = {"name": "fire", "center": [w - 12.0, fy], "radius": 5.0, "spread_rate": 0.0}
    keep_clear = [box(0, 0, 30, h), Point(w - 12.0, fy).buffer(12.0)]
    keep_clear += [box(w - 20, y - 8, w, y + 8) for y in exits_y]
    shapes: list = []
    for _ in range(600):
        if len(shapes) >= 10:
            break
        cx, cy = rng.uniform(36, w - 24), rng.uniform(8, h - 8)
        r = rng.uniform(3.0, 8.0)
        k = int(rng.integers(4, 8))
        ang = np.sort(rng.uniform(0, 2 * math.pi, k))
        pts = np.column_stack([cx + r * np.cos(ang), cy + r * rng.uniform(0.6, 1.0) * np.sin(ang)])
        poly = Polygon(pts).convex_hull
        if poly.area < 4.0 or any(poly.intersects(c) for c in keep_clear):
            continue
        if any(poly.distance(s) < 4.0 for s in shapes):
            continue
        shapes.append(poly)
    obstacles = []
    for i, s in enumerate(shapes):
        ring = np.asarray(s.exterior.coords)[:-1]
        obstacles.append({"name": f"P{i + 1}", "polygon": [[round(x, 3), round(y, 3)] for x, y in ring]})
    return {
        "name": f"generated-station:{int(seed)}",
        "bounds": [0, 0, w, h],
        "start": [10.0, h / 2],
        "goal": [w - 1.5, exits_y[1 - blocked_exit]],
        "obstacles": obstacles,
        "exits": exits,
        "fires": [fire],
        "spawn": [{"name": "west", "polygon": [[4, 10], [26, 10], [26, h - 10], [4, h - 10]]}],
    }


def hall_scene(door: float = 2.0) -> dict:
    """A hall 30 m x 20 m (x in [1, 31]) with four doors ``door`` m wide, two in the west wall and
    two in the east at y = 5 and 15, exits just beyond them: RiMEA 9's room with doors wide
    enough for a planning leader's clearance."""
    obstacles, exits = [], []
    for side, (x0, x1, out) in enumerate(((0.5, 1.0, (0.0, 0.5)), (31.0, 31.5, (31.5, 32.0)))):
        edges = [0.0, 5 - door / 2, 5 + door / 2, 15 - door / 2, 15 + door / 2, 20.0]
        for a, b in zip(edges[::2], edges[1::2]):
            obstacles.append({"polygon": [[x0, a], [x1, a], [x1, b], [x0, b]]})
        for k, y in enumerate((5.0, 15.0)):
            box_ = [
                [out[0], y - door / 2],
                [out[1], y - door / 2],
                [out[1], y + door / 2],
                [out[0], y + door / 2],
            ]
            exits.append({"name": f"{'WE'[side]}{k + 1}", "polygon": box_})
    return {
        "name": "hall with four doors",
        "bounds": [0, 0, 32, 20],
        "obstacles": obstacles,
        "start": [16, 10],
        "goal": [0.25, 5],
        "exits": exits,
    }


MAP_GENERATORS["generated-station"] = generated_station
MAP_GENERATORS["hall"] = lambda door: hall_scene(float(door))


def _bottleneck(width: str) -> dict:
    from antmarch.agents.benchmark.crowd import bottleneck_scene

    return bottleneck_scene(float(width))


MAP_GENERATORS["bottleneck"] = _bottleneck


def _spawn_region(kwargs: dict, rng: np.random.Generator, area: float, far: float) -> list[list[float]]:
    """A square spawn region placed at random where the scene's people may start, ``area`` m²
    per person, at least ``far`` times the scene's diagonal from every exit, so every episode
    starts somewhere else."""
    from shapely.geometry import Point, box

    from antmarch.envs.evacuation.spawn import free_space
    from antmarch.envs.scene import load_scene

    scene = load_scene(kwargs["scene"])
    n = int(kwargs.get("n_groups", 1)) * (1 + int(kwargs.get("n_followers", 9)))
    side = max(4.0, math.sqrt(area * n))
    free = free_space(scene, 0.5, 6.0)
    x0, y0, x1, y1 = scene.bounds
    far = far * math.hypot(x1 - x0, y1 - y0)
    exits = [Point(np.mean(e.polygon, axis=0)) for e in scene.exits]
    for _ in range(2000):
        cx = rng.uniform(x0 + side / 2, x1 - side / 2)
        cy = rng.uniform(y0 + side / 2, y1 - side / 2)
        region = box(cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2)
        if free.contains(region) and all(e.distance(region) >= far for e in exits):
            return [[float(x), float(y)] for x, y in np.asarray(region.exterior.coords)[:-1]]
    raise InputError(f"scene {scene.name!r}: no free square of {side:.3g} m far enough from the exits")


def _start_goal(kwargs: dict, rng: np.random.Generator) -> dict[str, tuple[float, float]]:
    """Start and goal moved by up to a tenth of the terrain's side from the terrain's own, each
    onto a node no steeper than the walking limit, so every episode's route differs."""
    from antmarch.envs.terrains import load_terrain_spec

    spec = load_terrain_spec(kwargs["terrain"])
    t = spec.terrain
    h = np.asarray(t.heights, dtype=np.float64)
    gy, gx = np.gradient(h, t.cell_size)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    ny, nx = h.shape
    out = {}
    for key, base in (("start", spec.start), ("goal", spec.goal)):
        bx = (base[0] - t.origin[0]) / t.cell_size
        by = (base[1] - t.origin[1]) / t.cell_size
        reach = max(1.0, 0.1 * min(nx, ny))
        for _ in range(500):
            ix = int(np.clip(round(bx + rng.uniform(-reach, reach)), 1, nx - 2))
            iy = int(np.clip(round(by + rng.uniform(-reach, reach)), 1, ny - 2))
            if slope[iy, ix] < 20.0:
                break
        out[key] = (float(t.origin[0] + ix * t.cell_size), float(t.origin[1] + iy * t.cell_size))
    return out


# ---- the registry -----------------------------------------------------------------------------

SUITES: dict[str, dict[str, BenchTask]] = {}


def register_task(task: BenchTask, suite: str = "v0") -> BenchTask:
    """Add ``task`` to ``suite``; an id registered twice is an error."""
    tasks = SUITES.setdefault(suite, {})
    if task.id in tasks:
        raise InputError(f"task {task.id!r} is already in suite {suite!r}")
    tasks[task.id] = task
    return task


def suite_tasks(suite: str = "v0") -> list[BenchTask]:
    """The tasks of ``suite``, in the order they were registered (easy to hard)."""
    if suite not in SUITES:
        raise InputError(f"--suite: unknown suite {suite!r}; choose from {', '.join(SUITES)}")
    return list(SUITES[suite].values())


def task_ids(suite: str = "v0") -> list[str]:
    return [t.id for t in suite_tasks(suite)]


def get_task(task_id: str, suite: str = "v0") -> BenchTask:
    """The task ``task_id`` of ``suite``; an unknown id is an error listing the known ones."""
    tasks = SUITES.get(suite, {})
    if task_id not in tasks:
        raise InputError(f"--tasks: unknown task {task_id!r}; choose from {', '.join(tasks)}")
    return tasks[task_id]


def behaviour_digest(task: BenchTask, steps: int = 40) -> str:
    """A hash of the task's definition and of ``steps`` steps of seeded random actions on its
    first evaluation episode (observations, rewards and flags), 16 hex digits."""
    from antmarch.agents.evaluation.compare import make_env

    h = hashlib.sha256(json.dumps(task.describe(), sort_keys=True).encode())
    seed = task.eval_seeds[0]
    kwargs, options = task.episode(seed)
    env = make_env(task.env, kwargs)
    try:
        obs, _ = env.reset(seed=seed, options=options)
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            for a in sorted(obs):
                h.update(np.ascontiguousarray(obs[a]).tobytes())
            if not env.agents:
                break
            actions = {}
            for a in env.agents:
                space = env.action_space(a)
                if hasattr(space, "n"):
                    actions[a] = int(rng.integers(space.n))
                else:
                    actions[a] = rng.uniform(space.low, space.high).astype(space.dtype)
            obs, rew, term, trunc, _ = env.step(actions)
            for a in sorted(rew):
                h.update(repr((a, float(rew[a]), bool(term[a]), bool(trunc[a]))).encode())
    finally:
        env.close()
    return h.hexdigest()[:16]


# ---- suite v0 ---------------------------------------------------------------------------------

_STATION_METRICS = ("evacuated_pct", "casualties", "mean_time_s", "collisions", "replans")
_MARCH_METRICS = ("arrived_pct", "casualties", "mean_time_s", "exposure", "cliff_agent_steps")

register_task(
    BenchTask(
        "station-static",
        0,
        "evacuation",
        "the station, fire at M: 10 people leave through N",
        env_kwargs={"scene": "station", "n_groups": 1, "n_followers": 9},
        starts="spawn-region",
        level="easy",
        quick=True,
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "station-spreading",
        0,
        "evacuation",
        "a second fire spreads across the shortest corridor: leaders must replan",
        env_kwargs={"n_groups": 1, "n_followers": 9},
        map_kwarg="scene",
        train_maps=("station-spreading",),
        eval_maps=("station-spreading",),
        starts="spawn-region",
        level="medium",
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "station-crowd100",
        0,
        "evacuation",
        "100 people in four groups through one gangway, every agent exposed",
        env_kwargs={"scene": "station", "n_groups": 4, "n_followers": 24},
        exposed="*",
        starts="spawn-region",
        level="medium",
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "station-crowd1000",
        0,
        "evacuation",
        "1000 people in ten groups, starting anywhere in the station; 150 s: who gets out, how soon",
        env_kwargs={"scene": "station", "n_groups": 10, "n_followers": 99},
        starts="spawn-region",
        spawn_area_m2=1.0,
        spawn_far=0.08,
        max_cycles=1500,
        level="hard",
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "bottleneck-egress",
        0,
        "evacuation",
        "20 people leave a 10 m room through a corridor 1.6 m wide and 4 m long, every agent exposed",
        env_kwargs={"n_groups": 2, "n_followers": 9},
        map_kwarg="scene",
        train_maps=("bottleneck:1.6",),
        eval_maps=("bottleneck:1.6",),
        exposed="*",
        starts="spawn-region",
        spawn_area_m2=1.5,
        max_cycles=1200,
        level="medium",
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "exit-closure",
        0,
        "evacuation",
        "a hall of four doors (RiMEA 9's kind), two closed at each reset from the seed, every agent exposed",
        env_kwargs={"n_groups": 4, "n_followers": 9},
        map_kwarg="scene",
        train_maps=("hall:2.0",),
        eval_maps=("hall:2.0",),
        exposed="*",
        starts="spawn-region",
        spawn_area_m2=2.0,
        closures=2,
        max_cycles=1200,
        level="medium",
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "station-generated",
        0,
        "evacuation",
        "generated stations: trained on 50 layouts, evaluated on 20 others",
        env_kwargs={"n_groups": 2, "n_followers": 9},
        map_kwarg="scene",
        train_maps=tuple(f"generated-station:{i}" for i in range(50)),
        eval_maps=tuple(f"generated-station:{1000 + i}" for i in range(20)),
        starts="spawn-region",
        max_cycles=2000,
        level="hard",
        metrics=_STATION_METRICS,
    )
)
register_task(
    BenchTask(
        "march-paper-snipers",
        0,
        "mountain-march",
        "the paper terrain with two snipers on the straight line; start and goal jittered",
        env_kwargs={"n_groups": 1, "n_followers": 9},
        map_kwarg="terrain",
        train_maps=("paper-snipers",),
        eval_maps=("paper-snipers",),
        starts="start-goal",
        level="medium",
        quick=True,
        metrics=_MARCH_METRICS,
    )
)
register_task(
    BenchTask(
        "march-generated-small",
        0,
        "mountain-march",
        "generated terrains 6.4 km across: trained on 50 seeds, evaluated on 20 others",
        env_kwargs={"n_groups": 1, "n_followers": 9},
        map_kwarg="terrain",
        train_maps=tuple(f"generated:{i}:65:100" for i in range(50)),
        eval_maps=tuple(f"generated:{1000 + i}:65:100" for i in range(20)),
        starts="start-goal",
        level="medium",
        metrics=_MARCH_METRICS,
    )
)
register_task(
    BenchTask(
        "march-generated-large",
        0,
        "mountain-march",
        "generated terrains 21 km across, two groups: trained on 50 seeds, evaluated on 20 others",
        env_kwargs={"n_groups": 2, "n_followers": 9},
        map_kwarg="terrain",
        train_maps=tuple(f"generated:{i}:211:100" for i in range(50)),
        eval_maps=tuple(f"generated:{1000 + i}:211:100" for i in range(20)),
        starts="start-goal",
        level="hard",
        metrics=_MARCH_METRICS,
    )
)
