"""The benchmark of evacuation_v0 and ``antmarch bench``: what it measures and its JSON contract."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from antmarch.agents.bench_envs import BENCHMARKS, DictFloorEnv, bench_evacuation, get_benchmark


def test_small_benchmark_reports_every_figure():
    result = bench_evacuation(
        runs=3, steps_per_run=3, counts=(10, 30), frames=2, render_size=120, peers=False
    )
    assert [row["agents"] for row in result["steps"]] == [10, 30]
    for row, floor in zip(result["steps"], result["floor"]):
        assert len(row["runs"]) == 3 and row["agent_steps_per_s"] == np.median(row["runs"])
        assert 0 < row["agent_steps_per_s"] < floor["agent_steps_per_s"]
        assert row["share_of_floor"] == pytest.approx(row["agent_steps_per_s"] / floor["agent_steps_per_s"])
    assert result["render"]["shape"] == [120, 120, 3] and result["render"]["frames_per_s"] > 0
    assert result["jit_warmup_s"]["env"] > 0 and result["rss_mb"] > 0
    assert "peers" not in result


def test_the_floor_is_a_valid_parallel_env():
    names = [f"leader_{g}" for g in range(3)]
    parallel_api_test(DictFloorEnv(names, 5), num_cycles=50)


def test_registry_and_bad_names():
    assert set(BENCHMARKS) >= {"evacuation", "mountain-march"}
    with pytest.raises(ValueError, match="unknown env 'moon'"):
        get_benchmark("moon")
    with pytest.raises(ValueError, match="runs"):
        bench_evacuation(runs=2)


def test_cli_prints_one_json_object_with_the_peers():
    cmd = [sys.executable, "-m", "antmarch.agents.cli", "bench", "--env", "evacuation"]
    done = subprocess.run(
        cmd + ["--runs", "3", "--steps", "2", "--json"], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert [row["agents"] for row in result["steps"]] == [10, 100, 1000]
    assert result["render"]["agents"] == 1000 and result["render"]["shape"] == [700, 700, 3]
    for name in ("magent2_battle_v4", "mpe2_simple_spread_v3"):
        peer = result["peers"][name]
        assert peer["steps"] if peer["installed"] else peer["reason"]
    if result["peers"]["magent2_battle_v4"]["installed"]:
        ratio = [
            r for r in result["ratios"] if r["peer"] == "magent2_battle_v4" and r["evacuation_agents"] == 1000
        ]
        assert len(ratio) == 1 and ratio[0]["ratio"] > 0
    bad = subprocess.run(cmd + ["--runs", "2"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--runs" in bad.stderr
