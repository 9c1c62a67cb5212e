"""Scene JSON: the built-in station, and bad scenes raising errors that name the field."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon

from antmarch.envs import SceneError, builtin_scenes, load_scene
from antmarch.planners.geometry import coordinate_tolerance

DATA = Path(__file__).parent / "data"
GOOD = {
    "name": "box",
    "bounds": [0, 0, 100, 100],
    "start": [10, 10],
    "goal": [90, 90],
    "obstacles": [{"name": "X", "polygon": [[40, 40], [60, 40], [60, 60], [40, 60]]}],
}


def _with(**changes):
    data = copy.deepcopy(GOOD)
    for key, value in changes.items():
        if value is None:
            data.pop(key)
        else:
            data[key] = value
    return data


def test_station_is_the_books_map():
    scene = load_scene("station")
    assert "station" in builtin_scenes()
    assert [o.name for o in scene.obstacles] == ["A", "B", "C", "D"]
    assert [o.label for o in scene.obstacles] == ["dining", "business", "entertainment", "retail"]
    assert scene.start.tolist() == [20, 180] and scene.goal.tolist() == [160, 90]
    assert scene.bounds == (0, 0, 200, 200)
    assert scene.clearance == 0.0
    # the book's data: barrier rows 1-4 are A, 5-8 B, 9-12 C, 13-15 D; its 20 links join barrier rows
    barrier = np.loadtxt(DATA / "station_book_barrier.txt")
    rows = np.loadtxt(DATA / "station_book_lines.txt", dtype=int)
    for obs, (lo, hi) in zip(scene.obstacles, [(0, 4), (4, 8), (8, 12), (12, 15)], strict=True):
        assert Polygon(obs.polygon).equals(Polygon(barrier[lo:hi])), obs.name
        assert len(obs.polygon) == hi - lo
    np.testing.assert_array_equal(scene.links, barrier[rows - 1])
    # T is inside exit N; exit M and its fire stay away from the S -> N experiment
    exits = {e.name: Polygon(e.polygon) for e in scene.exits}
    assert exits["N"].contains(Point(scene.goal))
    fire = Polygon(scene.fires[0].polygon)
    assert fire.distance(exits["M"]) < 5
    dijkstra = LineString(
        [[20, 180], [60, 180], [90, 160], [110, 150], [110, 90], [120, 70], [140, 90], [160, 90]]
    )
    assert fire.distance(dijkstra) > 5
    for obs in scene.obstacles:  # counter-clockwise vertices
        assert Polygon(obs.polygon).exterior.is_ccw


def test_a_scene_round_trips_through_to_dict():
    scene = load_scene("station")
    again = load_scene(scene.to_dict())
    np.testing.assert_array_equal(again.links, scene.links)
    assert again.to_dict() == scene.to_dict()


def test_scene_from_file(tmp_path):
    path = tmp_path / "box.json"
    path.write_text(json.dumps(GOOD))
    scene = load_scene(path)
    assert scene.name == "box" and scene.links is None
    assert load_scene(str(path)).name == "box"


@pytest.mark.parametrize(
    ("data", "field"),
    [
        (_with(bounds=None), r"^bounds: required"),
        (_with(start=None), r"^start: required"),
        (_with(colour="red"), r"^scene: unknown key\(s\) 'colour'"),
        (_with(bounds=[0, 0, 100]), r"^bounds"),
        (_with(bounds=[0, 0, -5, 100]), r"^bounds: need xmax > xmin"),
        (_with(start=[10]), r"^start: expected \[x, y\]"),
        (_with(start=[150, 10]), r"^start: .* outside the bounds"),
        (_with(goal=[50, 50]), r"^goal: .* inside obstacles\[0\]"),
        (_with(goal=["a", 2]), r"^goal: expected numbers"),
        (_with(start=[float("nan"), 2]), r"^start: values must be finite"),
        (_with(obstacles={"polygon": []}), r"^obstacles: expected a list"),
        (
            _with(obstacles=[{"polygon": [[0, 0], [1, 1]]}]),
            r"^obstacles\[0\]\.polygon: a polygon needs at least 3",
        ),
        (
            _with(obstacles=[{"polygon": [[20, 20], [30, 30], [30, 20], [20, 30]]}]),
            r"^obstacles\[0\]\.polygon: polygon is not simple",
        ),
        (
            _with(obstacles=[{"polygon": [[20, 20], [30, 30], [40, 40]]}]),
            r"^obstacles\[0\]\.polygon: polygon is not simple",
        ),
        (
            _with(obstacles=[{"polygon": [[20, 20], [20, 20], [30, 20], [30, 30]]}]),
            r"^obstacles\[0\]\.polygon: polygon has a repeated vertex",
        ),
        (_with(obstacles=[{"shape": "square"}]), r"^obstacles\[0\]: unknown key"),
        (_with(obstacles=[{"name": "X"}]), r"^obstacles\[0\]\.polygon: required"),
        (
            _with(obstacles=[{"polygon": [[90, 90], [120, 90], [120, 95]]}]),
            r"^obstacles\[0\]\.polygon: polygon leaves the bounds \[0\.0, 0\.0, 100\.0, 100\.0\] "
            r"\(its vertex \[120\.0, 90\.0\]\)",
        ),
        (
            _with(
                obstacles=[
                    {"polygon": [[40, 40], [60, 40], [60, 60], [40, 60]]},
                    {"polygon": [[50, 50], [70, 50], [70, 70], [50, 70]]},
                ]
            ),
            r"^obstacles\[1\]\.polygon: overlaps or touches obstacles\[0\]",
        ),
        (_with(links=[[0, 0], [1, 1]]), r"^links: expected"),
        (_with(links=[[[0, 0], [1, 1]], [[2, 2], [3]]]), r"^links: expected numbers"),
        (_with(spawn="all"), r"^spawn: expected a list"),
        (
            _with(exits=[{"name": "N", "polygon": [[1, 1], [2, 1], [2, 2]], "x": 1}]),
            r"^exits\[0\]: unknown key",
        ),
        (
            _with(fires=[{"polygon": [[1, 1], [2, 1], [2, 2]], "spread_rate": "fast"}]),
            r"^fires\[0\]\.spread_rate",
        ),
        (_with(clearance=True), r"^clearance: expected a number, got True"),
        (_with(links=[[[5, 5], [5, 5]]]), r"^links\[0\]: the two endpoints coincide"),
        (
            _with(links=[[[5, 5], [5, 9]], [[5, 5], [1e302, 5]]]),
            r"^links\[1\]: the endpoint \[1e\+302, 5.0\] lies outside",
        ),
        (_with(clearance=-1), r"^clearance: must be >= 0"),
        (_with(clearance="wide"), r"^clearance: expected a number"),
        (_with(clearance=15, start=[30, 30]), r"^start: .* closer than clearance=15 to obstacles\[0\]"),
        (_with(clearance=15), r"^start: .* closer than clearance=15 to the bounds"),
        (_with(fires=[{"center": [5, 5]}]), r"^fires\[0\]: a circular fire needs both"),
        (
            _with(fires=[{"center": [5, 5], "radius": 1, "polygon": [[0, 0], [1, 0], [0, 1]]}]),
            r"^fires\[0\]: give either",
        ),
        (_with(fires=[{"center": [5, 5], "radius": -1}]), r"^fires\[0\]\.radius"),
        (_with(fires=[{"center": [5, 5], "radius": 2, "spread_rate": -1}]), r"^fires\[0\]\.spread_rate"),
        (_with(exits=[{"name": "N"}]), r"^exits\[0\]\.polygon: required"),
        (
            _with(spawn=[{"polygon": [[41, 41], [59, 41], [59, 59]]}]),
            r"^spawn\[0\]\.polygon: the region lies entirely",
        ),
        (_with(units=""), r"^units"),
        (_with(name=3), r"^scene\.name: expected a string"),
    ],
)
def test_bad_scenes_name_the_field(data, field):
    with pytest.raises(SceneError, match=field):
        load_scene(data)


def test_bad_files_and_names(tmp_path):
    with pytest.raises(SceneError, match="unknown built-in scene 'nowhere'"):
        load_scene("nowhere")
    with pytest.raises(SceneError, match="no such file"):
        load_scene(str(tmp_path / "missing.json"))
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(SceneError, match="not valid JSON"):
        load_scene(broken)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00{")
    with pytest.raises(SceneError, match="scene: cannot read .*binary.json"):
        load_scene(binary)
    with pytest.raises(SceneError, match="scene: expected a name"):
        load_scene(42)
    assert issubclass(SceneError, ValueError)


def test_with_changes_none_drops_an_optional_key():
    station = load_scene("station")
    assert station.links is not None
    rebuilt = station.with_changes(links=None, clearance=1.0)
    assert rebuilt.links is None and rebuilt.clearance == 1.0
    for a, b in zip(rebuilt.polygons, station.polygons, strict=True):
        np.testing.assert_array_equal(a, b)


def test_links_take_the_scenes_tolerance_at_the_border_and_polygons_none():
    """A link's endpoint on the border may carry rounding, so it is held to the bounds within
    the scene's coordinate tolerance; a polygon's vertices are given as they are, and held to
    the bounds exactly. Past the tolerance, a link is refused by its endpoint."""
    geometry = [np.array(GOOD["obstacles"][0]["polygon"], float), np.array(GOOD["start"], float)]
    eps = coordinate_tolerance(GOOD["bounds"], [*geometry, np.array(GOOD["goal"], float)])
    assert 0.0 < eps < 1e-3
    near = 100.0 + 0.5 * eps
    scene = load_scene(_with(links=[[[60, 50], [near, 50]]]))
    assert scene.links[0, 1, 0] == near
    with pytest.raises(SceneError, match=r"^links\[0\]: the endpoint \[100\.001, 50\.0\] lies outside"):
        load_scene(_with(links=[[[60, 50], [100.001, 50]]]))
    with pytest.raises(SceneError, match=r"^links: values must be finite"):
        load_scene(_with(links=[[[60, 50], [float("nan"), 50]]]))
    with pytest.raises(SceneError, match=r"^obstacles\[0\]\.polygon: polygon leaves the bounds .*its vertex"):
        load_scene(_with(obstacles=[{"polygon": [[90, 90], [near, 90], [near, 95]]}]))
