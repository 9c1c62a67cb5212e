"""ACO3D and the exact DP: brute force on tiny lattices, cost bookkeeping, the move model, threats."""

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from _march_checks import assert_march_path_valid
from hypothesis import given, settings
from hypothesis import strategies as st

from antmarch.envs.terrains import generate_terrain, load_terrain_spec
from antmarch.planners.aco3d import ACO3D, ACO3DParams, heuristic, plan_march_coarse_to_fine
from antmarch.planners.dp3d import solve_dp
from antmarch.planners.plane_lattice import (
    MarchModel,
    book_lattice,
    book_path_cost,
    march_lattice,
    march_path_cost,
    path_cost,
)
from antmarch.planners.terrain import Terrain, TerrainError
from antmarch.planners.threats import Threat, exposure

SMALL = ACO3DParams(n_ants=8, n_iterations=30)


def brute_force_book(heights: np.ndarray, start, goal, n_levels: int) -> float:
    """Enumerate every (y, h) sequence column by column; cost recomputed from the points."""
    nr, nc = heights.shape
    states = [(y, h) for y in range(1, nr + 1) for h in range(1, n_levels + 1)]
    best = math.inf
    for middle in itertools.product(states, repeat=nc - 2):
        seq = [tuple(start), *middle, tuple(goal)]
        ok = all(abs(b[0] - a[0]) <= 2 and abs(b[1] - a[1]) <= 2 for a, b in zip(seq, seq[1:]))
        ok = ok and all(heights[y - 1, x + 1] < 200 * h for x, (y, h) in enumerate(middle))
        if ok:
            pts = np.array([[x + 1, y, 200.0 * h] for x, (y, h) in enumerate(seq)])
            best = min(best, book_path_cost(pts))
    return best


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_dp_matches_brute_force_on_tiny_book_terrains(seed):
    rng = np.random.default_rng(seed)
    heights = rng.uniform(0.0, 700.0, (3, 4))
    t = Terrain(heights, 1000.0)
    start, goal = (int(rng.integers(1, 4)), 3), (int(rng.integers(1, 4)), 4)
    expected = brute_force_book(heights, start, goal, n_levels=4)
    try:
        lat = book_lattice(t, start, goal, n_levels=4)
    except TerrainError:
        assert expected == math.inf
        return
    opt = solve_dp(lat)
    assert opt.cost == pytest.approx(expected, rel=1e-12)
    assert book_path_cost(opt.path) == pytest.approx(opt.cost, rel=1e-12)


def brute_force_march(lat, terrain, threats, model) -> float:
    """Every lateral sequence (the march lattice has one level), each checked edge by edge."""
    best = math.inf
    n = lat.n_lateral
    for middle in itertools.product(range(n), repeat=lat.n_planes - 2):
        seq = np.array([lat.start, *middle, lat.goal])
        if math.isfinite(lat.edge_cost_sum(seq)):
            best = min(best, march_path_cost(terrain, lat.path_points(seq), threats, model))
    return best


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_dp_matches_brute_force_on_tiny_march_terrains(seed):
    t = generate_terrain(seed, size=6, cell_size=100.0, relief=150.0)
    threats = (Threat((250.0, 250.0), 300.0, 1.5),)
    model = MarchModel(max_lateral=1, max_grade_deg=40.0)
    lat = march_lattice(t, (0.0, 200.0), (500.0, 300.0), threats, model)
    expected = brute_force_march(lat, t, threats, model)
    assert solve_dp(lat).cost == pytest.approx(expected, rel=1e-12)


def test_book_paper_aco_reports_recomputed_cost_and_never_beats_the_dp():
    lat = book_lattice(load_terrain_spec("paper").terrain)
    for seed in range(4):
        r = ACO3D(lat, SMALL).plan(np.random.default_rng(seed))
        assert r.cost >= r.optimal.cost - 1e-9
        assert r.cost == pytest.approx(book_path_cost(r.path), rel=1e-12)
        assert path_cost(lat, r.path) == pytest.approx(r.cost, rel=1e-12)
        assert r.gap >= -1e-12
        assert r.history.shape == (SMALL.n_iterations,)
        assert np.all(np.diff(r.history) <= 0) and r.history[-1] == r.cost
        assert 1 <= r.best_iteration <= SMALL.n_iterations
        assert r.history[r.best_iteration - 1] == r.cost  # 1-based, as the seed counts
        if r.best_iteration > 1:
            assert r.history[r.best_iteration - 2] > r.cost
        # The book's move model: one column per step, |dy| <= 2, |dh| <= 2, above the ground.
        x, y, z = r.path.T
        assert np.array_equal(x, np.arange(1, 22))
        assert np.abs(np.diff(y)).max() <= 2 and np.abs(np.diff(z / 200.0)).max() <= 2
        ground = load_terrain_spec("paper").terrain.heights[y[1:-1].astype(int) - 1, x[1:-1].astype(int) - 1]
        assert np.all(ground < z[1:-1])
    assert tuple(r.path[0]) == (1.0, 10.0, 800.0) and tuple(r.path[-1]) == (21.0, 8.0, 1000.0)


def test_same_seed_same_result_and_textbook_rules_run():
    lat = book_lattice(load_terrain_spec("paper").terrain)
    a = ACO3D(lat, SMALL).plan(np.random.default_rng(7))
    b = ACO3D(lat, SMALL).plan(np.random.default_rng(7))
    assert np.array_equal(a.path, b.path) and np.array_equal(a.history, b.history)
    tb = ACO3D(lat, ACO3DParams.textbook(n_ants=8, n_iterations=30)).plan(np.random.default_rng(7))
    assert tb.cost >= tb.optimal.cost - 1e-9


@pytest.mark.parametrize("source", ["paper", "generated:2:81:100"])
def test_march_paths_respect_cliffs_grade_and_visual_area(source):
    spec = load_terrain_spec(source)
    model = MarchModel()
    lat = march_lattice(spec.terrain, spec.start, spec.goal, (), model)
    assert lat.succ.max() >= 0
    r = ACO3D(lat, SMALL).plan(np.random.default_rng(0))
    for path in (r.path, r.optimal.path):
        assert_march_path_valid(spec.terrain, path, model)
    assert r.cost == pytest.approx(march_path_cost(spec.terrain, r.path, (), model), rel=1e-12)
    assert path_cost(lat, r.optimal.path, spec.terrain, (), model) == pytest.approx(r.optimal.cost, rel=1e-12)
    assert r.cost >= r.optimal.cost - 1e-9
    assert np.allclose(r.path[0, :2], spec.start) and np.allclose(r.path[-1, :2], spec.goal)


def test_march_with_threats_detours_and_costs_match():
    spec = load_terrain_spec("generated:11:81:100")
    t = spec.terrain
    model = MarchModel()
    free = solve_dp(march_lattice(t, spec.start, spec.goal, (), model))
    mid = free.path[len(free.path) // 2, :2]
    threats = (Threat(tuple(mid), range=1500.0, hinder_strength=3.0),)
    seen_before = exposure(t, threats, free.path[:, 0], free.path[:, 1]).sum()
    assert seen_before > 0  # the sniper covers the unthreatened route
    lat = march_lattice(t, spec.start, spec.goal, threats, model)
    opt = solve_dp(lat)
    aco = plan_march_coarse_to_fine(
        t, spec.start, spec.goal, threats, model, ACO3DParams(), np.random.default_rng(3)
    )
    for path in (opt.path, aco.path):
        assert_march_path_valid(t, path, model)
        assert exposure(t, threats, path[:, 0], path[:, 1]).sum() < seen_before
    assert aco.cost == pytest.approx(march_path_cost(t, aco.path, threats, model), rel=1e-12)
    assert opt.cost == pytest.approx(march_path_cost(t, opt.path, threats, model), rel=1e-12)
    assert aco.cost >= opt.cost - 1e-9


def test_march_endpoint_errors_name_the_field():
    t = load_terrain_spec("paper").terrain
    with pytest.raises(TerrainError, match="goal"):
        march_lattice(t, (1000.0, 10000.0), (99000.0, 8000.0))
    with pytest.raises(TerrainError, match="start, goal"):
        march_lattice(t, (1000.0, 10000.0), (1000.0, 10000.0))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"n_ants": 0}, "n_ants"), ({"local_decay": 1.0}, "local_decay"), ({"heuristic": "x"}, "heuristic"),
     ({"w_goal": -1.0}, "w_goal"), ({"init": "dp"}, "init"), ({"n_ants": "20"}, "n_ants"),
     ({"alpha": "x"}, "alpha"), ({"global_rate": None}, "global_rate"), ({"tau0": float("nan")}, "tau0")],
)  # fmt: skip
def test_bad_params_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ACO3DParams(**kwargs)


def test_eq6_heuristic_on_one_edge():
    lat = book_lattice(load_terrain_spec("paper").terrain)
    p = ACO3DParams()
    eta = heuristic(lat, p)
    plane, state = 3, int(np.flatnonzero(lat.reachable[3])[0])
    for m in np.flatnonzero(lat.succ[plane, state] >= 0):
        nxt = lat.succ[plane, state, m]
        if not lat.reachable[plane + 1, nxt]:
            assert eta[plane, state, m] == 0.0
            continue
        x, y, z = lat.points[plane + 1, nxt]
        gx, gy, gz = lat.points[-1, lat.goal]
        d = 1.0 / lat.cost[plane, state, m]  # eq. 7 through the step's fitness
        q = 1.0 / (1.0 + math.sqrt((gx - x) ** 2 + (gy - y) ** 2 + ((gz - z) / 200.0) ** 2))  # eq. 9
        s = lat.safety[plane + 1, nxt]  # eq. 8: share of feasible moves out of the point
        expected = d**p.w_distance * s**p.w_safety * q**p.w_goal  # eq. 6 with w4 = 0 (no threats)
        assert eta[plane, state, m] == pytest.approx(expected, rel=1e-12)
    # eq. 8 by hand at the next point of the first feasible move
    m = int(np.flatnonzero(lat.succ[plane, state] >= 0)[0])
    nxt = lat.succ[plane, state, m]
    out = lat.succ[plane + 1, nxt]
    on_lattice = [
        0 <= nxt // lat.n_levels + dl < lat.n_lateral and 0 <= nxt % lat.n_levels + dv < lat.n_levels
        for dl, dv in lat.moves
    ]
    assert lat.safety[plane + 1, nxt] == pytest.approx(np.sum(out >= 0) / np.sum(on_lattice))


def test_hinder_factor_enters_only_with_threats():
    spec = load_terrain_spec("generated:2:41:100")
    p = ACO3DParams()
    threats = (Threat(tuple(spec.goal), 1500.0, 2.0),)
    lat = march_lattice(spec.terrain, spec.start, spec.goal, threats)
    nxt = np.maximum(lat.succ, 0)
    planes = np.arange(lat.n_planes - 1)[:, None, None] + 1
    z = 1.0 / (1.0 + lat.exposure[planes, nxt])  # Z of eq. 6 at the next point
    eta = heuristic(lat, p)
    np.testing.assert_allclose(eta, heuristic(lat, replace(p, w_hinder=0.0)) * z**p.w_hinder, rtol=1e-12)
    assert np.any((z < 1) & (eta > 0))  # the sniper sees some usable points
    # without threats w4 is 0 whatever it is set to
    free = march_lattice(spec.terrain, spec.start, spec.goal)
    np.testing.assert_array_equal(heuristic(free, p), heuristic(free, replace(p, w_hinder=5.0)))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"climb_weight": "x"}, "climb_weight"), ({"max_lateral": 1.5}, "max_lateral"), ({"max_grade_deg": None},
     "max_grade_deg"), ({"plane_spacing": -1.0}, "plane_spacing"), ({"target_height": -1.0}, "target_height"),
     ({"cliff_slope_deg": 95.0}, "cliff_slope_deg")],
)  # fmt: skip
def test_bad_march_models_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        MarchModel(**kwargs)


def test_band_polish_is_the_dp_when_the_band_covers_the_map_and_never_worse():
    from antmarch.planners.polish3d import band_polish

    spec = load_terrain_spec("generated:2:41:100")
    lat = march_lattice(spec.terrain, spec.start, spec.goal)
    colony = ACO3D(lat, SMALL).plan(np.random.default_rng(0))
    full, cost = band_polish(lat.succ, lat.cost, colony.states, lat.n_levels, lat.n_lateral)
    assert cost == pytest.approx(colony.optimal.cost, rel=1e-12)
    for width in (0, 1, 2, 4):
        states, c = band_polish(lat.succ, lat.cost, colony.states, lat.n_levels, width)
        assert c <= colony.cost * (1 + 1e-12) and c >= colony.optimal.cost * (1 - 1e-12)
        assert path_cost(lat, lat.path_points(states), spec.terrain) == pytest.approx(c, rel=1e-9)
        assert np.all(np.abs(states // lat.n_levels - colony.states // lat.n_levels) <= width)
    unchanged, c0 = band_polish(lat.succ, lat.cost, colony.states, lat.n_levels, 0)
    np.testing.assert_array_equal(unchanged, colony.states)
    # the seed's colony is untouched by default; with polish_width the colony's own cost is kept
    polished = ACO3D(lat, replace(SMALL, polish_width=2)).plan(np.random.default_rng(0))
    assert polished.extra["colony_cost"] == colony.cost and polished.cost <= colony.cost
    np.testing.assert_array_equal(polished.history, colony.history)
    assert ACO3DParams().polish_width == 0


def _two_snipers(spec):
    free = solve_dp(march_lattice(spec.terrain, spec.start, spec.goal)).path
    k = len(free)
    return (Threat(tuple(free[k // 3, :2]), 3000.0, 2.0), Threat(tuple(free[2 * k // 3, :2]), 3000.0, 2.0))


def test_march_colony_with_band_polish_is_within_two_percent_on_held_out_maps():
    """The aco_plus team's colony on 211 x 211 generated maps, two snipers on the free optimum:
    median gap <= 2% (colony alone ~4%)."""
    from antmarch.envs.mountain_march.planning import MARCH_PARAMS

    assert MARCH_PARAMS.polish_width > 0
    polish = MARCH_PARAMS
    gaps, alone = [], []
    for m in range(6, 11):
        spec = load_terrain_spec(f"generated:{m}")
        lat = march_lattice(spec.terrain, spec.start, spec.goal, _two_snipers(spec))
        assert lat.n_lateral >= 200 and lat.n_planes >= 150
        r = ACO3D(lat, polish).plan(np.random.default_rng(0))
        assert r.cost <= r.extra["colony_cost"]
        gaps.append(r.gap)
        alone.append(r.extra["colony_cost"] / r.optimal.cost - 1.0)
    assert np.median(gaps) <= 0.02
    assert np.median(gaps) < np.median(alone)
