"""Property-based fuzzing of what users hand in before an episode: scene JSON, terrain specs, env
kwargs and planner parameters (tests/test_fuzz_episodes.py fuzzes what they hand in during one).

Each generated case must end in a working object or in a ``ValueError`` whose message starts
with the field it is about; any other exception, a case that runs past ``CASE_S`` seconds, or
an accepted input that builds a wrong world (an obstacle outside the bounds, an exit inside a
wall, a path through an obstacle, a length that is not the path's) fails. Under CI
(``CI=true``, see conftest.py) hypothesis is derandomised; the example counts of this file and
its companion add up to over 1000 cases, and each file runs in well under a minute.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
import shapely
from _fuzz import FUZZ, ODD, SIZES, outcome, time_limit
from _scenes2d import enters_obstacle
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon, box

from antmarch.envs import evacuation_v0, mountain_march_v0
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
