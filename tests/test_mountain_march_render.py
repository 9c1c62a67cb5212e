"""mountain_march_v0 rendering: both views, headless, with the column, snipers and planned paths.

Both views carry a header band above the scene and a legend band below it; agents are at least
``MIN_AGENT_RADIUS_PX`` wide; after a truncation the column stays drawn under "truncated N".
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from antmarch.envs import mountain_march_v0
from antmarch.envs.common.viewer import LEADER_RING, MIN_AGENT_RADIUS_PX
from antmarch.envs.mountain_march.rendering import GOAL, GROUP_COLOURS, status_text
from antmarch.envs.mountain_march.rendering import SNIPER as SNIPER_RED

ROOT = Path(__file__).resolve().parents[1]
SNIPER = [{"position": [9000.0, 9000.0], "range": 2500.0, "damage": 0.05}]


def make(**kw):
    return mountain_march_v0.parallel_env(terrain="paper", snipers=SNIPER, n_groups=3, n_followers=4, **kw)


def test_topdown_frame_shows_the_snipers_the_column_and_the_planned_path():
    env = make(render_mode="rgb_array", render_size=300)
    env.reset(seed=0)
    plain = env.render().copy()
    assert plain.shape == (300, 300, 3) and plain.dtype == np.uint8
    red = (plain[..., 0] > 180) & (plain[..., 1] < 60) & (plain[..., 2] < 60)
    assert red.sum() > 20  # the sniper triangle, its range circle and the leader rings
    u = env.unwrapped
    u.set_planned_path("leader_0", np.array([u.start, [11000.0, 15000.0], u.goal]))
    with_path = env.render()
    white = (with_path == 255).all(axis=2) & ~(plain == 255).all(axis=2)
    assert white.sum() > 100
    # The same state draws the same frame; a step moves the column, which changes it.
    u.set_planned_path("leader_0", None)
    np.testing.assert_array_equal(env.render(), plain)
    env.step({a: np.array([1.0, 0.0], np.float32) for a in env.agents})
    assert (env.render() != plain).any()


def test_perspective_frame_draws_the_terrain_mesh_and_hides_nothing_in_front():
    env = make(render_mode="rgb_array", render_view="perspective", render_size=240)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (180, 240, 3) and frame.dtype == np.uint8
    viewer = next(iter(env.unwrapped._viewers.values()))
    zbuf = viewer._zbuf
    vw, vh = viewer.view_size
    assert zbuf.shape == (vh, vw) and vw == 240 and 100 < vh < 180
    # The middle of the view is terrain (finite depth), the top is sky.
    assert np.isfinite(zbuf[vh // 3 : 2 * vh // 3, 80:160]).all()
    assert not np.isfinite(zbuf[:3]).any()
    # The ground reaches the bottom of the view: no band of empty sky below it.
    assert np.isfinite(zbuf[-(vh // 10) :]).mean() > 0.5 and np.isfinite(zbuf[-3:]).any()
    # Down the middle of the view the ground comes nearer: the near mesh is drawn over the far.
    ground = zbuf[:, 120][np.isfinite(zbuf[:, 120])]
    assert ground[-1] < 0.8 * ground[0]
    assert (np.diff(ground) < 1e-6 * ground[0]).mean() > 0.9
    # The column is on the screen: the leaders' projected points are in the frame and in sight.
    scr = viewer.camera.project(viewer._ground(np.asarray(env.unwrapped.positions)))
    leaders = env.unwrapped.layout.leaders
    assert all(viewer._visible(scr[i]) for i in leaders)


def test_frame_gives_either_view_whatever_the_render_mode():
    env = make()
    env.reset(seed=0)
    assert env.unwrapped.frame("topdown").shape[2] == 3
    assert env.unwrapped.frame("perspective").shape[2] == 3
    with pytest.raises(ValueError, match="view"):
        env.unwrapped.frame("side")


@pytest.mark.slow
def test_the_example_writes_a_gif_of_both_views(tmp_path):
    out = tmp_path / "march.gif"
    cmd = [sys.executable, str(ROOT / "examples" / "march_random.py"), "--out", str(out), "--steps", "6",
           "--size", "120", "--followers", "3", "--every", "3"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 3  # the reset, and steps 3 and 6
    assert frames.shape[1:3] == (120, 120 + 160)  # the two views side by side, the same height
    # The perspective panel is filled to its bottom: terrain, not a blank band.
    bottom = frames[:, -3:, 120:].astype(int)
    assert (bottom.min(axis=-1) < 240).mean() > 0.9
    assert [p.name for p in tmp_path.iterdir()] == ["march.gif"]  # no temp file left behind


def test_the_benchmark_reports_every_figure():
    from antmarch.agents.benchmark.envs import bench_spec
    from antmarch.envs import get_spec

    out = bench_spec(
        get_spec("mountain-march"),
        counts=(10, 30),
        runs=3,
        steps_per_run=5,
        frames=1,
        env_kwargs={"terrain": "generated:7:81"},
        render_size=64,
        peers=False,
        rss=False,
    )
    assert [row["agents"] for row in out["steps"]] == [10, 30]
    # rates and their relation, not their sizes: how fast is for the benchmark to print
    for row, f in zip(out["steps"], out["floor"], strict=True):
        assert row["agents"] == f["agents"] and row["agent_steps_per_s"] > 0 and f["agent_steps_per_s"] > 0
        assert row["share_of_floor"] == pytest.approx(row["agent_steps_per_s"] / f["agent_steps_per_s"])
    assert out["render"]["topdown"]["shape"] == [
        64,
        64,
        3,
    ]  # the bands take room from the scene, not the frame
    assert out["render"]["perspective"]["frames_per_s"] > 0
    assert out["jit_warmup_s"]["env"] > 0 and out["terrain"] == "generated:7:81"


def colour_count(img, colour):
    return int((img == np.array(colour, dtype=np.uint8)).all(axis=-1).sum())


def greyish(pixels):
    p = pixels.astype(int)
    return (np.abs(p[..., 0] - p[..., 1]) <= 3) & (np.abs(p[..., 1] - p[..., 2]) <= 3)


@pytest.mark.parametrize("view", ["topdown", "perspective"])
def test_both_views_have_a_legend_band_and_a_header_band_apart_from_the_scene(view):
    env = make(render_mode="rgb_array", render_size=400, render_view=view)
    env.reset(seed=0)
    frame = env.render()
    v = env.unwrapped._viewer(view, "rgb_array")
    ox, oy, sw, sh = v.scene_rect
    x, y, w, h = v.legend_box()
    assert oy >= v.header_height > 10 and y >= oy + sh and y + h == frame.shape[0]
    # The header band holds only the band's white and grey text: no terrain, no marker.
    assert greyish(frame[:oy]).all() and (frame[:oy].max(axis=-1) < 100).sum() > 30
    legend = frame[y:, :]
    assert greyish(legend[:, :2]).all()
    for colour in (SNIPER_RED, GOAL, LEADER_RING, tuple(GROUP_COLOURS[1])):
        assert colour_count(legend, colour) >= 3, colour
    labels = [item.label for item in v.legend_items()]
    assert {"leader", "followers", "planned route", "sniper", "goal"} <= set(labels)
    if view == "topdown":
        assert {"sniper's view", "start", "casualty"} <= set(labels)
        assert ("cliff" in labels) == bool(env.unwrapped.world.cliff.any())


def test_a_march_without_snipers_has_no_sniper_in_its_legend():
    env = mountain_march_v0.parallel_env(terrain="paper", snipers=[], n_followers=0, render_mode="rgb_array")
    env.reset(seed=0)
    labels = [item.label for item in env.unwrapped._viewer("topdown", "rgb_array").legend_items()]
    assert "sniper" not in labels and "sniper's view" not in labels and "followers" not in labels


def test_the_column_is_drawn_at_least_the_minimum_size_and_stays_drawn_after_truncation():
    env = make(render_mode="rgb_array", render_size=300, max_cycles=3)
    env.reset(seed=0)
    u = env.unwrapped
    v = u._viewer("topdown", "rgb_array")
    assert v.body_px >= MIN_AGENT_RADIUS_PX and len(v._disc) >= 29
    assert "marching 15" in status_text(u)
    while env.agents:
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert env.agents == [] and (u.status == 0).sum() == 15
    assert "truncated 15" in status_text(u) and "marching" not in status_text(u)
    frame = env.render()
    ox, oy, sw, sh = v.scene_rect
    scene = frame[oy : oy + sh, ox : ox + sw]
    assert colour_count(scene, GROUP_COLOURS[1]) >= 20 and colour_count(scene, LEADER_RING) >= 3 * 8


@pytest.mark.parametrize("view", ["topdown", "perspective"])
def test_the_legend_names_a_route_or_a_casualty_only_while_one_is_drawn(view):
    env = make(render_mode="rgb_array", render_size=400, render_view=view)
    env.reset(seed=0)
    u = env.unwrapped
    v = u._viewer(view, "rgb_array")
    top = v.legend_box()[1]

    def legend_pixels(colour) -> int:
        band = env.render()[top:]
        return int((band == np.array(colour, dtype=np.uint8)).all(axis=-1).sum())

    def shown() -> set[str]:
        return {item.label for item in v.legend_items() if v.legend_shown(item)}

    assert "planned route" not in shown() and "casualty" not in shown()
    white = legend_pixels((255, 255, 255))  # the start swatch's, in the top-down view
    height = v.legend_height
    u.set_planned_path("leader_0", np.array([u.start, [11000.0, 15000.0], u.goal]))
    assert "planned route" in shown() and legend_pixels((255, 255, 255)) > white + 10
    if view == "topdown":
        assert legend_pixels((20, 20, 20)) == 0
        u._status[1] = 2  # one casualty (status is a read-only view of it), drawn as such
        assert "casualty" in shown() and legend_pixels((20, 20, 20)) > 10
    assert v.legend_height == height  # the band keeps its size as entries come and go
