"""Reset options, actions and measurement windows refuse bad input, and a refused reset changes nothing.

A refusal is one InputError whose message starts with the option (or agent, or argument) at
fault; a refused ``reset(options=...)``, even one that fails while placing the people,
leaves the whole state of the env (see ``_state_digest``) as it was, and the episode goes on
exactly as in an untouched twin.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from _state_digest import state_digest

from antmarch.envs import InputError, evacuation_v0, mountain_march_v0

N_GROUPS, N_FOLLOWERS = 2, 4
N = N_GROUPS * (1 + N_FOLLOWERS)


def _evac(**kw):
    return evacuation_v0.parallel_env(n_groups=N_GROUPS, n_followers=N_FOLLOWERS, **kw)


def _march(**kw):
    return mountain_march_v0.parallel_env(n_groups=1, n_followers=3, terrain="generated:7:81", **kw)


def _min_gap(pos: np.ndarray) -> float:
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return float(d.min())


def _column(n: int, x0: float = 20.0, y: float = 170.0) -> list[list[float]]:
    return [[x0 + 2.0 * i, y] for i in range(n)]


def _steps(env, k: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(k):
        if not env.agents:
            break
        acts = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        obs, rew, term, trunc, _ = env.step(acts)
        out.append(({a: o.copy() for a, o in obs.items()}, dict(rew), dict(term), dict(trunc)))
    return out


def _same_steps(a: list, b: list) -> None:
    assert len(a) == len(b)
    for (oa, ra, ta, ua), (ob, rb, tb, ub) in zip(a, b):
        assert list(oa) == list(ob)
        for name in oa:
            np.testing.assert_array_equal(oa[name], ob[name])
        assert ra == rb and ta == tb and ua == ub


# ----------------------------------------------------------------- overlapping starts
@pytest.mark.parametrize("spacing", [50, (3.0, 40.0), 10.0])
def test_follower_spacing_option_never_overlaps(spacing):
    env = evacuation_v0.parallel_env()  # one group of ten: a long column
    env.reset(seed=0, options={"follower_spacing": spacing})
    u = env.unwrapped
    assert _min_gap(u.positions) >= 2 * u.config.dynamics.radius - 1e-9
    lo = spacing if np.isscalar(spacing) else spacing[0]
    assert u.follower_spacing[1:].min() >= lo


def test_follower_spacing_too_long_for_the_scene_is_refused():
    env = evacuation_v0.parallel_env()
    with pytest.raises(InputError, match=r"^follower_spacing: .*up to 100000.0 m"):
        env.reset(seed=0, options={"follower_spacing": 1e5})


# ----------------------------------------------------------------- options that are not what they say
@pytest.mark.parametrize(
    "options, field",
    [
        ({1: 2, "a": 3}, "options"),
        ({("a",): 1, "positions": None}, "options"),
        ({"positions": [[10**400, 170.0]] + _column(N - 1, 24.0)}, "positions"),
        ({"positions": [["20", "170"]] + _column(N - 1, 24.0)}, "positions"),
        ({"positions": [[True, 170.0]] + _column(N - 1, 24.0)}, "positions"),
        ({"positions": [[20 + 0j, 170.0]] + _column(N - 1, 24.0)}, "positions"),
        ({"positions": np.array(_column(N), dtype=complex)}, "positions"),
        ({"positions": np.array(_column(N)).astype(str)}, "positions"),
        ({"positions": np.ones((N, 2), dtype=bool)}, "positions"),
        ({"positions": "20,170"}, "positions"),
        ({"positions": {"leader_0": "20 170"}}, "positions"),
        ({"periodic": [True, 100.0]}, "periodic"),
        ({"periodic": [0.0, 10**400]}, "periodic"),
        ({"follower_spacing": True}, "follower_spacing"),
        ({"follower_spacing": 10**400}, "follower_spacing"),
        ({"follower_spacing": "3"}, "follower_spacing"),
        ({"closed_exits": [["N"]]}, "closed_exits"),
        ({"closed_exits": [True]}, "closed_exits"),
        (
            {"spawn_regions": [[[10, 150], [40, 150], [40, 190], [10, 190]]], "min_separation": True},
            "min_separation",
        ),
        ({"spawn_regions": [[[10, 150], [40, 150], [40, 190], ["10", 190]]]}, "spawn_regions"),
        ({"inflow": {"region": [[10, 150], [40, 150], [40, 190], [10, 190]], "rate": True}}, "inflow.rate"),
        ({"fires": [{"center": [110, 189], "radius": 9, "spread_rate": 1e200}]}, "fires"),
        ({"fires": [{"center": [110, 189], "radius": 9, "spread_rate": True}]}, "fires"),
    ],
)
def test_bad_options_are_one_input_error_naming_the_field(options, field):
    env = _evac()
    with pytest.raises(InputError, match=rf"^{field}\b"):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize(
    "make",
    [
        lambda: _evac(fire_spread_rate=1e200),
        lambda: _evac(
            scene={**_station(), "fires": [{"center": [110, 189], "radius": 9, "spread_rate": 1e200}]}
        ),
    ],
)
def test_fire_spread_rate_beyond_the_bound_is_refused_up_front(make):
    with pytest.raises(InputError, match=r"spread_rate: .*1e\+200"):
        make()


def _station() -> dict:
    from antmarch.envs.scene import load_scene

    return load_scene("station").to_dict()


def test_fire_spread_rate_at_the_bound_runs():
    from antmarch.envs.scene import MAX_SPREAD_RATE

    env = _evac(fire_spread_rate=MAX_SPREAD_RATE)
    env.reset(seed=0)
    steps = _steps(env, 25, seed=1)
    assert steps and all(np.isfinite(o).all() for s in steps for o in s[0].values())
    with pytest.raises(InputError, match="fire_spread_rate"):
        _evac(fire_spread_rate=MAX_SPREAD_RATE * 1.01)


# ----------------------------------------------------------------- the march's options
@pytest.mark.parametrize("options", [None, {}, {"options": 1}])
def test_march_takes_no_options_but_the_empty_ones(options):
    env = _march()
    obs, _ = env.reset(seed=3, options=options)
    twin = _march()
    twin_obs, _ = twin.reset(seed=3)
    for a in obs:
        np.testing.assert_array_equal(obs[a], twin_obs[a])


@pytest.mark.parametrize(
    "options, message",
    [
        ({"positions": [[0, 0]] * 4}, r"^options: unknown key\(s\) 'positions'"),
        ({"bogus": 1}, r"^options: unknown key\(s\) 'bogus'"),
        ({1: 1, "a": 2}, r"^options: "),
        ([("a", 1)], r"^options: expected a dict or None"),
    ],
)
def test_march_refuses_options_it_does_not_take(options, message):
    env = _march()
    env.reset(seed=1)
    before = state_digest(env)
    with pytest.raises(InputError, match=message):
        env.reset(seed=2, options=options)
    assert state_digest(env) == before


# ----------------------------------------------------------------- bools are not numbers
def test_bool_box_action_among_floats_is_refused():
    env = _evac()
    env.reset(seed=0)
    acts = {a: np.zeros(2, np.float32) for a in env.agents}
    victim = env.agents[3]
    for bad in ([True, False], np.array([True, False]), (np.bool_(True), 0.5)):
        with pytest.raises(InputError, match=rf"^action of agent '{victim}'"):
            env.step({**acts, victim: bad})
    with pytest.raises(InputError, match=r"^actions: "):
        env.unwrapped.step_arrays(np.zeros((len(env.agents), 2), dtype=bool))
    assert env.unwrapped.time == 0.0


def test_every_action_a_bool_is_refused():
    env = _evac()
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"^action of agent 'leader_0'"):
        env.step({a: np.array([True, True]) for a in env.agents})


@pytest.mark.parametrize("key", ["t_from", "t_to"])
@pytest.mark.parametrize("bad", [True, np.bool_(False), "1", 10**400, float("nan"), 1j])
def test_measurement_window_refuses_what_is_not_a_number(key, bad):
    env = _evac()
    env.reset(seed=0)
    with pytest.raises(InputError, match=rf"^{key}: "):
        env.unwrapped.measurements(**{key: bad})


def test_measurement_window_takes_numpy_numbers():
    env = _evac()
    env.reset(seed=0)
    _steps(env, 3, seed=0)
    a = env.unwrapped.measurements(t_from=np.int64(0), t_to=np.float32(1.0))
    b = env.unwrapped.measurements(t_from=0.0, t_to=1.0)
    assert a == b


# ----------------------------------------------------------------- quick refusals
def test_over_full_spawn_region_is_refused_quickly():
    env = evacuation_v0.parallel_env(n_groups=200, n_followers=99)  # 20,000 people
    square = [[10, 150], [40, 150], [40, 180], [10, 180]]
    t0 = time.perf_counter()
    with pytest.raises(InputError, match=r"^spawn_regions: .*20000"):
        env.reset(seed=0, options={"spawn_regions": [square]})
    assert time.perf_counter() - t0 < 1.0


def test_a_spawn_region_that_fits_still_fills():
    env = _evac()
    square = [[10, 150], [14, 150], [14, 154], [10, 154]]  # 16 m², ten people at 0.55 m
    env.reset(seed=0, options={"spawn_regions": [square]})
    assert _min_gap(env.unwrapped.positions) >= 0.55 - 1e-9


# ----------------------------------------------------------------- all or nothing
REFUSED = [
    {"positions": _column(N - 1)},
    {"positions": _column(N - 1) + [[20.0, 170.0]]},  # overlaps the first
    {"spawn_regions": [[[10, 150], [11, 150], [11, 151], [10, 151]]]},  # over-full
    {"follower_spacing": 1e5},
    {"periodic": [105.0, 190.0]},  # the people start outside the corridor
    {"closed_exits": ["M", "N"]},
    {"fires": [{"center": [110, 189], "radius": 9, "spread_rate": "fast"}]},
    {"inflow": {"region": [[10, 150], [40, 150], [40, 190], [10, 190]], "rate": -1}},
    {"bogus": 1},
]


@pytest.mark.parametrize("seed", [None, 11])
@pytest.mark.parametrize("options", REFUSED)
def test_a_refused_reset_changes_nothing(options, seed):
    env, twin = _evac(), _evac()
    for e in (env, twin):
        e.reset(seed=4, options={"closed_exits": ["M"]})
        _steps(e, 5, seed=9)
    before = state_digest(env)
    assert before == state_digest(twin)
    agents = list(env.agents)
    with pytest.raises(InputError):
        env.reset(seed=seed, options=options)
    assert state_digest(env) == before
    assert env.agents == agents and env.unwrapped.counts() == twin.unwrapped.counts()
    _same_steps(_steps(env, 8, seed=2), _steps(twin, 8, seed=2))
    assert state_digest(env) == state_digest(twin)


def test_a_refused_reset_after_the_spawner_was_built_changes_nothing():
    env, twin = _evac(), _evac()
    for e in (env, twin):
        e.reset(seed=4)
        _steps(e, 3, seed=9)
    before = state_digest(env)
    with pytest.raises(InputError, match="^follower_spacing"):
        env.reset(options={"follower_spacing": (2.0, 1e5)})
    assert state_digest(env) == before
    # a good reset after the refused one is the twin's reset
    env.reset(seed=8, options={"follower_spacing": 3.0})
    twin.reset(seed=8, options={"follower_spacing": 3.0})
    assert state_digest(env) == state_digest(twin)
    _same_steps(_steps(env, 5, seed=2), _steps(twin, 5, seed=2))


def test_options_reach_the_env_only_through_its_public_methods():
    from pathlib import Path

    import antmarch.envs.evacuation.options as options

    text = Path(options.__file__).read_text()
    assert "env._" not in text


@pytest.mark.parametrize("bad", [[["20", "170"]], [[True, 170.0]], [[20 + 1j, 170.0]], [[10**400, 170.0]]])
def test_positions_for_the_field_and_planned_paths_are_numbers(bad):
    env = _evac()
    env.reset(seed=0)
    u = env.unwrapped
    with pytest.raises(InputError, match=r"^positions: "):
        u.distance_field_direction(bad)
    with pytest.raises(InputError, match=r"^path of agent 'leader_0': "):
        u.set_planned_path("leader_0", bad + [[30.0, 170.0]])
    assert u.planned_paths == {}
    given = np.array([[20.0, 170.0], [30.0, 170.0]])
    u.set_planned_path("leader_0", given)
    assert given.flags.writeable  # the env keeps a copy and leaves the caller's array alone
    np.testing.assert_array_equal(u.planned_paths["leader_0"], given)


def test_the_quick_refusal_never_refuses_a_crowd_the_placement_fits():
    from shapely.geometry import box

    from antmarch.envs.evacuation.spawn import random_positions

    # A strip thinner than a body: the people line up, denser than the jam of a plane allows.
    strip = box(0.0, 0.0, 100.0, 1e-3)
    pts = random_positions(np.random.default_rng(0), strip, 130, 0.55, "spawn_regions")
    assert _min_gap(pts) >= 0.55
    square = box(0.0, 0.0, 30.0, 30.0)
    pts = random_positions(np.random.default_rng(0), square, 1800, 0.55, "spawn_regions")
    assert _min_gap(pts) >= 0.55
    t0 = time.perf_counter()
    with pytest.raises(InputError, match=r"^spawn_regions: only up to about \d+ of 6000 people fit"):
        random_positions(np.random.default_rng(0), square, 6000, 0.55, "spawn_regions")
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("name", [np.array(["door", "hall"]), ["door"], b"door", 1, None])
def test_measurement_names_are_strings(name):
    from antmarch.envs.scene import load_scene

    scene = {
        **load_scene("station").to_dict(),
        "measure": [
            {"name": "door", "line": [[150.0, 80.0], [150.0, 100.0]]},
            {"name": "hall", "polygon": [[130.0, 80.0], [155.0, 80.0], [155.0, 100.0], [130.0, 100.0]]},
        ],
    }
    env = _evac(scene=scene)
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"^line: no measurement line"):
        env.unwrapped.crossings(name)
    with pytest.raises(InputError, match=r"^area: no measurement area"):
        env.unwrapped.area_series(name)
    assert set(env.unwrapped.crossings("door")) == {"time", "agent", "direction"}
