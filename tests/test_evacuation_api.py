"""evacuation_v0 under the PettingZoo checkers, for the main argument combinations, plus our own
multi-step determinism (here and in a fresh process), pickling and the API details."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from env_helpers import (
    assert_finished_agents_actions_are_ignored,
    assert_infos_are_flat,
    assert_pickle_roundtrip,
    digest_here,
    digest_in_subprocess,
    random_actions,
)
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test

from antmarch.envs import evacuation_v0, mountain_march_v0
from antmarch.envs.evacuation.params import REWARD_TERMS
from antmarch.planners.errors import InputError

MODULE = "antmarch.envs.evacuation_v0"

COMBOS = {
    "1 group, continuous": {},
    "3 groups, discrete": {"n_groups": 3, "n_followers": 4, "continuous_actions": False},
    "3 groups, spreading fire": {"n_groups": 3, "n_followers": 3, "fire_spread_rate": 0.5},
    "3 groups, speed model": {"n_groups": 3, "n_followers": 4, "dynamics": {"model": "speed"}},
}
IDS = list(COMBOS)


@pytest.mark.parametrize("kwargs", COMBOS.values(), ids=IDS)
def test_parallel_api(kwargs):
    parallel_api_test(evacuation_v0.parallel_env(**kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", COMBOS.values(), ids=IDS)
def test_parallel_seed(kwargs):
    parallel_seed_test(lambda: evacuation_v0.parallel_env(**kwargs), num_cycles=100)


@pytest.mark.parametrize("kwargs", COMBOS.values(), ids=IDS)
def test_aec_api(kwargs):
    api_test(evacuation_v0.env(**kwargs), num_cycles=100)


@pytest.mark.parametrize("kwargs", COMBOS.values(), ids=IDS)
def test_render_on_the_aec_env(kwargs):
    render_test(lambda render_mode=None: evacuation_v0.env(render_mode=render_mode, **kwargs))


@pytest.mark.parametrize("kwargs", COMBOS.values(), ids=IDS)
def test_pickle_round_trip(kwargs):
    assert_pickle_roundtrip(evacuation_v0.parallel_env(**kwargs), seed=3, steps=20)


def test_unpickled_env_reports_the_health_it_steps_with():
    # health and follower_spacing are views of the packed state; a copy must view its own.
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=3)
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(clone.follower_spacing, env.follower_spacing)
    assert np.shares_memory(clone.health, clone._fs) and np.shares_memory(clone.follower_spacing, clone._fs)


def test_shim_functions_pickle_by_reference():
    for fn in (evacuation_v0.env, evacuation_v0.parallel_env):
        assert pickle.loads(pickle.dumps(fn)) is fn


@pytest.mark.slow
@pytest.mark.parametrize(
    "kwargs", [{"n_groups": 3, "n_followers": 4}, {"fire_spread_rate": 0.5, "continuous_actions": False}]
)
def test_500_steps_are_identical_from_reset_on_here_and_in_a_subprocess(kwargs):
    here = digest_here(MODULE, kwargs, seed=11, steps=500)
    assert digest_here(MODULE, kwargs, seed=11, steps=500) == here
    assert digest_in_subprocess(MODULE, kwargs, seed=11, steps=500) == here
    # The digest does see the seed (so the equality above is not vacuous).
    assert digest_here(MODULE, kwargs, seed=12, steps=500) != here


def test_reset_with_a_seed_restarts_the_same_episode():
    env = evacuation_v0.parallel_env(n_groups=2, fire_spread_rate=0.3)
    rng = np.random.default_rng(0)
    obs0, _ = env.reset(seed=5)
    pos0 = env.unwrapped.positions.copy()
    for _ in range(40):
        env.step(random_actions(env, rng))
    obs1, _ = env.reset(seed=5)
    np.testing.assert_array_equal(env.unwrapped.positions, pos0)
    for agent in obs0:
        np.testing.assert_array_equal(obs0[agent], obs1[agent])
    other, _ = env.reset(seed=6)
    assert not np.array_equal(env.unwrapped.positions, pos0)


def test_agent_names_and_columns():
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=3)
    env.reset(seed=0)
    assert env.possible_agents == [
        "leader_0",
        "follower_0_0",
        "follower_0_1",
        "follower_0_2",
        "leader_1",
        "follower_1_0",
        "follower_1_1",
        "follower_1_2",
    ]
    ahead = env.unwrapped.ahead
    names = env.possible_agents
    assert [names[a] if a >= 0 else None for a in ahead] == [
        None,
        "leader_0",
        "follower_0_0",
        "follower_0_1",
        None,
        "leader_1",
        "follower_1_0",
        "follower_1_1",
    ]
    spacing = env.unwrapped.follower_spacing
    assert spacing[0] == 0 and spacing[4] == 0
    followers = spacing[[1, 2, 3, 5, 6, 7]]
    assert np.all((followers >= 1.0) & (followers <= 2.0)) and len(set(followers)) == 6


def test_spaces_are_cached_and_observations_lie_in_them():
    env = evacuation_v0.parallel_env(n_groups=3, n_followers=4)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(30):
        obs, *_ = env.step(random_actions(env, rng))
    for agent, o in obs.items():
        space = env.observation_space(agent)
        assert space is env.observation_space(agent)
        assert env.action_space(agent) is env.action_space(agent)
        assert o.dtype == np.float32 and space.contains(o), agent
    fields = env.unwrapped.observation_fields
    assert fields["velocity"] == slice(0, 2)
    assert fields["health"].stop == env.observation_space("leader_0").shape[0] == 47
    leader = obs["leader_0"]
    follower = obs["follower_0_0"]
    assert leader[fields["is_leader"]][0] == 1.0 and follower[fields["is_leader"]][0] == 0.0
    assert np.all(leader[fields["ahead_offset"]] == 0.0)
    # The follower's offset points to its leader.
    pos = env.unwrapped.positions
    to_leader = pos[0] - pos[1]
    offset = follower[fields["ahead_offset"]]
    np.testing.assert_allclose(offset, to_leader / max(np.linalg.norm(to_leader), 10.0), atol=1e-6)


def test_infos_are_flat_numbers_with_the_reward_terms_and_metrics():
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=2, infos="full")
    _, infos = env.reset(seed=2)
    assert all(infos[a]["reward_progress"] == 0.0 for a in env.agents)
    rng = np.random.default_rng(2)
    for _ in range(10):
        obs, rewards, terms, truncs, infos = env.step(random_actions(env, rng))
    assert_infos_are_flat(env, infos, rewards)
    info = infos["follower_0_1"]
    assert set(info) == {f"reward_{t}" for t in REWARD_TERMS} | {
        "evacuated", "dead", "time", "path_length", "fire_exposure", "health"
    }  # fmt: skip
    assert info["time"] == pytest.approx(1.0)
    assert info["path_length"] > 0 and info["health"] == 1.0 and info["evacuated"] is False
    assert infos["leader_0"]["reward_spacing"] == 0.0
    assert infos["follower_0_1"]["reward_spacing"] < 0.0
    kept = dict(infos["follower_0_0"])
    env.step(random_actions(env, rng))
    assert dict(infos["follower_0_0"]) == kept, "an info kept from a step keeps that step's values"
    plain = dict(infos["follower_0_1"])
    assert json.loads(json.dumps(plain)) == plain


def test_lean_infos_by_default_hold_the_outcome_flags_and_the_table_holds_the_rest():
    lean = evacuation_v0.parallel_env(n_groups=2, n_followers=2, max_cycles=2000)
    full = evacuation_v0.parallel_env(n_groups=2, n_followers=2, max_cycles=2000, infos="full")
    assert lean.unwrapped.info_mode == "lean" and full.unwrapped.info_mode == "full"
    obs, infos = lean.reset(seed=6)
    obs_full, infos_full = full.reset(seed=6)
    assert all(type(i) is dict and list(i) == ["evacuated", "dead"] for i in infos.values())
    keys = lean.unwrapped.info_keys
    finished = 0
    while lean.agents:
        actions = _to_the_exit(lean, obs)
        obs, _, terms, _, infos = lean.step(actions)
        obs_full, _, _, _, infos_full = full.step(actions)
        u = lean.unwrapped
        values = u.step_info_values
        assert [u.possible_agents[i] for i in u.step_info_indices] == list(infos)
        np.testing.assert_array_equal(values, full.unwrapped.step_info_values)
        for row, (agent, info) in enumerate(infos.items()):
            assert type(info) is dict and list(info) == ["evacuated", "dead"]
            assert all(type(v) is bool for v in info.values())
            assert info == {k: infos_full[agent][k] for k in info}
            assert info["evacuated"] == (values[row, keys.index("evacuated")] == 1.0) == terms[agent]
            assert infos_full[agent]["health"] == values[row, keys.index("health")]
        finished += sum(i["evacuated"] for i in infos.values())
    assert finished == len(lean.possible_agents)


@pytest.mark.parametrize("module", [evacuation_v0, mountain_march_v0], ids=["evacuation", "mountain_march"])
@pytest.mark.parametrize("bad", ["rich", "", None, True, 1])
def test_an_infos_setting_that_is_not_lean_or_full_is_refused_by_name(module, bad):
    with pytest.raises(InputError, match=rf"infos: expected 'lean' or 'full', got {bad!r}"):
        module.parallel_env(infos=bad)


def test_full_infos_are_new_plain_dicts_each_step_that_keep_their_step_while_held():
    env = evacuation_v0.parallel_env(n_groups=3, n_followers=3, infos="full")
    env.reset(seed=4)
    rng = np.random.default_rng(4)
    infos = env.step(random_actions(env, rng))[4]
    held, row = infos["follower_1_2"], env.agents.index("follower_1_2")
    expected = env.unwrapped.step_reward_terms[row].copy()
    seen = list(infos.values())  # all kept alive, so that no two can share an id
    for _ in range(6):
        infos = env.step(random_actions(env, rng))[4]
        terms = env.unwrapped.step_reward_terms.tolist()
        assert [[info[f"reward_{t}"] for t in REWARD_TERMS] for info in infos.values()] == terms
        seen += infos.values()
    assert [held[f"reward_{t}"] for t in REWARD_TERMS] == expected.tolist()
    assert type(held) is dict and len({id(v) for v in seen}) == len(seen)  # none handed out twice
    held["terminal_observation"] = np.zeros(2)  # a caller may write into its own
    assert "terminal_observation" not in env.step(random_actions(env, rng))[4]["follower_1_2"]


def test_infos_kept_over_an_episode_while_agents_leave_hold_their_own_steps():
    # as a metrics recorder keeps them: agents leave, each step has fewer rows, and kept infos stay as they were
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=2, max_cycles=2000, infos="full")
    obs, _ = env.reset(seed=6)
    kept, last = [], {}
    while env.agents:
        obs, _, _, _, infos = env.step(_to_the_exit(env, obs))
        kept.append((list(infos.values()), env.unwrapped.step_reward_terms.tolist()))
        last.update(infos)
    assert len(kept[-1][0]) < len(kept[0][0])  # agents left on the way
    for infos, terms in kept:
        assert [[info[f"reward_{t}"] for t in REWARD_TERMS] for info in infos] == terms
    assert all(last[a]["evacuated"] for a in env.possible_agents)


def test_a_full_info_holds_floats_and_flags_as_bools_in_the_order_of_info_keys():
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=2, fire_spread_rate=1.0, infos="full")
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(30):
        infos = env.step(random_actions(env, rng))[4]
    values = env.unwrapped.step_info_values
    for row, agent in enumerate(env.agents):
        info = infos[agent]
        assert list(info) == list(env.unwrapped.info_keys)
        assert info.get("episode") is None and info.get("episode", 7) == 7 and "episode" not in info
        with pytest.raises(KeyError):
            info["episode"]
        assert type(info["evacuated"]) is bool and type(info["dead"]) is bool and type(info["time"]) is float
        assert [float(v) for v in info.values()] == values[row].tolist()


@pytest.mark.parametrize("module", [evacuation_v0, mountain_march_v0], ids=["evacuation", "mountain_march"])
def test_observations_held_keep_their_step_and_dropped_arrays_come_back(module):
    # the arrays behind the observations are pooled: only those nothing refers to are written again
    env = module.parallel_env(n_groups=2, n_followers=3)
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    first = env.step(random_actions(env, rng))[0]  # the whole dict held
    kept_first = {a: v.copy() for a, v in first.items()}
    agent = env.agents[1]
    row = env.step(random_actions(env, rng))[0][agent]  # one agent's view held
    kept_row = row.copy()
    part = env.step(random_actions(env, rng))[0][agent][2:5]  # a slice of one held
    kept_part = part.copy()
    with_arrays = env.unwrapped.step_arrays(np.zeros((len(env.agents), 2)))[0]  # step_arrays' array held
    kept_arrays = with_arrays.copy()
    bases = []
    for _ in range(12):
        obs = env.step(random_actions(env, rng))[0]
        bases.append(id(obs[agent].base))
        obs[agent][:] = 7.0  # a caller may write into its own copy
        del obs
    assert all(np.array_equal(first[a], kept_first[a]) for a in kept_first)
    assert np.array_equal(row, kept_row) and np.array_equal(part, kept_part)
    assert np.array_equal(with_arrays, kept_arrays)
    # a loop that drops each step's observations is handed the same few arrays again
    assert len(set(bases[2:])) <= 2 < len(bases)
    fresh = env.step(random_actions(env, rng))[0]
    assert not (fresh[agent] == 7.0).all(), "a reused array is written whole"


def test_the_observation_pool_runs_only_where_reference_counts_tell_held_arrays_from_free_ones(monkeypatch):
    from antmarch.envs.common import dicts

    assert dicts._reference_counts_tell() is dicts.POOLING is True  # CPython, as the tests run
    for wrong in (lambda entry: True, lambda entry: False):  # a count that misses holders, or sees phantoms
        monkeypatch.setattr(dicts, "_unheld", wrong)
        assert dicts._reference_counts_tell() is False
    monkeypatch.undo()
    monkeypatch.setattr(dicts, "POOLING", False)
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=3)
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    steps = [env.step(random_actions(env, rng))[0] for _ in range(6)]  # all held
    kept = [{a: v.copy() for a, v in obs.items()} for obs in steps]
    bases = {id(next(iter(obs.values())).base) for obs in steps}
    assert len(bases) == 6, "without the pool every step's array is new"
    for _ in range(3):
        env.step(random_actions(env, rng))
    assert all(np.array_equal(obs[a], k[a]) for obs, k in zip(steps, kept) for a in obs)


def _to_the_exit(env, obs):
    f = env.unwrapped.observation_fields["exit_direction"]
    return {a: obs[a][f] for a in env.agents}


def test_actions_for_agents_that_have_finished_are_ignored():
    assert_finished_agents_actions_are_ignored(
        lambda: evacuation_v0.parallel_env(n_groups=1, n_followers=4), _to_the_exit, seed=0, limit=2000
    )


def test_truncation_at_max_cycles_ends_every_agent():
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=2, max_cycles=7)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for step in range(7):
        _, _, terms, truncs, _ = env.step(random_actions(env, rng))
        assert all(truncs.values()) == (step == 6)
    assert env.agents == []
    assert env.step({}) == ({}, {}, {}, {}, {})
    with pytest.raises(ValueError, match="no agents left"):
        env.unwrapped.step_arrays(np.zeros((0, 2)))


@pytest.mark.slow
def test_render_takes_and_ignores_a_mode_argument():
    env = evacuation_v0.parallel_env(render_mode="rgb_array", render_size=120)
    env.reset(seed=0)
    frame = env.render()
    np.testing.assert_array_equal(env.render("rgb_array"), frame)
    np.testing.assert_array_equal(env.render(mode="human"), frame)


def test_state_is_a_global_vector_in_its_space():
    env = evacuation_v0.parallel_env(n_groups=3, n_followers=2, fire_spread_rate=1.0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(25):
        env.step(random_actions(env, rng))
    state = env.state()
    assert state.shape == env.state_space.shape == (8 * 9 + 1 + 1,)
    assert env.state_space.contains(state)
    b = env.unwrapped.scene.bounds
    np.testing.assert_allclose(state[0:2], (env.unwrapped.positions[0] - b[:2]) / 200.0, rtol=1e-6)
    assert state[-1] > 0  # the fire has grown


def test_distance_field_direction_leads_to_gangway_n():
    env = evacuation_v0.parallel_env()
    env.reset(seed=0)
    u = env.unwrapped
    assert u.safe_exits == ["N"]
    dirs, dist = u.distance_field_direction(np.array([[20.0, 180.0], [150.0, 90.0], [110.0, 100.0]]))
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-9)
    assert dirs[1, 0] > 0.9  # west of N, walk east
    assert 150 < dist[0] < 260 and dist[1] == pytest.approx(6.0, abs=0.6)
    with pytest.raises(ValueError, match="positions"):
        u.distance_field_direction(np.array([1.0, 2.0]))


def test_planned_paths_are_validated_and_kept_per_agent():
    env = evacuation_v0.parallel_env()
    env.reset(seed=0)
    u = env.unwrapped
    u.set_planned_path("leader_0", [[20, 180], [60, 100], [160, 90]])
    assert u.planned_paths["leader_0"].shape == (3, 2)
    with pytest.raises(ValueError, match="leader_0"):
        u.set_planned_path("leader_0", [[0, 0, 0]])
    with pytest.raises(ValueError, match="leader_9"):
        u.set_planned_path("leader_9", [[0, 0]])
    u.set_planned_path("leader_0", None)
    assert u.planned_paths == {}


def test_the_spec_example_runs():
    doc = evacuation_v0.__doc__
    code = doc.split("``` python\n", 1)[1].split("```", 1)[0]
    namespace: dict = {}
    exec(compile(code, "evacuation_v0 docstring", "exec"), namespace)
    env = namespace["env"]
    assert env.agents == [] and len(env.possible_agents) == 10


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"dynamics": {"substeps": 10**300}}, "substeps"),  # found by the fuzz: it overflowed float division
        ({"max_cycles": 2**63}, "max_cycles"),
        ({"n_followers": 10**40}, "n_followers"),
        ({"sensors": {"n_rays": 2**40}}, "n_rays"),
    ],
)
def test_an_integer_setting_too_large_for_the_kernels_is_refused_by_name(kwargs, field):
    with pytest.raises(InputError, match=rf"{field}: expected an integer <= 2147483647, got \d+"):
        evacuation_v0.parallel_env(**kwargs)
