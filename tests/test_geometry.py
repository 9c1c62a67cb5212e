"""Unit tests of the free-space geometry (points, segments, corners, clearance)."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from antmarch.planners import PlanError, free_space, path_length
from antmarch.planners.random_scenes import random_scene

SQUARE = np.array([[40.0, 40.0], [60.0, 40.0], [60.0, 60.0], [40.0, 60.0]])
BOUNDS = (0.0, 0.0, 100.0, 100.0)


@pytest.fixture(scope="module")
def free():
    return free_space([SQUARE], BOUNDS)


def test_path_length_sums_legs():
    assert path_length(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])) == pytest.approx(11.0, rel=1e-15)
    assert path_length(np.array([[1.0, 1.0]])) == 0.0


def test_points_inside_obstacle_or_outside_bounds_are_not_free(free):
    assert free.contains(np.array([10.0, 10.0]))
    assert not free.contains(np.array([50.0, 50.0]))
    assert not free.contains(np.array([150.0, 50.0]))
    assert not free.contains(np.array([-1.0, 50.0]))


def test_points_on_walls_are_free(free):
    assert free.contains(np.array([40.0, 50.0]))  # on an obstacle edge
    assert free.contains(np.array([60.0, 60.0]))  # on an obstacle corner
    assert free.contains(np.array([0.0, 30.0]))  # on the border


@pytest.mark.parametrize(
    ("a", "b", "expected"),
    [
        ((10, 50), (90, 50), False),  # straight through the square
        ((10, 10), (90, 10), True),  # well below it
        ((40, 40), (60, 60), False),  # the diagonal, corner to corner, inside
        ((40, 40), (60, 40), True),  # along its bottom edge
        ((30, 40), (70, 40), True),  # along the edge and beyond both corners
        ((20, 80), (80, 20), False),  # across the square through its centre
        ((30, 70), (70, 30), False),  # corner-cutting chord
        ((20, 60), (80, 60), True),  # along the top edge
        ((50, 70), (70, 50), True),  # touching the corner (60, 60) from outside
        ((10, 10), (110, 10), False),  # leaves the bounds
    ],
)
def test_segment_free(free, a, b, expected):
    assert free.segment_free(np.array(a, float), np.array(b, float)) is expected


def test_segment_free_agrees_with_shapely_on_random_segments(free):
    rng = np.random.default_rng(3)
    inner = Polygon(SQUARE)
    for _ in range(300):
        a, b = rng.uniform(0, 100, (2, 2))
        from shapely.geometry import LineString

        line = LineString([a, b])
        enters = line.intersection(inner).length > 1e-9
        assert free.segment_free(a, b) is (not enters)


def test_corners_that_jut_into_free_space(free):
    corners = free.ring_xy[free.reflex_vertices()]
    # the 4 corners of the square obstacle; the border's corners are convex for the free space
    assert sorted(map(tuple, corners.tolist())) == sorted(map(tuple, SQUARE.tolist()))


def test_path_free_checks_every_leg(free):
    assert free.path_free(np.array([[10.0, 10.0], [10.0, 90.0], [90.0, 90.0]]))
    assert not free.path_free(np.array([[10.0, 10.0], [10.0, 50.0], [90.0, 50.0]]))


def test_clearance_grows_obstacles_and_shrinks_the_border():
    c = 5.0
    fs = free_space([SQUARE], BOUNDS, clearance=c)
    square = Polygon(SQUARE)
    assert not fs.contains(np.array([50.0, 63.0]))  # 3 above the square
    assert fs.contains(np.array([50.0, 65.5]))
    assert not fs.contains(np.array([2.0, 50.0]))  # too near the border
    # every vertex of the grown obstacles keeps the clearance, and so does every edge point
    ring = fs.ring_xy
    for p in ring:
        assert square.distance(Point(p)) >= c * (1 - 1e-9)
    edge_mid = 0.5 * (ring + np.roll(ring, -1, axis=0))
    for p in edge_mid:
        assert square.distance(Point(p)) >= c * (1 - 1e-9)


def test_clearance_keeps_a_valid_start_reachable():
    c = 5.0
    # exactly at the clearance from the corner (60, 60), diagonally: inside the polygonal buffer
    s = np.array([60.0, 60.0]) + c / np.sqrt(2) * np.array([1.0, 1.0]) * 1.0000001
    fs = free_space([SQUARE], BOUNDS, clearance=c, keep=[s])
    assert fs.contains(s)


def test_bad_inputs_name_the_argument():
    with pytest.raises(PlanError, match="bounds"):
        free_space([SQUARE], (0, 0, -1, 10))
    with pytest.raises(PlanError, match=r"polygons\[0\]"):
        free_space([np.array([[0.0, 0.0], [1.0, 1.0]])], BOUNDS)
    with pytest.raises(PlanError, match="clearance"):
        free_space([SQUARE], BOUNDS, clearance=-1.0)
    with pytest.raises(PlanError, match="clearance"):
        free_space([SQUARE], BOUNDS, clearance=60.0)
    with pytest.raises(PlanError, match=r"polygons\[0\]"):
        free_space([np.array([[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]])], BOUNDS)


def test_obstacle_touching_the_border():
    wall = np.array([[0.0, 40.0], [30.0, 40.0], [30.0, 60.0], [0.0, 60.0]])
    fs = free_space([wall], BOUNDS)
    assert not fs.contains(np.array([10.0, 50.0]))
    assert fs.segment_free(np.array([10.0, 20.0]), np.array([60.0, 50.0]))
    assert not fs.segment_free(np.array([10.0, 20.0]), np.array([10.0, 80.0]))
    corners = {tuple(p) for p in fs.ring_xy[fs.reflex_vertices()].tolist()}
    assert corners == {(30.0, 40.0), (30.0, 60.0)}


@pytest.mark.parametrize("seed", range(5))
def test_mitre_corners_keep_the_clearance(seed):
    """A mitred clearance keeps the whole clearance from every obstacle, corners included, with fewer vertices.

    The round join's polygon keeps 98-99.3% of it on these scenes (GEOS spreads a corner's arc
    over segments of its own choosing).
    """
    polygons, bounds, _, _ = random_scene(seed, 6)
    kept = {}
    for join in ("round", "mitre"):
        free = free_space(polygons, bounds, 2.0, join=join)
        kept[join] = min(free.region.distance(Polygon(p)) for p in polygons)
    assert kept["mitre"] >= 2.0 * (1 - 1e-9)
    assert kept["round"] >= 2.0 * 0.97
    rings = {j: len(free_space(polygons, bounds, 2.0, join=j).ring_xy) for j in ("round", "mitre")}
    assert rings["mitre"] < rings["round"] / 2
    with pytest.raises(PlanError, match="clearance_join"):
        free_space(polygons, bounds, 2.0, join="square")
