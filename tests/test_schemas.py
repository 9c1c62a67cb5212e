"""The JSON Schemas the package ships (antmarch.envs.schemas) agree with the loaders.

A schema holds the structure and the loader checks more (geometry, files, extents), so the one
direction that must hold everywhere is: what the schema refuses, the loader refuses. It is checked
on every built-in scene, the test scenes, hand-written cases of each rule, and the fuzz cases of
tests/test_fuzz.py.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jsonschema
import pytest
from _fuzz import FUZZ, outcome
from hypothesis import given, settings
from test_fuzz import scene_data, terrain_spec

from antmarch.envs.scene import builtin_scenes, load_scene, parse_scene
from antmarch.envs.schemas import NAMES, load_schema
from antmarch.envs.terrains import load_terrain_spec
from antmarch.planners.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
SCENE = jsonschema.Draft202012Validator(load_schema("scene"))
TERRAIN = jsonschema.Draft202012Validator(load_schema("terrain"))
STATION_FILE = ROOT / "envs" / "scenes" / "station.json"
STATION = json.loads(STATION_FILE.read_text())


@pytest.mark.parametrize("name", NAMES)
def test_the_schemas_are_valid_draft_2020_12(name):
    schema = load_schema(name)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


def test_an_unknown_schema_is_refused_by_name():
    with pytest.raises(InputError, match="schema: unknown name 'scenes'"):
        load_schema("scenes")


@pytest.mark.parametrize("name", builtin_scenes())
def test_every_built_in_scene_meets_the_schema_as_shipped_and_as_loaded(name):
    shipped = json.loads((ROOT / "envs" / "scenes" / f"{name}.json").read_text())
    assert list(SCENE.iter_errors(shipped)) == []
    assert list(SCENE.iter_errors(load_scene(name).to_dict())) == []


def test_the_test_scenes_meet_the_schema():
    for path in sorted((ROOT / "tests" / "data").glob("*scene*.json")):
        data = json.loads(path.read_text())
        parse_scene(data)
        assert list(SCENE.iter_errors(data)) == [], path


def _station(**changes):
    data = copy.deepcopy(STATION)
    for key, value in changes.items():
        if value is None:
            data.pop(key)
        else:
            data[key] = value
    return data


# One case for each rule the scene schema holds; each is refused by both.
SCENE_REFUSALS = {
    "no bounds": _station(bounds=None),
    "no goal": _station(goal=None),
    "unknown key": _station(colour="red"),
    "bounds of 3": _station(bounds=[0, 0, 200]),
    "a string as a number": _station(start=["20", 180]),
    "a bool as a number": _station(start=[True, 180]),
    "a point of 3": _station(goal=[160, 90, 0]),
    "a polygon of 2": _station(obstacles=[{"polygon": [[10, 10], [20, 10]]}]),
    "an obstacle without polygon": _station(obstacles=[{"name": "x"}]),
    "an unknown obstacle key": _station(obstacles=[{"polygon": [[10, 10], [20, 10], [20, 20]], "h": 3}]),
    "a number as a name": _station(name=7),
    "empty units": _station(units=""),
    "negative clearance": _station(clearance=-1),
    "a fire with polygon and radius": _station(
        fires=[{"polygon": [[50, 50], [60, 50], [60, 60]], "center": [55, 55], "radius": 2}]
    ),
    "a fire without radius": _station(fires=[{"center": [55, 55]}]),
    "a zero radius": _station(fires=[{"center": [55, 55], "radius": 0}]),
    "a negative spread": _station(fires=[{"center": [55, 55], "radius": 2, "spread_rate": -1}]),
    "an exit without polygon": _station(exits=[{"name": "N"}]),
    "empty links": _station(links=[]),
    "a link of one point": _station(links=[[[1, 1]]]),
    "a measure without name": _station(measure=[{"line": [[10, 10], [20, 10]]}]),
    "a measure with line and polygon": _station(
        measure=[{"name": "m", "line": [[10, 10], [20, 10]], "polygon": [[1, 1], [2, 1], [2, 2]]}]
    ),
    "not an object": [1, 2, 3],
}


@pytest.mark.parametrize("case", list(SCENE_REFUSALS))
def test_what_the_scene_schema_refuses_the_parser_refuses(case):
    data = SCENE_REFUSALS[case]
    assert not SCENE.is_valid(data), f"the schema takes {case}"
    with pytest.raises(InputError):
        parse_scene(data)


def test_the_docs_say_what_goal_does_in_the_evacuation():
    goal = load_schema("scene")["properties"]["goal"]["description"]
    assert "nearest safe exit" in goal and "plan2d" in goal


TERRAIN_REFUSALS = {
    "no heightmap": {"cell_size": 100.0},
    "unknown key": {"heightmap": "paper", "colour": 1},
    "empty heightmap": {"heightmap": ""},
    "a number as heightmap": {"heightmap": 3},
    "a string height": {"heightmap": [[1, 2], ["3", 4]], "cell_size": 10.0},
    "zero cell size": {"heightmap": [[1, 2], [3, 4]], "cell_size": 0},
    "a bool cell size": {"heightmap": [[1, 2], [3, 4]], "cell_size": True},
    "a point of 3": {"heightmap": "paper", "start": [1000, 1000, 0]},
    "zero height scale": {"heightmap": "paper", "height_scale": 0},
    "a threat without range": {
        "heightmap": "paper",
        "threats": [{"position": [5000, 5000], "hinder_strength": 1}],
    },
    "a zero range": {
        "heightmap": "paper",
        "threats": [{"position": [5000, 5000], "range": 0, "hinder_strength": 1}],
    },
    "a negative eye height": {
        "heightmap": "paper",
        "threats": [{"position": [5000, 5000], "range": 9, "hinder_strength": 1, "eye_height": -1}],
    },
    "a number as a threat name": {
        "heightmap": "paper",
        "threats": [{"position": [5000, 5000], "range": 9, "hinder_strength": 1, "name": 7}],
    },
    "an unknown threat key": {
        "heightmap": "paper",
        "threats": [{"position": [5000, 5000], "range": 9, "hinder_strength": 1, "kind": "x"}],
    },
}


@pytest.mark.parametrize("case", list(TERRAIN_REFUSALS))
def test_what_the_terrain_schema_refuses_the_loader_refuses(case):
    data = TERRAIN_REFUSALS[case]
    assert not TERRAIN.is_valid(data), f"the schema takes {case}"
    with pytest.raises(InputError):
        load_terrain_spec(data)


@pytest.mark.parametrize(
    "spec",
    [
        {"heightmap": "paper"},
        {"heightmap": "generated:3:17:50", "name": "g", "start": [100, 400], "goal": [700, 400]},
        {
            "heightmap": [[0, 1, 2], [1, 2, 3]],
            "cell_size": 10.0,
            "origin": [0, 0],
            "height_scale": 2.0,
            "height_offset": -1.0,
            "threats": [
                {"position": [10, 5], "range": 30, "hinder_strength": 1.5, "eye_height": 2, "name": "A"}
            ],
        },
    ],
)
def test_valid_terrain_specs_meet_the_schema(spec):
    load_terrain_spec(spec)
    assert list(TERRAIN.iter_errors(spec)) == []


def _refused_by(load, data) -> bool:
    return outcome(load, data) is None


@settings(max_examples=200, **FUZZ)
@given(scene_data())
def test_fuzz_scene_schema_refusals_are_parser_refusals(data):
    if not SCENE.is_valid(data):
        assert _refused_by(parse_scene, data), next(SCENE.iter_errors(data)).message


@settings(max_examples=120, **FUZZ)
@given(terrain_spec())
def test_fuzz_terrain_schema_refusals_are_loader_refusals(spec):
    if not TERRAIN.is_valid(spec):
        assert _refused_by(load_terrain_spec, spec), next(TERRAIN.iter_errors(spec)).message
