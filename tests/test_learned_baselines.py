"""The benchmark's learned baselines: training on a task's training episodes only, the training
script end to end, a BenchMARL policy as a team, and the committed curves against the cells."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from antmarch.agents.benchmark import leaderboard
from antmarch.agents.benchmark.suite import BenchTask, get_task

ROOT = Path(__file__).resolve().parents[1]
CURVES = leaderboard.PUBLISHED / "ppo_curves_v0.json"


def load_example(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _tiny_task(exposed: str) -> BenchTask:
    return BenchTask(
        "tiny-train",
        0,
        "evacuation",
        "a short station episode",
        env_kwargs={"scene": "station", "n_groups": 2, "n_followers": 2},
        starts="spawn-region",
        exposed=exposed,
        train_seeds=tuple(range(5)),
        eval_seeds=(100, 101),
        max_cycles=15,
    )


@pytest.mark.rl
@pytest.mark.parametrize("exposed, slots", [("leader_*", 2), ("*", 6)])
def test_task_vec_env_plays_the_tasks_training_episodes_only(exposed, slots):
    from antmarch.agents.rl.task_train import TaskVecEnv
    from antmarch.envs import evacuation_v0

    task = _tiny_task(exposed)
    vec = TaskVecEnv(task, n_envs=2, seed=3)
    try:
        assert vec.k == slots and vec.exposed[0] == "leader_0"
        obs = vec.reset()
        seen = list(vec.train_seeds_used)
        assert len(seen) == 2 and set(seen) <= set(task.train_seeds)
        assert vec.episode_seeds == seen

        def start_of(seed: int) -> np.ndarray:  # the task's episode of ``seed``, from a fresh env
            kwargs, options = task.episode(seed, train=True)
            env = evacuation_v0.parallel_env(**kwargs)
            ref, _ = env.reset(seed=seed, options=options)
            env.close()
            return np.stack([ref[a] for a in vec.exposed])

        for i, seed in enumerate(seen):
            np.testing.assert_array_equal(obs[i * slots : (i + 1) * slots], start_of(seed))
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(task.max_cycles + 1):
            obs, _, dones, _ = vec.step(rng.uniform(-1, 1, (vec.num_envs, 2)).astype(np.float32))
            for i in np.flatnonzero(dones[::slots]):  # a copy that ended starts the next drawn seed's episode
                ended += 1
                np.testing.assert_array_equal(
                    obs[i * slots : (i + 1) * slots], start_of(vec.episode_seeds[i])
                )
        assert ended >= 2, "every copy's 15-step episode ended"
        assert len(vec.train_seeds_used) == 2 + ended
        assert set(vec.train_seeds_used) <= set(task.train_seeds)
    finally:
        vec.close()
    again = TaskVecEnv(task, n_envs=2, seed=3)
    again.reset()
    assert again.train_seeds_used == seen  # the draw is the run's seed's
    again.close()


@pytest.mark.slow
@pytest.mark.rl
def test_benchmark_ppo_script_trains_evaluates_and_publishes_end_to_end(tmp_path, monkeypatch, capsys):
    script = load_example("benchmark_ppo")
    out = tmp_path / "runs"
    curves, figure = tmp_path / "curves.json", tmp_path / "curves.png"
    argv = ["benchmark_ppo.py", "--out", str(out), "--tasks", "bottleneck-egress-v0", "--seeds", "0"]
    argv += ["--env-steps", "64", "--n-envs", "1", "--quick", "--write"]
    argv += ["--curves", str(curves), "--figure", str(figure)]
    monkeypatch.setattr("sys.argv", argv)
    script.main()
    record = json.loads((out / "bottleneck-egress-v0" / "train-seed-0" / "curve.json").read_text())
    assert record["env_steps"] >= 64 and record["budget_env_steps"] == 64
    assert record["task"] == "bottleneck-egress-v0" and record["exposed"] == "*"
    cells = sorted((out / "cells" / "bottleneck-egress-v0" / "ppo" / "train-seed-0").glob("*.json"))
    assert [c.name for c in cells] == ["seed-10000.json", "seed-10001.json"]
    cell = json.loads(cells[0].read_text())
    assert cell["team"] == "ppo" and cell["train_seed"] == 0 and cell["status"] == "ok"
    assert cell["budget_env_steps"] == 64 and cell["checkpoint"].endswith("model.zip")
    published = json.loads(curves.read_text())
    assert published["runs"]["bottleneck-egress-v0"]["0"]["env_steps"] == record["env_steps"]
    assert figure.stat().st_size > 10_000
    # a second run finds the run trained and evaluated: it trains and evaluates nothing again
    model = out / "bottleneck-egress-v0" / "train-seed-0" / "model.zip"
    stamps = [p.stat().st_mtime_ns for p in (model, *cells)]
    script.main()
    assert [p.stat().st_mtime_ns for p in (model, *cells)] == stamps
    assert "mean time to safety" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.rl("benchmarl", "torchrl", "tensordict", "torch")
def test_a_tiny_benchmarl_policy_evaluates_as_a_benchmark_team(tmp_path):
    from antmarch.agents.benchmark.run import check_team, run_cell
    from antmarch.agents.benchmark.suite import behaviour_digest
    from antmarch.agents.rl.benchmarl_bench import MarlPolicy, train_mappo
    from antmarch.envs.common.actions import DISCRETE_DIRECTIONS
    from antmarch.planners.errors import InputError

    path = tmp_path / "mappo.pt"
    rec = train_mappo("bottleneck-egress-v0", path, frames=40, seed=0, batch=20)
    assert rec["env_steps"] >= 40 and len(rec["curve"]) == 2
    task = get_task("bottleneck-egress-v0")
    team = f"benchmarl:{path}"
    assert check_team(team, task) == team
    with pytest.raises(InputError, match="no checkpoint"):
        check_team(f"benchmarl:{tmp_path / 'missing.pt'}", task)
    policy = MarlPolicy(path)
    assert set(policy.group_map) == {"leader", "follower_0", "follower_1"}
    from antmarch.agents.evaluation.compare import make_env

    kwargs, options = task.episode(task.eval_seeds[0])
    env = make_env(task.env, kwargs)
    first, _ = env.reset(seed=task.eval_seeds[0], options=options)
    policy.reset(env)
    obs = np.stack([first["leader_0"], first["follower_1_3"]])
    acts = policy.act_batch(["leader_0", "follower_1_3"], obs)
    # a discrete move, handed to the continuous env as its velocity fraction (float32, as the Box)
    moves = DISCRETE_DIRECTIONS.astype(np.float32)
    assert acts.shape == (2, 2) and acts.dtype == np.float32
    assert all((moves == a).all(axis=1).any() for a in acts)
    env.close()
    cell = run_cell(task.id, "v0", team, task.eval_seeds[0], behaviour_digest(task), str(tmp_path / "cells"))
    assert cell["status"] == "ok", cell.get("error")
    assert cell["metrics"]["agents"] == 20 and cell["metrics"]["time_to_safety_s"] > 0
    (tmp_path / "bad.pt").write_bytes(b"not a policy")
    with pytest.raises(InputError, match="not a BenchMARL policy file"):
        MarlPolicy(tmp_path / "bad.pt")


def test_the_committed_learned_runs_match_their_cells_and_the_leaderboard():
    curves = json.loads(CURVES.read_text())
    cells = json.loads((leaderboard.PUBLISHED / "v0.json").read_text())["cells"]
    readme = (ROOT / "README.md").read_text()
    for team, runs in (("ppo", curves["runs"]), ("mappo", curves.get("mappo", {}))):
        mine = [c for c in cells if c["team"] == team]
        assert mine, f"no {team} cells committed"
        assert {c["task"] for c in mine} == set(runs)
        for task_id, by_seed in runs.items():
            task = get_task(task_id)
            assert task.exposed in ("*", "leader_*")
            for seed, run in by_seed.items():
                assert run["task"] == task_id and run["seed"] == int(seed)
                assert run["env_steps"] >= run["budget_env_steps"]
                if team == "ppo":
                    assert run["budget_env_steps"] == curves["budgets_env_steps"][task_id]
                    assert run["curve"] and run["curve"][-1]["env_steps"] <= run["env_steps"]
                ran = [c for c in mine if c["task"] == task_id and c["train_seed"] == int(seed)]
                assert sorted(c["seed"] for c in ran) == list(task.eval_seeds)
                assert all(c["status"] == "ok" for c in ran)
                assert {c["budget_env_steps"] for c in ran} == {run["budget_env_steps"]}
        rows = [line for line in readme.splitlines() if line.startswith(f"| {team} |")]
        assert len(rows) == 1, f"README's leaderboard has no single {team} row"
        cols = [x.strip() for x in rows[0].split("|")]
        n_runs = len(next(iter(runs.values()))) * 20
        assert cols[6] == str(len(runs)) and cols[7] == str(n_runs), rows[0]
