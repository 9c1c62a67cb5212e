"""A third env in one file (tests/third_env.py), registered at run time, runs through every tool:
PettingZoo's API test, compare with random and greedy teams, rollout --gif and --html, and bench."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import third_env
from pettingzoo.test import parallel_api_test

from antmarch.agents.evaluation.compare import check_team_for_env, compare
from antmarch.envs import EnvSpec, InputError, env_names, get_spec, register

HERE = Path(__file__).resolve().parent
NAME = "third_env:plane"  # module:NAME, as the CLI takes an env that lives outside the package


def _cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "antmarch.agents.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=HERE,
    )


def test_the_file_registers_its_spec_and_passes_the_parallel_api_test():
    assert "plane" in env_names()
    spec = get_spec(NAME)
    assert spec is get_spec("plane") is third_env.SPEC
    assert spec.module == "third_env" and spec.outcome == "reached"
    parallel_api_test(spec.parallel_env(n_groups=2, n_followers=2), num_cycles=100)


def test_compare_runs_random_and_greedy_and_greedy_gets_there():
    result = compare(
        NAME, ["random", "greedy"], [0, 1], {"n_followers": 2}, executor="serial", progress=False
    )
    assert result["outcome"] == "reached"
    greedy = result["teams"]["greedy"]["summary"]
    random = result["teams"]["random"]["summary"]
    assert greedy["reached_pct"]["mean"] == 100.0  # straight at the goal on an open plane
    assert random["reached_pct"]["mean"] < 100.0
    assert 1.0 <= greedy["walked_vs_optimal"]["mean"] < 1.1
    # teams that need what this env lacks are refused by name, before any episode runs
    with pytest.raises(InputError, match="distance field"):
        compare(NAME, ["distance_field"], [0], executor="serial", progress=False)


def test_a_taken_name_or_a_bad_spec_is_refused():
    with pytest.raises(InputError, match="already registered"):
        register(EnvSpec(name="plane", module="elsewhere", view="elsewhere:View", outcome="reached"))
    with pytest.raises(InputError, match="built-in"):
        register(EnvSpec(name="evacuation", module="elsewhere", view="elsewhere:View", outcome="out"))
    with pytest.raises(InputError, match="EnvSpec.outcome"):
        EnvSpec(name="x", module="m", view="m:V", outcome="")
    with pytest.raises(InputError, match="no_such_module"):
        get_spec("no_such_module:plane")
    with pytest.raises(InputError, match="registered no env named 'nope'"):
        get_spec("third_env:nope")
    bare = EnvSpec(name="bare", module="third_env", view="third_env:PlaneView", outcome="reached")
    with pytest.raises(InputError, match="declares none"):  # no task: no team runs on it
        check_team_for_env("random", bare)
    assert check_team_for_env("random", NAME) == "random"
    with pytest.raises(InputError, match=r"needs a task with plan\(\)"):  # the plane's task plans nothing
        check_team_for_env("aco", NAME)
    from antmarch.agents.evaluation.compare import default_teams

    assert default_teams(NAME) == ["greedy", "random"]


def test_cli_rollout_writes_the_gif_and_the_replay_page(tmp_path):
    gif, page = tmp_path / "plane.gif", tmp_path / "plane.html"
    done = _cli(
        "rollout", "--env", NAME, "--team", "greedy", "--gif", str(gif), "--html", str(page),
        "--size", "160", "--json",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["env"] == NAME and result["reached_pct"] == 100.0
    frames = iio.imread(gif)
    assert frames.shape[0] == result["frames"] >= 2 and frames.shape[1:] == (160, 160, 3)
    assert not np.array_equal(frames[0], frames[-1])  # the agents moved
    text = page.read_text()
    assert '"kind": "plane"' in text or '"kind":"plane"' in text
    assert "reached" in text


@pytest.mark.slow
def test_cli_compare_and_bench_run_it(tmp_path):
    done = _cli("compare", "--env", NAME, "--policies", "random,greedy", "--seeds", "2", "--workers", "2")
    assert done.returncode == 0, done.stderr
    assert "reached %" in done.stdout and "greedy" in done.stdout and "random" in done.stdout
    done = _cli(
        "bench", "--env", NAME, "--runs", "3", "--steps", "3", "--counts", "10", "--no-peers", "--json"
    )
    assert done.returncode == 0, done.stderr
    bench = json.loads(done.stdout)
    assert bench["env"] == "plane_v0" and bench["steps"][0]["agents"] == 10
    assert bench["steps"][0]["agent_steps_per_s"] > 0 and bench["rss_mb"] > 0


def test_its_benchmark_task_runs_and_reports(tmp_path):
    from antmarch.agents.benchmark import leaderboard
    from antmarch.agents.benchmark.run import run_suite

    out = run_suite(tmp_path, ["greedy", "random"], suite="plane", executor="serial", progress=False)
    assert (out["cells"], out["ran"], out["failed"]) == (8, 8, [])
    rep = leaderboard.report([tmp_path], suite="plane")
    board = {r["team"]: r for r in rep["leaderboard"]}
    assert board["greedy"]["mean"] == 1.0 and board["random"]["mean"] == 0.0
    row = rep["tasks"]["plane-reach-v0"]["teams"]["greedy"]
    assert row["success_pct"] == 100.0 and row["failed"] == 0
