"""The benchmark of evacuation_v0 and ``antmarch bench``: what it measures and its JSON contract."""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from antmarch.agents.benchmark.envs import BENCHMARKS, bench_spec, get_benchmark
from antmarch.agents.benchmark.memory import rss_in_fresh_process
from antmarch.agents.benchmark.peers import DictFloorEnv
from antmarch.envs import get_spec


def bench_evacuation(**kwargs):
    return bench_spec(get_spec("evacuation"), **kwargs)


@pytest.mark.slow
def test_small_benchmark_reports_every_figure():
    result = bench_evacuation(
        runs=3, steps_per_run=3, counts=(10, 30), frames=2, render_size=120, peers=False, rss=False
    )
    assert result["env"] == "evacuation_v0" and result["scene"] == "station"
    assert [row["agents"] for row in result["steps"]] == [10, 30]
    assert set(result["loops"]) == {"consuming", "step_only"}
    for row, floor in zip(result["steps"], result["floor"]):
        assert len(row["runs"]) == 3 and row["agent_steps_per_s"] == np.median(row["runs"])
        assert row["step_only_agent_steps_per_s"] == np.median(row["step_only_runs"])
        # Rates only, no timing comparison: runs of 3 steps on a shared machine order them at random
        # (that the consuming loop is the step plus the work on its result is the bench's to print).
        assert all(0 < r < np.inf for r in [*row["runs"], *row["step_only_runs"], *floor["runs"]])
        assert row["share_of_floor"] == pytest.approx(row["agent_steps_per_s"] / floor["agent_steps_per_s"])
        assert row["steps_per_s"] == pytest.approx(row["agent_steps_per_s"] / row["agents"])
    render = result["render"]
    assert render["agents"] == 30
    assert render["topdown"]["shape"] == [120, 120, 3] and render["topdown"]["frames_per_s"] > 0
    assert result["jit_warmup_s"]["env"] > 0 and result["jit_warmup_s"]["first_frame"]["topdown"] > 0
    assert "peers" not in result and "rss" not in result
    # the infos' cost: the same consuming loop with and without them, at the largest count
    ic = result["infos_cost"]
    # a difference of two noisy loops: never fewer than 15 run pairs, whatever --runs says
    assert ic["agents"] == 30 and len(ic["shares"]) == 15 and ic["share"] == np.median(ic["shares"])
    assert ic["step_ms"] > 0 and ic["step_without_infos_ms"] > 0


def test_the_memory_probe_runs_only_the_env_in_a_fresh_process():
    # This process holds far more than one small env, whatever ran in it before; the probe's
    # figures are its own. (A small env with a frame peaks near 200 MB, as a test process does
    # that has run only this module: a ballast of 40 MB left this test to the order of the run.)
    big = np.ones(600_000_000 // 8)  # 600 MB here, which a fresh process does not carry
    out = rss_in_fresh_process("antmarch.envs.evacuation_v0", {"n_followers": 3}, 5, 0, ["topdown"])
    del big
    here = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    assert 0 < out["imports_mb"] <= out["env_mb"] <= out["with_render_mb"] < here
    assert out["private_mb"] > 0 and out["shared_libs_mb"] > 0


def test_the_floor_is_a_valid_parallel_env():
    names = [f"leader_{g}" for g in range(3)]
    parallel_api_test(DictFloorEnv(names, 5), num_cycles=50)


def test_registry_and_bad_names():
    assert set(BENCHMARKS) >= {"evacuation", "mountain-march"}
    with pytest.raises(ValueError, match="unknown env 'moon'"):
        get_benchmark("moon")
    with pytest.raises(ValueError, match="runs"):
        bench_evacuation(runs=2)


@pytest.mark.slow
def test_cli_prints_one_json_object_with_the_peers():
    cmd = [sys.executable, "-m", "antmarch.agents.cli.main", "bench", "--env", "evacuation"]
    done = subprocess.run(
        cmd + ["--runs", "3", "--steps", "2", "--json"], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert [row["agents"] for row in result["steps"]] == [10, 100, 1000]
    assert result["render"]["agents"] == 1000 and result["render"]["topdown"]["shape"] == [700, 700, 3]
    assert result["rss"]["agents"] == 1000 and result["rss_mb"] == result["rss"]["env_mb"] > 0
    for name in ("magent2_battle_v4", "mpe2_simple_spread_v4"):
        peer = result["peers"][name]
        assert peer["steps"] if peer["installed"] else peer["reason"]
        for row in peer.get("steps", []):  # rates only: 2 steps a run do not order them
            assert 0 < row["agent_steps_per_s"] < np.inf and 0 < row["step_only_agent_steps_per_s"] < np.inf
    sc = result["scripted"]
    assert (
        sc["agents"] == 5 and len(sc["cost_ratios"]) == 9 and min(sc["cost_ratios"]) > 0
    )  # at least 9 pairs
    assert sc["cost_ratio"] == pytest.approx(
        np.median(sc["cost_ratios"])
    )  # each run pair's raw / wrapped rate
    assert 0 < sc["policy_share"] <= 1
    if result["peers"]["magent2_battle_v4"]["installed"]:
        ratio = [r for r in result["ratios"] if r["peer"] == "magent2_battle_v4" and r["env_agents"] == 1000]
        assert len(ratio) == 1 and ratio[0]["ratio"] > 0
        h2h = result["head_to_head"]
        assert h2h["agents"] == 1000 and h2h["peer_agents"] == 968 and len(h2h["consuming"]["runs"]) == 3
        assert h2h["consuming"]["ratio"] == np.median(h2h["consuming"]["runs"]) > 0
        c = result["consumers"]
        assert c["agents"] == 1000 and c["peer_agents"] == 968 and c["load_avg_before"] >= 0
        for row in c["consumers"].values():  # the ratio of the medians of alternating runs
            assert len(row["runs"]) == len(row["peer_runs"]) == 3
            assert row["ratio"] == pytest.approx(np.median(row["runs"]) / np.median(row["peer_runs"]))
            # and each run over the peer's run beside it
            pairs = np.array(row["runs"]) / np.array(row["peer_runs"])
            assert row["run_ratio"] == pytest.approx(np.median(pairs))
            assert np.isfinite(row["step_us_for_goal"])  # the env.step its goal needs
    bad = subprocess.run(cmd + ["--runs", "2"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--runs" in bad.stderr


@pytest.mark.slow
def test_cli_benchmarks_the_march_the_same_way(capsys):
    cmd = [sys.executable, "-m", "antmarch.agents.cli.main", "bench", "--env", "mountain-march"]
    args = ["--runs", "3", "--steps", "2", "--counts", "10", "--no-peers", "--json"]
    done = subprocess.run(cmd + args, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["env"] == "mountain_march_v0" and result["terrain"] == "paper"
    assert [row["agents"] for row in result["steps"]] == [10] and len(result["floor"]) == 1
    assert set(result["render"]) == {"agents", "topdown", "perspective"}
    assert result["render"]["perspective"]["shape"] == [450, 600, 3]
    assert set(result["jit_warmup_s"]["first_frame"]) == {"topdown", "perspective"}
    assert result["rss"]["agents"] == 10 and result["rss_mb"] > 0 and "peers" not in result
    c = result["consumers"]
    assert c["agents"] == 10 and c["peer"] is None and list(c["consumers"]) == ["step", "sb3", "full", "hold"]
    for row in c["consumers"].values():
        assert len(row["runs"]) == 3 and row["agent_steps_per_s"] == np.median(row["runs"]) > 0
        assert "ratio" not in row
    # The same tables as the evacuation's, as the docs show them (the recorder lays out the same)
    from antmarch.agents.benchmark.tables import bench_tables

    _, printer = get_benchmark("mountain-march")
    printer(result)
    table = capsys.readouterr().out
    for text in (
        "mountain_march_v0 on paper",
        "agent-steps/s",
        "mountain_march_v0 at 10 agents (no peer: not asked for (--no-peers))",
        "Consuming: env.step",
        "step only",
        "API floor",
        "rgb_array perspective",
        "peak RSS",
    ):
        assert text in table
    tables = bench_tables(result, None, "antmarch bench")
    assert [t.name for t in tables] == [
        "speed-mountain-march-v0-consumers",
        "speed-mountain-march-v0",
        "speed-mountain-march-v0-costs",
    ]  # no peers measured: no table of them
    for t in tables:
        assert all(cell in table for row in t.rows for cell in row)


def test_consumer_loops_read_what_each_trainer_reads():
    from antmarch.agents.benchmark import consumers
    from antmarch.envs import evacuation_v0

    reads = []

    class Spy(dict):  # an info that records the keys read from it
        def get(self, key, default=None):
            reads.append(key)
            return dict.get(self, key, default)

        def __iter__(self):  # overridden, so dict(info) reads keys() rather than the storage
            return dict.__iter__(self)

        def keys(self):
            reads.append("*")
            return dict.keys(self)

    class Watched:
        def __init__(self) -> None:
            self.env = evacuation_v0.parallel_env(n_groups=2, n_followers=2)

        def __getattr__(self, name):
            return getattr(self.env, name)

        def step(self, actions):
            obs, rew, te, tr, infos = self.env.step(actions)
            return obs, rew, te, tr, {a: Spy(i) for a, i in infos.items()}

    env = Watched()
    for consumer, expected in (("step", []), ("sb3", ["episode", "is_success"] * 6), ("full", ["*"] * 6)):
        reads.clear()
        assert consumers._loop(env, 1, consumer, 0).rate > 0
        assert reads == expected, consumer
    out = consumers.consumer_loops(
        lambda: evacuation_v0.parallel_env(n_followers=3), 3, 4, 0, with_peer=False
    )
    assert out["peer"] is None and out["peer_reason"] == "not asked for (--no-peers)" and out["agents"] == 4
    assert all(len(row["runs"]) == 3 for row in out["consumers"].values())
    assert all(set(row["us_per_step"]) == {"actions", "step", "reading"} for row in out["consumers"].values())
    # the share of env.step in its kernel, from a run with the kernel's calls timed, then put back
    from antmarch.envs.evacuation import evacuation, step

    assert 0.0 < out["kernel_share"] < 1.0
    assert evacuation.world_step_kept is step.world_step_kept
    # the observation pool's gain: step-only runs with it on and off, alternating, and it on again after
    from antmarch.envs.common import dicts

    pool = out["pool"]
    # a difference of two noisy loops, as the infos' cost: never fewer than 15 run pairs
    assert pool["pooling"] is dicts.POOLING is True and len(pool["on_runs"]) == len(pool["off_runs"]) == 15
    ratios = np.array(pool["on_runs"]) / np.array(pool["off_runs"])
    assert pool["gain"] == pytest.approx(np.median(ratios) - 1.0) and pool["goal"] == consumers.POOL_GOAL
    assert "observation pool buys the step-only consumer" in consumers.pool_line(pool)


def test_consumer_loops_split_each_step_into_actions_env_step_and_reading():
    from antmarch.agents.benchmark import consumers
    from antmarch.envs import evacuation_v0

    class Slow:  # env.step takes at least 4 ms, and reading an info key 1 ms
        def __init__(self) -> None:
            self.env = evacuation_v0.parallel_env(n_groups=2, n_followers=2)

        def __getattr__(self, name):
            return getattr(self.env, name)

        def step(self, actions):
            time.sleep(0.004)
            obs, rew, te, tr, infos = self.env.step(actions)
            return obs, rew, te, tr, {a: SlowInfo(i) for a, i in infos.items()}

    class SlowInfo(dict):
        def get(self, key, default=None):
            time.sleep(0.001)
            return dict.get(self, key, default)

    for consumer in ("step", "sb3"):
        t = consumers._loop(Slow(), 5, consumer, 0)
        per_step = 6 / t.rate * 1e6  # 6 agents a step
        assert t.step_us >= 4000 and t.actions_us > 0
        if consumer == "step":
            assert t.reading_us == 0.0
        else:  # two keys of each of 6 infos, each read taking at least 1 ms
            assert t.reading_us >= 12_000
        # the parts are the loop, but for its own bookkeeping
        assert 0.97 * per_step <= t.actions_us + t.step_us + t.reading_us <= per_step


def test_the_step_budget_is_the_env_step_at_which_a_loop_meets_its_goal():
    from antmarch.agents.benchmark import consumers

    def row(rate, peer_rate, actions, step, reading):
        return {
            "agent_steps_per_s": rate,
            "peer_agent_steps_per_s": peer_rate,
            "us_per_step": {"actions": actions, "step": step, "reading": reading},
        }

    out = {
        "consumers": {
            "step": row(600_000.0, 400_000.0, 100.0, 1500.0, 0.0),  # 1.5x of a 1.5x goal: met just
            "full": row(300_000.0, 200_000.0, 100.0, 1400.0, 1500.0),  # 1.5x of 2x: short
            "hold": {"agent_steps_per_s": 1.0, "us_per_step": {}},  # no peer: no budget
        }
    }
    consumers.add_step_budgets(out, {"consumers_ratio_to_magent2": 2.0, "step_only_ratio_to_magent2": 1.5})
    step, full = out["consumers"]["step"], out["consumers"]["full"]
    assert step["step_us_for_goal"] == pytest.approx(1500.0)  # the goal is met: the step may stay
    # full: the loop takes 3000 us a step at 1.5x; at 2x it would take 2250, with the same 100 + 1500
    # around the step, so the step would have to come down to 650 us
    assert full["step_us_for_goal"] == pytest.approx(650.0)
    loop_at_budget = 100.0 + full["step_us_for_goal"] + 1500.0
    assert 300_000.0 * 3000.0 / loop_at_budget / 200_000.0 == pytest.approx(2.0)
    assert "step_us_for_goal" not in out["consumers"]["hold"]
    # the march holds its step-only loop to a goal of its own; an env with one goal holds every loop to it
    assert consumers.consumer_goal({"consumers_ratio_to_magent2": 2.0}, "step") == 2.0
    assert consumers.consumer_goal({}, "full") is None


# A fresh process: in this one, other tests may have stepped the envs already. The stand-in for
# the consumer loops reports whether the env's step kernel has run once, loaded or compiled.
_KERNEL_LOADED_BEFORE_THE_LOOPS = """
import importlib, sys
import antmarch.agents.benchmark.envs as bench
from antmarch.envs import get_spec

spec = get_spec(sys.argv[1])
module, name = spec.bench.step_kernels[0].split(":")
kernel = getattr(importlib.import_module(module), name)

def loops(*args, **kwargs):
    print("signatures", len(kernel.signatures))
    raise SystemExit(0)

bench.consumer_loops = loops
bench.bench_spec(spec, runs=3, steps_per_run=1, counts=(10,), peers=False, rss=False,
                 consumers_only=sys.argv[2] == "consumers-only")
"""


@pytest.mark.parametrize("env", ["evacuation", "mountain-march"])
@pytest.mark.parametrize("mode", ["consumers-only", "whole"])
def test_the_step_kernels_load_before_the_consumer_loops_start(env, mode):
    """numba loads a kernel at its first call: the bench's first step comes before the clocks,
    in --consumers-only as in the whole bench (a reset alone calls no step kernel)."""
    done = subprocess.run(
        [sys.executable, "-c", _KERNEL_LOADED_BEFORE_THE_LOOPS, env, mode],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[-2:] == ["signatures", "1"], done.stdout
