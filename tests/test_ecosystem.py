"""The MARL libraries users bring, each run by its own recipe on the envs, with no glue.

SB3 through SuperSuit is in test_rl.py; here RLlib (PPO, new API stack, on a ScriptedAgents env),
TorchRL's PettingZooWrapper (both envs) and BenchMARL's MAPPO, plus PettingZoo's AEC conversion.
Each trains or steps a few hundred env steps on fixed seeds.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import api_test
from pettingzoo.utils.conversions import aec_to_parallel, parallel_to_aec

from antmarch.agents.policies import ScriptedFollower
from antmarch.agents.team import ScriptedAgents
from antmarch.envs import evacuation_v0, mountain_march_v0

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.rl("ray", "torch")
def test_rllib_ppo_trains_on_the_leaders_with_scripted_followers(capsys):
    """Episodes end (RLlib's __all__ flags come out True on every last step) and PPO trains."""
    out = load("rllib_ppo").main(
        ["--iterations", "2", "--batch", "128", "--groups", "2", "--followers", "2", "--max-cycles", "30"]
    )
    assert out["env_steps"] >= 256
    assert out["episodes"] >= 256 // 31, out  # every 30-step episode was closed
    assert np.isfinite(out["episode_return_mean"])
    assert "iteration 2:" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.rl("ray", "torch")
def test_rllib_wrapper_renders_and_ends_every_episode():
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    rllib_ppo = load("rllib_ppo")
    env = rllib_ppo.make_env({"n_groups": 2, "n_followers": 2, "max_cycles": 12, "render_mode": "rgb_array"})
    assert isinstance(env, ParallelPettingZooEnv)
    obs, _ = env.reset(seed=3)
    frame = env.render()  # RLlib passes the render mode on
    assert frame.ndim == 3 and frame.shape[2] == 3
    for step in range(1, 13):
        actions = {a: np.zeros(2, np.float32) for a in obs}
        obs, _, terms, truncs, _ = env.step(actions)
        assert truncs["__all__"] == (step == 12) and not terms["__all__"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "make",
    [
        lambda: evacuation_v0.parallel_env(n_groups=1, n_followers=3, max_cycles=40, infos="full"),
        lambda: mountain_march_v0.parallel_env(
            terrain="generated:3:41", goal=(800.0, 3400.0), snipers=[], n_followers=3, max_cycles=40,
            dynamics={"dt": 30.0}, infos="full",
        ),
        lambda: evacuation_v0.parallel_env(n_groups=1, n_followers=3, max_cycles=40),  # lean infos
    ],
    ids=["evacuation", "mountain_march", "evacuation_lean"],
)  # fmt: skip
@pytest.mark.rl("torchrl", "tensordict", "torch")
def test_torchrl_pettingzoo_wrapper_takes_the_envs_as_they_are(make):
    import torch
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = PettingZooWrapper(env=make(), use_mask=True, seed=0)
    # TorchRL groups agents by the name before the last underscore: the leaders, each group's followers.
    assert env.group_map == {"leader": ["leader_0"], "follower_0": [f"follower_0_{i}" for i in range(3)]}
    check_env_specs(env)
    td = env.rollout(45, break_when_any_done=False)  # past one episode's end, into the next
    info = td["next", "follower_0", "info"]
    if make().unwrapped.info_mode == "lean":  # the outcome flags alone, as tensors all the same
        flags = torch.stack([td["next", "follower_0", "info", k] for k in ("evacuated", "dead")])
        assert set(info.keys()) == {"evacuated", "dead"} and bool(((flags == 0) | (flags == 1)).all())
        return
    assert {"reward_progress", "reward_time", "health", "time", "path_length"} <= set(info.keys())
    for group in ("leader", "follower_0"):
        reward = td["next", group, "reward"].squeeze(-1)
        terms = sum(td["next", group, "info", k] for k in info.keys() if k.startswith("reward_"))
        mask = td["next", group, "mask"]
        torch.testing.assert_close(reward[mask], terms[mask].to(reward.dtype), rtol=1e-5, atol=1e-5)
    assert td["next", "done"].any(), "the 40-step episode ended inside the rollout"


@pytest.mark.slow
@pytest.mark.rl("benchmarl", "torchrl", "tensordict", "torch")
def test_benchmarl_mappo_trains_on_the_task():
    out = load("torchrl_benchmarl").main(
        ["--frames", "200", "--batch", "100", "--followers", "2", "--max-cycles", "40"]
    )
    assert out["frames"] >= 200


@pytest.mark.rl("benchmarl", "torchrl", "torch")
def test_benchmarl_task_names_a_bad_argument():
    from antmarch.agents.rl.benchmarl_task import AntmarchTask

    with pytest.raises(ValueError, match="n_followrs"):
        AntmarchTask.evacuation(n_followrs=3)
    with pytest.raises(ValueError, match="name"):
        AntmarchTask("STATION", {})


def test_pettingzoo_aec_conversions_keep_passing():
    env = ScriptedAgents(
        evacuation_v0.parallel_env(n_groups=1, n_followers=2, max_cycles=30),
        {"follower_*": ScriptedFollower()},
    )
    api_test(parallel_to_aec(env), num_cycles=40)
    back = aec_to_parallel(evacuation_v0.env(n_groups=1, n_followers=2, max_cycles=30))
    obs, _ = back.reset(seed=0)
    while back.agents:
        obs, *_ = back.step({a: np.zeros(2, np.float32) for a in back.agents})
    assert back.step({}) == ({}, {}, {}, {}, {})
