"""Terrain geometry, slope, cliffs, the safety factor, and the terrain sources and loaders."""

import numpy as np
import pytest
from antmarch.planners.terrain import Terrain, TerrainError, segment_hits_mask
from hypothesis import given, settings
from hypothesis import strategies as st


def test_bilinear_height_is_exact_on_a_plane_and_at_nodes():
    rows, cols = np.mgrid[0:5, 0:7]
    h = 3.0 * cols * 10 + 2.0 * rows * 10 + 7.0  # z = 3x + 2y + 7 with 10 m cells
    t = Terrain(h, 10.0, origin=(100.0, -50.0))
    rng = np.random.default_rng(0)
    x = rng.uniform(100.0, 160.0, 50)
    y = rng.uniform(-50.0, -10.0, 50)
    np.testing.assert_allclose(t.height_at(x, y), 3.0 * (x - 100.0) + 2.0 * (y + 50.0) + 7.0)
    xs, ys = t.node_xy(rows.ravel(), cols.ravel())
    np.testing.assert_array_equal(t.height_at(xs, ys), h.ravel())
    np.testing.assert_allclose(t.slope_deg, np.degrees(np.arctan(np.hypot(3.0, 2.0))))


def test_height_outside_the_map_is_an_error():
    t = Terrain(np.zeros((3, 3)), 1.0)
    with pytest.raises(TerrainError, match="outside"):
        t.height_at(np.array([2.5]), np.array([0.0]))


def test_cliff_mask_and_safety_factor():
    h = np.zeros((9, 9))
    h[:, 5:] = 50.0  # a 50 m step between columns 4 and 5, 10 m cells
    t = Terrain(h, 10.0)
    cliff = t.cliff_mask(35.0)
    assert cliff[:, 4:6].all() and not cliff[:, :4].any() and not cliff[:, 6:].any()
    assert t.cliff_mask(35.0) is cliff
    s = t.safety_factor(radius_cells=1, limit_deg=35.0)
    assert s[4, 0] == 1.0 and s[4, 4] == 0.0
    assert s[4, 3] == pytest.approx(2.0 / 3.0)  # one of its three columns is cliff
    assert s[0, 0] == 1.0  # the window is cut to the map
    assert t.segment_crosses_cliff((0.0, 0.0), (30.0, 80.0)) is False
    assert t.segment_crosses_cliff((0.0, 0.0), (80.0, 80.0)) is True


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    a=st.tuples(st.floats(0, 90), st.floats(0, 60)),
    b=st.tuples(st.floats(0, 90), st.floats(0, 60)),
)
def test_supercover_walk_finds_every_cell_a_dense_sampling_finds(seed, a, b):
    mask = np.random.default_rng(seed).random((7, 10)) < 0.15
    t = Terrain(np.zeros((7, 10)), 10.0)
    ts = np.linspace(0.0, 1.0, 2001)
    xs = a[0] + ts * (b[0] - a[0])
    ys = a[1] + ts * (b[1] - a[1])
    r, c = t.nearest_node(xs, ys)
    dense_hit = bool(mask[r, c].any())
    walk_hit = bool(segment_hits_mask(mask, 10.0, 0.0, 0.0, a[0], a[1], b[0], b[1]))
    if dense_hit:
        assert walk_hit


def test_supercover_walk_misses_cells_off_the_segment():
    mask = np.zeros((5, 5), bool)
    mask[0, 4] = True
    assert not segment_hits_mask(mask, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0)
    assert segment_hits_mask(mask, 1.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.2)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"heights": np.array([[0.0, np.nan], [0.0, 0.0]]), "cell_size": 1.0}, "heights"),
        ({"heights": np.zeros(4), "cell_size": 1.0}, "heights"),
        ({"heights": np.zeros((1, 5)), "cell_size": 1.0}, "heights"),
        ({"heights": np.zeros((3, 3)), "cell_size": 0.0}, "cell_size"),
        ({"heights": np.zeros((3, 3)), "cell_size": -2.0}, "cell_size"),
        ({"heights": np.zeros((3, 3)), "cell_size": 1.0, "origin": (0.0,)}, "origin"),
    ],
)
def test_bad_terrains_name_the_field(kwargs, field):
    with pytest.raises(TerrainError, match=field):
        Terrain(**kwargs)


def test_terrain_heights_are_a_read_only_copy():
    src = np.zeros((3, 3))
    t = Terrain(src, 1.0)
    src[0, 0] = 5.0
    assert t.heights[0, 0] == 0.0
    with pytest.raises(ValueError):
        t.heights[0, 0] = 1.0
