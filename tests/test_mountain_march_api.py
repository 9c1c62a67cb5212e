"""mountain_march_v0 against PettingZoo's checkers, and our own determinism and pickle tests."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from env_helpers import (
    assert_finished_agents_actions_are_ignored,
    assert_infos_are_flat,
    assert_last_step_flags,
    assert_pickle_roundtrip,
    assert_step_arrays_is_step,
    digest_here,
    digest_in_subprocess,
    rollout_digest,
)
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test

from antmarch.envs import mountain_march_v0

MODULE = "antmarch.envs.mountain_march_v0"
# A small generated map keeps the checkers fast; the paper map is the default one.
TERRAINS = {"paper": "paper", "generated": "generated:7:81"}
SNIPER = {"paper": [{"position": [9000.0, 9000.0], "range": 2500.0, "damage": 0.05}], "generated": None}


def kwargs(terrain: str, groups: int, continuous: bool, **extra) -> dict:
    out = dict(
        terrain=TERRAINS[terrain],
        snipers=SNIPER[terrain],
        n_groups=groups,
        n_followers=2,
        continuous_actions=continuous,
        dynamics={"dt": 30.0},
    )
    out.update(extra)
    return out


COMBOS = [
    pytest.param(t, g, c, id=f"{t}-{g}g-{'cont' if c else 'disc'}")
    for t in TERRAINS
    for g in (1, 3)
    for c in (True, False)
]


@pytest.mark.parametrize("terrain,groups,continuous", COMBOS)
def test_parallel_api(terrain, groups, continuous):
    env = mountain_march_v0.parallel_env(**kwargs(terrain, groups, continuous))
    parallel_api_test(env, num_cycles=1000)


@pytest.mark.parametrize("terrain,groups,continuous", COMBOS)
def test_parallel_seed(terrain, groups, continuous):
    parallel_seed_test(
        lambda: mountain_march_v0.parallel_env(**kwargs(terrain, groups, continuous)), num_cycles=200
    )


@pytest.mark.parametrize("terrain,continuous", [("paper", True), ("generated", False)])
def test_aec_api(terrain, continuous):
    api_test(mountain_march_v0.env(**kwargs(terrain, 3, continuous)), num_cycles=200)


@pytest.mark.parametrize("view", ["topdown", "perspective"])
def test_render(view):
    def env_fn(render_mode=None):
        return mountain_march_v0.env(
            **kwargs("generated", 1, True, render_view=view, render_mode=render_mode, render_size=160)
        )

    render_test(env_fn)


def test_shim_functions_pickle_by_reference():
    for fn in (mountain_march_v0.env, mountain_march_v0.parallel_env):
        assert pickle.loads(pickle.dumps(fn)) is fn


def test_step_arrays_is_step_without_the_dicts():
    # A sniper on the start shoots the column down within a few steps.
    sniper = [{"position": [400.0, 3400.0], "range": 3000.0, "damage": 0.3}]
    kw = kwargs("generated", 3, True, snipers=sniper)
    assert_step_arrays_is_step(lambda: mountain_march_v0.parallel_env(**kw), seed=2, steps=60)


def _leaders_walk(env, obs):
    f = env.unwrapped.observation_fields["goal_direction"]
    still = np.zeros(2, np.float32)
    return {a: obs[a][f] if a.startswith("leader") else still for a in env.agents}


def test_actions_for_soldiers_who_have_arrived_are_ignored():
    assert_finished_agents_actions_are_ignored(
        lambda: mountain_march_v0.parallel_env(
            **kwargs("generated", 3, True, goal=(800.0, 3400.0), snipers=[], max_cycles=50)
        ),
        _leaders_walk,
        seed=0,
        limit=50,
    )


def test_soldiers_who_arrive_on_the_last_step_are_terminated_and_everyone_truncated():
    leaders_walk = _leaders_walk
    assert_last_step_flags(
        lambda cycles: mountain_march_v0.parallel_env(
            **kwargs("generated", 3, True, goal=(800.0, 3400.0), snipers=[], max_cycles=cycles)
        ),
        leaders_walk,
        seed=0,
        limit=50,
    )


def test_truncation_ends_every_agent_at_max_cycles():
    env = mountain_march_v0.parallel_env(
        terrain="generated:7:81", n_followers=4, max_cycles=40, dynamics={"dt": 30.0}
    )
    env.reset(seed=0)
    seen_done = set()
    while env.agents:
        actions = {a: np.array([0.0, 0.0], np.float32) for a in env.agents}
        _, _, terms, truncs, infos = env.step(actions)
        for a in terms:
            if terms[a] or truncs[a]:
                seen_done.add(a)
                assert truncs[a] and not terms[a]
    assert seen_done == set(env.possible_agents)
    assert env.unwrapped._cycles == 40


@pytest.mark.slow
@pytest.mark.parametrize("terrain,groups,continuous", [("paper", 3, True), ("generated", 1, False)])
def test_multi_step_determinism_here_and_in_a_subprocess(terrain, groups, continuous):
    kw = kwargs(terrain, groups, continuous)
    a = digest_here(MODULE, kw, seed=5, steps=300)
    b = digest_here(MODULE, kw, seed=5, steps=300)
    c = digest_here(MODULE, kw, seed=6, steps=300)
    assert a == b
    assert a != c
    assert digest_in_subprocess(MODULE, kw, seed=5, steps=300) == a


def test_reset_reseeds_everything():
    env_fn = lambda: mountain_march_v0.parallel_env(**kwargs("paper", 3, True))  # noqa: E731
    assert rollout_digest(env_fn, 3, 50) == rollout_digest(env_fn, 3, 50)
    env = env_fn()
    env.reset(seed=3)
    spacing, fitness = env.follower_spacing.copy(), env.fitness.copy()
    env.reset(seed=4)
    assert not np.array_equal(spacing, env.follower_spacing)
    env.reset(seed=3)
    np.testing.assert_array_equal(spacing, env.follower_spacing)
    np.testing.assert_array_equal(fitness, env.fitness)


@pytest.mark.slow
@pytest.mark.parametrize("terrain", ["paper", "generated"])
def test_pickle_round_trip(terrain):
    env = mountain_march_v0.parallel_env(**kwargs(terrain, 3, True, render_mode="rgb_array", render_size=96))
    env.reset(seed=1)
    env.render()
    assert_pickle_roundtrip(env, seed=2, steps=20)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.render().shape == env.render().shape


def test_observations_are_in_their_space_and_the_fields_cover_them():
    env = mountain_march_v0.parallel_env(**kwargs("paper", 3, True))
    obs, _ = env.reset(seed=0)
    fields = env.observation_fields
    dim = env.observation_space("leader_0").shape[0]
    assert sum(s.stop - s.start for s in fields.values()) == dim == 16 + 2 * 25
    rng = np.random.default_rng(0)
    for _ in range(100):
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), a
        obs, *_ = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
    o = obs["leader_0"]
    assert o[fields["has_ahead"]][0] == 0.0
    assert obs["follower_0_0"][fields["has_ahead"]][0] == 1.0
    assert env.state().shape == env.state_space.shape
    assert env.state_space.contains(env.state())


def test_infos_carry_the_reward_terms_and_metrics():
    env = mountain_march_v0.parallel_env(**kwargs("paper", 1, True, rewards={"time": -1.0}), infos="full")
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({a: np.array([1.0, 0.0], np.float32) for a in env.agents})
    assert_infos_are_flat(env, infos, rewards)
    for info in infos.values():
        terms = {k[len("reward_") :]: v for k, v in info.items() if k.startswith("reward_")}
        assert set(terms) == {"progress", "climb", "threat_damage", "casualty", "arrival", "time", "spacing"}
        assert terms["time"] == -1.0
        assert info["path_length"] > 0 and info["time"] == 30.0
        for key in ("arrived", "casualty", "exposure", "climb", "damage", "health"):
            assert key in info


def test_render_takes_and_ignores_a_mode_argument():
    env = mountain_march_v0.parallel_env(
        **kwargs("generated", 1, True, render_mode="rgb_array", render_size=96)
    )
    env.reset(seed=0)
    frame = env.render()
    np.testing.assert_array_equal(env.render("rgb_array"), frame)
