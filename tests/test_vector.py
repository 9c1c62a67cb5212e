"""The batched API (antmarch.envs.vector): each copy is a separate env reset with seed + i, step
for step and across its autoresets; bad actions are refused naming the copy and the agent."""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.envs import evacuation_v0, mountain_march_v0, vector
from antmarch.planners.errors import InputError

# A room with a door on the west wall and a fire spreading from the east (it draws from the
# env's generator every step): some people walk out, some burn.
ROOM = {
    "name": "burning-room",
    "bounds": [0, 0, 30, 10],
    "obstacles": [],
    "start": [5, 5],
    "goal": [0.2, 5],
    "exits": [{"name": "door", "polygon": [[0, 3], [0.5, 3], [0.5, 7], [0, 7]]}],
    "fires": [{"name": "blaze", "center": [16, 5], "radius": 2, "spread_rate": 1.0}],
    "spawn": [{"polygon": [[1, 2], [9, 2], [9, 8], [1, 8]]}],
}
EVACUATION = {"scene": ROOM, "n_groups": 2, "n_followers": 3, "max_cycles": 40}
# A sniper on the start shoots the column down within a few steps.
MARCH = {
    "terrain": "generated:7:81",
    "snipers": [{"position": [400.0, 3400.0], "range": 3000.0, "damage": 0.3}],
    "n_groups": 2,
    "n_followers": 2,
    "dynamics": {"dt": 30.0},
    "max_cycles": 12,
}
# The same room with its fire static: nothing needs Python per step, so the batch steps every
# copy by one kernel call (fused); the people walk out of the door.
STILL_ROOM = {**ROOM, "fires": [{"name": "blaze", "center": [16, 5], "radius": 2}]}
CASES = {
    "evacuation": (evacuation_v0, EVACUATION, False),
    "evacuation-fused": (evacuation_v0, {**EVACUATION, "scene": STILL_ROOM, "max_cycles": 60}, True),
    "march": (mountain_march_v0, MARCH, False),
}


def _actions(rng, obs, continuous, alive):
    """Actions that depend on the trajectory (the observation), with noise; NaN or out-of-range
    values for the agents that are not alive, which the batch must ignore."""
    e, n = obs.shape[:2]
    if continuous:
        act = np.clip(0.6 * obs[..., 2:4] + rng.uniform(-0.4, 0.4, (e, n, 2)), -1, 1).astype(np.float32)
        act[~alive] = np.nan
    else:
        act = rng.integers(0, 9, (e, n))
        act[~alive] = 99
    return act


def _run_both(module, kwargs, num_envs, seed, steps, threads, fused=False):
    """Steps the batch and ``num_envs`` separate envs with the same actions; checks every array."""
    vec = vector.make(module.__name__.rpartition(".")[2], num_envs, threads=threads, **kwargs)
    refs = [module.parallel_env(**kwargs) for _ in range(num_envs)]
    obs, infos = vec.reset(seed=seed)
    assert obs.shape == (num_envs, vec.num_agents, vec.obs_dim) and obs.dtype == np.float32
    assert infos["seeds"] == [seed + i for i in range(num_envs)] and infos["alive"].all()
    names = vec.possible_agents
    for i, ref in enumerate(refs):
        ref_obs, _ = ref.reset(seed=seed + i)
        np.testing.assert_array_equal(obs[i], np.stack([ref_obs[a] for a in names]))
    assert vec.fused == fused
    continuous = vec.continuous
    rng = np.random.default_rng(seed)
    seen = {"finished": 0, "ended_by_time": 0, "ended_all_done": 0, "partly_alive": 0}
    for _ in range(steps):
        act = _actions(rng, vec.obs, continuous, vec.alive)
        obs, rewards, terms, truncs, alive = vec.step(act)
        for i, ref in enumerate(refs):
            live = list(ref.agents)
            r_obs, r_rew, r_term, r_trunc, _ = ref.step({a: act[i, names.index(a)] for a in live})
            want_obs = np.zeros((len(names), vec.obs_dim), np.float32)
            want_rew = np.zeros(len(names))
            for a in live:
                j = names.index(a)
                want_obs[j] = r_obs[a]
                want_rew[j] = r_rew[a]
            np.testing.assert_array_equal(rewards[i], want_rew)
            assert terms[i].tolist() == [bool(r_term.get(a, False)) for a in names]
            assert truncs[i].tolist() == [bool(r_trunc.get(a, False)) for a in names]
            np.testing.assert_allclose(vec.reward_terms[i].sum(axis=1), want_rew, rtol=1e-12, atol=1e-12)
            seen["finished"] += int(terms[i].sum())
            if ref.agents:
                assert not vec.ended[i]
                np.testing.assert_array_equal(obs[i], want_obs)
                assert alive[i].tolist() == [a in ref.agents for a in names]
                seen["partly_alive"] += int(not alive[i].all())
            else:  # same-step autoreset: the last observation is kept, the new episode returned
                assert vec.ended[i]
                np.testing.assert_array_equal(vec.final_obs[i], want_obs)
                assert vec.final_alive[i].tolist() == [a in live for a in names]
                np.testing.assert_array_equal(vec.final_status[i], ref.unwrapped.status)
                seen["ended_by_time" if truncs[i].any() else "ended_all_done"] += 1
                new_obs, _ = ref.reset()
                np.testing.assert_array_equal(obs[i], np.stack([new_obs[a] for a in names]))
                assert alive[i].all()
        assert vec.fused == fused
    vec.close()
    return seen


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("name", sorted(CASES))
def test_each_copy_is_a_separate_env_seeded_seed_plus_i_across_autoresets(name, threads):
    module, kwargs, fused = CASES[name]
    steps = 3 * kwargs["max_cycles"] + 5
    seen = _run_both(module, kwargs, num_envs=3, seed=11, steps=steps, threads=threads, fused=fused)
    # the run went through what it checks: agents leaving early, and copies reset
    assert seen["finished"] > 0 and seen["partly_alive"] > 0, seen
    assert seen["ended_by_time"] + seen["ended_all_done"] >= 3, seen


def test_discrete_actions_follow_the_separate_envs():
    kwargs = {**MARCH, "continuous_actions": False}
    seen = _run_both(mountain_march_v0, kwargs, num_envs=2, seed=4, steps=30, threads=2)
    assert seen["ended_by_time"] + seen["ended_all_done"] >= 2, seen


def test_a_copy_ended_by_every_agent_finishing_resets_on_that_step():
    # everyone under fire from the start: the column is shot down before the time limit
    kwargs = {
        **MARCH,
        "max_cycles": 200,
        "snipers": [{"position": [400.0, 3400.0], "range": 9000.0, "damage": 0.6}],
    }
    seen = _run_both(mountain_march_v0, kwargs, num_envs=2, seed=0, steps=25, threads=1)
    assert seen["ended_all_done"] >= 2 and seen["ended_by_time"] == 0, seen


def test_the_fused_step_is_turned_off_on_request_and_by_what_needs_python():
    kw = {**CASES["evacuation-fused"][1], "n_groups": 1, "n_followers": 2}
    off = vector.make("evacuation_v0", 2, fused=False, **kw)
    off.reset(seed=0)
    assert not off.fused
    on = vector.make("evacuation_v0", 2, **kw)
    on.reset(seed=0)
    assert on.fused
    on.reset(seed=0, options={"closed_exits": []})  # reset options may change the world
    assert not on.fused
    on.reset(seed=0)
    assert on.fused
    with pytest.raises(InputError, match="fused: expected True or False, got 1"):
        vector.make("evacuation_v0", 2, fused=1, **kw)


def _stepped_vec(**kw):
    vec = vector.make("evacuation_v0", 2, scene=ROOM, n_groups=1, n_followers=2, **kw)
    vec.reset(seed=0)
    return vec


def test_bad_continuous_actions_name_the_copy_and_the_agent():
    vec = _stepped_vec()
    good = np.zeros((2, 3, 2))
    for value, match in ((np.nan, "must be finite"), (1.5, "outside Box"), (-np.inf, "must be finite")):
        bad = good.copy()
        bad[1, 2, 0] = value
        with pytest.raises(InputError, match=rf"copy 1, agent 'follower_0_1': {match}"):
            vec.step(bad)
    with pytest.raises(InputError, match=r"expected shape \(2, 3, 2\).*got \(2, 3\)"):
        vec.step(np.zeros((2, 3)))
    with pytest.raises(InputError, match="dtype bool"):
        vec.step(np.zeros((2, 3, 2), dtype=bool))
    listed = good.tolist()
    listed[0][1][1] = True  # numpy would read it as 1.0
    with pytest.raises(InputError, match=r"copy 0, agent 'follower_0_0': a bool is not an action"):
        vec.step(listed)
    with pytest.raises(InputError, match="actions: expected"):
        vec.step("left")
    # nothing moved: a refused batch steps no copy
    assert all(env.time == 0.0 for env in vec.envs)
    obs, *_ = vec.step(good)
    assert all(env.time > 0.0 for env in vec.envs) and np.isfinite(obs).all()


def test_actions_of_any_real_dtype_step_as_their_values_cast_to_float64():
    act = np.random.default_rng(3).uniform(-1, 1, (2, 3, 2))
    act[1, 2] = [1, -1]  # the bounds themselves are in the space
    for dtype in (np.float16, np.float32, np.dtype(">f4"), np.longdouble, np.int8, np.uint8):
        given = np.clip(act, 0, 1).astype(dtype) if dtype == np.uint8 else act.astype(dtype)
        vec, ref = _stepped_vec(), _stepped_vec()
        obs, *_ = vec.step(given)
        np.testing.assert_array_equal(vec._velocity, given.astype(np.float64))
        ref_obs, *_ = ref.step(given.astype(np.float64))
        np.testing.assert_array_equal(obs, ref_obs)


def test_bad_discrete_actions_name_the_copy_and_the_agent():
    vec = _stepped_vec(continuous_actions=False)
    with pytest.raises(InputError, match=r"copy 1, agent 'leader_0': outside Discrete\(9\)"):
        vec.step(np.array([[0, 0, 0], [9, 0, 0]]))
    with pytest.raises(InputError, match=r"copy 0, agent 'leader_0': outside Discrete\(9\)"):
        vec.step(np.array([[-1, 0, 0], [0, 0, 0]]))
    with pytest.raises(InputError, match="integers of Discrete"):
        vec.step(np.zeros((2, 3)))
    with pytest.raises(InputError, match=r"copy 1, agent 'follower_0_1': a bool is not an action"):
        vec.step([[0, 1, 2], [3, 4, True]])
    with pytest.raises(InputError, match=r"expected shape \(2, 3\)"):
        vec.step(np.zeros((2, 3, 2), dtype=np.int64))
    with pytest.raises(InputError, match=r"copy 1, agent 'follower_0_0': outside Discrete\(9\)"):
        vec.step(np.array([[0, 1, 2], [3, 40, 5]], dtype=">i2"))  # any byte order
    vec.step(np.array([[0, 1, 2], [3, 4, 5]], dtype=">i2"))
    np.testing.assert_array_equal(vec._velocity[1, 1], vec._table[4])


def test_make_refuses_bad_arguments_by_name():
    with pytest.raises(
        InputError, match="name: expected one of evacuation_v0, mountain_march_v0, got 'evac'"
    ):
        vector.make("evac", 2)
    for bad in (0, True, 2.0):
        with pytest.raises(InputError, match=f"num_envs: expected an integer >= 1, got {bad!r}"):
            vector.make("evacuation_v0", bad)
    with pytest.raises(InputError, match="threads: expected an integer >= 1 or None, got 0"):
        vector.make("evacuation_v0", 2, threads=0)
    with pytest.raises(InputError, match="step: call reset"):
        vector.make("evacuation_v0", 1, scene=ROOM, n_groups=1, n_followers=1).step(np.zeros((1, 2, 2)))
    with pytest.raises(InputError, match="seed"):
        _stepped_vec().reset(seed=-1)
    for bad in (2, -1, True):
        with pytest.raises(InputError, match=rf"i: expected a copy index in 0..1, got {bad!r}"):
            _stepped_vec().reset_copy(bad)
    with pytest.raises(ValueError, match="n_groups"):  # the env's own kwargs are checked by the env
        vector.make("evacuation_v0", 2, n_groups=0)


@pytest.mark.slow
def test_bench_vector_prints_every_figure_as_json():
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "antmarch.agents.cli.main", "bench", "--vector", "--json"]
        + ["--runs", "3", "--steps", "2", "--no-peers"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    shapes = [(c["env"], c["num_envs"], c["num_agents"]) for c in result["cases"]]
    assert shapes == [("evacuation_v0", 4, 1000), ("evacuation_v0", 64, 10), ("mountain_march_v0", 4, 1000)]
    for c in result["cases"]:
        assert len(c["runs"]) == 3 and c["agent_steps_per_s"] == np.median(c["runs"]) > 0
        assert c["per_core"] == pytest.approx(c["agent_steps_per_s"] / min(c["threads"], result["cores"]))
        assert 0 < c["kernel_share"] < 1 and c["load_1min_before"] >= 0
        assert c["one_thread_agent_steps_per_s"] > 0
    # the station's fire is static: the evacuation is stepped by its batch kernel, the march is not
    assert [c["fused"] for c in result["cases"]] == [True, True, False]
    assert result["supersuit"] == {"skipped": "--no-peers"}
    assert result["rss_mb"] == result["rss"]["peak_mb"] > result["rss"]["imports_mb"] > 0
    assert result["goals"]["rss_mb_4x1000"] == 400
    # each case carries the goal its key names
    keys = ("evacuation_4x1000", "evacuation_64x10", "mountain_march_4x1000")
    assert [c["goal"] for c in result["cases"]] == [result["goals"][f"{k}_agent_steps_per_s"] for k in keys]


def test_a_step_watcher_added_after_reset_sees_every_fused_step_with_its_terms():
    kw = {**CASES["evacuation-fused"][1], "n_groups": 1, "n_followers": 2}
    vec = vector.make("evacuation_v0", 2, **kw)
    vec.reset(seed=3)
    env = vec.envs[1]
    seen = []
    env.watch_steps(lambda: seen.append((env.time, env.step_reward_terms.copy(), list(env.agents))))
    rng = np.random.default_rng(0)
    for step in range(1, 6):
        live = [vec.possible_agents.index(a) for a in env.agents]
        vec.step(rng.uniform(-1, 1, (2, 3, 2)))
        assert vec.fused and len(seen) == step
        assert seen[-1][0] == pytest.approx(step * env._dt)
        np.testing.assert_array_equal(seen[-1][1], vec.reward_terms[1, live])
        assert seen[-1][2] == env.agents


@pytest.mark.slow
def test_bench_vector_prints_every_case_with_its_per_core_rate_and_kernel_share():
    """``antmarch bench --vector`` end to end (a short run): the three batched cases, SuperSuit
    beside the batched SB3 env, and the memory of a fresh process, each figure positive."""
    import json
    import subprocess
    import sys

    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "antmarch.agents.cli.main",
            "bench",
            "--vector",
            "--runs",
            "3",
            "--steps",
            "5",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    cases = {(c["env"], c["num_envs"], c["num_agents"]) for c in out["cases"]}
    assert cases == {("evacuation_v0", 4, 1000), ("evacuation_v0", 64, 10), ("mountain_march_v0", 4, 1000)}
    for c in out["cases"]:
        # per core: over the cores its threads could use (a batch below THREADS_FROM_AGENTS runs on one)
        cores_used = min(c["threads"], out["cores"])
        assert c["agent_steps_per_s"] > 0 and c["per_core"] == c["agent_steps_per_s"] / cores_used
        assert 0 < c["kernel_share"] <= 1
    assert out["supersuit"]["ratio"] > 0 and out["rss_mb"] > 0


def test_the_vector_bench_reads_its_cases_kernels_and_peer_from_the_registry():
    """``antmarch bench --vector`` measures what the envs' bench defaults declare: their cases, the
    step kernels whose share it reports, and the env compared with SuperSuit; the goals keep their names."""
    from antmarch.agents.benchmark import vector as bench_vector
    from antmarch.envs.registry import load_attr

    cases = bench_vector.vector_cases()
    assert [(s.module_name, c, a) for s, c, a, _ in cases] == [
        ("evacuation_v0", 4, 1000),
        ("evacuation_v0", 64, 10),
        ("mountain_march_v0", 4, 1000),
    ]
    assert bench_vector.goals() == {
        "evacuation_4x1000_agent_steps_per_s": 2_000_000,
        "evacuation_64x10_agent_steps_per_s": 1_000_000,
        "mountain_march_4x1000_agent_steps_per_s": 1_500_000,
        "ratio_to_supersuit_10x8": 10.0,
        "rss_mb_4x1000": 400,
    }
    assert bench_vector._peer_spec().name == "evacuation"
    assert bench_vector._layout("evacuation_v0", 10) == {"n_groups": 1, "n_followers": 9}
    for spec in {s.name: s for s, *_ in cases}.values():
        assert spec.bench.step_kernels and all(callable(load_attr(p)) for p in spec.bench.step_kernels)
    with pytest.raises(InputError, match="no env module 'moon_v0'"):
        bench_vector._layout("moon_v0", 10)


def test_set_threads_changes_the_threads_and_not_the_results():
    kw = {"scene": "station", "n_groups": 1, "n_followers": 3}
    a, b = vector.make("evacuation_v0", 3, threads=1, **kw), vector.make("evacuation_v0", 3, threads=1, **kw)
    b.set_threads(2)
    assert (a.threads, b.threads) == (1, 2)
    acts = np.random.default_rng(0).uniform(-1, 1, (5, 3, a.num_agents, 2)).astype(np.float32)
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    for k in range(5):
        if k == 3:
            b.set_threads(1)
        oa, ra, *_ = a.step(acts[k])
        ob, rb, *_ = b.step(acts[k])
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb)
    b.set_threads(99)
    assert b.threads == 3  # at most one a copy
    with pytest.raises(InputError, match="threads: expected an integer >= 1, got 0"):
        b.set_threads(0)
    a.close()
    b.close()
