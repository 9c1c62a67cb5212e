"""Team routing and the ScriptedAgents wrapper (PettingZoo checkers, pickling)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from antmarch.agents.policies import ACOLeader, GreedyPolicy, RandomPolicy, ScriptedFollower
from antmarch.agents.team import ScriptedAgents, Team
from antmarch.envs import evacuation_v0


def small_env(**kw):
    return evacuation_v0.parallel_env(n_followers=3, max_cycles=200, **kw)


def test_team_routes_agents_by_pattern_and_rejects_unmatched():
    env = small_env()
    obs, _ = env.reset(seed=0)
    leader, follower = GreedyPolicy(), RandomPolicy()
    team = Team({"leader_*": leader, "follower_*": follower})
    team.reset(env, seed=0)
    acts = team.actions(obs)
    assert list(acts) == env.agents
    assert all(env.action_space(a).contains(np.asarray(x, dtype=np.float32)) for a, x in acts.items())
    lonely = Team({"leader_*": GreedyPolicy()})
    lonely.reset(env, seed=0)
    with pytest.raises(ValueError, match="follower_0_0"):
        lonely.actions(obs)
    with pytest.raises(ValueError, match="has no reset"):
        Team({"*": object()})


def test_random_policy_is_seeded():
    def run(seed):
        env = small_env()
        obs, _ = env.reset(seed=0)
        team = Team({"*": RandomPolicy()})
        team.reset(env, seed=seed)
        return np.array(list(team.actions(obs).values()))

    assert np.array_equal(run(3), run(3)) and not np.array_equal(run(3), run(4))


@pytest.mark.parametrize(
    "scripted, exposed_prefix",
    [({"follower_*": ScriptedFollower()}, "leader_"), ({"leader_*": ACOLeader()}, "follower_")],
)
def test_scripted_agents_passes_the_parallel_api_test(scripted, exposed_prefix):
    env = ScriptedAgents(small_env(), scripted)
    assert env.possible_agents and all(a.startswith(exposed_prefix) for a in env.possible_agents)
    parallel_api_test(env, num_cycles=300)


def test_followers_only_exposure_episode_and_pickle():
    env = ScriptedAgents(small_env(), {"leader_*": ACOLeader()})
    obs, _ = env.reset(seed=1)
    for _ in range(20):
        obs, *_ = env.step({a: np.zeros(2, dtype=np.float32) for a in env.agents})
    clone = pickle.loads(pickle.dumps(env))
    acts = {a: np.array([0.3, -0.2], dtype=np.float32) for a in env.agents}
    out_a = env.step(acts)
    out_b = clone.step(acts)
    for a in env.agents:
        assert np.array_equal(out_a[0][a], out_b[0][a])
    assert env.unwrapped.positions[0].tolist() == clone.unwrapped.positions[0].tolist()
    with pytest.raises(ValueError, match="leader_0"):
        env.step({"leader_0": np.zeros(2, dtype=np.float32)})
