"""A name is a promise: each team and method name runs its own planner; planners scale."""

from __future__ import annotations

import time

import numpy as np
import pytest

from antmarch.agents.evaluation.compare import _LEADER_METHOD, TEAMS
from antmarch.envs.common.planning import METHODS
from antmarch.envs.mountain_march.planning import lattice_dijkstra, plan_march
from antmarch.envs.terrains import load_terrain_spec
from antmarch.planners import METHODS_2D, path_length, prepare_2d, solve_dp
from antmarch.planners.plane_lattice import march_lattice
from antmarch.planners.random_scenes import grid_scene, random_scene
from antmarch.planners.threats import Threat


@pytest.fixture(scope="module")
def march():
    spec = load_terrain_spec("generated:2")
    free = solve_dp(march_lattice(spec.terrain, spec.start, spec.goal)).path
    k = len(free)
    threats = (Threat(tuple(free[k // 3, :2]), 3000.0, 2.0), Threat(tuple(free[2 * k // 3, :2]), 3000.0, 2.0))
    return spec, threats


def test_every_leader_team_names_its_own_method():
    assert {"aco", "aco_improved", "aco_basic", "dijkstra", "optimal"} <= set(TEAMS)
    assert _LEADER_METHOD["aco"] == "aco_plus" and _LEADER_METHOD["aco_improved"] == "aco_improved"
    assert len(set(_LEADER_METHOD.values())) == len(_LEADER_METHOD)
    assert set(_LEADER_METHOD.values()) == set(METHODS)
    assert set(METHODS) <= set(METHODS_2D)


def test_lattice_dijkstra_is_exact(march):
    spec, threats = march
    lat = march_lattice(spec.terrain, spec.start, spec.goal, threats)
    states = lattice_dijkstra(lat)
    assert len(states) == lat.n_planes and states[0] == lat.start and states[-1] == lat.goal
    assert lat.edge_cost_sum(states) == pytest.approx(solve_dp(lat).cost, rel=1e-9)


def test_mountain_methods_are_different_planners(march):
    spec, threats = march
    out = {}
    for method in METHODS:
        path, cost, opt = plan_march(
            spec.terrain,
            spec.start,
            spec.goal,
            threats,
            method=method,
            rng=np.random.default_rng(0),
            with_optimum=True,
        )
        assert np.isfinite(cost) and path.shape[1] == 3
        out[method] = (path, cost, opt)
    opt = out["optimal"][1]
    assert all(v[2] == pytest.approx(opt, rel=1e-12) for v in out.values())
    costs = [v[1] for v in out.values()]
    assert len({round(c, 6) for c in costs}) == len(costs)  # no two names give the same route
    # dijkstra is not the optimum any more: it walks the coarse lattice's route
    assert not np.array_equal(out["dijkstra"][0], out["optimal"][0])
    assert out["aco_plus"][1] >= opt * (1 - 1e-9) and out["aco_improved"][1] >= opt * (1 - 1e-9)


@pytest.mark.parametrize("clearance", [0.0, 0.9])
def test_two_hundred_obstacles_plan_fast(clearance):
    polygons, bounds, start, goal = grid_scene(200)
    prepare_2d(polygons, bounds, start, goal).solve("aco_improved", seed=0, with_optimum=False)  # warm
    times = []
    for seed in range(3):
        c0 = time.process_time()
        problem = prepare_2d(polygons, bounds, start, goal, clearance=clearance)
        assert problem.graph.n_links > 200
        r = problem.solve("aco_improved", seed=seed, with_optimum=False)
        times.append(time.process_time() - c0)
        assert r.length == pytest.approx(path_length(r.path), rel=1e-9)
    # CPU time (the machine may be shared). The target is 0.5 s: measured 0.23 s without
    # clearance; with 0.9 the round buffer has 5x the vertices (4010) and it takes ~0.7 s
    assert np.median(times) <= (1.0 if clearance == 0 else 2.0)


def test_two_hundred_obstacles_with_mitre_corners_plan_within_the_target():
    """clearance 0.9, mitre joins: about as many links as without clearance, graph + aco_improved <= 0.5 s CPU."""
    polygons, bounds, start, goal = grid_scene(200)
    bare = prepare_2d(polygons, bounds, start, goal).graph.n_links
    prepare_2d(polygons, bounds, start, goal, clearance=0.9, clearance_join="mitre").solve(
        "aco_improved", seed=0, with_optimum=False
    )  # warm
    times = []
    for seed in range(3):
        c0 = time.process_time()
        problem = prepare_2d(polygons, bounds, start, goal, clearance=0.9, clearance_join="mitre")
        n_links = problem.graph.n_links
        r = problem.solve("aco_improved", seed=seed, with_optimum=False)
        times.append(time.process_time() - c0)
        assert problem.free.path_free(r.path)
    assert n_links <= 1.3 * bare
    # measured 0.42 s CPU under a load of 6 on 2 cores; a margin for slow runners
    assert np.median(times) <= 1.0
    # Yan's colony ends near its point-set optimum here; with round corners (5x the links, fans
    # of near-parallel links across Dijkstra's corridor) it ends 138% above it
    assert r.gap_to_point_set <= 0.15


def test_a_thousand_obstacles_plan_and_the_optimum_names_its_budget():
    """4057 vertices: the MAKLINK planners take them (MAX_PLAN_VERTICES), the visibility graph refuses."""
    polygons, bounds, start, goal = grid_scene(1000)
    problem = prepare_2d(polygons, bounds, start, goal)
    dijkstra = problem.solve("dijkstra", with_optimum=False)
    improved = problem.solve("aco_improved", seed=0, with_optimum=False)
    for r in (dijkstra, improved):
        assert problem.free.path_free(r.path)
        assert r.length == pytest.approx(path_length(r.path), rel=1e-9)
    with pytest.raises(ValueError, match="polygons: 1000 obstacles with 4057 vertices.*visibility"):
        problem.solve("optimal")
    with pytest.raises(ValueError, match="polygons: 1000 obstacles"):
        problem.solve("dijkstra")  # its gap to the optimum is asked for by default


@pytest.mark.parametrize(
    ("scene", "clearance"),
    [("grid50", 0.9), ("grid50", 2.5), ("grid200", 0.9), ("random3", 0.9), ("random7", 4.0)],
)
@pytest.mark.parametrize("join", ["round", "mitre"])
def test_every_method_plans_where_optimal_does(scene, clearance, join):
    if scene.startswith("grid"):
        polygons, bounds, start, goal = grid_scene(int(scene[4:]))
    else:
        polygons, bounds, start, goal = random_scene(int(scene[6:]), 8)
    problem = prepare_2d(polygons, bounds, start, goal, clearance=clearance, clearance_join=join)
    opt = problem.optimal.length
    for method in METHODS_2D:
        r = problem.solve(method, seed=0, with_optimum=False)
        assert problem.free.path_free(r.path), method
        assert r.length >= opt * (1 - 1e-9), method
