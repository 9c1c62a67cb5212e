"""Nothing crashes, hangs or lies (issue 12): one test per reported input, planners, loaders, budgets.

Every bad input ends in a ValueError whose message starts with the field it is about, within
seconds; inputs that can be honoured (large bounds, a far but resolvable origin, heuristic
weights that underflow) give real answers, checked against the same problem posed plainly.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _scenes2d import enters_obstacle
from shapely.geometry import Polygon

from antmarch.envs import evacuation_v0, mountain_march_v0
from antmarch.envs.scene import load_scene, parse_scene
from antmarch.envs.terrains import load_terrain_spec
from antmarch.planners.aco2d import BasicACOParams, ImprovedACOParams
from antmarch.planners.aco3d import ACO3D, ACO3DParams, aco_kernel
from antmarch.planners.geometry import path_length
from antmarch.planners.plan2d import plan_2d, prepare_2d
from antmarch.planners.plane_lattice import book_lattice

QUICK_S = 10.0  # a refusal must come at once; this is generous for a loaded CI machine


def station() -> dict:
    return load_scene("station").to_dict()


def _map(value, f):
    return [_map(v, f) for v in value] if isinstance(value, list) else f(value)


def transformed(f, *, links: bool = True) -> dict:
    """The station with every coordinate mapped by ``f`` (and radii scaled like lengths)."""
    d = station()
    for key in ("start", "goal", "bounds"):
        d[key] = _map(d[key], f)
    for key in ("obstacles", "exits", "spawn"):
        for item in d[key]:
            item["polygon"] = _map(item["polygon"], f)
    scale = abs(f(1.0) - f(0.0))
    for fire in d["fires"]:
        fire["center"] = _map(fire["center"], f)
        fire["radius"] *= scale
    if links:
        d["links"] = _map(d["links"], f)
    else:
        d.pop("links")
    return d


def refused(match: str, fn, *args, **kwargs) -> str:
    """``fn`` raises a ValueError matching ``match`` (anchored at the field) within QUICK_S."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match) as info:
        fn(*args, **kwargs)
    assert time.perf_counter() - t0 < QUICK_S
    return str(info.value)


# ----------------------------------------------------------------- crashes and wrong answers
def _aco3d_in_subprocess(kwargs: dict) -> subprocess.CompletedProcess:
    # in a child process, so that a segfault fails this test instead of killing the run
    code = (
        "import numpy as np, json\n"
        "from antmarch.envs.terrains import load_terrain\n"
        "from antmarch.planners.aco3d import ACO3D, ACO3DParams\n"
        "from antmarch.planners.plane_lattice import book_lattice\n"
        "lat = book_lattice(load_terrain('paper'))\n"
        f"r = ACO3D(lat, ACO3DParams(n_iterations=30, **{kwargs!r})).plan(np.random.default_rng(0))\n"
        "pts = lat.path_points(r.states)\n"
        "print(json.dumps({'cost': r.cost, 'opt': r.optimal.cost, 'states': r.states.tolist(),"
        " 'same_path': bool(np.array_equal(pts, r.path)), 'n_states': int(lat.n_states)}))\n"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)


@pytest.mark.slow
@pytest.mark.parametrize("kwargs", [{"w_distance": 400.0}, {"w_goal": 1e6}, {"w_safety": 1e6}])
def test_aco3d_with_underflowing_weights_plans_a_real_path(kwargs):
    proc = _aco3d_in_subprocess(kwargs)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    states = np.array(out["states"])
    assert (states >= 0).all() and (states < out["n_states"]).all()
    assert out["same_path"]
    assert np.isfinite(out["cost"]) and out["cost"] >= out["opt"] * (1 - 1e-12)


def test_aco3d_kernel_never_reads_an_unset_best():
    lat = book_lattice(load_terrain_spec("paper").terrain)
    eta = np.zeros_like(ACO3D(lat).eta)  # no move has any weight: no ant can finish
    tau = np.ones((lat.n_planes, lat.n_states))
    rand = np.random.default_rng(0).random((3, 2, lat.n_planes - 1))
    best, cost, best_it, history = aco_kernel(
        lat.succ, eta, lat.cost, tau, lat.start, rand, 1.0, 0.5, 0.2, 100.0, lat.cost_unit, 1e-3
    )
    assert best_it == -1 and np.isinf(cost) and (best == -1).all() and np.isinf(history).all()
    colony = ACO3D(lat, ACO3DParams(n_iterations=3))
    colony.eta = eta
    refused(r"^alpha: no ant reached the goal", colony.plan, np.random.default_rng(0))


def _station_plans(bounds, links=None, methods=("dijkstra", "aco_basic", "aco_improved", "optimal")):
    s = load_scene("station")
    out = {}
    for m in methods:
        params = {
            "aco_basic": BasicACOParams(n_iterations=60),
            "aco_improved": ImprovedACOParams(n_iterations=30),
        }
        out[m] = plan_2d(s.polygons, bounds, s.start, s.goal, m, links=links, seed=0, params=params.get(m))
    return s, out


@pytest.mark.parametrize("size", [1e9, 1e10, 1e12])
def test_large_bounds_never_plan_through_obstacles(size):
    s, plain = _station_plans(load_scene("station").bounds)
    _, big = _station_plans([0.0, 0.0, size, size])
    for method, result in big.items():
        assert not enters_obstacle(result.path, s.polygons), (method, result.path.tolist())
        assert result.length == pytest.approx(path_length(result.path), rel=1e-12)
    # the floor around the obstacles grew, nothing near them changed: the optimum is the same
    assert big["optimal"].length == pytest.approx(plain["optimal"].length, rel=1e-9)
    assert big["optimal"].length < big["dijkstra"].length * (1 + 1e-9)


def test_astronomic_bounds_are_refused_not_a_geos_error():
    s = load_scene("station")
    refused(
        r"^bounds: coordinates reach", plan_2d, s.polygons, [-1e200, -1e200, 1e200, 1e200], s.start, s.goal
    )
    refused(r"^bounds: the span", plan_2d, s.polygons, [-1e308, -1e308, 1e308, 1e308], s.start, s.goal)


@pytest.mark.parametrize("offset", [1e6, -1e9, 1e9])
def test_a_shifted_station_plans_as_the_station(offset):
    base = load_scene("station")
    moved = parse_scene(transformed(lambda v: v + offset))
    for links in ("scene", None):
        for method in ("dijkstra", "optimal", "aco_improved"):
            kw = {
                "seed": 0,
                "params": ImprovedACOParams(n_iterations=30) if method == "aco_improved" else None,
            }
            a = plan_2d(base.polygons, base.bounds, base.start, base.goal, method,
                        links=base.links if links else None, **kw)  # fmt: skip
            b = plan_2d(moved.polygons, moved.bounds, moved.start, moved.goal, method,
                        links=moved.links if links else None, **kw)  # fmt: skip
            assert b.length == pytest.approx(a.length, rel=1e-9, abs=1e-6), (method, links)
            if method != "aco_improved":  # a colony may pick another point on the same straight leg
                np.testing.assert_allclose(b.path - offset, a.path, atol=1e-5)


@pytest.mark.parametrize("offset", [1e12, -1e12])
def test_an_unresolvable_origin_is_refused_plainly(offset):
    msg = refused(r"^bounds: coordinates reach", parse_scene, transformed(lambda v: v + offset))
    assert "origin" in msg and "coincide" not in msg
    s = parse_scene(transformed(lambda v: v + 1e9))  # resolvable, accepted
    polys = [p + (offset - 1e9) for p in s.polygons]
    refused(r"^bounds: coordinates reach", prepare_2d, polys, np.array(s.bounds) + offset - 1e9,
            s.start + offset - 1e9, s.goal + offset - 1e9)  # fmt: skip


def test_an_exit_inside_an_obstacle_is_refused():
    d = station()
    d["exits"][0] = {"name": "I", "polygon": [[55, 138], [65, 138], [65, 142]]}
    refused(r"^exits\[0\]\.polygon: the exit lies entirely inside obstacles\[0\]", parse_scene, d)


@pytest.mark.parametrize(
    "fire, field",
    [
        ({"polygon": [[190, 10], [230, 10], [230, 40]]}, r"^fires\[0\]\.polygon: polygon leaves the bounds"),
        ({"center": [195, 100], "radius": 9}, r"^fires\[0\]\.radius: polygon leaves the bounds"),
    ],
)
def test_fires_outside_the_bounds_are_refused_like_obstacles(fire, field):
    d = station()
    d["fires"] = [fire]
    refused(field, parse_scene, d)


# ----------------------------------------------------------------- hangs and blow-ups
def _nested(depth: int):
    v: object = 1.0
    for _ in range(depth):
        v = [v]
    return v


def test_deeply_nested_scene_json_names_the_field(tmp_path: Path):
    path = tmp_path / "deep.json"
    path.write_text('{"bounds": ' + "[" * 100_000 + "]" * 100_000 + "}")
    refused(r"deep\.json: the JSON is nested too deeply", load_scene, str(path))
    d = station()
    d["start"] = _nested(5000)
    refused(r"^start: expected numbers", parse_scene, d)


def test_deeply_nested_terrain_json_names_the_field(tmp_path: Path):
    path = tmp_path / "deep.json"
    path.write_text('{"heightmap": ' + "[" * 100_000 + "]" * 100_000 + ', "cell_size": 100}')
    refused(r"deep\.json: the JSON is nested too deeply", load_terrain_spec, str(path))
    refused(
        r"^heightmap: expected numbers", load_terrain_spec, {"heightmap": _nested(5000), "cell_size": 100}
    )


def test_huge_numbers_in_scene_json_name_the_field(tmp_path: Path):
    text = json.dumps(station())
    for digits, field in ((401, "start"), (5001, "goal")):
        data = json.loads(text)
        data[field] = ["DIGITS", 10]
        path = tmp_path / f"d{digits}.json"
        path.write_text(json.dumps(data).replace('"DIGITS"', "1" * digits))
        refused(rf"^{field}: values must be finite", load_scene, str(path))
    data = json.loads(text)
    data["start"] = [10**400, 1]  # the same as a Python int
    refused(r"^start: values must be finite", parse_scene, data)


@pytest.mark.parametrize("factor", [1000.0, 1e10])
def test_a_scaled_station_says_which_parameter_is_too_fine(factor):
    d = transformed(lambda v: v * factor, links=False)
    msg = refused(r"^sensors\.field_cell: 0\.5 m over a", evacuation_v0.parallel_env, scene=d)
    assert "cells of the exit distance field" in msg and "limit" in msg


def test_bounds_near_the_float_limit_are_refused():
    d = station()
    d["bounds"] = [-1e308, -1e308, 1e308, 1e308]
    d.pop("links")
    refused(r"^bounds: the span", parse_scene, d)


@pytest.mark.parametrize("factor", [1e148, 1e300])
def test_a_span_whose_areas_overflow_is_refused(factor):
    # the station scaled by 1e300 (a span of 2e302) was accepted, with areas and buffers at inf
    msg = refused(r"^bounds: the span", parse_scene, transformed(lambda v: v * factor, links=False))
    assert "1e+150 m" in msg and "overflow" in msg
    s = parse_scene(transformed(lambda v: v * 1e147, links=False))  # a span of 2e149: squares stay finite
    assert all(np.isfinite(Polygon(o.polygon).area) for o in s.obstacles)


def test_a_huge_terrain_cell_names_walk_cell():
    refused(
        r"^dynamics\.walk_cell: 100\.0 m on a terrain",
        mountain_march_v0.parallel_env,
        terrain={"heightmap": "paper", "cell_size": 1e300},
    )


def test_a_400k_vertex_obstacle_is_refused_at_once():
    d = station()
    ang = np.linspace(0, 2 * np.pi, 400_000, endpoint=False)
    d["obstacles"] = [{"polygon": np.c_[60 + 15 * np.cos(ang), 60 + 15 * np.sin(ang)].tolist()}]
    d.pop("links")
    refused(r"^obstacles\[0\]\.polygon: has 400000 vertices, over the limit", parse_scene, d)


def test_22500_obstacles_are_refused_at_once():
    d = station()
    d.pop("links")
    d["fires"], d["spawn"] = [], []
    d["obstacles"] = [
        {"polygon": [[x, y], [x + 0.3, y], [x + 0.3, y + 0.3], [x, y + 0.3]]}
        for x in np.arange(1, 199, 198 / 150)
        for y in np.arange(1, 199, 198 / 150)
    ][:22_500]
    refused(r"^scene: has 2250\d polygons, over the limit", parse_scene, d)


def test_many_obstacles_load_fast():
    # within the limit, overlaps are found with a tree: a few hundred obstacles load in well under a second
    d = station()
    d.pop("links")
    d["fires"], d["spawn"] = [], []
    xs = np.arange(1, 199, 198 / 40)
    d["obstacles"] = [{"polygon": [[x, y], [x + 1, y], [x + 1, y + 1], [x, y + 1]]} for x in xs for y in xs]
    d["start"], d["goal"] = [0.5, 199.5], [199.5, 0.5]
    d["exits"] = [{"name": "E", "polygon": [[199.5, 100], [200, 100], [200, 101], [199.5, 101]]}]
    t0 = time.perf_counter()
    assert len(parse_scene(d).obstacles) == 1600
    assert time.perf_counter() - t0 < QUICK_S
    d["obstacles"][-1]["polygon"] = [[p[0] - 0.5, p[1]] for p in d["obstacles"][-2]["polygon"]]
    refused(r"^obstacles\[1599\]\.polygon: overlaps or touches obstacles\[1598\]", parse_scene, d)


def _built_and_reset(module, kwargs):
    # the refusal may come from the constructor or from the first reset (the lane spawner is built there)
    module.parallel_env(**kwargs).reset(seed=0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"spawn": {"grow_step": 1e-9}, "n_groups": 10, "n_followers": 50}, r"^spawn\.grow_step: 1e-09 m"),
        ({"fire": {"update_interval": 1e-12}, "fire_spread_rate": 1.0}, r"^fire\.update_interval: 1e-12 s"),
        ({"sensors": {"field_cell": 1e-3}}, r"^sensors\.field_cell: 0\.001 m"),
        ({"render_size": 20000}, r"^render_size: a side of 20000 px"),
    ],
)
def test_evacuation_kwargs_that_would_hang_name_themselves(kwargs, field):
    msg = refused(field, _built_and_reset, evacuation_v0, kwargs)
    assert "limit" in msg


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"spawn": {"lane_width": 1e9}}, r"^spawn\.lane_width: 1000000000\.0 m"),
        ({"dynamics": {"walk_cell": 1.0}}, r"^dynamics\.walk_cell: 1\.0 m"),
        ({"render_size": 20000}, r"^render_size: a side of 20000 px"),
    ],
)
def test_march_kwargs_that_would_hang_name_themselves(kwargs, field):
    msg = refused(field, _built_and_reset, mountain_march_v0, kwargs)
    assert "limit" in msg


def test_colony_sizes_are_estimated_before_allocation():
    refused(r"^n_ants \* n_iterations: 20 x 1000000000000", ImprovedACOParams, n_iterations=10**12)
    refused(r"^n_ants \* n_iterations", BasicACOParams, n_iterations=10**12)
    refused(r"^n_ants \* n_iterations", ACO3DParams, n_iterations=10**12)
    s = load_scene("station")
    msg = refused(r"^zeta: 1e-06 m on a link", plan_2d, s.polygons, s.bounds, s.start, s.goal,
                  "aco_improved", links=s.links, seed=0, params=ImprovedACOParams(zeta=1e-6))  # fmt: skip
    assert "division points" in msg


def test_a_fine_but_fair_field_cell_still_works():
    # the budget refuses only what it must: a 0.2 m field over the station is 1e6 cells
    env = evacuation_v0.parallel_env(sensors={"field_cell": 0.2}, n_followers=1)
    env.reset(seed=0)
    env.step({a: np.zeros(2, dtype=np.float32) for a in env.agents})


# ----------------------------------------------------------------- one rule: numbers are numbers
@pytest.mark.parametrize(
    "key, value, field",
    [
        ("bounds", ["0", "0", "200", "200"], r"^bounds: expected numbers, got '0'"),
        ("start", [True, 1], r"^start: expected numbers, got True"),
        ("goal", [None, 1], r"^goal: expected numbers, got None"),
        ("clearance", True, r"^clearance: expected a number"),
    ],
)
def test_the_scene_loader_takes_numbers_only(key, value, field):
    d = station()
    d[key] = value
    refused(field, parse_scene, d)


def test_link_and_polygon_coordinates_take_numbers_only():
    d = station()
    d["links"][0][1] = ["0", 140]
    refused(r"^links: expected numbers", parse_scene, d)
    d = station()
    d["obstacles"][1]["polygon"][0] = [False, 30]
    refused(r"^obstacles\[1\]\.polygon: expected numbers", parse_scene, d)


def test_reset_seeds():
    env = evacuation_v0.parallel_env(n_followers=1)
    a, _ = env.reset(seed=np.int64(3))
    b, _ = env.reset(seed=3)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    for bad in (True, np.bool_(False), 1.5, "3", -1):
        refused(r"^seed: expected an integer", env.reset, seed=bad)


def test_plan_2d_seed_must_be_an_integer():
    s = load_scene("station")
    for bad in ("x", 1.5, True):
        refused(
            r"^seed: expected an integer",
            plan_2d,
            s.polygons,
            s.bounds,
            s.start,
            s.goal,
            "aco_basic",
            seed=bad,
        )
    refused(
        r"^rng: expected a numpy Generator",
        plan_2d,
        s.polygons,
        s.bounds,
        s.start,
        s.goal,
        "aco_basic",
        rng=3,
    )


def test_terrain_kwargs_and_fields_take_numbers_only(tmp_path: Path):
    path = tmp_path / "h.npy"
    np.save(path, np.arange(16.0).reshape(4, 4))
    refused(r"^h\.npy: cell_size: must be a positive number", load_terrain_spec, path, cell_size="100")
    refused(r"^h\.npy: cell_size: must be a positive number", load_terrain_spec, path, cell_size=True)
    refused(r"^origin: expected \[x, y\]", load_terrain_spec, path, cell_size=10.0, origin=("0", 0))
    assert load_terrain_spec(path, cell_size=np.float32(10.0)).terrain.cell_size == 10.0
    refused(r"^start: expected \[x, y\]", load_terrain_spec, {"heightmap": "paper", "start": ["1000", 10000]})
    refused(
        r"^cell_size: expected a finite number", load_terrain_spec, {"heightmap": "paper", "cell_size": "9"}
    )
    refused(
        r"^heightmap: expected numbers", load_terrain_spec, {"heightmap": [[1, 2], [3, "4"]], "cell_size": 1}
    )


def test_lattice_sizes_are_estimated_before_allocation():
    from antmarch.planners.plane_lattice import MarchModel, march_lattice

    spec = load_terrain_spec("paper")
    refused(r"^n_levels: 1000000 levels", book_lattice, spec.terrain, n_levels=10**6)
    fine = MarchModel(plane_spacing=1.0, lateral_spacing=1.0)
    msg = refused(
        r"^plane_spacing, lateral_spacing: 1 m x 1 m",
        march_lattice,
        spec.terrain,
        spec.start,
        spec.goal,
        (),
        fine,
    )
    assert "lattice edges" in msg


@pytest.mark.parametrize("env_module", ["evacuation_v0", "mountain_march_v0"])
def test_a_discrete_bool_is_refused_alone_and_among_integers(env_module):
    """One rule for bools: not an action, whether every agent sends one or one agent among integers."""
    import importlib

    module = importlib.import_module(f"antmarch.envs.{env_module}")
    env = module.parallel_env(n_groups=1, n_followers=2, continuous_actions=False)
    env.reset(seed=0)
    agents = list(env.agents)
    mixed = {a: (True if k == 1 else 3) for k, a in enumerate(agents)}
    with pytest.raises(ValueError, match=rf"action of agent '{agents[1]}'.*integer"):
        env.step(mixed)
    with pytest.raises(ValueError, match=rf"action of agent '{agents[0]}'.*integer"):
        env.step({a: np.bool_(False) for a in agents})
    env.step({a: 3 for a in agents})  # integers still walk
    env.close()
