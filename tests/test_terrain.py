"""Terrain geometry, slope, cliffs, the safety factor, and the terrain sources and loaders."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from antmarch.envs.terrains import TerrainSpec, generate_terrain, load_terrain, load_terrain_spec
from antmarch.planners.terrain import Terrain, TerrainError, segment_hits_mask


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


def test_slope_at_and_downsample():
    rows, cols = np.mgrid[0:9, 0:9]
    h = 0.5 * cols * 10.0  # a 1:2 ramp along x with 10 m cells
    t = Terrain(h, 10.0, origin=(5.0, 5.0))
    np.testing.assert_allclose(
        t.slope_at(np.array([5.0, 47.5]), np.array([5.0, 60.0])), np.degrees(np.arctan(0.5))
    )
    coarse = t.downsample(4)
    assert coarse.shape == (3, 3) and coarse.cell_size == 40.0 and coarse.origin == t.origin
    np.testing.assert_array_equal(coarse.heights, h[::4, ::4])
    np.testing.assert_allclose(coarse.height_at(np.array([45.0]), np.array([5.0])), t.height_at(45.0, 5.0))
    with pytest.raises(TerrainError, match="factor: 3 does not divide"):
        t.downsample(3)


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


# ---------------------------------------------------------------------- sources and loaders


def test_paper_terrain_is_built_in_with_the_book_endpoints():
    spec = load_terrain_spec("paper")
    t = spec.terrain
    assert t.shape == (21, 21) and t.cell_size == 1000.0
    assert t.heights[0, 0] == 2000.0 and t.heights[12, 2] == 0.0
    assert spec.start == (1000.0, 10000.0) and spec.goal == (21000.0, 8000.0)
    # World x / 1000 is the book's 1-based column: node (row 9, column 0) is the start.
    assert t.height_at(1000.0, 10000.0) == t.heights[9, 0]


def test_generator_is_seeded_and_sized():
    a = generate_terrain(5, size=211, cell_size=100.0)
    b = generate_terrain(5, size=211, cell_size=100.0)
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, generate_terrain(6, size=211).heights)
    assert a.shape == (211, 211) and a.extent == (0.0, 0.0, 21000.0, 21000.0)
    spec = load_terrain_spec("generated:5:33:50")
    assert spec.terrain.shape == (33, 33) and spec.terrain.cell_size == 50.0
    assert spec.terrain.contains(*spec.start) and spec.terrain.contains(*spec.goal)
    with pytest.raises(TerrainError, match="generated:SEED"):
        load_terrain_spec("generated:abc")
    with pytest.raises(TerrainError, match="cell_size: .* got -5.0"):
        load_terrain_spec("generated:1:21:-5")
    with pytest.raises(TerrainError, match="cell_size: .* got nan"):
        load_terrain_spec("generated:1:21:nan")
    with pytest.raises(TerrainError, match="seed: .* got -1"):
        load_terrain_spec("generated:-1")
    with pytest.raises(TerrainError, match="size: .* got 2"):
        load_terrain_spec("generated:1:2")


def test_npy_csv_and_png_round_trip(tmp_path):
    import imageio.v3 as iio

    h = np.arange(12, dtype=np.float64).reshape(3, 4) * 100.0
    np.save(tmp_path / "h.npy", h)
    np.savetxt(tmp_path / "h.csv", h, delimiter=",")
    counts = np.array([[0, 1000, 65535], [300, 40000, 2]], dtype=np.uint16)
    iio.imwrite(tmp_path / "h.png", counts)
    assert np.array_equal(load_terrain(tmp_path / "h.npy", cell_size=10.0).heights, h)
    assert np.array_equal(load_terrain(str(tmp_path / "h.csv"), cell_size=10.0).heights, h)
    png = load_terrain(tmp_path / "h.png", cell_size=10.0)
    # All 16 bits kept, and image rows flipped so row index grows with y (north up).
    assert np.array_equal(png.heights, counts[::-1].astype(np.float64))


def test_geotiff_reads_cell_size_and_origin(tmp_path):
    import rasterio  # in the test extra: this check never skips
    from rasterio.transform import Affine

    h = np.array([[3.0, 4.0, 5.0], [0.0, 1.0, 2.0]], dtype=np.float32)  # north row first
    with rasterio.open(tmp_path / "h.tif", "w", driver="GTiff", height=2, width=3, count=1, dtype="float32",
                       transform=Affine(100.0, 0.0, 500.0, 0.0, -100.0, 1200.0)) as ds:  # fmt: skip
        ds.write(h, 1)
    t = load_terrain(tmp_path / "h.tif")
    assert t.cell_size == 100.0 and t.origin == (550.0, 1050.0)
    assert np.array_equal(t.heights, h[::-1])


def test_geotiff_without_the_extra_names_it(tmp_path, monkeypatch):
    import sys

    (tmp_path / "h.tif").write_bytes(b"II*\x00")
    monkeypatch.setitem(sys.modules, "rasterio", None)
    with pytest.raises(TerrainError, match=r"antmarch\[geotiff\]"):
        load_terrain(tmp_path / "h.tif")


def test_bad_files_give_clear_errors(tmp_path):
    np.save(tmp_path / "nan.npy", np.array([[0.0, np.nan], [1.0, 2.0]]))
    np.save(tmp_path / "flat.npy", np.zeros(5))
    (tmp_path / "ragged.csv").write_text("1,2,3\n4,5\n")
    np.save(tmp_path / "ok.npy", np.zeros((3, 3)))
    (tmp_path / "nan.csv").write_text("1,2\n3,nan\n")
    with pytest.raises(TerrainError, match=r"nan.npy: heights: 1 non-finite values .* row 0, column 1: nan"):
        load_terrain(tmp_path / "nan.npy", cell_size=1.0)
    with pytest.raises(TerrainError, match=r"nan.csv: heights: 1 non-finite values .* row 1, column 1: nan"):
        load_terrain(tmp_path / "nan.csv", cell_size=1.0)
    with pytest.raises(TerrainError, match="shape"):
        load_terrain(tmp_path / "flat.npy", cell_size=1.0)
    with pytest.raises(TerrainError, match="rectangular"):
        load_terrain(tmp_path / "ragged.csv", cell_size=1.0)
    with pytest.raises(TerrainError, match="cell_size"):
        load_terrain(tmp_path / "ok.npy")
    with pytest.raises(TerrainError, match="cell_size"):
        load_terrain(tmp_path / "ok.npy", cell_size=-1.0)
    with pytest.raises(FileNotFoundError, match="missing.npy"):
        load_terrain(tmp_path / "missing.npy", cell_size=1.0)
    with pytest.raises(TerrainError, match="unknown name"):
        load_terrain("atlantis")
    with pytest.raises(TerrainError, match="unknown file type"):
        load_terrain(tmp_path / "h.xyz")


def write_spec(tmp_path, **fields):
    np.save(tmp_path / "hm.npy", np.zeros((5, 6)))
    data = {"heightmap": "hm.npy", "cell_size": 10.0, **fields}
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(data))
    return path


def test_json_spec_with_threats_start_and_goal(tmp_path):
    path = write_spec(
        tmp_path,
        name="flat",
        origin=[100.0, 0.0],
        start=[100.0, 20.0],
        goal=[150.0, 20.0],
        threats=[{"position": [120.0, 10.0], "range": 30.0, "hinder_strength": 2.0, "name": "a"}],
    )
    spec = load_terrain_spec(path)
    assert isinstance(spec, TerrainSpec) and spec.name == "flat"
    assert spec.terrain.origin == (100.0, 0.0) and spec.start == (100.0, 20.0)
    assert spec.threats[0].hinder_strength == 2.0 and spec.threats[0].eye_height == 2.0
    inline = load_terrain_spec({"heightmap": "paper", "threats": []})
    assert inline.start == (1000.0, 10000.0)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"colour": "red"}, "unknown keys"),
        ({"cell_size": 0.0}, "cell_size"),
        ({"cell_size": "big"}, "cell_size"),
        ({"start": [1.0]}, "start"),
        ({"goal": [1000.0, 0.0]}, "goal"),
        ({"threats": {"position": [0, 0]}}, "threats"),
        ({"threats": [{"position": [0, 0], "range": 5.0}]}, r"threats\[0\]\.hinder_strength"),
        ({"threats": [{"position": [0, 0], "range": -5.0, "hinder_strength": 1.0}]}, r"threats\[0\]\.range"),
        (
            {"threats": [{"position": [999, 0], "range": 5.0, "hinder_strength": 1.0}]},
            r"threats\[0\]\.position",
        ),
        ({"threats": [{"position": [0, 0], "range": 5.0, "hinder_strength": 1.0, "fov": 3}]}, "unknown keys"),
        ({"heightmap": 3}, "heightmap"),
        ({"heightmap": [[0.0, 1.0], [2.0]]}, "heightmap"),
    ],
)
def test_bad_json_spec_fields_are_named(tmp_path, fields, message):
    with pytest.raises(TerrainError, match=message):
        load_terrain_spec(write_spec(tmp_path, **fields))


def test_spec_file_that_is_not_json(tmp_path):
    (tmp_path / "bad.json").write_text("{heightmap: ")
    with pytest.raises(TerrainError, match="not valid JSON"):
        load_terrain_spec(tmp_path / "bad.json")
    with pytest.raises(TerrainError, match="heightmap: required"):
        load_terrain_spec({"cell_size": 1.0})
