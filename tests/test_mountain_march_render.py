"""mountain_march_v0 rendering: both views, headless, with the column, snipers and planned paths."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from antmarch.envs import mountain_march_v0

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
    # The middle of the view is terrain (finite depth), the top is sky.
    assert np.isfinite(zbuf[60:150, 80:160]).all()
    assert not np.isfinite(zbuf[:5]).any()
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


def test_the_example_writes_a_gif_of_both_views(tmp_path):
    out = tmp_path / "march.gif"
    cmd = [sys.executable, str(ROOT / "examples" / "march_random.py"), "--out", str(out), "--steps", "6",
           "--size", "120", "--followers", "3", "--every", "3"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 3  # the reset, and steps 3 and 6
    assert frames.shape[2] == 240  # the two views side by side
    assert [p.name for p in tmp_path.iterdir()] == ["march.gif"]  # no temp file left behind


def test_the_benchmark_reports_every_figure():
    from antmarch.agents.cli.bench_march import bench_mountain_march

    out = bench_mountain_march(
        counts=(10, 30),
        runs=3,
        steps_per_run=5,
        frames=1,
        terrain="generated:7:81",
        render_size=64,
        peers=False,
        rss=False,
    )
    assert [row["agents"] for row in out["steps"]] == [10, 30]
    assert all(
        0 < row["agent_steps_per_s"] < f["agent_steps_per_s"] for row, f in zip(out["steps"], out["floor"])
    )
    assert out["render"]["topdown"]["shape"] == [64, 64, 3]
    assert out["render"]["perspective"]["frames_per_s"] > 0
    assert out["jit_warmup_s"]["env"] > 0 and out["terrain"] == "generated:7:81"
