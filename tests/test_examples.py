"""The examples of the agents' targets run, small, and show what they claim.

Each example is loaded from its file and its ``main(argv)`` called in this process (the serial
executor, one or two seeds, a few agents); the 20-seed figures come from running them whole.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from antmarch.agents.evaluation.compare import make_team
from antmarch.agents.policies import ScriptedFollower

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.slow


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_compare_policies_meets_the_station_targets(capsys, tmp_path):
    out = load("compare_policies").main(
        ["--seeds", "1", "--agents", "4", "--policies", "aco,optimal,greedy", "--executor", "serial",
         "--csv", str(tmp_path / "t.csv")]
    )  # fmt: skip
    text = capsys.readouterr().out
    assert "| aco |" in text and "| optimal |" in text and "| greedy |" in text
    assert [met for *_, met in out["checks"]] == [True] * 4, out["checks"]
    assert text.count("met: ") == 4 and "NOT MET" not in text
    assert (tmp_path / "t.csv").read_text().startswith("team,n_seeds")


def test_leader_idea_measures_the_planning_saving(capsys):
    out = load("leader_idea").main(["--seeds", "1", "--sizes", "2,4", "--executor", "serial"])
    text = capsys.readouterr().out
    assert "| 4 | independent |" in text and "followers' path / optimal" in text
    # The saving's cause: the leader plans once for the group, the independent team once per agent.
    plans = [met for what, _, met in out["checks"] if "plans once" in what]
    assert plans == [True, True], out["checks"]
    # Its size is a timing, printed by the example (met or NOT MET), not asserted here: one plan
    # takes about 25 ms, and on a shared machine a call now and then takes twice that, so the
    # ratio at 2 agents (about 2x) can fall to 1x in a run.
    cpu = [
        r["teams"][t]["summary"]["planning_cpu_s"]["mean"]
        for r in out["sizes"].values()
        for t in ("aco", "independent")
    ]
    assert all(c > 0 for c in cpu), cpu
    assert (
        "2 agents: the leader idea saves planning CPU" in text
        and "4 agents: the leader idea saves planning CPU" in text
    )


def test_spreading_fire_leader_replans_and_greedy_is_worse(capsys):
    out = load("spreading_fire_replan").main(
        ["--seeds", "1", "--agents", "4", "--policies", "aco,greedy", "--executor", "serial"]
    )
    text = capsys.readouterr().out
    assert "(fire on route)" in text
    assert [met for *_, met in out["checks"]] == [True] * 3, out["checks"]


def test_march_leader_arrives_past_the_snipers(capsys):
    out = load("march_leader").main(
        ["--seeds", "1", "--agents", "3", "--policies", "aco,greedy", "--executor", "serial"]
    )
    text = capsys.readouterr().out
    assert "arrived %" in text and "cliff agent-steps" in text
    assert [met for *_, met in out["checks"]] == [True] * 3, out["checks"]


@pytest.mark.rl
def test_scripted_agents_rl_trains_the_leader_and_compares_it(capsys, tmp_path):
    model = tmp_path / "leader.zip"
    out = load("scripted_agents_rl").main(
        ["--timesteps", "256", "--n-steps", "64", "--agents", "3", "--max-cycles", "60", "--seeds", "1",
         "--executor", "serial", "--out", str(model)]
    )  # fmt: skip
    text = capsys.readouterr().out
    assert model.is_file() and out["trained_agents"] == ["leader_0"]
    ppo = out["teams"][f"ppo:{model}"]["summary"]
    assert ppo["steps"]["mean"] == 60 and ppo["agents"]["mean"] == 3
    team = make_team(f"ppo:{model}")  # the team compare ran: the model leads scripted followers
    assert team.patterns == ["leader_*", "follower_*"] and isinstance(team.policies[1], ScriptedFollower)
    assert f"| ppo:{model} |" in text and "| aco |" in text


@pytest.mark.parametrize(
    "name",
    ["evacuation_random", "march_random", "web3d_replay", "bench_web3d", "train_ppo", "scripted_agents_rl"],
)
def test_an_example_writes_nothing_unless_told_where(name, tmp_path):
    import os
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, str(EXAMPLES / f"{name}.py")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, SDL_VIDEODRIVER="dummy"),
    )
    assert done.returncode == 2, done.stderr
    assert "the following arguments are required: --out" in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["bench_plan2d", "bench_plan3d"])
def test_the_cold_kernel_figure_empties_the_cache_the_package_reads(name, monkeypatch, tmp_path):
    import subprocess

    from antmarch.planners import jit

    module = load(name)
    seen = []

    def fake_run(cmd, env=None, **kwargs):
        seen.append(env)
        assert list(Path(env[jit.CACHE_ENV]).iterdir()) == []  # empty when the process starts
        return subprocess.CompletedProcess(cmd, 0, stdout="1.0\n", stderr="")

    monkeypatch.setenv(jit.CACHE_ENV, str(tmp_path / "warm"))
    monkeypatch.setattr(module.subprocess, "run", fake_run)
    if name == "bench_plan2d":
        module.jit_times()
    else:
        module.warmup_in_new_process(cold=True)
    assert seen and seen[0][jit.CACHE_ENV] != str(tmp_path / "warm")


def test_an_experiment_records_its_table_and_renders_the_page(tmp_path, monkeypatch):
    """--record writes docs/results/<name>.json and fills the page's block from it (in a copy of the layout)."""
    from antmarch.agents.evaluation import experiments

    (tmp_path / "docs").mkdir()
    (tmp_path / "examples").mkdir()
    (tmp_path / "README.md").write_text("no block\n")
    page = tmp_path / "docs" / "p.md"
    other = "<!-- results:not-recorded -->\nkept\n<!-- /results:not-recorded -->\n"
    page.write_text(
        "intro\n<!-- results:march-snipers -->\n<!-- /results:march-snipers -->\n" + other + "end\n"
    )
    script = tmp_path / "examples" / "march_leader.py"
    stat = {"mean": 100.0, "ci95": 0.0, "n": 1}
    result = {"outcome": "arrived", "teams": {"aco": {"summary": {"arrived_pct": stat}}}, "seeds": [0]}
    experiments.publish_result(
        result, "march-snipers", "one seed", str(script), ["--seeds", "1", "--record"], True
    )
    saved = json.loads((tmp_path / "docs" / "results" / "march-snipers.json").read_text())
    assert saved["command"] == "python examples/march_leader.py --seeds 1"
    assert saved["columns"][0] == "team" and saved["rows"][0][0] == "aco"
    text = page.read_text()
    assert "*one seed*" in text and "| aco | 100.0 ± 0.0 |" in text and text.endswith(other + "end\n")


def test_record_speed_lays_out_every_figure_the_bench_measured(capsys):
    module = load("record_speed")
    module.main(["--env", "evacuation", "--runs", "3", "--steps", "3", "--counts", "10", "20", "--no-peers"])
    out = capsys.readouterr().out
    tables = out.split("<sub>")
    # the consumers, the counts and the costs, each with its command line (no peers measured: no table of them)
    assert len(tables) == 4
    assert "| consumer | agent-steps/s |" in tables[0] and "(no peer: " in tables[0]
    for name in ("step", "sb3", "full", "hold"):
        assert f"\n| {name} | " in tables[0]
    counts = [line.split(" | ")[0] for line in tables[1].splitlines() if line[:4] in ("| 10", "| 20")]
    assert counts == ["| 10", "| 20"]
    assert "| infos at 20 agents" in tables[2] and "| peak RSS of a fresh process" in tables[2]
    assert out.count("python examples/record_speed.py --env evacuation --runs 3") == 3
