"""Line of sight, viewsheds and exposure over hand-built terrains."""

import numpy as np
import pytest

from antmarch.planners.terrain import Terrain
from antmarch.planners.threats import (
    Threat,
    ThreatError,
    exposure,
    exposure_raster,
    hinder_factor,
    line_of_sight,
    viewshed,
    visible,
)


def ridge_terrain(ridge_height: float = 100.0) -> Terrain:
    """Flat ground at 0 m with a north-south ridge along x = 100 m (column 10)."""
    h = np.zeros((11, 21))
    h[:, 10] = ridge_height
    return Terrain(h, 10.0)


def test_ridge_hides_the_far_side():
    t = ridge_terrain()
    sniper = Threat((0.0, 50.0), range=1000.0, hinder_strength=2.0)
    xs = np.array([20.0, 90.0, 100.0, 110.0, 150.0, 200.0])
    seen = visible(t, sniper, xs, np.full(6, 50.0))
    assert seen.tolist() == [True, True, True, False, False, False]


def test_low_ridge_hides_nothing_when_the_sniper_looks_over_it():
    t = ridge_terrain(ridge_height=1.0)
    sniper = Threat((0.0, 50.0), range=1000.0, hinder_strength=1.0, eye_height=5.0)
    assert visible(t, sniper, np.array([150.0, 200.0]), np.array([50.0, 50.0])).all()


def test_line_of_sight_both_ways_and_over_the_crest():
    t = ridge_terrain()
    assert not line_of_sight(t, (0.0, 50.0, 2.0), (200.0, 50.0, 2.0))
    assert not line_of_sight(t, (200.0, 50.0, 2.0), (0.0, 50.0, 2.0))
    # High enough on both sides, the line passes above the 100 m crest.
    assert line_of_sight(t, (0.0, 50.0, 150.0), (200.0, 50.0, 150.0))
    # Parallel to the ridge, on one side, nothing is in the way.
    assert line_of_sight(t, (50.0, 0.0, 1.0), (50.0, 100.0, 1.0))


def test_range_limits_exposure():
    t = Terrain(np.zeros((11, 11)), 10.0)
    sniper = Threat((0.0, 0.0), range=50.0, hinder_strength=3.0)
    e = exposure(t, [sniper], np.array([30.0, 40.0, 60.0]), np.array([0.0, 30.0, 0.0]))
    assert e.tolist() == [3.0, 3.0, 0.0]
    assert hinder_factor(e).tolist() == [0.25, 0.25, 1.0]


def test_viewshed_is_cached_and_matches_pointwise_exposure():
    t = ridge_terrain()
    a = Threat((0.0, 50.0), range=1000.0, hinder_strength=2.0)
    b = Threat((200.0, 20.0), range=80.0, hinder_strength=0.5)
    vs = viewshed(t, a)
    assert viewshed(t, a) is vs
    assert not vs.flags.writeable
    assert vs[:, :11].all() and not vs[:, 11:].any()
    raster = exposure_raster(t, [a, b])
    rows, cols = np.divmod(np.arange(11 * 21), 21)
    xs, ys = t.node_xy(rows, cols)
    assert np.array_equal(raster.ravel(), exposure(t, [a, b], xs, ys))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"position": (0.0, float("nan")), "range": 10.0, "hinder_strength": 1.0}, "position"),
        ({"position": (0.0, 0.0), "range": 0.0, "hinder_strength": 1.0}, "range"),
        ({"position": (0.0, 0.0), "range": 10.0, "hinder_strength": -1.0}, "hinder_strength"),
        ({"position": (0.0, 0.0), "range": 10.0, "hinder_strength": 1.0, "eye_height": "x"}, "eye_height"),
    ],
)
def test_bad_threats_name_the_field(kwargs, field):
    with pytest.raises(ThreatError, match=field):
        Threat(**kwargs)


def test_threat_off_the_map_is_an_error():
    t = ridge_terrain()
    with pytest.raises(ThreatError, match="position"):
        exposure(t, [Threat((-5.0, 0.0), 10.0, 1.0)], np.array([0.0]), np.array([0.0]))
