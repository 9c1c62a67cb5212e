"""``antmarch plan2d``: the JSON contract, scenes from files, plots and errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _scenes2d import enters_obstacle

from antmarch.agents.cli.main import main
from antmarch.planners import METHODS_2D, path_length

DATA = Path(__file__).parent / "data"
BOOK_PATH = [[20, 180], [60, 180], [90, 160], [110, 150], [110, 90], [120, 70], [140, 90], [160, 90]]


def _run_json(capsys, *args):
    code = main(["plan2d", *args, "--json"])
    out = capsys.readouterr().out
    assert code == 0
    return json.loads(out)


@pytest.fixture(scope="module")
def station_json():
    # one real process: stdout must hold the JSON object and nothing else
    proc = subprocess.run(
        [sys.executable, "-m", "antmarch.agents.cli.main", "plan2d", "--scene", "station", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(proc.stdout)


def test_station_contract_for_all_methods(station_json):
    assert station_json["scene"] == "station"
    results = station_json["results"]
    assert list(results) == list(METHODS_2D)
    for method, r in results.items():
        for key in ("length", "path", "elapsed_s"):
            assert key in r, (method, key)
        assert r["length"] == pytest.approx(path_length(np.array(r["path"])), rel=1e-9)
    for method in ("aco_basic", "aco_improved", "aco_plus"):
        r = results[method]
        assert isinstance(r["best_iteration"], int)
        assert r["best_iteration"] == r["history"].index(r["length"]) + 1  # 1-based, as in plan3d
        assert "gap_to_optimal" in results[method] and "gap_to_point_set" in results[method]
    assert results["dijkstra"]["path"] == BOOK_PATH
    assert results["aco_improved"]["length"] <= results["aco_basic"]["length"]


def test_same_seed_same_json_in_another_process(station_json, capsys):
    here = _run_json(capsys, "--scene", "station")
    for method in METHODS_2D:
        assert here["results"][method]["path"] == station_json["results"][method]["path"]
        assert here["results"][method].get("history") == station_json["results"][method].get("history")


def test_method_narrows(capsys):
    out = _run_json(capsys, "--scene", "station", "--method", "optimal", "--method", "dijkstra")
    assert list(out["results"]) == ["dijkstra", "optimal"]


def test_scene_file_without_links(capsys):
    out = _run_json(capsys, "--scene", str(DATA / "corridor_scene.json"), "--seed", "3")
    assert out["scene"] == "corridor"
    r = out["results"]
    assert r["aco_plus"]["length"] <= 1.01 * r["optimal"]["length"]  # its corridor search leaves Dijkstra's
    assert r["dijkstra"]["length"] > r["optimal"]["length"]


def test_scene_file_with_an_obstacle_touching_the_border(tmp_path, capsys):
    scene = {
        "name": "touching",
        "bounds": [0, 0, 100, 100],
        "start": [10, 10],
        "goal": [90, 90],
        "obstacles": [{"polygon": [[40, 40], [60, 40], [100, 60], [40, 60]]}],
    }
    path = tmp_path / "touching.json"
    path.write_text(json.dumps(scene))
    out = _run_json(capsys, "--scene", str(path))
    poly = [np.array(scene["obstacles"][0]["polygon"], dtype=float)]
    for method, r in out["results"].items():
        p = np.array(r["path"])
        assert r["length"] == pytest.approx(path_length(p), rel=1e-9), method
        assert not enters_obstacle(p, poly), method
        assert r["length"] >= out["results"]["optimal"]["length"] * (1 - 1e-9), method


def test_text_output_is_a_table(capsys):
    assert main(["plan2d", "--scene", "station", "--method", "dijkstra", "--method", "optimal"]) == 0
    out = capsys.readouterr().out
    assert "method" in out and "dijkstra" in out and "optimal" in out
    assert "229.061" in out and "180.777" in out


@pytest.mark.parametrize(
    ("scene", "argv", "message"),
    [
        ({"goal": [20, 5]}, [], "goal: [20.0, 5.0] is outside the bounds [0.0, 0.0, 10.0, 10.0]"),
        ({"start": [float("nan"), 1]}, [], "start: values must be finite, got [nan, 1]"),
        ({"obstacles": [{"polygon": [[1, 1], [2, 2]]}]}, [], "obstacles[0].polygon: a polygon needs at least 3"),
        ({"links": [[[0, 5], [10, 5]]], "obstacles": [{"polygon": [[4, 4], [6, 4], [6, 6]]}]}, [],
         "links[0]: [[0.0, 5.0], [10.0, 5.0]] crosses an obstacle"),
        ({"doors": []}, [], "scene: unknown key(s) 'doors'"),
        ({}, ["--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
        ({}, ["--clearance", "-1"], "--clearance: must be a finite number >= 0, got -1.0"),
        ({}, ["--clearance", "nan"], "--clearance: must be a finite number >= 0, got nan"),
        ({}, ["--clearance", "6"], "clearance: 6.0 leaves no room inside the bounds"),
        ({}, ["--plot", "out.gif"], "--plot: 'out.gif' must end in one of .png, .svg, .pdf"),
        ({}, ["--plot", "bad.json/out.png"], "--plot: 'bad.json' in 'bad.json/out.png' is a file, not a folder"),
    ],
)  # fmt: skip
def test_bad_input_is_one_clear_line(tmp_path, monkeypatch, capsys, scene, argv, message):
    monkeypatch.chdir(tmp_path)
    data = {"bounds": [0, 0, 10, 10], "obstacles": [], "start": [1, 1], "goal": [9, 9], **scene}
    Path("bad.json").write_text(json.dumps(data))
    assert main(["plan2d", "--scene", "bad.json", *argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    errors = [line for line in captured.err.splitlines() if not line.startswith("plan2d: ")]
    assert len(errors) == 1 and errors[0].startswith("antmarch plan2d: error: ") and message in errors[0]


def test_bad_scene_files_and_names(tmp_path, capsys):
    (tmp_path / "broken.json").write_text("{not json")
    for spec, message in (
        ("nowhere", "scene: unknown built-in scene 'nowhere'; built-in: station"),
        (str(tmp_path / "missing.json"), "scene: no such file"),
        (str(tmp_path / "broken.json"), "not valid JSON"),
    ):
        assert main(["plan2d", "--scene", spec, "--json"]) == 2
        captured = capsys.readouterr()
        assert captured.out == "" and message in captured.err and "Traceback" not in captured.err


def test_plot_writes_an_image(tmp_path, capsys):
    out = tmp_path / "plan.png"
    data = _run_json(capsys, "--scene", "station", "--plot", str(out))
    assert data["plot"] == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"]  # no temporary file left behind


def test_a_failed_plot_leaves_no_file(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    def broken(self, fname, **kwargs):
        Path(fname).write_bytes(b"half a png")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    out = tmp_path / "plan.png"
    with pytest.raises(OSError, match="disk full"):
        main(["plan2d", "--scene", "station", "--method", "optimal", "--plot", str(out), "--json"])
    capsys.readouterr()
    assert list(tmp_path.iterdir()) == []


def test_plot_without_matplotlib_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    code = main(["plan2d", "--scene", "station", "--method", "optimal", "--plot", str(tmp_path / "x.png")])
    assert code == 2
    err = capsys.readouterr().err
    assert "matplotlib" in err and "antmarch[plot]" in err
    assert not (tmp_path / "x.png").exists()


_HEAVY_CHECK = (
    "print('HEAVY', [m for m in ('pettingzoo', 'gymnasium', 'pygame', 'matplotlib') if m in sys.modules], "
    "file=sys.stderr)\n"
)


@pytest.mark.slow
def test_plan2d_does_not_import_heavy_modules():
    code = (
        "import sys, argparse\n"
        "from antmarch.agents.cli import plan2d\n"
        "p = argparse.ArgumentParser(); sub = p.add_subparsers()\n"
        "plan2d.run(plan2d.add_parser(sub).parse_args(['--scene', 'station']))\n" + _HEAVY_CHECK
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY []" in proc.stderr


def test_cli_path_does_not_import_heavy_modules():
    # the console script builds every subcommand's parser: their modules must import lightly too
    code = (
        "import sys\n"
        "from antmarch.agents.cli.main import main\n"
        "main(['plan2d', '--scene', 'station', '--json'])\n" + _HEAVY_CHECK
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY []" in proc.stderr


def test_reproduce_paper_example_prints_the_table():
    script = Path(__file__).parents[1] / "examples" / "reproduce_paper_2d.py"
    proc = subprocess.run(
        [sys.executable, str(script), "--seeds", "3"], capture_output=True, text=True, check=True
    )
    lines = proc.stdout.splitlines()
    assert next(line for line in lines if line.startswith("|")).startswith("| method |")
    rows = {line.split("|")[1].strip(): line for line in lines if line.startswith("| ") and "---" not in line}
    assert set(rows) >= {"dijkstra", "aco_basic", "aco_improved", "optimal"}
    assert "229.06" in rows["dijkstra"] and "180.78" in rows["dijkstra"] and "181 m" in rows["dijkstra"]
    assert "174 m @ iteration 380" in rows["aco_basic"] and "(3/3)" in rows["aco_basic"]
    assert "7 legs" in proc.stdout
