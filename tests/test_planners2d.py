"""The 2D planners on the station (the seed's experiment), on a corridor scene and random scenes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _scenes2d import PINCHED, enters_obstacle, scenes
from hypothesis import HealthCheck, given, settings
from shapely.geometry import LineString, Polygon

from antmarch.envs import load_scene
from antmarch.planners import (
    METHODS_2D,
    BasicACOParams,
    ImprovedACOParams,
    LinkPoints,
    PlanError,
    PlusACOParams,
    Problem2D,
    book_fractions,
    even_fractions,
    guide_points,
    path_length,
    plan_2d,
    prepare_2d,
)
from antmarch.planners.random_scenes import BOUNDS, random_scene

DATA = Path(__file__).parent / "data"
SEEDS = range(20)
BOOK_PATH = [[20, 180], [60, 180], [90, 160], [110, 150], [110, 90], [120, 70], [140, 90], [160, 90]]


@pytest.fixture(scope="module")
def station():
    return Problem2D.from_scene(load_scene("station"))


@pytest.fixture(scope="module")
def station_runs(station):
    return {
        "aco_basic": [station.solve("aco_basic", seed=s) for s in SEEDS],
        "aco_improved": [station.solve("aco_improved", seed=s) for s in SEEDS],
        "aco_plus": [station.solve("aco_plus", seed=s) for s in SEEDS],
    }


def _assert_sound(result, polygons):
    assert result.path.ndim == 2 and result.path.shape[1] == 2
    assert result.length == pytest.approx(path_length(result.path), rel=1e-9)
    assert not enters_obstacle(result.path, polygons)


def test_dijkstra_is_the_books_path_with_its_true_length(station):
    r = station.solve("dijkstra")
    np.testing.assert_array_equal(r.path, np.array(BOOK_PATH, dtype=float))
    assert r.length == path_length(np.array(BOOK_PATH, dtype=float))  # all 7 legs
    assert len(r.extras["leg_lengths"]) == 7
    # the seed's 181 m is the textbook's sum without the last two legs
    assert r.extras["book_length"] == pytest.approx(181, abs=0.5)
    assert r.extras["book_length"] == pytest.approx(sum(r.extras["leg_lengths"][:5]), rel=1e-12)
    _assert_sound(r, station.polygons)


def test_optimal_on_station(station):
    r = station.optimal
    _assert_sound(r, station.polygons)
    # S touches A's top corner on the way to (100, 140), then C's corner (140, 100)
    assert r.length == pytest.approx(
        np.hypot(80, 40) + np.hypot(40, 40) + np.hypot(20, 10),
        rel=1e-12,
    )


def test_basic_aco_reaches_the_optimum_of_its_point_set(station_runs, station):
    runs = station_runs["aco_basic"]
    hits = sum(abs(r.length - r.point_set_optimum) <= 1e-9 * r.length for r in runs)
    assert hits >= 19
    for r in runs:
        assert r.length >= r.point_set_optimum - 1e-9
        assert r.link_sequence == tuple(i - 1 for i in station.graph.dijkstra()[1:-1])
        assert len(r.history) == BasicACOParams().n_iterations
        assert np.all(np.diff(r.history) <= 0)
        assert r.history[r.best_iteration - 1] == r.history[-1]
        _assert_sound(r, station.polygons)
    # the seed reports 174 m for the basic colony
    assert np.median([r.length for r in runs]) == pytest.approx(174, abs=1.0)


@pytest.mark.parametrize("method", ["aco_improved", "aco_plus"])
def test_both_colonies_beat_basic_in_every_seed(station_runs, station, method):
    basic = station_runs["aco_basic"]
    runs = station_runs[method]
    for b, i in zip(basic, runs):
        assert i.length < b.length
        assert i.gap_to_optimal is not None and i.gap_to_optimal >= -1e-12
        assert i.optimal_length == pytest.approx(station.optimal.length, rel=1e-12)
        assert i.length >= i.point_set_optimum - 1e-9
        assert np.all(np.diff(i.history) <= 0) and i.history[i.best_iteration - 1] == i.history[-1]
        _assert_sound(i, station.polygons)
    assert len(runs[0].history) == 100


def test_improved_colony_is_the_seeds(station_runs, station):
    """Dijkstra's link sequence, eq. 1's points, roulette: it searches (the best is not found at once)."""
    runs = station_runs["aco_improved"]
    dijkstra = tuple(i - 1 for i in station.graph.dijkstra()[1:-1])
    assert all(r.link_sequence == dijkstra for r in runs)
    # roulette only: the best length falls over the iterations in (nearly) every seed
    assert np.mean([r.history[0] > r.history[-1] for r in runs]) >= 0.9
    assert np.median([r.best_iteration for r in runs]) > 5
    # the seed reports 172.5 m at iteration 20; the station's optimum (168.37 m) is below it
    at_20 = np.median([r.history[19] for r in runs])
    assert station.optimal.length <= at_20 <= 172.5


def test_station_is_easy_for_the_plus_colony(station_runs, station):
    """The direction rule alone is the optimum on the station: aco_plus has it at iteration 1."""
    points = station.link_points("aco_improved")
    guided = path_length(points.path(0, guide_points(points)[0, : points.nlinks[0]]))
    assert guided == pytest.approx(station.optimal.length, rel=1e-9)
    assert all(r.length == pytest.approx(station.optimal.length, rel=1e-9) for r in station_runs["aco_plus"])


def _greedy_gaps(problem):
    """Gaps of one greedy ant of each colony to its own point-set optimum."""
    from antmarch.planners import point_set_optimum

    pts = problem.link_points("aco_improved")
    guided = path_length(pts.path(0, guide_points(pts)[0, : pts.nlinks[0]]))
    improved = guided / point_set_optimum(pts)[0] - 1
    one = problem.solve(
        "aco_plus", seed=0, params=PlusACOParams(n_ants=1, n_iterations=1, q0=1.0), with_optimum=False
    )
    return improved, one.gap_to_point_set


@pytest.fixture(scope="module")
def hard_scenes():
    """Generated scenes where a single greedy ant of either colony is >= 3% above its point-set optimum."""
    chosen = []
    for k in range(60):
        problem = prepare_2d(*random_scene(k, 6))
        if min(_greedy_gaps(problem)) >= 0.03:
            chosen.append(problem)
        if len(chosen) == 3:
            break
    assert len(chosen) == 3
    return chosen


def _assert_converges(runs):
    """The best length falls over the iterations, in most runs and on the median."""
    first = np.array([r.history[0] for r in runs])
    final = np.array([r.history[-1] for r in runs])
    for r in runs:
        assert np.all(np.diff(r.history) <= 0)
        assert r.length == pytest.approx(r.history[-1], rel=1e-9)
    assert np.mean(final < first) >= 0.9
    assert np.median(final / first) < 0.99
    assert np.median([r.best_iteration for r in runs]) > 1
    return np.array([r.gap_to_point_set for r in runs])


# Generated scenes (random_scene(k, n_obstacles)) whose Dijkstra corridor has at most
# SHORT_CORRIDOR_LINKS links and where a greedy ant of either colony is >= 3% above the
# point-set optimum: all such scenes among k < 150 for 2, 3, 4 and 6 obstacles.
SHORT_CORRIDOR_SCENES = [(2, 56), (3, 5), (3, 17), (3, 124), (4, 99), (6, 23), (6, 129)]
SHORT_CORRIDOR_LINKS = 5
# Yan's colony needs more iterations than the default 100 there (at 20 x 100: 96% of runs
# within 0.5% on 4 links, 95% on 5); both colonies run this budget in the test
SHORT_CORRIDOR_BUDGET = {"n_ants": 20, "n_iterations": 500}


@pytest.fixture(scope="module")
def short_corridor_scenes():
    problems = [prepare_2d(*random_scene(k, n)) for n, k in SHORT_CORRIDOR_SCENES]
    for p in problems:
        assert min(_greedy_gaps(p)) >= 0.03
        assert p.link_points("aco_improved").nlinks[0] <= SHORT_CORRIDOR_LINKS
    return problems


@pytest.mark.parametrize("method", ["aco_improved", "aco_plus"])
def test_both_colonies_converge_on_short_corridors(short_corridor_scenes, method):
    params = (ImprovedACOParams if method == "aco_improved" else PlusACOParams)(**SHORT_CORRIDOR_BUDGET)
    runs = [
        p.solve(method, seed=s, params=params, with_optimum=False)
        for p in short_corridor_scenes
        for s in SEEDS
    ]
    gaps = _assert_converges(runs)
    assert np.mean(gaps <= 0.005) >= 0.95


def test_plus_colony_converges_on_long_corridors(hard_scenes):
    """Corridors of 9, 8 and 5 links: ours ends within 0.5% of the point-set optimum in >= 95% of runs (20 x 100)."""
    runs = [p.solve("aco_plus", seed=s, with_optimum=False) for p in hard_scenes for s in SEEDS]
    assert np.mean(_assert_converges(runs) <= 0.005) >= 0.95


# Yan's colony as the seed writes it, on the same corridors (9, 8 and 5 links), 20 x 100: 30% of the 60
# runs end within 0.5% (measured); 20 x 2000 reaches 37%. Eq. 2 on every point an ant takes
# and eq. 3 once an iteration hold the pheromone of a point at ~3 tau0, so the roulette's
# chance of the optimal point stays ~1-20% on each link and the colony never concentrates.
YAN_LONG_CORRIDOR_WITHIN_HALF_PERCENT = 0.2
# The same rules with a 100x lower starting pheromone (tau0_rel, where the seed gives no
# value) lift that ceiling: 98% of the runs within 0.5% at 20 x 500 (measured).
YAN_LOW_TAU0 = {"n_ants": 20, "n_iterations": 500, "tau0_rel": 0.0007}
YAN_LOW_TAU0_WITHIN_HALF_PERCENT = 0.9


def test_yan_colony_on_long_corridors_is_held_by_its_pheromone_ceiling(hard_scenes):
    runs = [p.solve("aco_improved", seed=s, with_optimum=False) for p in hard_scenes for s in SEEDS]
    gaps = _assert_converges(runs)
    assert np.mean(gaps <= 0.005) >= YAN_LONG_CORRIDOR_WITHIN_HALF_PERCENT
    assert np.median(gaps) <= 0.03
    low = ImprovedACOParams(**YAN_LOW_TAU0)
    runs = [
        p.solve("aco_improved", seed=s, params=low, with_optimum=False) for p in hard_scenes for s in SEEDS
    ]
    assert np.mean(_assert_converges(runs) <= 0.005) >= YAN_LOW_TAU0_WITHIN_HALF_PERCENT


@pytest.mark.slow
def test_same_seed_same_result_in_another_process(station):
    import subprocess
    import sys

    code = (
        "import json\n"
        "from antmarch.envs import load_scene\n"
        "from antmarch.planners import Problem2D\n"
        "p = Problem2D.from_scene(load_scene('station'))\n"
        "print(json.dumps({m: p.solve(m, seed=11).to_dict() for m in ('aco_basic', 'aco_improved', 'aco_plus')}))\n"
    )
    there = json.loads(
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    )
    for method in ("aco_basic", "aco_improved", "aco_plus"):
        here = station.solve(method, seed=11)
        assert there[method]["path"] == here.path.tolist()
        assert there[method]["history"] == here.history.tolist()
        assert there[method]["best_iteration"] == here.best_iteration
    # and the seed matters: another one changes the basic colony's course
    assert station.solve("aco_basic", seed=12).history.tolist() != there["aco_basic"]["history"]


def test_same_seed_same_result(station):
    a = station.solve("aco_improved", seed=7)
    b = station.solve("aco_improved", seed=7)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.history, b.history)
    c = station.solve("aco_basic", rng=np.random.default_rng(3))
    d = station.solve("aco_basic", seed=3)
    np.testing.assert_array_equal(c.history, d.history)


def test_plus_leaves_a_worse_dijkstra_corridor():
    scene = load_scene(str(DATA / "corridor_scene.json"))
    problem = Problem2D.from_scene(scene)
    dijkstra = problem.solve("dijkstra")
    opt = problem.optimal.length
    basic = problem.solve("aco_basic", seed=0)
    # the Dijkstra corridor holds no path within 5% of the optimum: the basic colony is stuck
    assert basic.point_set_optimum > 1.05 * opt
    for seed in range(10):
        r = problem.solve("aco_plus", seed=seed)
        assert r.length <= 1.01 * opt
        assert r.link_sequence != dijkstra.link_sequence
        _assert_sound(r, scene.polygons)


def test_optimal_matches_pyvisgraph():
    import pyvisgraph  # in the test extra, with tqdm, which it imports undeclared

    for seed in range(6):
        polygons, _, s, t = random_scene(seed, 5)
        # pyvisgraph knows no border: keep the border out of the way
        big = (-400.0, -400.0, 600.0, 600.0)
        ours = plan_2d(polygons, big, s, t, "optimal").length
        g = pyvisgraph.VisGraph()
        g.build([[pyvisgraph.Point(*p) for p in poly] for poly in polygons], workers=1, status=False)
        path = g.shortest_path(pyvisgraph.Point(*s), pyvisgraph.Point(*t))
        theirs = path_length(np.array([[p.x, p.y] for p in path]))
        assert ours == pytest.approx(theirs, rel=1e-9)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes)
def test_random_scenes_all_methods_sound(scene):
    polygons, _, start, goal = scene
    problem = prepare_2d(polygons, BOUNDS, start, goal)
    opt = problem.optimal.length
    small_basic = BasicACOParams(n_ants=5, n_iterations=30)
    small_improved = ImprovedACOParams(n_ants=8, n_iterations=20)
    small_plus = PlusACOParams(n_ants=8, n_iterations=20)
    for method in METHODS_2D:
        params = {"aco_basic": small_basic, "aco_improved": small_improved, "aco_plus": small_plus}.get(
            method
        )
        r = problem.solve(method, seed=1, params=params)
        _assert_sound(r, polygons)
        np.testing.assert_array_equal(r.path[0], start)
        np.testing.assert_array_equal(r.path[-1], goal)
        assert r.length >= opt * (1 - 1e-9)
        if r.point_set_optimum is not None:  # no colony beats the exact optimum of its own points
            assert r.length >= r.point_set_optimum * (1 - 1e-9) and r.point_set_optimum >= opt * (1 - 1e-9)


@pytest.mark.parametrize("name", sorted(PINCHED))
def test_all_methods_where_rings_pinch(name):
    polygons = [np.array(p) for p in PINCHED[name]]
    problem = prepare_2d(polygons, BOUNDS, (10.0, 10.0), (190.0, 20.0))
    opt = problem.optimal.length
    for method in METHODS_2D:
        r = problem.solve(method, seed=0)
        _assert_sound(r, polygons)
        assert r.length >= opt * (1 - 1e-9)


def test_start_on_the_goal_is_a_zero_length_path(station):
    problem = prepare_2d(station.polygons, station.bounds, (20.0, 180.0), (20.0, 180.0))
    for method in METHODS_2D:
        r = problem.solve(method, seed=0)
        np.testing.assert_array_equal(r.path, [[20.0, 180.0], [20.0, 180.0]])
        assert r.length == 0.0 and r.gap_to_optimal == 0.0, method


def test_clearance_keeps_paths_away_from_walls():
    scene = load_scene("station")
    c = 4.0
    problem = Problem2D.from_scene(scene, clearance=c)
    base = Problem2D.from_scene(scene).optimal.length
    shapes = [Polygon(p) for p in scene.polygons]
    for method in METHODS_2D:
        r = problem.solve(method, seed=0)
        assert r.length == pytest.approx(path_length(r.path), rel=1e-9)
        assert r.length >= problem.optimal.length * (1 - 1e-9)
        line = LineString(r.path)
        assert min(s.distance(line) for s in shapes) >= c * (1 - 1e-6), method
    assert problem.optimal.length > base


def test_clearance_with_the_books_links():
    scene = load_scene("station")
    problem = Problem2D.from_scene(scene, clearance=2.0)
    assert problem.graph.given
    shapes = [Polygon(p) for p in scene.polygons]
    for method in ("dijkstra", "aco_basic", "aco_improved", "aco_plus"):
        r = problem.solve(method, seed=0)
        line = LineString(r.path)
        assert min(s.distance(line) for s in shapes) >= 2.0 * (1 - 1e-6), method


def test_bad_arguments_name_themselves(station):
    with pytest.raises(PlanError, match="method"):
        station.solve("astar")
    with pytest.raises(PlanError, match="params"):
        station.solve("aco_basic", seed=0, params=ImprovedACOParams())
    with pytest.raises(PlanError, match="start"):
        plan_2d(station.polygons, station.bounds, (60, 140), (160, 90), "optimal")
    with pytest.raises(PlanError, match="goal"):
        plan_2d(station.polygons, station.bounds, (20, 180), (np.nan, 90), "optimal")
    with pytest.raises(ValueError, match="n_ants"):
        BasicACOParams(n_ants=0)
    with pytest.raises(ValueError, match="zeta"):
        ImprovedACOParams(zeta=-1.0)
    with pytest.raises(ValueError, match="q0"):
        PlusACOParams(q0=1.5)
    with pytest.raises(PlanError, match="params: aco_plus takes PlusACOParams"):
        station.solve("aco_plus", seed=0, params=ImprovedACOParams())
    with pytest.raises(ValueError, match="tau0_rel"):
        ImprovedACOParams(tau0_rel=0)
    with pytest.raises(ValueError, match="tau0: expected a number > 0, got 0"):
        BasicACOParams(tau0=0)
    with pytest.raises(ValueError, match="guide_floor"):
        PlusACOParams(guide_floor="high")
    with pytest.raises(PlanError, match=r"polygons\[0\]: expected a \(k, 2\) array of numbers"):
        plan_2d([[[0, 0], [1, "a"], [1, 1]]], (0, 0, 10, 10), (5, 5), (6, 6), "optimal")
    with pytest.raises(PlanError, match="bounds"):
        plan_2d([], (0, 0, "x", 10), (5, 5), (6, 6), "optimal")
    with pytest.raises(PlanError, match="start: expected a finite"):
        plan_2d([], (0, 0, 10, 10), "ab", (6, 6), "optimal")


def test_result_to_dict_has_the_contract_keys(station):
    d = station.solve("aco_improved", seed=0).to_dict()
    for key in (
        "length",
        "path",
        "elapsed_s",
        "best_iteration",
        "history",
        "gap_to_optimal",
        "gap_to_point_set",
    ):
        assert key in d
    assert isinstance(d["path"], list) and isinstance(d["history"], list)


def test_the_obstacle_check_can_fail(station):
    through_a = np.array([[20.0, 180.0], [70.0, 140.0], [160.0, 90.0]])
    assert enters_obstacle(through_a, station.polygons)
    along_edge = np.array([[20.0, 180.0], [60.0, 160.0], [100.0, 140.0]])
    assert not enters_obstacle(along_edge, station.polygons)


@pytest.mark.parametrize(("length", "segments"), [(21.0, 8), (18.5, 6), (3.0, 2), (1.0, 2), (30.0, 10)])
def test_eq1_even_division(length, segments):
    # zeta = 3: Int(21 / 3) = 7 is odd, so 8 segments; Int(18.5 / 3) = 6 is even, so 6
    f = even_fractions(length, 3.0)
    np.testing.assert_allclose(f, np.arange(segments + 1) / segments, rtol=0, atol=1e-15)
    assert f[0] == 0.0 and f[-1] == 1.0  # both end points: the path may turn on a corner


def test_textbook_points_and_defaults():
    np.testing.assert_allclose(book_fractions(123.0), np.arange(1, 11) / 10)  # h = j/10, j = 1..10
    p = BasicACOParams()
    assert (p.n_ants, p.n_iterations, p.q0, p.rho_local, p.tau0, p.rho_global, p.eta_power) == (
        10, 500, 0.8, 0.1, 0.0003, 0.1, 2.0
    )  # fmt: skip


def _one_link(passable_from_s):
    """S = (0, 0), T = (10, 0), one link from (5, -5) to (5, 5) split into 10 points."""
    frac = np.arange(11) / 10.0
    a, b = np.array([5.0, -5.0]), np.array([5.0, 5.0])
    pts = (a + frac[:, None] * (b - a))[None, None]
    passable = np.zeros((1, 2, 11, 11), dtype=bool)
    passable[0, 0, 0, :] = passable_from_s
    passable[0, 1, :, 0] = True
    return LinkPoints(
        sequences=((0,),), pts=pts, frac=frac[None, None], npts=np.array([[11]]), nlinks=np.array([1]),
        start=np.array([0.0, 0.0]), goal=np.array([10.0, 0.0]), passable=passable,
        trusted=np.array([[False, False]]),
    )  # fmt: skip


def test_direction_rule_takes_the_point_nearest_the_crossing_of_st():
    # line ST crosses the link at O = (5, 0), which is division point 5
    assert guide_points(_one_link(np.ones(11, dtype=bool)))[0, 0] == 5
    # not passable from S: the next nearest to O that is (6 and 4 tie at 1 m; the lower index wins)
    blocked = np.ones(11, dtype=bool)
    blocked[5] = False
    assert guide_points(_one_link(blocked))[0, 0] == 4
    blocked[4] = False
    assert guide_points(_one_link(blocked))[0, 0] == 6


def test_guided_pheromone_peaks_at_the_guide_point():
    from antmarch.planners.aco2d import _guided_pheromone

    points = _one_link(np.ones(11, dtype=bool))
    tau = _guided_pheromone(points.frac, points.npts, guide_points(points), 1.0, 0.5)[0, 0]
    assert tau[5] == 1.0 and tau[0] == tau[10] == 0.5
    assert np.all(np.diff(tau[:6]) > 0) and np.all(np.diff(tau[5:]) < 0)


def test_improved_heuristic_is_the_direction_rule():
    from antmarch.planners.aco2d import _direction_eta, direction_distances

    points = _one_link(np.ones(11, dtype=bool))
    # O = (5, 0) is point 5; the points are 1 m apart
    np.testing.assert_allclose(direction_distances(points)[0, 0], np.abs(np.arange(11) - 5.0), atol=1e-12)
    eta = _direction_eta(points, 1.0, 1.0)[0, 0]
    assert np.argmax(eta) == 5 and eta[5] == 1.0 and eta[4] == eta[6] == 0.5
