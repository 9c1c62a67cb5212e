"""PPO through SuperSuit and SB3: training, saving, loading and playing, on a small env of our own.

The env below is small on purpose (seconds to train) but a full ParallelEnv: agents that reach
the goal leave early (black death), the rest are truncated at max_cycles, and it has a
continuous and a discrete action space.
"""

from __future__ import annotations

import os
import pickle
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.test import parallel_api_test

from antmarch.agents import rl

ROOT = Path(__file__).resolve().parents[1]
DISCRETE_MOVES = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.float32)


class GoalReach(ParallelEnv):
    """Point masses in [-1, 1]^2 that must reach the origin; an agent at the goal is removed."""

    metadata = {"name": "goal_reach_v0", "render_modes": []}
    render_mode = None

    def __init__(self, n_agents: int = 3, continuous: bool = True, max_cycles: int = 40):
        self.possible_agents = [f"agent_{i}" for i in range(n_agents)]
        self.continuous = continuous
        self.max_cycles = max_cycles
        self._obs_space = gymnasium.spaces.Box(-2.0, 2.0, (4,), np.float32)
        self._act_space = (
            gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32) if continuous else gymnasium.spaces.Discrete(5)
        )
        self.np_random, _ = seeding.np_random(None)
        self.agents: list[str] = []

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _obs(self, i: int) -> np.ndarray:
        return np.concatenate([self.pos[i], self.vel[i]]).astype(np.float32)

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        self.agents = self.possible_agents[:]
        self.pos = self.np_random.uniform(-1.0, 1.0, (len(self.agents), 2))
        self.vel = np.zeros_like(self.pos)
        self.t = 0
        return {a: self._obs(i) for i, a in enumerate(self.agents)}, {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        for agent in self.agents:
            i = self.possible_agents.index(agent)
            a = actions[agent]
            move = np.asarray(a, np.float32) if self.continuous else DISCRETE_MOVES[int(a)]
            before = np.linalg.norm(self.pos[i])
            self.vel[i] = 0.1 * np.clip(move, -1, 1)
            self.pos[i] = np.clip(self.pos[i] + self.vel[i], -1.5, 1.5)
            after = np.linalg.norm(self.pos[i])
            obs[agent] = self._obs(i)
            rew[agent] = float(before - after)
            term[agent] = bool(after < 0.15)
            trunc[agent] = self.t >= self.max_cycles
            info[agent] = {}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, info


def test_goal_reach_is_a_valid_parallel_env():
    parallel_api_test(GoalReach(), num_cycles=100)
    parallel_api_test(GoalReach(continuous=False), num_cycles=100)


def _exposure(which: str, max_cycles: int = 40):
    """evacuation_v0 with every agent, the leader only or the followers only exposed."""
    from antmarch.agents.policies import ACOLeader, ScriptedFollower
    from antmarch.agents.team import ScriptedAgents
    from antmarch.envs import evacuation_v0

    env = evacuation_v0.parallel_env(n_groups=1, n_followers=3, max_cycles=max_cycles)
    if which == "leaders":
        return ScriptedAgents(env, {"follower_*": ScriptedFollower()})
    if which == "followers":
        return ScriptedAgents(env, {"leader_*": ACOLeader()})
    return env


@pytest.mark.parametrize("which", ["everyone", "leaders", "followers"])
@pytest.mark.rl
def test_supersuit_episode_ends_on_the_step_after_the_last_without_moving_anyone(which):
    """SuperSuit's black death steps once more after the last agent has gone; that step is empty."""
    vec = rl.make_vec_env(lambda: _exposure(which, max_cycles=5), n_envs=1)
    inner = vec.venv.vec_envs[0].par_env.unwrapped
    world_steps = []
    step_world = inner._step_world
    inner._step_world = lambda act: (world_steps.append(inner._cycles), step_world(act))[1]
    vec.reset()
    n = vec.num_envs
    for step in range(1, 7):
        _, rewards, dones, _ = vec.step(np.zeros((n, 2), np.float32))
        assert dones.all() == (step == 6), (step, dones)
    assert rewards.tolist() == [0.0] * n
    assert world_steps == [0, 1, 2, 3, 4], "the trailing step moves no agent, scripted or not"
    vec.close()


@pytest.mark.parametrize("which", ["everyone", "leaders", "followers"])
@pytest.mark.rl
def test_sb3_ppo_with_its_own_seed_trains_on_any_exposure(which):
    """PettingZoo's SB3 recipe with the seed given to PPO itself, as SB3 users write it."""
    from stable_baselines3 import PPO

    def run():
        vec = rl.make_vec_env(lambda: _exposure(which), n_envs=2)
        model = PPO("MlpPolicy", vec, seed=7, n_steps=32, batch_size=64, n_epochs=1, device="cpu")
        model.learn(total_timesteps=200)
        vec.close()
        return model

    model = run()
    assert model.num_timesteps >= 200
    slots = {"everyone": 4, "leaders": 1, "followers": 3}[which]
    assert model.n_envs == 2 * slots
    again = run()
    for (k, v), w in zip(model.policy.state_dict().items(), again.policy.state_dict().values()):
        assert np.array_equal(v.numpy(), w.numpy()), k


@pytest.mark.slow
@pytest.mark.parametrize("continuous", [True, False], ids=["box", "discrete"])
@pytest.mark.rl
def test_train_save_load_act(tmp_path, continuous):
    path = rl.train_ppo(
        lambda: GoalReach(continuous=continuous),
        total_timesteps=2000,
        seed=3,
        save_path=tmp_path / "ppo.zip",
        n_envs=2,
    )
    assert path == tmp_path / "ppo.zip" and path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["ppo.zip"], "no temp file left behind"
    meta = rl.read_metadata(path)
    assert meta["seed"] == 3 and meta["agents"] == ["agent_0", "agent_1", "agent_2"]
    assert meta["num_timesteps"] >= 2000 and meta["agent_steps_per_s"] > 0

    policy = rl.PPOPolicy(path)
    env = GoalReach(continuous=continuous)
    obs, _ = env.reset(seed=11)
    action = policy.act("agent_0", obs["agent_0"], env)
    if continuous:
        assert isinstance(action, np.ndarray) and action.dtype == np.float32 and action.shape == (2,)
    else:
        assert isinstance(action, int) and 0 <= action < 5
    assert env.action_space("agent_0").contains(action)

    names = list(obs)
    batch = policy.act_batch(names, np.stack([obs[a] for a in names]))
    assert batch.shape == ((3, 2) if continuous else (3,))
    assert batch.dtype == (np.float32 if continuous else np.int64)
    singles = np.array([policy(a, obs[a]) for a in names])
    # one forward pass of 3 rows and 3 of 1 row round differently in the last float32 bit
    np.testing.assert_allclose(batch, singles, rtol=0, atol=1e-6)

    # a whole episode through the env, every action valid
    steps = 0
    while env.agents:
        obs, *_ = env.step({a: policy.act(a, obs[a], env) for a in env.agents})
        steps += 1
    assert 1 <= steps <= env.max_cycles

    clone = pickle.loads(pickle.dumps(policy))
    np.testing.assert_array_equal(
        clone.act_batch(names[:1], batch_obs := np.zeros((1, 4))), policy.act_batch(names[:1], batch_obs)
    )


@pytest.mark.slow
@pytest.mark.rl
def test_training_is_deterministic_for_a_seed(tmp_path):
    def params(path):
        policy = rl.PPOPolicy(path)
        return {k: v.numpy().copy() for k, v in policy.model.policy.state_dict().items()}

    kwargs = dict(total_timesteps=1024, n_envs=2, ppo_kwargs={"n_steps": 64, "n_epochs": 2})
    a = params(rl.train_ppo(GoalReach, seed=5, save_path=tmp_path / "a.zip", **kwargs))
    b = params(rl.train_ppo(GoalReach, seed=5, save_path=tmp_path / "b.zip", **kwargs))
    c = params(rl.train_ppo(GoalReach, seed=6, save_path=tmp_path / "c.zip", **kwargs))
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert any(not np.array_equal(a[k], c[k]) for k in a), "another seed trains another policy"


@pytest.mark.slow
@pytest.mark.rl
def test_stochastic_play_repeats_with_the_policy_seed(tmp_path):
    path = rl.train_ppo(GoalReach, total_timesteps=256, seed=0, save_path=tmp_path / "m.zip")
    policy = rl.PPOPolicy(path, deterministic=False)
    obs = np.random.default_rng(0).uniform(-1, 1, (50, 4)).astype(np.float32)
    names = [f"agent_{i}" for i in range(50)]
    policy.reset(seed=9)
    first = policy.act_batch(names, obs)
    policy.reset(seed=9)
    np.testing.assert_array_equal(first, policy.act_batch(names, obs))
    assert not np.array_equal(first, policy.act_batch(names, obs)), "the generator moves on"
    assert np.all(np.abs(first) <= 1.0)


@pytest.mark.slow
@pytest.mark.rl
def test_bad_input_is_named(tmp_path):
    with pytest.raises(ValueError, match="total_timesteps"):
        rl.train_ppo(GoalReach, total_timesteps=0, seed=0, save_path=tmp_path / "m.zip")
    with pytest.raises(ValueError, match="seed"):
        rl.train_ppo(GoalReach, total_timesteps=10, seed=-1, save_path=tmp_path / "m.zip")
    with pytest.raises(ValueError, match=r"ppo_kwargs\['seed'\]"):
        rl.train_ppo(
            GoalReach, total_timesteps=10, seed=0, save_path=tmp_path / "m.zip", ppo_kwargs={"seed": 1}
        )
    with pytest.raises(ValueError, match=r"ppo_kwargs\['n_step'\]"):
        rl.train_ppo(
            GoalReach, total_timesteps=10, seed=0, save_path=tmp_path / "m.zip", ppo_kwargs={"n_step": 8}
        )
    with pytest.raises(ValueError, match="ParallelEnv"):
        rl.train_ppo(
            lambda: gymnasium.make("CartPole-v1"), total_timesteps=10, seed=0, save_path=tmp_path / "m.zip"
        )
    assert not any(tmp_path.iterdir()), "a failed training writes no file"

    with pytest.raises(FileNotFoundError, match="missing.zip"):
        rl.PPOPolicy(tmp_path / "missing.zip")
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.zip"):
        rl.PPOPolicy(tmp_path / "junk.zip")

    path = rl.train_ppo(GoalReach, total_timesteps=64, seed=0, save_path=tmp_path / "m.zip")
    assert zipfile.is_zipfile(path)
    policy = rl.PPOPolicy(path)
    with pytest.raises(ValueError, match="shape"):
        policy.act("agent_0", np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="agent_1"):
        policy.act_batch(["agent_0", "agent_1"], np.array([[0, 0, 0, 0], [0, np.nan, 0, 0]], np.float32))


@pytest.mark.slow
@pytest.mark.rl
def test_train_only_the_leader_with_scripted_followers(tmp_path):
    """A subset of agents trains through ScriptedAgents; the saved policy then plays in a Team."""
    from antmarch.agents.policies import ScriptedFollower
    from antmarch.agents.team import ScriptedAgents, Team
    from antmarch.envs import evacuation_v0

    def leaders_only():
        env = evacuation_v0.parallel_env(n_followers=3, max_cycles=50)
        return ScriptedAgents(env, {"follower_*": ScriptedFollower()})

    path = rl.train_ppo(leaders_only, total_timesteps=256, seed=2, save_path=tmp_path / "leader.zip")
    assert rl.read_metadata(path)["agents"] == ["leader_0"]

    env = evacuation_v0.parallel_env(n_followers=3, max_cycles=50)
    team = Team({"leader_*": rl.PPOPolicy(path), "follower_*": ScriptedFollower()})
    observations, _ = env.reset(seed=4)
    team.reset(env, seed=4)
    steps = 0
    while env.agents:
        actions = team.actions(observations)
        assert env.action_space("leader_0").contains(actions["leader_0"])
        observations, *_ = env.step(actions)
        steps += 1
    assert steps == 50


@pytest.mark.slow
@pytest.mark.rl
def test_example_trains_plots_and_compares(tmp_path):
    args = ["--out", str(tmp_path / "run"), "--env-steps", "300", "--groups", "2", "--agents", "3"]
    args += ["--n-envs", "1", "--max-cycles", "60", "--seeds", "2", "--workers", "1"]
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "train_ppo.py"), *args],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "SDL_VIDEODRIVER": "dummy"},
    )
    assert out.returncode == 0, out.stderr
    run = tmp_path / "run"
    assert re.search(r"trained 3\d\d env steps \(\d+ leader steps, \d+ episodes\)", out.stdout), out.stdout
    from antmarch.agents.rl.train import read_curve

    rows = read_curve(run / "curve.csv")
    assert len(rows) >= 4 and all(r["leaders_evacuated_pct"] in (0.0, 50.0, 100.0) for r in rows)
    assert (run / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (run / "compare.md").read_text()
    assert f"--policies ppo:{run / 'model.zip'},greedy,random --seeds 2 --seed-offset 1000" in table
    assert re.search(r"^\| ppo:\S+ \| \d", table, re.M) and "| greedy |" in table and "| random |" in table
    assert rl.read_metadata(run / "model.zip")["agents"] == ["leader_0", "leader_1"]


@pytest.mark.rl
def test_training_resumes_from_its_checkpoint_within_its_budget(tmp_path):
    from antmarch.agents.rl.train import read_curve, train_leaders

    kw = dict(groups=1, followers=1, n_envs=1, max_cycles=40, ppo_kwargs={"n_steps": 40, "n_epochs": 1})
    first = train_leaders(tmp_path, max_env_steps=120, seed=1, **kw)
    assert 120 <= first["env_steps"] < 160 and len(read_curve(tmp_path / "curve.csv")) == 3
    again = train_leaders(tmp_path, max_env_steps=240, seed=1, resume=True, **kw)
    rows = read_curve(tmp_path / "curve.csv")
    assert 240 <= again["env_steps"] < 280 and len(rows) == 6
    assert [r["env_steps"] for r in rows] == sorted(r["env_steps"] for r in rows)
    assert again["train_seconds"] > first["train_seconds"]
    fresh = train_leaders(tmp_path, max_env_steps=80, seed=1, **kw)
    assert fresh["env_steps"] < 120 and len(read_curve(tmp_path / "curve.csv")) == 2
    with pytest.raises(ValueError, match="minutes"):
        train_leaders(tmp_path, minutes=0, **kw)


@pytest.mark.parametrize("which", ["everyone", "leaders", "followers"])
@pytest.mark.rl
def test_native_vector_env_steps_the_same_episode_without_dicts(which):
    """ArrayVecEnv (step_arrays) gives the slots SuperSuit's path gives, and ends on the last real step."""
    from antmarch.agents.rl.vec_env import ArrayVecEnv

    native = ArrayVecEnv(lambda: _exposure(which, max_cycles=6), n_envs=2)
    superseded = rl.make_vec_env(lambda: _exposure(which, max_cycles=6), n_envs=2)
    assert native.num_envs == superseded.num_envs
    native.seed(4)
    superseded.seed(4)
    a, b = native.reset(), superseded.reset()
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(0)
    returns = np.zeros(native.num_envs)
    for step in range(1, 7):
        actions = rng.uniform(-1, 1, (native.num_envs, 2)).astype(np.float32)
        obs_a, rew_a, done_a, info_a = native.step(actions)
        obs_b, rew_b, done_b, _ = superseded.step(actions)
        returns += rew_a
        assert step == 6 or not any(info_a)
        np.testing.assert_allclose(rew_a, rew_b, rtol=1e-6, atol=1e-6)
        assert done_a.all() == (step == 6) and not done_b.any()  # SuperSuit ends one step later
        if step < 6:
            np.testing.assert_array_equal(obs_a, obs_b)
    assert all(info["TimeLimit.truncated"] for info in info_a)
    assert info_a[0]["terminal_observation"].shape == native.observation_space.shape
    # the episode record SB3 logs: each slot's return and length, and who got out
    np.testing.assert_allclose([info["episode"]["r"] for info in info_a], returns, rtol=1e-5)
    assert all(info["episode"]["l"] == 6 and info["is_success"] is False for info in info_a)
    assert all(info["copy_success_pct"] == 0.0 for info in info_a)
    native.close()
    superseded.close()


@pytest.mark.rl
def test_ppo_trains_through_the_native_vector_env_with_its_seed():
    from stable_baselines3 import PPO

    from antmarch.agents.rl.vec_env import ArrayVecEnv

    def run():
        vec = ArrayVecEnv(lambda: _exposure("leaders"), n_envs=4)
        model = PPO("MlpPolicy", vec, seed=3, n_steps=32, batch_size=64, n_epochs=1, device="cpu")
        model.learn(total_timesteps=256)
        return model

    a, b = run(), run()
    assert a.num_timesteps >= 256
    for (k, v), w in zip(a.policy.state_dict().items(), b.policy.state_dict().values()):
        assert np.array_equal(v.numpy(), w.numpy()), k
    with pytest.raises(ValueError, match="step_arrays"):
        ArrayVecEnv(GoalReach)


@pytest.mark.rl
def test_the_sb3_paths_are_timed_in_one_run_with_where_the_time_goes():
    from antmarch.agents.policies import ScriptedFollower
    from antmarch.agents.rl.bench_paths import time_paths
    from antmarch.agents.rl.vec_env import BatchedVecEnv

    def batched():
        scripted = lambda: {"follower_*": ScriptedFollower()}  # noqa: E731
        return BatchedVecEnv("evacuation_v0", 2, scripted=scripted, n_groups=1, n_followers=3, max_cycles=20)

    out = time_paths(
        lambda: _exposure("leaders", max_cycles=20), 2, 64, runs=1, batched=batched, n_steps=32, batch_size=32
    )
    for name in ("supersuit", "native", "batched"):
        m = out[f"{name}_median"]
        assert m["env_steps"] == 64 and 0 < m["env_s"] < m["wall_s"] and 0 < m["update_s"] < m["wall_s"]
        assert m["collect_other_s"] > 0
    s, n, b = out["supersuit_median"], out["native_median"], out["batched_median"]
    assert out["ratio_env_steps_per_s"] == pytest.approx(n["env_steps_per_s"] / s["env_steps_per_s"])
    assert out["batched_ratio_env_steps_per_s"] == pytest.approx(b["env_steps_per_s"] / s["env_steps_per_s"])
    assert out["batched_ratio_env_only"] == pytest.approx(
        b["env_only_env_steps_per_s"] / s["env_only_env_steps_per_s"]
    )
    # the bound is a ratio of two runs' times, which load can order either way in runs this short
    assert out["native_bound_if_env_free"] == pytest.approx(
        s["wall_s"] / (n["update_s"] + n["collect_other_s"])
    )
    assert "batched_ratio_env_steps_per_s" not in time_paths(
        lambda: _exposure("leaders", max_cycles=20), 2, 32, runs=1, n_steps=16, batch_size=16
    )
