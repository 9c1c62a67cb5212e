"""Bad actions and bad arguments of evacuation_v0 raise ValueErrors that name what is wrong."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import assert_bad_actions_are_refused

from antmarch.envs import evacuation_v0


def test_bad_actions_are_refused_by_agent_name():
    assert_bad_actions_are_refused(lambda **kw: evacuation_v0.parallel_env(n_groups=2, n_followers=2, **kw))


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
        evacuation_v0.parallel_env(scene=scene, n_groups=20, n_followers=9).reset(seed=0)  # checked at reset
