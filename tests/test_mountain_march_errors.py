"""mountain_march_v0 rejects bad actions, terrains, snipers and arguments with errors that name them."""

from __future__ import annotations

import numpy as np
import pytest
from env_helpers import assert_bad_actions_are_refused

from antmarch.envs import mountain_march_v0

SMALL = dict(terrain="generated:7:81", n_followers=2)


def make(**kw):
    return mountain_march_v0.parallel_env(**{**SMALL, **kw})


def test_bad_actions_are_refused_by_agent_name():
    assert_bad_actions_are_refused(make)


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"terrain": "nowhere"}, "unknown name 'nowhere'"),
        ({"terrain": "generated:x"}, "generated:SEED"),
        ({"terrain": {"heightmap": [[0.0, np.nan], [0.0, 0.0]], "cell_size": 10.0}}, "non-finite"),
        ({"terrain": {"heightmap": [[0.0, 1.0], [0.0, 0.0]], "cell_size": -1.0}}, "cell_size"),
        ({"terrain": {"heightmap": [[0.0]], "cell_size": 10.0}}, "at least 2x2"),
        (
            {"terrain": {"heightmap": [[0.0, 1.0], [0.0, 0.0]], "cell_size": 10.0}},
            "start: the terrain spec gives none",
        ),
        ({"start": [-5.0, 100.0]}, "start: .* outside the terrain extent"),
        ({"goal": [1.0, np.inf]}, "goal: expected two finite numbers"),
        ({"goal": [400.0, 3450.0]}, "start: .* inside the goal region"),
        ({"snipers": [{"position": [100.0, 100.0], "range": -1.0, "damage": 0.1}]}, r"snipers\[0\]\.range"),
        ({"snipers": [{"position": [1e6, 100.0], "range": 10.0, "damage": 0.1}]}, r"snipers\[0\]\.position"),
        ({"snipers": [{"position": [100.0, 100.0], "range": 10.0}]}, r"snipers\[0\]\.damage: required"),
        ({"snipers": [{"position": [100.0, 100.0], "range": 10.0, "damage": 0.1, "rof": 3}]}, "unknown keys"),
        ({"snipers": "many"}, "snipers: expected a list"),
        ({"speed": 2.0}, "unknown argument.*'speed'"),
        ({"dynamics": {"dt": 600.0}}, "dt: a step is seconds to a minute"),
        ({"dynamics": {"dt": 0.0}}, "dt: must be > 0"),
        ({"dynamics": {"cliff_limit_deg": 95.0}}, "cliff_limit_deg"),
        ({"dynamics": {"fitness": (1.2, 0.8)}}, "fitness: need lo <= hi"),
        ({"dynamics": {"warp": 1}}, "dynamics: unknown argument.*'warp'"),
        ({"rewards": {"progress": "lots"}}, "progress: expected a number"),
        ({"spawn": {"follower_spacing": (0.5, 2.0)}}, "follower_spacing: the least spacing"),
        ({"sensors": {"patch_size": 4}}, "patch_size: must be odd"),
        ({"n_groups": 0}, "n_groups"),
        ({"render_view": "isometric"}, "render_view"),
        ({"render_mode": "ansi"}, "render_mode"),
    ],
)
def test_bad_arguments_raise_clear_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        make(**kw)


def test_start_or_goal_on_a_cliff_is_rejected():
    heights = np.zeros((21, 21))
    heights[:, 10] = 300.0  # the flanks, nodes 9 and 11 (x = 450 and 550 m), are cliffs
    spec = {"heightmap": heights.tolist(), "cell_size": 50.0, "start": [100.0, 500.0], "goal": [450.0, 500.0]}
    with pytest.raises(ValueError, match="goal: .* lies on a cliff cell"):
        mountain_march_v0.parallel_env(terrain=spec, n_followers=0)


def test_a_missing_terrain_file_is_named():
    with pytest.raises(FileNotFoundError, match="no such file: /no/such/map.npy"):
        make(terrain="/no/such/map.npy")


def test_a_bad_terrain_file_names_the_file(tmp_path):
    bad = tmp_path / "ridge.npy"
    np.save(bad, np.array([[1.0, np.nan], [2.0, 3.0]]))
    with pytest.raises(ValueError, match="ridge.npy"):
        mountain_march_v0.parallel_env(terrain=str(bad))


def test_planned_paths_are_checked():
    env = make()
    env.reset(seed=0)
    env.set_planned_path("leader_0", [[0.0, 0.0, 1.0], [100.0, 50.0, 2.0]])
    assert env.planned_paths["leader_0"].shape == (2, 2)
    with pytest.raises(ValueError, match="path of agent 'leader_0'"):
        env.set_planned_path("leader_0", [[0.0, np.nan]])
    with pytest.raises(ValueError, match="unknown agent"):
        env.set_planned_path("leader_9", [[0.0, 0.0]])
    env.set_planned_path("leader_0", None)
    assert env.planned_paths == {}


def test_start_goal_and_snipers_come_from_a_terrain_spec(tmp_path):
    heights = np.linspace(0.0, 200.0, 41)[None, :] * np.ones((41, 1))
    np.save(tmp_path / "slope.npy", heights)
    spec = {
        "heightmap": "slope.npy",
        "cell_size": 100.0,
        "start": [300.0, 2000.0],
        "goal": [3700.0, 2000.0],
        "threats": [{"position": [2000.0, 2500.0], "range": 1500.0, "hinder_strength": 2.0, "name": "hill"}],
    }
    path = tmp_path / "slope.json"
    path.write_text(__import__("json").dumps(spec))
    env = mountain_march_v0.parallel_env(terrain=str(path), n_followers=1)
    u = env.unwrapped
    np.testing.assert_array_equal(u.start, [300.0, 2000.0])
    np.testing.assert_array_equal(u.goal, [3700.0, 2000.0])
    assert [t.name for t in u.threats] == ["hill"]
    np.testing.assert_allclose(
        u.sniper_damage, [2.0 * 0.2]
    )  # hinder_strength x damage_per_hinder, per minute
    # kwargs win over the spec; a dict sniper's hinder strength is its damage over damage_per_hinder.
    env = mountain_march_v0.parallel_env(
        terrain=str(path),
        goal=[3000.0, 1000.0],
        snipers=[{"position": [100.0, 100.0], "range": 50.0, "damage": 0.5}],
    )
    np.testing.assert_array_equal(env.unwrapped.goal, [3000.0, 1000.0])
    assert env.unwrapped.threats[0].hinder_strength == pytest.approx(2.5)
    assert mountain_march_v0.parallel_env(terrain=str(path), snipers=[]).unwrapped.threats == ()
