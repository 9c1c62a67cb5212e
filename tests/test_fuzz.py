"""Property-based fuzzing of what users hand in: scene JSON, terrain specs, env kwargs, planner parameters,
reset options, measurement windows and actions.

Each generated case must end in a working object or in a ``ValueError`` whose message starts
with the field it is about; any other exception, a case that runs past ``CASE_S`` seconds, or
an accepted input that builds a wrong world (an obstacle outside the bounds, an exit inside a
wall, a path through an obstacle, a length that is not the path's) fails. Under CI
(``CI=true``, see conftest.py) hypothesis is derandomised; the example counts below add up to
over 1000 cases, and the whole file runs in well under a minute.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import re
import signal

import numpy as np
import pytest
import shapely
from _scenes2d import enters_obstacle
from _state_digest import state_digest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon, box

from antmarch.envs import InputError, evacuation_v0, mountain_march_v0
from antmarch.envs.evacuation import options as evac_options_module
from antmarch.envs.evacuation.params import EvacuationConfig
from antmarch.envs.mountain_march.params import MarchConfig
from antmarch.envs.scene import Scene, load_scene, parse_scene
from antmarch.envs.terrains import TerrainSpec, load_terrain_spec
from antmarch.planners import aco2d
from antmarch.planners.aco2d import BasicACOParams, ImprovedACOParams
from antmarch.planners.aco3d import ACO3D, ACO3DParams
from antmarch.planners.geometry import path_length
from antmarch.planners.plan2d import prepare_2d
from antmarch.planners.plane_lattice import book_lattice
from antmarch.planners.validation import is_number

CASE_S = 30  # s, the longest one generated case may take (most take milliseconds; CI machines are shared)
# "obstacles[2].polygon: ...", "sensors.field_cell: ...", "n_ants * n_iterations: ...", "terrain spec: ..."
# (after the file, when one was read: "/tmp/x.npy: cell_size: ...")
FIELD = re.compile(r"^(\S+\.(npy|csv|png|tiff?|json): )?[A-Za-z_][\w\[\]\.,* ]{0,60}?: ")
FUZZ = dict(
    deadline=None,  # the per-case alarm below bounds the time, not hypothesis' deadline
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)


class CaseTimeout(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: float = CASE_S):
    def _raise(signum, frame):
        raise CaseTimeout(f"case ran past {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def outcome(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, or None when it raised a ValueError that names a field."""
    with time_limit():
        try:
            out = fn(*args, **kwargs)
        except ValueError as exc:
            assert FIELD.match(str(exc)), f"a ValueError that names no field: {exc}"
            event(f"refused: {str(exc).split(':')[0]}")
            return None
    event(f"accepted: {getattr(fn, '__name__', 'call')}")
    return out


# Values users get wrong: wrong types, the edges of float64, huge integers, nesting.
ODD = st.one_of(
    st.sampled_from(
        [0, -1, 1e-300, 1e-12, 1e300, -1e308, 1e308, 10**400, float("nan"), float("inf"), True, False, None]
    ),
    st.sampled_from(["", "0", "200", "x", [], {}, [[]], [[[1.0]]], [1.0], [1, 2, 3], [True, 1], ["0", "0"]]),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
)
SIZES = st.sampled_from([1e-6, 1e-3, 0.3, 1.0, 7.0, 100.0, 1e4, 1e9, 1e300])


# ----------------------------------------------------------------- scene JSON
STATION = load_scene("station").to_dict()


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


PATHS = [p for p in _paths(STATION) if p]


def _set(obj, path, value):
    for key in path[:-1]:
        obj = obj[key]
    obj[path[-1]] = value


def _get(obj, path):
    for key in path:
        obj = obj[key]
    return obj


def _map_numbers(obj, f):
    if isinstance(obj, dict):
        return {k: (v if k in ("name", "label", "units") else _map_numbers(v, f)) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_map_numbers(v, f) for v in obj]
    if isinstance(obj, (int, float)) and not isinstance(obj, bool):
        return _number_op(f, obj)
    return obj


def _number_op(f, value):
    """``f(value)``, or ``value`` itself when it is an integer too large for float arithmetic (a
    10**400 put there by an earlier edit stays, for the parser to refuse)."""
    try:
        return f(value)
    except OverflowError:
        return value


@st.composite
def scene_data(draw):
    data = copy.deepcopy(STATION)
    if draw(st.booleans()):
        data.pop("links")
    for _ in range(draw(st.integers(1, 3))):
        op = draw(
            st.sampled_from(["replace", "replace", "nudge", "delete", "unknown", "scale", "shift", "move"])
        )
        path = draw(st.sampled_from([p for p in PATHS if _exists(data, p)] or [("name",)]))
        if op == "replace":
            # a copy: ODD hands out the same list objects each time, which a later op would mutate
            _set(data, path, copy.deepcopy(draw(ODD)))
        elif op == "nudge" and isinstance(_get(data, path), (int, float)):
            dv = draw(st.floats(-60, 60))
            _set(data, path, _number_op(lambda v, dv=dv: v + dv, _get(data, path)))
        elif op == "delete" and isinstance(_get(data, path[:-1]), dict):
            _get(data, path[:-1]).pop(path[-1], None)
        elif op == "unknown":
            data[draw(st.sampled_from(["colour", "obstacle", "Bounds"]))] = 1
        elif op == "scale":
            k = draw(SIZES)
            data = _map_numbers(data, lambda v, k=k: v * k)
        elif op == "shift":
            d = draw(st.sampled_from([1e3, -1e6, 1e9, 1e10, 1e12, -1e15, 1e200]))
            data = _map_numbers(data, lambda v, d=d: v + d)
        elif op == "move":
            key = draw(st.sampled_from(["start", "goal", "exits", "fires"]))
            xy = [draw(st.floats(-20, 220)), draw(st.floats(-20, 220))]
            if key in ("start", "goal"):
                data[key] = xy
            elif key == "exits" and data.get("exits"):
                x, y = xy
                data["exits"][0] = {"name": "X", "polygon": [[x, y], [x + 6, y], [x + 6, y + 4]]}
            elif key == "fires":
                data["fires"] = [{"center": xy, "radius": draw(st.floats(0.5, 40))}]
    return data


def _exists(data, path):
    try:
        _get(data, path)
        return True
    except (KeyError, IndexError, TypeError):
        return False


def check_scene(scene: Scene) -> None:
    """An accepted scene is a sound world."""
    xmin, ymin, xmax, ymax = scene.bounds
    assert all(math.isfinite(v) for v in scene.bounds) and xmax > xmin and ymax > ymin
    area = box(*scene.bounds)
    shapes = [Polygon(o.polygon) for o in scene.obstacles]
    tol = 1e-9 * max(xmax - xmin, ymax - ymin)
    for arr in [*(o.polygon for o in scene.obstacles), *(e.polygon for e in scene.exits), scene.start]:
        assert arr.dtype == np.float64 and np.isfinite(arr).all()
    for s in shapes:
        assert s.is_valid and area.buffer(tol).covers(s)
    for i, a in enumerate(shapes):
        for b in shapes[i + 1 :]:
            assert not a.intersects(b)
    for p in (scene.start, scene.goal):
        assert area.buffer(tol).covers(Point(p)) and not any(s.contains(Point(p)) for s in shapes)
    for e in scene.exits:
        exit_shape = Polygon(e.polygon)
        assert area.buffer(tol).covers(exit_shape)
        free = exit_shape.difference(shapely.union_all(shapes)) if shapes else exit_shape
        assert free.area > 0
    for f in scene.fires:
        assert area.buffer(tol).covers(Polygon(f.polygon))
    assert parse_scene(scene.to_dict()).to_dict() == scene.to_dict()


@settings(max_examples=200, **FUZZ)
@given(scene_data())
def test_fuzz_scene_json(data):
    scene = outcome(parse_scene, data)
    if scene is not None:
        check_scene(scene)


# ----------------------------------------------------------------- terrain specs
GOOD_MAPS = st.one_of(
    st.sampled_from(["paper", "generated:0:9", "generated:3:17:50", "generated:5:33"]),
    st.lists(st.lists(st.floats(-100, 3000), min_size=3, max_size=3), min_size=2, max_size=5),
)
BAD_MAPS = st.one_of(
    st.sampled_from(["generated:1:2", "generated:x", "generated:1:5000", "nope", ""]),
    st.lists(st.lists(ODD, min_size=1, max_size=3), min_size=1, max_size=3),
    ODD,
)


POINT = st.lists(st.floats(-1e3, 3e4), min_size=2, max_size=2)


@st.composite
def terrain_spec(draw):
    """A spec of sound values, then (half the time) one of its keys made odd."""
    spec = {"heightmap": draw(GOOD_MAPS if draw(st.integers(0, 4)) else BAD_MAPS)}
    for key, good in (
        ("cell_size", st.sampled_from([0.5, 10.0, 100.0, 1000.0, 1e300])),
        ("origin", st.lists(st.sampled_from([0.0, -500.0, 1e4, 1e9, 1e15]), min_size=2, max_size=2)),
        ("height_scale", st.sampled_from([0.1, 1.0, 3.0])),
        ("height_offset", st.floats(-1e4, 1e4)),
        ("start", POINT),
        ("goal", POINT),
        ("name", st.just("t")),
    ):
        if draw(st.integers(0, 3)) == 0:
            spec[key] = draw(good)
    if draw(st.integers(0, 3)) == 0:
        threat = {
            "position": draw(st.lists(st.floats(0, 2e4), min_size=2, max_size=2)),
            "range": draw(st.floats(10, 5e3)),
            "hinder_strength": draw(st.floats(0, 5)),
        }
        spec["threats"] = [threat]
    if isinstance(spec["heightmap"], list) and "cell_size" not in spec:
        spec["cell_size"] = 10.0  # an inline map needs one
    if draw(st.booleans()):
        key = draw(
            st.sampled_from(["cell_size", "origin", "height_scale", "start", "name", "threats", "extra"])
        )
        spec[key] = draw(ODD)
    return spec


def check_terrain(spec: TerrainSpec) -> None:
    t = spec.terrain
    assert np.isfinite(t.heights).all() and t.cell_size > 0 and math.isfinite(t.cell_size)
    assert all(math.isfinite(v) for v in t.extent)
    for p in (spec.start, spec.goal):
        if p is not None:
            assert bool(t.contains(*p))
    for threat in spec.threats:
        assert bool(t.contains(*threat.position)) and math.isfinite(threat.range)


@settings(max_examples=120, **FUZZ)
@given(terrain_spec())
def test_fuzz_terrain_spec(spec):
    out = outcome(load_terrain_spec, spec)
    if out is not None:
        check_terrain(out)


@pytest.fixture(scope="module")
def heightmap_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "h.npy"
    np.save(path, np.random.default_rng(0).random((6, 7)) * 40.0)
    return path


@settings(max_examples=30, **FUZZ)
@given(cell=st.one_of(st.none(), SIZES, ODD), origin=st.one_of(st.none(), st.tuples(SIZES, SIZES), ODD))
def test_fuzz_terrain_file_kwargs(heightmap_file, cell, origin):
    out = outcome(load_terrain_spec, heightmap_file, cell_size=cell, origin=origin)
    if out is not None:
        check_terrain(out)
        assert out.terrain.cell_size == float(cell)


# ----------------------------------------------------------------- env kwargs
VALUES = st.one_of(
    st.sampled_from([0, -1, 1e-12, 1e-9, 1e-3, 0.05, 0.3, 0.5, 1, 2, 3, 10, 60, 1e3, 1e9, 1e300]),
    st.sampled_from([float("nan"), float("inf"), True, "1", None, (1.0, 2.0), (2.0, 1.0), 10**400]),
)
EVAC_FIELDS = {
    "dynamics": ["dt", "substeps", "radius", "max_speed", "desired_speed", "interaction_range"],
    "fire": ["update_interval", "spread_jitter", "field_refresh", "near_range", "field_cost"],
    "sensors": ["n_neighbours", "n_rays", "ray_range", "field_cell"],
    "spawn": ["follower_spacing", "lane_spacing", "group_gap", "wall_margin", "region_side", "grow_step"],
}
MARCH_FIELDS = {
    "dynamics": ["dt", "min_separation", "goal_radius", "walk_cell", "cliff_limit_deg", "fitness"],
    "sensors": ["patch_size", "patch_spacing", "follow_range"],
    "spawn": ["follower_spacing", "group_gap", "lane_spacing", "lane_width"],
    "threat": ["damage_per_hinder", "target_height"],
}
TOP = ["n_groups", "n_followers", "max_cycles", "render_size"]
EVAC_PARAMS = dict(EvacuationConfig.param_sets)
MARCH_PARAMS = dict(MarchConfig.param_sets)


@st.composite
def env_kwargs(draw, fields, extra, base, params_of):
    kwargs = dict(base)
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from([*fields, "top"]))
        value = draw(VALUES)
        if where != "top" and draw(st.integers(0, 2)):
            key = draw(st.sampled_from(fields[where]))
            default = getattr(params_of[where](), key)
            factor = draw(st.sampled_from([0.5, 0.9, 1.0, 1.5, 2.0, 10.0]))
            if isinstance(default, bool) or default is None:
                continue
            if isinstance(default, int):
                kwargs.setdefault(where, {})[key] = max(0, int(round(default * factor)))
            elif isinstance(default, tuple):
                kwargs.setdefault(where, {})[key] = tuple(v * factor for v in default)
            else:
                kwargs.setdefault(where, {})[key] = default * factor
            continue
        if where == "top":
            key = draw(st.sampled_from(TOP + extra))
            kwargs[key] = (
                int(value)
                if isinstance(value, float)
                and value.is_integer()
                and key != "fire_spread_rate"
                and abs(value) < 50
                else value
            )
        else:
            kwargs.setdefault(where, {})[draw(st.sampled_from(fields[where]))] = value
    return kwargs


def run_env(make, kwargs):
    env = outcome(make, **kwargs)
    if env is None:
        return
    # the spawner may be built at the first reset: its refusal is a ValueError naming a field too
    if outcome(env.reset, seed=0) is None:
        return
    with time_limit():
        for _ in range(3):
            if not env.agents:
                break
            obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
            for a, o in obs.items():
                space = env.observation_space(a)
                assert np.isfinite(o).all() and space.contains(o), (a, o)


@settings(max_examples=40, **FUZZ)
@given(env_kwargs(EVAC_FIELDS, ["fire_spread_rate"], {"n_followers": 2}, EVAC_PARAMS))
def test_fuzz_evacuation_kwargs(kwargs):
    run_env(evacuation_v0.parallel_env, kwargs)


@settings(max_examples=30, **FUZZ)
@given(env_kwargs(MARCH_FIELDS, [], {"n_followers": 2, "terrain": "generated:7:81"}, MARCH_PARAMS))
def test_fuzz_march_kwargs(kwargs):
    run_env(mountain_march_v0.parallel_env, kwargs)


# ----------------------------------------------------------------- planner parameters
STATION_SCENE = load_scene("station")
PROBLEM = prepare_2d(STATION_SCENE.polygons, STATION_SCENE.bounds, STATION_SCENE.start, STATION_SCENE.goal)
WANTED = ["n_ants", "n_iterations", "zeta", "q0", "beta", "guide_floor", "n_corridors", "corridor_pool",
          "rho_local", "tau0", "rho_global", "eta_power", "alpha", "w_distance", "w_safety", "w_goal",
          "local_decay", "tau_min"]  # fmt: skip
COLONIES = {"aco_basic": BasicACOParams, "aco_improved": ImprovedACOParams}
if hasattr(aco2d, "PlusACOParams"):
    COLONIES["aco_plus"] = aco2d.PlusACOParams
PARAM_FIELDS = {
    cls: [f.name for f in dataclasses.fields(cls) if f.name in WANTED]
    for cls in [*COLONIES.values(), ACO3DParams]
}
PARAM_VALUES = st.one_of(VALUES, st.integers(1, 30), st.floats(0, 1), st.sampled_from([400.0, 1e6, 10**12]))


@st.composite
def planner_params(draw):
    cls = draw(st.sampled_from(list(PARAM_FIELDS)))
    kwargs = {"n_iterations": 5, "n_ants": 4}
    for _ in range(draw(st.integers(1, 3))):
        kwargs[draw(st.sampled_from(PARAM_FIELDS[cls]))] = draw(PARAM_VALUES)
    return cls, kwargs


@settings(max_examples=100, **FUZZ)
@given(planner_params())
def test_fuzz_planner_params(case):
    cls, kwargs = case
    params = outcome(cls, **kwargs)
    if params is None:
        return
    if params.n_iterations * params.n_ants > 100 or getattr(params, "zeta", 3.0) < 1.0:
        return  # valid, but a long run: the budget tests cover the sizes
    if getattr(params, "n_corridors", 8) > 8 or getattr(params, "corridor_pool", 40) > 40:
        return  # valid; more corridors are a longer search, not another outcome
    if cls is ACO3DParams:
        result = outcome(ACO3D(_lattice(), params).plan, np.random.default_rng(0), with_optimum=True)
        if result is not None:
            assert (result.states >= 0).all() and np.isfinite(result.cost)
            assert result.cost >= result.optimal.cost * (1 - 1e-12)
        return
    method = next(m for m, c in COLONIES.items() if c is cls)
    result = outcome(PROBLEM.solve, method, seed=0, params=params, with_optimum=False)
    if result is not None:
        assert not enters_obstacle(result.path, STATION_SCENE.polygons)
        assert result.length == pytest.approx(path_length(result.path), rel=1e-12)


_LATTICE = []


def _lattice():
    if not _LATTICE:
        _LATTICE.append(book_lattice(load_terrain_spec("paper").terrain))
    return _LATTICE[0]


OPTIMUM = PROBLEM.solve("optimal").length
for _method, _cls in COLONIES.items():  # kernels loaded and corridors built before any case is timed
    PROBLEM.solve(_method, seed=0, with_optimum=False, params=_cls(n_iterations=2, n_ants=2))


@settings(max_examples=50, **FUZZ)
@given(
    scale=st.sampled_from([1e-3, 1.0, 1e3, 1e6]),
    offset=st.sampled_from([0.0, 1e3, -1e6, 1e9, 1e10, 1e12, 1e200]),
    grow=st.sampled_from([1.0, 1e3, 1e7, 1e10]),
    method=st.sampled_from(["dijkstra", "optimal"]),
    seed=st.one_of(st.none(), st.integers(0, 5), st.sampled_from(["x", 1.5, True, np.int64(2)])),
)
def test_fuzz_plan_2d_coordinates(scale, offset, grow, method, seed):
    s = STATION_SCENE
    polys = [p * scale + offset for p in s.polygons]
    lo, hi = np.array(s.bounds[:2]), np.array(s.bounds[2:])
    centre = 0.5 * (lo + hi)
    bounds = [
        *((centre - (centre - lo) * grow) * scale + offset),
        *((centre + (hi - centre) * grow) * scale + offset),
    ]
    problem = outcome(prepare_2d, polys, bounds, s.start * scale + offset, s.goal * scale + offset)
    if problem is None:
        return
    result = outcome(problem.solve, method, seed=seed, with_optimum=False)
    if result is None:
        return
    assert not enters_obstacle(result.path, polys, tol=1e-6 * scale)
    assert result.length == pytest.approx(path_length(result.path), rel=1e-12)
    if method == "optimal":
        assert result.length == pytest.approx(OPTIMUM * scale, rel=1e-6)


# -- periodic seams with obstacles at random places at and near them (issue 25) --------------------
# Kept apart from the cases above. Either the corridor is refused with a ValueError naming the
# field, or a short random rollout never has a body in an obstacle or two bodies overlapping,
# both measured by the nearest image across the seam.
from test_invariants import min_image_pairs, with_images  # noqa: E402


@st.composite
def seam_case(draw):
    """A corridor, its periodic strip, and 1-4 boxes or triangles within 1.5 m of either seam."""
    width = draw(st.sampled_from([16.0, 22.0]))
    height = draw(st.sampled_from([4.0, 6.0]))
    inset = draw(st.sampled_from([0.0, 0.5, 1.0]))
    period = (inset, width - draw(st.sampled_from([0.0, 0.5, 1.0])))
    shapes = []
    for _ in range(draw(st.integers(1, 4))):
        seam = period[draw(st.integers(0, 1))]
        w = draw(st.floats(0.02, 1.5))
        h = draw(st.floats(0.02, 1.5))
        # inside the bounds (the scene's own check is fuzzed above): x within 1.5 m of the seam
        cx = min(max(seam + draw(st.floats(-1.5, 1.5)), w / 2 + 0.01), width - w / 2 - 0.01)
        cy = draw(st.floats(h / 2 + 0.01, height - h / 2 - 0.01))
        if draw(st.booleans()):
            shapes.append(box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2))
        else:
            shapes.append(Polygon([(cx, cy + h / 2), (cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2)]))
    obstacles = [[[float(x), float(y)] for x, y in list(p.exterior.coords)[:-1]] for p in shapes]
    return width, height, period, obstacles


def _seam_env(width, height, obstacles):
    scene = {
        "name": "fuzzed periodic corridor",
        "bounds": [0.0, 0.0, width, height],
        "obstacles": [{"polygon": p} for p in obstacles],
        "start": [width / 2, 0.3],
        "goal": [width / 2, height - 0.1],
        "exits": [{"name": "slot", "polygon": [[width / 2 - 0.2, height - 0.15], [width / 2 + 0.2, height - 0.15],
                                                [width / 2 + 0.2, height], [width / 2 - 0.2, height]]}],
    }  # fmt: skip
    return evacuation_v0.parallel_env(scene=scene, n_groups=4, n_followers=3, max_cycles=60)


@settings(max_examples=100, derandomize=True, **FUZZ)
@given(seam_case(), st.integers(0, 3))
def test_fuzz_periodic_seams_refuse_or_keep_bodies_out_of_obstacles_and_apart(case, seed):
    width, height, period, obstacles = case
    env = outcome(_seam_env, width, height, obstacles)
    if env is None:
        return
    options = {"periodic": list(period), "spawn_regions": [[[period[0], 0], [period[1], 0], [period[1], height],
                                                            [period[0], height]]]}  # fmt: skip
    if outcome(env.reset, seed=seed, options=options) is None:
        return
    u = env.unwrapped
    dyn = u.config.dynamics
    walls = with_images(obstacles, period)
    rng = np.random.default_rng(seed)
    heading = rng.uniform(0, 2 * np.pi, len(env.possible_agents))
    with time_limit():
        for step in range(40):
            pos = u.positions[u.live_indices]
            gap = shapely.distance(walls, shapely.points(pos))
            assert (gap >= dyn.radius - 1e-3).all(), (
                f"step {step}: a body {dyn.radius - gap.min():.4f} m in an obstacle"
            )
            closest, _ = min_image_pairs(pos, period)
            assert closest >= 2 * dyn.radius - dyn.max_overlap - 1e-3, (
                f"step {step}: closest pair {closest:.4f} m"
            )
            if not env.agents:
                break
            turn = rng.random(len(heading)) < 0.1
            heading[turn] = rng.uniform(0, 2 * np.pi, int(turn.sum()))
            h = heading[u.live_indices]
            env.step_arrays(np.column_stack([np.cos(h), np.sin(h)]))
    event("rolled out")


# ----------------------------------------------------------------- reset options, measurements, actions
# A case either works or raises one InputError whose message starts with the field at fault; a
# refused reset or step leaves the whole state of the env (see _state_digest) as it was.
def _fuzz_env(make, key):
    """One env per kind, reset to the same point mid-episode before each case."""
    env = _FUZZ_ENVS.get(key)
    if env is None:
        env = _FUZZ_ENVS[key] = make()
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(2):
        if env.unwrapped.config.continuous_actions:
            env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        else:
            env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    return env


_FUZZ_ENVS: dict = {}
# the fields a refused reset may name: the options, and the spawn argument whose lanes lay the columns
OPTION_FIELDS = {*evac_options_module.OPTION_KEYS, "options", "spawn"}
SQUARE = [[10.0, 150.0], [30.0, 150.0], [30.0, 170.0], [10.0, 170.0]]
EVAC_N = 6  # agents of the fuzzed evacuation: 2 groups of a leader and 2 followers
COLUMN = [[20.0 + 2.0 * i, 175.0] for i in range(EVAC_N)]
NUMBERS = st.one_of(
    st.sampled_from([0.0, 0.3, 0.55, 1.0, 2.0, 3.0, 10.0, 50.0, 105.0, 190.0, 1e5, 1e300, -5.0]),
    st.integers(-3, 300),
    st.sampled_from([np.float32(2.5), np.int64(3), np.float16(1.5)]),
)
WEIRD = st.one_of(ODD, NUMBERS, st.sampled_from([1j, np.bool_(True), np.array(2.0), b"1", object]))


@st.composite
def _points(draw, n):
    """n [x, y] points, good or spoiled: a column, an array of another dtype, odd entries."""
    pts = [list(p) for p in COLUMN[:n]] + [[40.0 + 2.0 * i, 175.0] for i in range(max(0, n - len(COLUMN)))]
    how = draw(st.sampled_from(["good", "entry", "dtype", "shape", "dict", "odd"]))
    if how == "entry" and pts:
        pts[draw(st.integers(0, len(pts) - 1))][draw(st.integers(0, 1))] = draw(WEIRD)
    elif how == "dtype":
        dtype = draw(
            st.sampled_from([np.float16, np.float32, np.int32, np.bool_, np.complex128, np.str_, object])
        )
        return np.array(pts).astype(dtype)
    elif how == "shape":
        return draw(st.sampled_from([pts[:-1], [p + [0.0] for p in pts], [x for p in pts for x in p], [pts]]))
    elif how == "dict":
        names = [f"leader_{g}" if i == 0 else f"follower_{g}_{i - 1}" for g in range(2) for i in range(3)]
        out = dict(zip(names, pts))
        if draw(st.booleans()):
            out[draw(st.sampled_from(["leader_9", 3, None]))] = [1.0, 1.0]
        return out
    elif how == "odd":
        return draw(WEIRD)
    return pts


@st.composite
def evac_options(draw):
    # one option, sometimes with another (or a key that is none), so each option's own checks are reached
    keys = [draw(st.sampled_from(evac_options_module.OPTION_KEYS))]
    if keys[0] == "min_separation" and draw(st.integers(0, 3)):
        keys.append("spawn_regions")
    keys += draw(
        st.lists(st.sampled_from([*evac_options_module.OPTION_KEYS, "options", "bogus", 7, None]), max_size=1)
    )
    out: dict = {}
    for key in keys:
        if key == "positions":
            out[key] = draw(_points(EVAC_N))
        elif key == "spawn_regions":
            out[key] = draw(
                st.one_of(st.just([SQUARE]), st.lists(_points(draw(st.integers(0, 5))), max_size=2), WEIRD)
            )
        elif key in ("min_separation", "follower_spacing"):
            out[key] = draw(st.one_of(NUMBERS, WEIRD, st.tuples(NUMBERS, NUMBERS)))
        elif key == "closed_exits":
            out[key] = draw(st.one_of(st.lists(st.sampled_from(["M", "N", "X", 1, True]), max_size=2), WEIRD))
        elif key == "fires":
            fire = {"center": [110.0, 189.0], "radius": draw(st.one_of(st.just(9.0), WEIRD))}
            fire["spread_rate"] = draw(st.one_of(st.just(0.1), WEIRD))
            out[key] = draw(st.sampled_from([[fire], [], [fire, fire], fire]))
        elif key == "periodic":
            out[key] = draw(
                st.one_of(st.lists(NUMBERS, min_size=2, max_size=2), st.lists(WEIRD, max_size=3), WEIRD)
            )
        elif key == "inflow":
            spec = {
                "region": draw(st.one_of(st.just(SQUARE), WEIRD)),
                "rate": draw(st.one_of(NUMBERS, WEIRD)),
            }
            if draw(st.booleans()):
                spec["min_separation"] = draw(st.one_of(NUMBERS, WEIRD))
            out[key] = draw(st.one_of(st.just(spec), WEIRD))
        else:
            out[key] = draw(WEIRD)
    return out


def _numbers_only(value) -> bool:
    """Whether every leaf of ``value`` is a real number (no bool, string or complex number, no int
    past the float range): what an accepted position must have been."""
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "fiu"
    if isinstance(value, dict):
        value = list(value.values())
    if isinstance(value, (list, tuple)):
        return all(map(_numbers_only, value))
    return is_number(value) or (isinstance(value, float) and not math.isfinite(value))


def _refused_or_works(env, call, fields, *args, **kwargs):
    """``call(*args, **kwargs)`` on ``env``: its result, or None after an InputError whose message
    starts with one of ``fields`` (a refusal that left the state of the env as it was)."""
    before = state_digest(env)
    with time_limit():
        try:
            out = call(*args, **kwargs)
        except InputError as exc:
            head = re.split(r"[:\[. ]", str(exc), maxsplit=1)[0]
            assert head in fields, f"an InputError naming no field of {sorted(map(str, fields))}: {exc}"
            assert state_digest(env) == before, f"the refusal changed the env: {exc}"
            event(f"refused: {head}")
            return None
    event("accepted")
    return out


@pytest.mark.slow  # 150 resets of the station: seconds
@settings(max_examples=150, **FUZZ)
@given(evac_options())
def test_fuzz_evacuation_reset_options(options):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2), "evacuation")
    fields = OPTION_FIELDS | {"inflow", "positions", "fires"}
    if _refused_or_works(env, env.reset, fields, seed=3, options=options) is None:
        return
    assert _numbers_only(options.get("positions", [])), "accepted positions that are not numbers"
    u = env.unwrapped
    walking = u.status == 0
    pos = u.positions[walking]
    if len(pos) > 1 and "inflow" not in options:  # a waiting body stands at its source
        gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) + np.eye(len(pos)) * 1e9
        assert gaps.min() >= 2 * u.config.dynamics.radius - 1e-9
    with time_limit():
        obs, *_ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert all(np.isfinite(o).all() for o in obs.values())


@settings(max_examples=60, **FUZZ)
@given(_points(EVAC_N))
def test_fuzz_evacuation_reset_positions(positions):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2), "evacuation")
    if _refused_or_works(env, env.reset, {"positions"}, seed=3, options={"positions": positions}) is None:
        return
    assert _numbers_only(positions), f"accepted positions that are not numbers: {positions!r}"
    given = positions.values() if isinstance(positions, dict) else positions
    np.testing.assert_array_equal(env.unwrapped.positions, np.asarray(list(given), dtype=np.float64))


@settings(max_examples=40, **FUZZ)
@given(st.one_of(st.none(), evac_options(), WEIRD))
def test_fuzz_march_reset_options(options):
    env = _fuzz_env(
        lambda: mountain_march_v0.parallel_env(n_groups=1, n_followers=2, terrain="generated:7:81"), "march"
    )
    out = _refused_or_works(env, env.reset, {"options"}, seed=3, options=options)
    # the march takes no options: only None, {} and PettingZoo's placeholder key go through
    assert (out is not None) == (
        options is None or (isinstance(options, dict) and set(options) <= {"options"})
    )


MEASURED = {
    **load_scene("station").to_dict(),
    "measure": [
        {"name": "door", "line": [[150.0, 80.0], [150.0, 100.0]]},
        {"name": "hall", "polygon": [[130.0, 80.0], [155.0, 80.0], [155.0, 100.0], [130.0, 100.0]]},
    ],
}


# what a window's seconds are not, drawn often: bools, an int past the float range, a string, NaN
SECONDS_GONE_WRONG = st.sampled_from([True, np.bool_(False), 10**400, "1", float("nan"), 1j])


@settings(max_examples=60, **FUZZ)
@given(
    t_from=st.one_of(st.none(), NUMBERS, SECONDS_GONE_WRONG, WEIRD),
    t_to=st.one_of(st.none(), NUMBERS, SECONDS_GONE_WRONG, WEIRD),
    line=st.one_of(st.sampled_from(["door", "hall", "", "DOOR"]), WEIRD),
    area=st.one_of(st.sampled_from(["hall", "door"]), WEIRD),
)
def test_fuzz_measurement_specs(t_from, t_to, line, area):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(scene=MEASURED, n_groups=2, n_followers=2), "measured")
    u = env.unwrapped
    summary = _refused_or_works(env, u.measurements, {"t_from", "t_to"}, t_from=t_from, t_to=t_to)
    if summary is not None:
        assert all(t is None or is_number(t) for t in (t_from, t_to)), "accepted a window that is not seconds"
        assert set(summary["lines"]) == {"door"} and set(summary["areas"]) == {"hall"}
        assert summary["areas"]["hall"]["steps"] >= 0
    crossings = _refused_or_works(env, u.crossings, {"line"}, line)
    assert (crossings is not None) == (line == "door")
    series = _refused_or_works(env, u.area_series, {"area"}, area)
    assert (series is not None) == (area == "hall")


ACTION_VALUES = st.one_of(
    st.tuples(st.floats(-1, 1, width=16), st.floats(-1, 1, width=16)).map(lambda v: np.array(v, np.float16)),
    st.tuples(st.floats(-1, 1, width=32), st.floats(-1, 1, width=32)).map(lambda v: np.array(v, np.float32)),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1)).map(list),
    st.tuples(st.integers(-1, 1), st.integers(-1, 1)).map(lambda v: np.array(v)),
    st.sampled_from(
        [
            [True, False],
            np.array([True, False]),
            (np.bool_(True), 0.5),
            [float("nan"), 0.0],
            np.array([np.inf, 0.0]),
            np.float32(0.5),
            np.array(0.5),
            np.array(3),
            np.zeros(3),
            np.zeros((2, 1)),
            [0.5],
            [[0.1, 0.2]],
            [2.0, 0.0],
            ["0.1", "0.2"],
            [1j, 0.0],
            None,
            0,
            True,
            4,
            np.int64(8),
            9,
            -1,
            1.0,
            np.bool_(False),
        ]
    ),
)


@st.composite
def action_dicts(draw, agents):
    acts = {a: draw(ACTION_VALUES) for a in agents}
    how = draw(st.sampled_from(["as is", "as is", "missing", "unknown"]))
    if how == "missing" and acts:
        del acts[draw(st.sampled_from(sorted(acts)))]
    elif how == "unknown":
        acts[draw(st.sampled_from(["leader_9", "sniper_0", 3, None]))] = np.zeros(2, np.float32)
    return acts


def _valid(value, continuous: bool) -> bool:
    """Whether an action is valid for the space, by the rules of the docstring."""
    if continuous:
        if isinstance(value, (list, tuple)):
            if any(
                isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)) for v in value
            ):
                return False
        arr = np.asarray(value)
        return arr.shape == (2,) and arr.dtype.kind in "fiu" and bool((np.abs(arr) <= 1).all())
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iu":
        value = value.item()  # a 0-d integer array is an integer, as for gymnasium's Discrete
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        return False
    return 0 <= int(value) <= 8


@pytest.mark.slow  # 150 envs stepped with fuzzed actions: seconds
@settings(max_examples=150, **FUZZ)
@given(continuous=st.booleans(), data=st.data())
def test_fuzz_actions(continuous, data):
    env = _fuzz_env(
        lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2, continuous_actions=continuous),
        f"actions {continuous}",
    )
    agents = list(env.agents)
    acts = data.draw(action_dicts(agents))
    fields = {"actions", "action"}
    out = _refused_or_works(env, env.step, fields, acts)
    good = set(acts) == set(agents) and all(_valid(acts[a], continuous) for a in agents)
    assert (out is not None) == good, acts
    if out is None:
        return
    assert list(out[0]) == agents and all(np.isfinite(o).all() for o in out[0].values())


@settings(max_examples=50, **FUZZ)
@given(
    dtype=st.sampled_from(
        [np.float16, np.float32, np.float64, np.int8, np.int64, np.bool_, np.complex64, object]
    ),
    shape=st.sampled_from(["rows", "flat", "one more", "0-d"]),
    spoil=st.sampled_from([None, np.nan, np.inf, 2.0, -1.0]),
)
def test_fuzz_step_arrays(dtype, shape, spoil):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2), "step arrays")
    n = len(env.agents)
    arr = np.random.default_rng(0).uniform(-1, 1, (n, 2))
    if spoil is not None:
        arr[n - 1, 1] = spoil
    arr = {"rows": arr, "flat": arr.ravel(), "one more": np.vstack([arr, arr[:1]]), "0-d": arr[0, 0]}[shape]
    with np.errstate(invalid="ignore"):
        arr = arr.astype(dtype)
    out = _refused_or_works(env, env.unwrapped.step_arrays, {"actions", "action"}, arr)
    good = shape == "rows" and np.dtype(dtype).kind in "fiu" and bool((np.abs(arr.astype(float)) <= 1).all())
    assert (out is not None) == good
