"""Bad actions and bad arguments of evacuation_v0 raise ValueErrors that name what is wrong."""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.envs import evacuation_v0


@pytest.fixture(scope="module")
def env():
    return evacuation_v0.parallel_env(n_groups=2, n_followers=2)


def _actions(env, **override):
    acts = {a: np.zeros(2, dtype=np.float32) for a in env.agents}
    acts.update(override)
    return acts


@pytest.mark.parametrize(
    "bad,message",
    [
        (np.array([np.nan, 0.0], dtype=np.float32), "finite"),
        (np.array([0.1, 0.2, 0.3], dtype=np.float32), "Box"),
        (np.array([1.5, 0.0], dtype=np.float32), "outside"),
        (0.5, "Box"),
        ("north", "Box"),
    ],
)
def test_bad_continuous_action_names_the_agent(env, bad, message):
    env.reset(seed=0)
    before = env.unwrapped.positions.copy()
    with pytest.raises(ValueError, match=rf"follower_1_0.*{message}|{message}.*follower_1_0"):
        env.step(_actions(env, follower_1_0=bad))
    # Nothing moved: the check comes before the step.
    np.testing.assert_array_equal(env.unwrapped.positions, before)


def test_unknown_missing_and_finished_agents(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="leader_7"):
        env.step(_actions(env, leader_7=np.zeros(2, dtype=np.float32)))
    acts = _actions(env)
    del acts["follower_0_1"]
    with pytest.raises(ValueError, match="follower_0_1"):
        env.step(acts)
    with pytest.raises(ValueError, match="dict"):
        env.step([np.zeros(2)] * 6)


@pytest.mark.parametrize("bad", [9, -1, 2.0, np.array([1, 2]), None, "3"])
def test_bad_discrete_action_names_the_agent(bad):
    env = evacuation_v0.parallel_env(n_groups=1, n_followers=2, continuous_actions=False)
    env.reset(seed=0)
    acts = dict.fromkeys(env.agents, 0)
    acts["follower_0_0"] = bad
    with pytest.raises(ValueError, match="follower_0_0"):
        env.step(acts)


def test_good_discrete_actions_walk_the_compass():
    env = evacuation_v0.parallel_env(n_groups=1, n_followers=0, continuous_actions=False)
    env.reset(seed=0)
    start = env.unwrapped.positions[0].copy()
    for _ in range(20):
        env.step({"leader_0": np.int64(1)})  # east
    moved = env.unwrapped.positions[0] - start
    assert moved[0] > 1.5 and abs(moved[1]) < 0.3


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"n_group": 2}, "unknown argument.*'n_group'"),
        ({"n_groups": 0}, "n_groups"),
        ({"n_groups": 2.5}, "n_groups"),
        ({"n_followers": -1}, "n_followers"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"render_mode": "ansi"}, "render_mode"),
        ({"continuous_actions": "yes"}, "continuous_actions"),
        ({"fire_spread_rate": -1.0}, "fire_spread_rate"),
        ({"rewards": {"colision": -1.0}}, "rewards.*'colision'"),
        ({"rewards": {"collision": "big"}}, "rewards.collision"),
        ({"dynamics": {"dt": 0.5}}, "dynamics.dt.*radius"),
        ({"dynamics": {"desired_speed": 3.0}}, "desired_speed"),
        ({"dynamics": 3}, "dynamics"),
        ({"sensors": {"n_rays": -2}}, "n_rays"),
        ({"spawn": {"follower_spacing": (2.0, 1.0)}}, "follower_spacing"),
        ({"spawn": {"follower_spacing": (0.1, 0.2)}}, "follower_spacing"),
        ({"fire": {"spread_jitter": 2.0}}, "spread_jitter"),
        ({"scene": "nowhere"}, "unknown built-in scene"),
        ({"scene": {"bounds": [0, 0, 10, 10], "obstacles": [], "start": [1, 1], "goal": [9, 9]}}, "no exits"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        evacuation_v0.parallel_env(**kwargs)


def test_too_many_people_for_the_free_space():
    scene = {
        "bounds": [0, 0, 10, 10],
        "obstacles": [],
        "start": [2, 2],
        "goal": [9, 9],
        "exits": [{"name": "E", "polygon": [[9, 9], [10, 9], [10, 10], [9, 10]]}],
    }
    with pytest.raises(ValueError, match="n_groups.*lanes"):
        evacuation_v0.parallel_env(scene=scene, n_groups=20, n_followers=9)


def test_unknown_agent_in_spaces():
    env = evacuation_v0.parallel_env()
    with pytest.raises(ValueError, match="leader_3"):
        env.action_space("leader_3")
