"""`antmarch plan3d`: the JSON contract, re-measurable costs, options and errors."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _march_checks import assert_march_path_valid

from antmarch.agents.cli.main import main
from antmarch.envs.terrains import load_terrain_spec
from antmarch.planners.dp3d import solve_dp
from antmarch.planners.plane_lattice import MarchModel, book_lattice, book_path_cost, march_path_cost
from antmarch.planners.threats import Threat, exposure


def run_json(capsys, *argv):
    assert main(["plan3d", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # one JSON object, nothing else on stdout
    return json.loads(out)


def test_book_contract_and_costs(capsys):
    d = run_json(capsys, "--terrain", "paper", "--objective", "book", "--seed", "3", "--iterations", "40")
    assert d["terrain"] == "paper"
    aco, opt = d["results"]["aco"], d["results"]["optimal"]
    assert {"cost", "path", "best_iteration", "history", "elapsed_s"} <= set(aco)
    assert {"cost", "path"} <= set(opt)
    assert len(aco["history"]) == 40 and aco["history"][-1] == aco["cost"]
    assert aco["best_iteration"] == aco["history"].index(aco["cost"]) + 1  # 1-based, as in plan2d
    assert aco["cost"] == pytest.approx(book_path_cost(np.array(aco["path"])), rel=1e-12)
    assert opt["cost"] == pytest.approx(book_path_cost(np.array(opt["path"])), rel=1e-12)
    assert aco["cost"] >= opt["cost"] - 1e-9
    assert aco["gap"] == pytest.approx(aco["cost"] / opt["cost"] - 1.0)
    assert aco["path"][0] == [1.0, 10.0, 800.0] and aco["path"][-1] == [21.0, 8.0, 1000.0]


@pytest.mark.parametrize("terrain", ["paper", "generated:2:81:100"])
def test_march_paths_from_the_cli_keep_the_move_model_and_avoid_a_sniper(capsys, terrain):
    spec = load_terrain_spec(terrain)
    common = ["--terrain", terrain, "--objective", "march", "--iterations", "30"]
    free = run_json(capsys, *common)["results"]
    free_opt = np.array(free["optimal"]["path"])
    # a sniper on the middle of the unthreatened optimum
    x, y = free_opt[len(free_opt) // 2, :2]
    reach = 4 * spec.terrain.cell_size
    d = run_json(capsys, *common, "--threat", f"{x},{y},{reach},3")
    threats = [Threat((x, y), reach, 3.0)]
    assert d["threats"][0]["position"] == [x, y]
    seen_free = exposure(spec.terrain, threats, free_opt[:, 0], free_opt[:, 1]).sum()
    assert seen_free > 0
    for key in ("aco", "optimal"):
        for result in (free, d["results"]):
            path = np.array(result[key]["path"])
            assert_march_path_valid(spec.terrain, path, MarchModel())
            assert np.allclose(path[0, :2], spec.start) and np.allclose(path[-1, :2], spec.goal)
        r = d["results"][key]
        path = np.array(r["path"])
        assert r["cost"] == pytest.approx(
            march_path_cost(spec.terrain, path, threats, MarchModel()), rel=1e-9
        )
        # the detour: less exposure than the route planned without the sniper
        assert exposure(spec.terrain, threats, path[:, 0], path[:, 1]).sum() < seen_free, key


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ["--terrain", "paper", "--objective", "book", "--seed", "5", "--iterations", "30"],
        ["--terrain", "generated:4:61:100", "--objective", "march", "--seed", "5", "--iterations", "20",
         "--threat", "3000,3000,1500,2", "--init", "coarse"],
    ],
)  # fmt: skip
def test_same_seed_same_json_in_another_process(capsys, argv):
    here = run_json(capsys, *argv)
    proc = subprocess.run(
        [sys.executable, "-m", "antmarch.agents.cli.main", "plan3d", *argv, "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    there = json.loads(proc.stdout)
    for key in ("aco", "optimal"):
        assert here["results"][key]["path"] == there["results"][key]["path"]
        assert here["results"][key]["cost"] == there["results"][key]["cost"]
    assert here["results"]["aco"]["history"] == there["results"]["aco"]["history"]
    other = run_json(capsys, *argv, "--seed", "6")
    assert other["results"]["aco"]["history"] != here["results"]["aco"]["history"]


def test_plot_is_written(tmp_path, capsys):
    out = tmp_path / "plan.png"
    d = run_json(
        capsys, "--terrain", "paper", "--objective", "march", "--iterations", "10", "--plot", str(out)
    )
    assert d["plot"] == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in out.parent.iterdir()] == ["plan.png"]  # no temp file left
    svg = tmp_path / "plan.svg"
    run_json(capsys, "--terrain", "paper", "--iterations", "5", "--plot", str(svg))
    assert svg.read_text().lstrip().startswith("<?xml")


def test_a_failed_plot_leaves_no_file(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    def broken(self, fname, **kwargs):
        Path(fname).write_bytes(b"half a png")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    out = tmp_path / "plan.png"
    out.write_bytes(b"old")
    with pytest.raises(OSError, match="disk full"):
        main(["plan3d", "--terrain", "paper", "--iterations", "2", "--plot", str(out), "--json"])
    capsys.readouterr()
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"] and out.read_bytes() == b"old"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--terrain", "atlantis"], "unknown name"),
        (
            ["--objective", "book", "--threat", "1000,1000,500,1"],
            "belong to the march objective",
        ),
        (
            ["--objective", "book", "--init", "coarse"],
            "--init: coarse-to-fine applies to the march objective",
        ),
        (["--objective", "march", "--threat", "1,2,3"], "--threat"),
        (["--objective", "march", "--start", "1000,10000", "--goal", "99000,1"], "goal"),
        (["--objective", "book", "--start", "30,4"], "start"),
        (["--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
        (["--ants", "0"], "--ants: must be an integer >= 1, got 0"),
        (["--iterations", "0"], "--iterations: must be an integer >= 1, got 0"),
        (["--objective", "march", "--threat", "2000,2000,-5,1"], "--threat[0] '2000,2000,-5,1': range"),
        (["--objective", "march", "--threat", "99999,2000,5,1"], "--threat[0] '99999,2000,5,1': position"),
        (["--terrain", "generated:1:21:-5"], "cell_size: must be a positive number of metres, got -5.0"),
        (["--terrain", "missing.npy", "--cell-size", "10"], "no such file: missing.npy"),
        (["--plot", "out.gif"], "--plot: 'out.gif' must end in one of .png, .svg, .pdf"),
        (
            ["--plot", f"{__file__}/out.png"],
            f"--plot: '{__file__}' in '{__file__}/out.png' is a file, not a folder",
        ),
    ],
)
def test_bad_options_are_one_clear_line(capsys, argv, message):
    assert main(["plan3d", *argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("antmarch plan3d: error: ") and message in lines[0]


@pytest.mark.parametrize(
    ("heights", "cell", "message"),
    [
        ("nan", "10", "nan.csv: heights: 1 non-finite values (NaN/inf), first at row 1, column 2: nan"),
        ("ok", "-5", "ok.csv: cell_size: must be a positive number of metres, got -5.0"),
        ("ok", "nan", "ok.csv: cell_size: must be a positive number of metres, got nan"),
        ("ragged", "10", "ragged.csv: heights: not a rectangular table of numbers"),
    ],
)
def test_bad_terrain_files_are_one_clear_line(tmp_path, monkeypatch, capsys, heights, cell, message):
    monkeypatch.chdir(tmp_path)
    Path("ok.csv").write_text("1,2,3\n4,5,6\n7,8,9\n")
    Path("nan.csv").write_text("1,2,3\n4,5,nan\n7,8,9\n")
    Path("ragged.csv").write_text("1,2,3\n4,5\n")
    argv = ["plan3d", "--terrain", f"{heights}.csv", "--cell-size", cell, "--objective", "march", "--json"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and message in lines[0]


def test_lean_import_path():
    code = (
        "import sys, antmarch.agents.cli.plan3d; "
        "bad = [m for m in ('pettingzoo', 'pygame', 'matplotlib') if m in sys.modules]; print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_reproduction_example_runs():
    script = Path(__file__).resolve().parents[1] / "examples" / "reproduce_paper_3d.py"
    out = subprocess.run(
        [sys.executable, str(script), "--seeds", "2"], capture_output=True, text=True, check=True
    )
    optimum = solve_dp(book_lattice(load_terrain_spec("paper").terrain)).cost
    assert f"DP optimum **{optimum:.4f}**" in out.stdout
    rows = [line for line in out.stdout.splitlines() if line.startswith("| eq6 (default) |")]
    median_best = float(rows[0].split("|")[2])
    assert median_best >= optimum
