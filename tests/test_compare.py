"""antmarch compare and rollout: executors agree, the CLI outputs, and a PPO model in the table."""

from __future__ import annotations

import csv
import functools
import json
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

from antmarch.agents.cli.main import main
from antmarch.agents.evaluation.compare import compare, default_teams
from antmarch.agents.evaluation.metrics import mean_ci
from antmarch.agents.plots.plot_compare import PlotExtraMissing, episode_curves, plot_compare
from antmarch.agents.policies import ScriptedFollower
from antmarch.agents.team import ScriptedAgents
from antmarch.envs import evacuation_v0

SMALL = {"n_followers": 2, "max_cycles": 400}


def strip(result):
    """The numbers of a compare result, without the planning CPU times (they are measured)."""
    out = {}
    for team, data in result["teams"].items():
        for ep in data["episodes"]:
            out[(team, ep["seed"])] = {
                k: v
                for k, v in ep.items()
                if k not in ("planning_cpu_s", "plans") and not k.endswith("cpu_s")
            }
    return out


def test_mean_ci():
    s = mean_ci([1.0, 2.0, 3.0])
    assert s["mean"] == 2.0 and s["ci95"] == pytest.approx(4.303 * 1.0 / 3**0.5) and s["n"] == 3
    assert mean_ci([float("nan")])["n"] == 0


@pytest.mark.slow
@pytest.mark.rl
def test_local_and_ray_give_the_same_numbers():
    teams, seeds = ["aco", "greedy"], [0, 1]
    local = compare("evacuation", teams, seeds, SMALL, executor="local", max_workers=2, progress=False)
    ray = compare("evacuation", teams, seeds, SMALL, executor="ray", max_workers=2, progress=False)
    assert strip(local) == strip(ray)
    assert local["teams"]["aco"]["summary"]["evacuated_pct"]["n"] == 2


@pytest.mark.slow
def test_compare_cli_json_csv_and_plot(tmp_path, capsys):
    out_csv, out_png = tmp_path / "table.csv", tmp_path / "compare.png"
    code = main(
        ["compare", "--policies", "aco,greedy", "--seeds", "2", "--agents", "3", "--max-cycles", "300",
         "--executor", "serial", "--no-progress", "--csv", str(out_csv), "--plot", str(out_png), "--json"]
    )  # fmt: skip
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["teams"]) == {"aco", "greedy"} and data["seeds"] == [0, 1]
    rows = list(csv.DictReader(out_csv.open()))
    assert [r["team"] for r in rows] == ["aco", "greedy"]
    assert float(rows[0]["planning_cpu_s_mean"]) > 0 and float(rows[1]["planning_cpu_s_mean"]) == 0
    assert main(["compare", "--policies", "aco,nonsense", "--seeds", "1"]) == 2
    # the evacuated-over-time series: non-decreasing, ending at the episode's evacuated share
    for team in data["teams"].values():
        for ep in team["episodes"]:
            share = np.asarray(ep["curve"])[:, 1]
            assert np.all(np.diff(share) >= 0) and share[-1] == pytest.approx(ep["evacuated_pct"])
        grid = np.asarray(team["curve"])[:, 0]
        per_ep = episode_curves(team, grid)
        assert per_ep.shape == (2, len(grid))
        assert np.allclose(per_ep.mean(axis=0), np.asarray(team["curve"])[:, 1])
    image = imageio.imread(out_png)
    assert image.ndim == 3 and image.shape[0] > 400 and image.shape[1] > 400
    assert image.std() > 10  # drawn, not blank
    assert data["plot"] == str(out_png) and not list(tmp_path.glob(".*tmp*"))


def test_plot_errors_are_named(tmp_path, monkeypatch):
    result = {"env": "evacuation", "seeds": [0], "teams": {"aco": {
        "summary": {"evacuated_pct": {"mean": 100.0, "ci95": None, "n": 1}},
        "curve": [[0.0, 0.0], [10.0, 100.0]],
        "episodes": [{"curve": [[0.0, 0.0], [10.0, 100.0]]}],
    }}}  # fmt: skip
    with pytest.raises(ValueError, match="--plot: expected a .png"):
        plot_compare(result, tmp_path / "x.txt")
    with pytest.raises(ValueError, match="does not exist"):
        plot_compare(result, tmp_path / "nope" / "x.png")
    with pytest.raises(ValueError, match="metrics: 'casualties'"):
        plot_compare(result, tmp_path / "x.png", metrics=["casualties"])
    assert plot_compare(result, tmp_path / "x.svg").read_text().lstrip().startswith("<?xml")
    monkeypatch.setitem(sys.modules, "matplotlib.backends.backend_agg", None)
    with pytest.raises(PlotExtraMissing, match=r"antmarch\[plot\]"):
        plot_compare(result, tmp_path / "y.png")
    assert not (tmp_path / "y.png").exists()


def test_compare_march_defaults_and_env_only_teams(capsys):
    assert default_teams("mountain-march") == ["aco", "independent", "greedy", "random"]
    assert "distance_field" in default_teams("evacuation")
    with pytest.raises(ValueError, match="distance_field.*--env evacuation"):
        compare("mountain-march", ["distance_field"], [0], progress=False)


@pytest.mark.slow
def test_rollout_writes_a_gif(tmp_path, capsys):
    gif = tmp_path / "evac.gif"
    assert main(["rollout", "--agents", "3", "--gif", str(gif), "--frame-every", "50", "--size", "160"]) == 0
    text = capsys.readouterr().out
    assert "evacuated %: 100.000" in text and "wrote" in text
    frames = imageio.mimread(gif)
    assert len(frames) > 5 and frames[0].shape == (160, 160, 3)
    assert not list(tmp_path.glob(".*tmp*"))


def leaders_only_env():
    return ScriptedAgents(
        evacuation_v0.parallel_env(n_followers=3, max_cycles=200), {"follower_*": ScriptedFollower()}
    )


@pytest.mark.slow
@pytest.mark.rl
def test_ppo_trains_on_scripted_agents_and_is_compared(tmp_path):
    from antmarch.agents.rl.sb3 import PPOPolicy, train_ppo

    path = train_ppo(
        functools.partial(leaders_only_env), total_timesteps=2000, seed=0, save_path=tmp_path / "m.zip"
    )
    policy = PPOPolicy(path)
    assert policy.observation_space.shape == evacuation_v0.parallel_env().observation_space("leader_0").shape
    result = compare("evacuation", [f"ppo:{path}", "greedy"], [0], {"n_followers": 3, "max_cycles": 200},
                     executor="serial", progress=False)  # fmt: skip
    ppo = result["teams"][f"ppo:{path}"]["summary"]
    assert ppo["evacuated_pct"]["n"] == 1 and ppo["steps"]["mean"] == 200


@pytest.mark.slow
def test_march_compare_and_rollout_cli(tmp_path, capsys):
    code = main(
        ["compare", "--env", "mountain-march", "--terrain", "paper-snipers", "--policies", "aco,greedy",
         "--seeds", "1", "--agents", "3", "--executor", "serial", "--no-progress"]
    )  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    assert "arrived %" in text and "cliff agent-steps" in text
    aco_row = next(line for line in text.splitlines() if line.startswith("| aco |"))
    assert aco_row.split("|")[2].strip() == "100.0"
    gif = tmp_path / "march.gif"
    code = main(
        ["rollout", "--env", "mountain-march", "--terrain", "paper-snipers", "--agents", "3", "--gif", str(gif),
         "--frame-every", "200", "--size", "160"]
    )  # fmt: skip
    assert code == 0
    assert "arrived %: 100.000" in capsys.readouterr().out
    frames = imageio.mimread(gif)
    assert len(frames) > 5 and frames[0].shape[:2] == (160, 160)
    assert main(["rollout", "--env", "mountain-march", "--team", "distance_field"]) == 2
