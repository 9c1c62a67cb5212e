"""Rendering of evacuation_v0: what the frames show, both modes headless, and the example GIF.

The frame explains itself: a legend band, a header band that never covers the scene, labels
inside their polygons and the frame, agents at least ``MIN_AGENT_RADIUS_PX`` wide, and the
agents still inside after a truncation drawn under a header that says so.
"""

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
from antmarch.envs.common.viewer import BAND, MIN_AGENT_RADIUS_PX, agent_radius_px, inside_polygon
from antmarch.envs.evacuation.rendering import (
    EXIT_BLOCKED,
    EXIT_SAFE,
    FIRE,
    FLOOR,
    GROUP_COLOURS,
    LEADER_RING,
    OBSTACLE,
    OUTLINE,
    PATH,
    SPAWN,
    header_text,
)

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


@pytest.mark.slow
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


@pytest.mark.slow
def test_a_rendering_env_still_pickles():
    import pickle

    env = evacuation_v0.parallel_env(render_mode="rgb_array", render_size=200)
    env.reset(seed=1)
    a = env.render()
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(clone.render(), a)


@pytest.mark.slow
def test_example_writes_a_gif(tmp_path):
    out = tmp_path / "sub" / "evac.gif"
    cmd = [sys.executable, str(ROOT / "examples" / "evacuation_random.py"), "--out", str(out)]
    cmd += ["--steps", "20", "--size", "160", "--groups", "2", "--followers", "3", "--every", "5"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 5 and frames.shape[1:3] == (160, 160)
    assert sorted(p.name for p in out.parent.iterdir()) == ["evac.gif"]  # no temp file left


def viewer_of(env):
    return env.unwrapped._viewer("topdown", "rgb_array")


def greyish(pixels):
    """Pixels whose channels differ by at most 3: the band's white and its grey text, not the scene."""
    p = pixels.astype(int)
    return (np.abs(p[..., 0] - p[..., 1]) <= 3) & (np.abs(p[..., 1] - p[..., 2]) <= 3)


@pytest.mark.parametrize("size", [700, 480])
def test_the_legend_band_shows_each_item_in_its_colour(size):
    env = evacuation_v0.parallel_env(n_groups=3, render_mode="rgb_array", render_size=size)
    env.reset(seed=0)
    frame = env.render()
    v = viewer_of(env)
    x, y, w, h = v.legend_box()
    assert y >= v.scene_rect[1] + v.scene_rect[3] and y + h == frame.shape[0] and h > 10
    legend = frame[y : y + h, x : x + w]
    for colour in (EXIT_SAFE, EXIT_BLOCKED, FIRE, SPAWN, LEADER_RING, PATH, tuple(GROUP_COLOURS[1])):
        assert count(legend, colour) >= 4, colour
    labels = [item.label for item in v.legend_items()]
    assert labels == ["exit", "blocked exit", "fire", "start area", "leader", "followers", "planned route"]


def test_the_legend_names_only_what_the_scene_has():
    import json

    from antmarch.envs import scenes

    scene = json.loads((Path(scenes.__file__).parent / "station.json").read_text())
    scene["fires"] = []
    env = evacuation_v0.parallel_env(scene=scene, n_groups=1, n_followers=0, render_mode="rgb_array")
    env.reset(seed=0)
    labels = [item.label for item in viewer_of(env).legend_items()]
    assert "fire" not in labels and "blocked exit" not in labels and "followers" not in labels
    assert labels[0] == "exit" and "leader" in labels


def test_the_header_has_its_own_band_above_the_scene():
    env = evacuation_v0.parallel_env(n_groups=3, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    v = viewer_of(env)
    top = v.scene_rect[1]
    assert top >= v.header_height > 10
    band = frame[:top]
    assert greyish(band).all()  # only the band's white and the text: no floor, fire or exit
    assert (band.max(axis=-1) < 100).sum() > 50  # the text is there
    # The fire disc and gangway M, at the top edge of the station, are wholly below the band.
    fire_rows = np.flatnonzero((frame == np.array(FIRE, np.uint8)).all(axis=-1).any(axis=1))
    m_rows = np.flatnonzero((frame == np.array(EXIT_BLOCKED, np.uint8)).all(axis=-1).any(axis=1))
    scene_rows = m_rows[m_rows < v.legend_box()[1]]  # the legend's own swatch is below the scene
    assert fire_rows.min() >= top and len(scene_rows) and scene_rows.min() >= top
    assert (frame[:top] == np.array(BAND, np.uint8)).all(axis=-1).mean() > 0.8


def test_labels_stay_inside_their_polygons_and_the_frame():
    env = evacuation_v0.parallel_env(n_groups=1, n_followers=0, render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    v = viewer_of(env)
    bg = v._background  # floor, shapes and labels; no agents, no paths
    ox, oy, sw, sh = v.scene_rect
    yy, xx = np.mgrid[0 : bg.shape[0], 0 : bg.shape[1]]
    dark = (bg.max(axis=-1) < 120) & ~(bg == np.array(OUTLINE, np.uint8)).all(axis=-1)
    inner = (xx > ox + 3) & (xx < ox + sw - 3) & (yy > oy + 3) & (yy < oy + sh - 3)
    # Away from the exits' and the start's labels, every dark (text) pixel lies inside an obstacle.
    free = inner.copy()
    u = env.unwrapped
    for at in [ex.polygon for ex in u.scene.exits] + [np.array([u.scene.start])]:
        lo, hi = v.to_px(at).min(axis=0) - 40, v.to_px(at).max(axis=0) + 40
        free &= ~((xx >= lo[0]) & (xx <= hi[0]) & (yy >= lo[1]) & (yy <= hi[1]))
    text = np.column_stack([xx[dark & free], yy[dark & free]]) + 0.5
    assert len(text) > 200  # A-D and their labels
    inside = np.zeros(len(text), dtype=bool)
    for ob in u.scene.obstacles:
        inside |= inside_polygon(text, v.to_px(ob.polygon))
    assert inside.all(), text[~inside][:5]
    # Each obstacle shows its letter and its label: text pixels inside every polygon.
    for ob in u.scene.obstacles:
        assert inside_polygon(text, v.to_px(ob.polygon)).sum() > 40, ob.name
    # The exits' labels are whole inside the scene: their text keeps off the scene's edge.
    for ex in u.scene.exits:
        lo, hi = v.to_px(ex.polygon).min(axis=0) - 40, v.to_px(ex.polygon).max(axis=0) + 40
        near = dark & (xx >= lo[0]) & (xx <= hi[0]) & (yy >= lo[1]) & (yy <= hi[1]) & inner
        near &= ~(bg == np.array(EXIT_BLOCKED, np.uint8)).all(axis=-1)
        rows = yy[near]
        assert len(rows) > 10 and rows.min() > oy + 2, ex.name


def test_agents_are_drawn_at_their_radius_but_never_smaller_than_the_minimum():
    assert agent_radius_px(0.25, 3.5) == MIN_AGENT_RADIUS_PX
    assert agent_radius_px(0.25, 40.0) == 10.0
    env = evacuation_v0.parallel_env(n_groups=1, n_followers=1, render_mode="rgb_array", render_size=300)
    env.reset(seed=0)
    frame = env.render()
    v = viewer_of(env)
    assert v.body_px >= MIN_AGENT_RADIUS_PX
    follower = v.to_px(env.unwrapped.positions[env.unwrapped.agent_index("follower_0_0")]).astype(int)
    patch = frame[follower[1] - 6 : follower[1] + 7, follower[0] - 6 : follower[0] + 7]
    # A disc of radius 3 px is 29 px; the dots of old were 13.
    assert count(patch, GROUP_COLOURS[0]) >= 25


def test_agents_still_inside_at_truncation_stay_drawn_and_the_header_says_truncated():
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=9, max_cycles=5, render_mode="rgb_array")
    env.reset(seed=0)
    u = env.unwrapped
    assert "walking 20" in header_text(u) and "truncated" not in header_text(u)
    while env.agents:
        env.step(dict.fromkeys(env.agents, np.zeros(2, dtype=np.float32)))
    assert env.agents == [] and (u.status == 0).sum() == 20
    assert "truncated 20" in header_text(u) and "walking" not in header_text(u)
    frame = env.render()
    v = viewer_of(env)
    for g in range(2):
        assert count(frame, GROUP_COLOURS[g]) >= 9 * 20, g
    assert count(frame, LEADER_RING) >= 2 * 8
    # The header band shows text; the frame at truncation differs from the empty station.
    assert (frame[: v.scene_rect[1]].max(axis=-1) < 100).sum() > 50
    assert count(frame, FLOOR) < count(v._background, FLOOR)


def test_each_body_is_outlined_so_a_close_column_reads_as_people_at_the_quick_start_size():
    from antmarch.envs.common.viewer import MIN_AGENT_RADIUS_PX

    env = evacuation_v0.parallel_env(render_mode="rgb_array", render_size=480)
    env.reset(seed=0)
    frame = env.render()
    u = env.unwrapped
    rim = (frame == np.array([40, 40, 40], dtype=np.uint8)).all(axis=-1)
    ys, xs = np.nonzero(rim)
    # every one of the ten bodies has dark outline pixels round it, within its drawn radius
    for px, py in viewer_of(env).to_px(u.positions):
        near = np.hypot(xs - px, ys - py) <= MIN_AGENT_RADIUS_PX + 1
        assert near.sum() >= 3, (px, py)
    assert MIN_AGENT_RADIUS_PX >= 4
