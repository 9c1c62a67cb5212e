"""Rendering of evacuation_v0: what the frames show, both modes headless, and the example GIF."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from env_helpers import random_actions

from antmarch.envs import evacuation_v0
from antmarch.envs.evacuation.rendering import EXIT_BLOCKED, EXIT_SAFE, FIRE, LEADER_RING, OBSTACLE, PATH

ROOT = Path(__file__).resolve().parents[1]


def colour_at(frame, viewer, xy, colour, radius=2):
    """True if ``colour`` appears within ``radius`` px of world point ``xy``."""
    px, py = viewer.to_px(np.asarray(xy, dtype=float)).astype(int)
    patch = frame[max(py - radius, 0) : py + radius + 1, max(px - radius, 0) : px + radius + 1]
    return bool((patch == np.array(colour, dtype=np.uint8)).all(axis=-1).any())


def count(frame, colour):
    return int((frame == np.array(colour, dtype=np.uint8)).all(axis=-1).sum())


def test_rgb_array_shows_the_station():
    env = evacuation_v0.parallel_env(n_groups=3, render_mode="rgb_array")
    env.reset(seed=0)
    u = env.unwrapped
    u.set_planned_path("leader_0", [[20, 180], [60, 110], [160, 90]])
    frame = env.render()
    assert frame.shape == (700, 700, 3) and frame.dtype == np.uint8
    v = u._viewer("topdown", "rgb_array")
    for ob in u.scene.obstacles:
        assert colour_at(frame, v, ob.polygon.mean(axis=0) + [0, 6], OBSTACLE, 1)
    assert colour_at(frame, v, [110, 189], FIRE)  # the fire at M
    assert colour_at(frame, v, [160, 88], EXIT_SAFE)  # N leads out
    assert colour_at(frame, v, [102, 196.5], EXIT_BLOCKED)  # M is blocked by the fire
    assert colour_at(frame, v, [40, 145], PATH, 3)  # on the planned path's first leg
    for g in range(3):
        leader = u.positions[u.agent_index(f"leader_{g}")]
        ring = frame[:, :, :][
            int(v.to_px(leader)[1]) - 6 : int(v.to_px(leader)[1]) + 7,
            int(v.to_px(leader)[0]) - 6 : int(v.to_px(leader)[0]) + 7,
        ]
        assert count(ring, LEADER_RING) >= 8, g
    # The frame is fresh each time: drawing on it changes nothing in the env.
    frame[:] = 0
    again = env.render()
    assert again.any() and not np.shares_memory(frame, again)


def test_a_spreading_fire_grows_on_screen_and_agents_move():
    env = evacuation_v0.parallel_env(fire_spread_rate=1.0, render_mode="rgb_array", render_size=400)
    env.reset(seed=0)
    first = env.render()
    rng = np.random.default_rng(0)
    for _ in range(50):
        env.step(random_actions(env, rng))
    later = env.render()
    assert first.shape == (400, 400, 3)
    assert count(later, FIRE) > 1.5 * count(first, FIRE)
    assert not np.array_equal(first, later)


def test_human_mode_runs_headless_and_returns_none(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = evacuation_v0.parallel_env(n_groups=1, n_followers=2, render_mode="human", render_size=200)
    env.reset(seed=0)  # human mode draws on reset and on every step
    env.step(dict.fromkeys(env.agents, np.zeros(2, dtype=np.float32)))
    assert env.render() is None
    assert os.environ.get("SDL_VIDEODRIVER") == "dummy"
    env.close()


def test_render_without_a_mode_warns_and_returns_none():
    env = evacuation_v0.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_a_rendering_env_still_pickles():
    import pickle

    env = evacuation_v0.parallel_env(render_mode="rgb_array", render_size=200)
    env.reset(seed=1)
    a = env.render()
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(clone.render(), a)


def test_example_writes_a_gif(tmp_path):
    out = tmp_path / "sub" / "evac.gif"
    cmd = [sys.executable, str(ROOT / "examples" / "evacuation_random.py"), "--out", str(out)]
    cmd += ["--steps", "20", "--size", "160", "--groups", "2", "--followers", "3", "--every", "5"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 5 and frames.shape[1:3] == (160, 160)
    assert sorted(p.name for p in out.parent.iterdir()) == ["evac.gif"]  # no temp file left
