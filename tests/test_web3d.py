"""The Web3D replay without a browser: what the recorder records, what the page holds, the frame
rule, the size of a 1000-agent page, and the errors (tests/test_web3d_browser.py plays the pages)."""

from __future__ import annotations

import base64
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from antmarch.agents.cli import main as cli
from antmarch.agents.evaluation.compare import make_env, make_team
from antmarch.agents.policies import ACOLeader, ScriptedFollower
from antmarch.agents.replay.page import (
    MAX_BYTES,
    build_page,
    frame_stride,
    kept_frames,
    quantise,
    write_replay_html,
)
from antmarch.agents.replay.recorder import ReplayRecorder
from antmarch.agents.team import ScriptedAgents

SNIPERS = [{"name": "west", "position": [8000.0, 9300.0], "range": 3000.0, "damage": 0.05}]


def run(env, team, seed=0):
    """Drive ``env`` with ``team`` to the end; the positions after each step."""
    obs, _ = env.reset(seed=seed)
    team.reset(env, seed=seed)
    out = [np.array(env.unwrapped.positions)]
    while env.agents:
        obs, *_ = env.step(team.actions(obs, env.agents))
        out.append(np.array(env.unwrapped.positions))
    return out


def page_parts(text: str) -> tuple[dict, dict, np.ndarray]:
    """The figure, the player's data and the decoded uint16 positions (F, N, dims) of a page."""
    fig = json.loads(re.search(r'id="antmarch-figure">(.*?)</script>', text, re.S).group(1))
    data = json.loads(re.search(r'id="antmarch-data">(.*?)</script>', text, re.S).group(1))
    raw = base64.b64decode(re.search(r'id="antmarch-positions">(.*?)</script>', text, re.S).group(1))
    q = np.frombuffer(raw, dtype="<u2").reshape(data["frames"], data["n"], data["dims"])
    return fig, data, q


def decoded(data: dict, q: np.ndarray) -> np.ndarray:
    qd = data["quant"]
    xy = np.stack([qd["x0"] + q[..., 0] * qd["dx"], qd["y0"] + q[..., 1] * qd["dy"]], axis=-1)
    return xy


@pytest.fixture(scope="module")
def station_replay():
    env = ReplayRecorder(make_env("evacuation", {"n_groups": 2, "n_followers": 4, "max_cycles": 400}))
    positions = run(env, make_team("aco"))
    return env.replay, positions


@pytest.fixture(scope="module")
def march_replay():
    kw = {"n_groups": 1, "n_followers": 5, "max_cycles": 60, "snipers": SNIPERS}
    env = ReplayRecorder(make_env("mountain-march", kw))
    positions = run(env, make_team("aco"))
    return env.replay, positions


def test_recording_changes_nothing_and_holds_every_step(station_replay):
    rep, positions = station_replay
    plain = run(
        make_env("evacuation", {"n_groups": 2, "n_followers": 4, "max_cycles": 400}), make_team("aco")
    )
    assert len(plain) == len(positions) == rep.n_captures
    for a, b, c in zip(plain, positions, rep.positions):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(c, a, atol=1e-3)  # float32 copies
    assert rep.times[0] == 0.0 and np.all(np.diff(rep.times) > 0)
    assert rep.outcome_names == ("evacuated", "dead")
    assert rep.counts[-1][0] == int((rep.status[-1] == rep.outcome_codes[0]).sum())
    leader_paths = [name for _, name, p in rep.paths if p is not None]
    assert {"leader_0", "leader_1"} <= set(leader_paths)


def test_recorder_inside_and_outside_scripted_agents_record_the_same_episode():
    kw = {"n_groups": 1, "n_followers": 3, "max_cycles": 50}
    inner = ReplayRecorder(make_env("evacuation", kw))
    outer_env = ScriptedAgents(inner, {"follower_*": ScriptedFollower()})
    outer = ReplayRecorder(ScriptedAgents(make_env("evacuation", kw), {"follower_*": ScriptedFollower()}))
    for env in (outer_env, outer):
        leader = ACOLeader()
        obs, _ = env.reset(seed=3)
        leader.reset(env, seed=3)
        while env.agents:
            acts = leader.act_batch(list(env.agents), np.stack([obs[a] for a in env.agents]))
            obs, *_ = env.step(dict(zip(env.agents, acts)))
    a, b = inner.replay, outer.replay
    assert a.n_captures == b.n_captures > 1
    for p, q in zip(a.positions, b.positions):
        np.testing.assert_array_equal(p, q)


def test_page_holds_the_recorded_positions_within_the_quantisation(march_replay):
    rep, _ = march_replay
    text = build_page(rep, validate=True)
    fig, data, q = page_parts(text)
    assert data["frames"] == rep.n_captures and data["stride"] == 1
    xy = decoded(data, q)
    truth = np.stack(rep.positions)
    step = np.array([data["quant"]["dx"], data["quant"]["dy"]])
    assert np.all(np.abs(xy - truth) <= step / 2 + 1e-6)
    z = data["quant"]["z0"] + q[..., 2] * data["quant"]["dz"]
    lift = z - np.stack(rep.heights)
    span = np.ptp(rep.env.terrain.heights)
    assert lift.min() > 0 and lift.max() < 0.1 * span  # drawn just above the ground
    names = [t.get("name") for t in fig["data"]]
    for name in ("terrain", "sniper", "sniper range", "planned route", "followers", "leaders", "casualties"):
        assert name in names, names
    assert data["terrain"]["rgbSeen"] is not None  # the sniper sees some ground
    assert data["routes"] and data["routes"][0]["frame"] == 1  # planned on the first step


def test_page_is_self_contained(station_replay):
    text = build_page(station_replay[0])
    markup = re.sub(r"<script\b[^>]*>.*?</script>", "", text, flags=re.S)  # the page outside its scripts
    assert "<script" in text and not re.search(r"<script[^>]*\bsrc=", text)
    assert "<link" not in markup and not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", markup)
    fig, data, _ = page_parts(text)
    labels = " ".join(" ".join(t.get("text", [])) for t in fig["data"] if t.get("name") == "labels")
    for word in ("A", "B", "C", "D", "M", "N", "S", "dining"):
        assert f"<b>{word}</b>" in labels or word in labels
    assert data["fires"] and data["traces"]["fire"] is not None
    exits = [t["name"] for t in fig["data"] if t.get("type") == "mesh3d"]
    assert "exit" in exits and "blocked exit" in exits  # N safe, M blocked by the fire


def test_spreading_fire_grows_from_version_to_version():
    from antmarch.envs.evacuation.spec import scene_for

    kw = {"scene": scene_for("station-spreading"), "n_groups": 1, "n_followers": 1, "max_cycles": 300}
    env = ReplayRecorder(make_env("evacuation", kw))
    run(env, make_team("aco"))
    _, data, _ = page_parts(build_page(env.replay))
    fires = data["fires"]
    assert len(fires) >= 3
    areas = [np.ptp(f["x"]) * np.ptp(f["y"]) for f in fires]
    assert areas[-1] > areas[0]
    assert [f["frame"] for f in fires] == sorted({f["frame"] for f in fires})


def test_truncated_agents_are_counted_on_the_last_frame():
    env = ReplayRecorder(make_env("evacuation", {"n_groups": 1, "n_followers": 4, "max_cycles": 20}))
    run(env, make_team("aco"))
    rep = env.replay
    assert rep.truncated
    _, data, _ = page_parts(build_page(rep))
    walking, out, dead, trunc = data["counts"][-1]
    assert trunc == 5 and walking == 0 and out == dead == 0
    assert data["counts"][-2][3] == 0


def test_frame_rule():
    assert frame_stride(1001, 1000, 3, 2000, MAX_BYTES) == 1  # 1000 agents x 1000 steps: every step
    k = frame_stride(3001, 1000, 3, 2000, MAX_BYTES)
    kept = kept_frames(3001, k)
    assert len(kept) * 1000 * 3 * 2 <= MAX_BYTES
    assert len(kept_frames(3001, k - 1)) * 6000 > MAX_BYTES  # the smallest such k
    assert kept[0] == 0 and kept[-1] == 3000 and np.all(np.diff(kept)[:-1] == k)
    assert len(kept_frames(101, frame_stride(101, 10, 2, 11, MAX_BYTES))) <= 11
    assert list(kept_frames(10, 4)) == [0, 4, 8, 9]
    for bad in (1, 0, 2.5, True):
        with pytest.raises(ValueError, match="max_frames"):
            frame_stride(10, 10, 2, bad, MAX_BYTES)
    with pytest.raises(ValueError, match="max_bytes"):
        frame_stride(10, 1000, 3, 100, 100)


def test_quantise_error_is_half_a_step():
    rng = np.random.default_rng(0)
    v = rng.uniform(3.0, 2003.0, 10_000)
    q, step = quantise(v, 3.0, 2003.0)
    assert q.dtype == np.dtype("<u2") and step == pytest.approx(2000.0 / 65535)
    assert np.abs(3.0 + q * step - v).max() <= step / 2 + 1e-9


def test_1000_agents_1000_steps_fit_in_20_mb():
    env = make_env("mountain-march", {"n_groups": 10, "n_followers": 99, "snipers": SNIPERS})
    rec = ReplayRecorder(env)
    rec.reset(seed=0)
    rep = rec.replay
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = env.unwrapped.terrain.extent
    for _ in range(1000):  # 1000 steps of made-up walking, as the page sees them
        p = np.column_stack([rng.uniform(x0, x1, 1000), rng.uniform(y0, y1, 1000)]).astype(np.float32)
        rep.positions.append(p)
        rep.heights.append(rng.uniform(0, 2000, 1000).astype(np.float32))
        rep.status.append(rep.status[0])
        rep.counts.append(rep.counts[0])
        rep.times.append(rep.times[-1] + 10.0)
    text = build_page(rep)
    _, data, q = page_parts(text)
    assert data["frames"] == 1001 and data["n"] == 1000
    assert len(text.encode()) <= 20_000_000


def test_errors_name_the_field(tmp_path, monkeypatch, station_replay):
    rep = station_replay[0]
    with pytest.raises(ValueError, match="html: .* must end in one of .html"):
        write_replay_html(rep, tmp_path / "page.txt")
    (tmp_path / "folder.html").mkdir()
    with pytest.raises(ValueError, match="html: .* is a folder"):
        write_replay_html(rep, tmp_path / "folder.html")
    with pytest.raises(ValueError, match="replay: expected a Replay"):
        build_page({"positions": []})
    with pytest.raises(ValueError, match="replay: nothing recorded"):
        _ = ReplayRecorder(make_env("evacuation", {"n_followers": 1})).replay
    from pettingzoo import ParallelEnv

    class Other(ParallelEnv):
        metadata = {"name": "other_v0"}
        possible_agents = ["a"]

    with pytest.raises(ValueError, match="env: the Web3D replay records .*other_v0"):
        ReplayRecorder(Other())
    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.graph_objects", None)
    monkeypatch.setitem(sys.modules, "plotly.offline", None)
    with pytest.raises(ValueError, match=r"html: .*needs plotly.*antmarch\[web\]"):
        write_replay_html(rep, tmp_path / "page.html")
    assert not list(tmp_path.glob("page*"))  # nothing written


def test_write_is_atomic(tmp_path, monkeypatch, station_replay):
    target = tmp_path / "out" / "page.html"
    path = write_replay_html(station_replay[0], target)
    assert path == target and target.stat().st_size > 1_000_000
    before = target.read_bytes()

    def boom(*args, **kwargs):
        raise RuntimeError("stopped while writing")

    monkeypatch.setattr("antmarch.agents.replay.page.build_page", boom)
    with pytest.raises(RuntimeError):
        write_replay_html(station_replay[0], target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in target.parent.iterdir()) == ["page.html"]


def test_cli_rollout_writes_the_page(tmp_path, capsys):
    out = tmp_path / "march.html"
    rc = cli.main(
        ["rollout", "--env", "mountain-march", "--agents", "3", "--max-cycles", "20", "--html", str(out)]
    )
    assert rc == 0
    assert f"wrote {out} (Web3D replay)" in capsys.readouterr().out
    _, data, _ = page_parts(out.read_text())
    assert data["kind"] == "terrain" and data["frames"] == 21 and data["n"] == 3
    rc = cli.main(["rollout", "--env", "evacuation", "--html", str(tmp_path / "x.png")])
    assert rc != 0
    assert "--html: " in capsys.readouterr().err
    assert not Path(tmp_path / "x.png").exists()


def test_example_writes_a_page_from_python(tmp_path, capsys):
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "examples" / "web3d_replay.py"
    spec = importlib.util.spec_from_file_location("example_web3d_replay", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = module.main(
        [
            "--env",
            "evacuation",
            "--groups",
            "1",
            "--agents",
            "3",
            "--max-cycles",
            "30",
            "--out",
            str(tmp_path / "s.html"),
        ]
    )
    assert "page " in capsys.readouterr().out
    _, data, _ = page_parts(out["path"].read_text())
    assert data["kind"] == "floor-plan" and data["frames"] == 31 and data["n"] == 3


# -- every way of stepping is recorded; a person waiting at an inflow source is drawn waiting -------
def _walk_east(u):
    """Continuous actions for the live agents: east at half speed."""
    return np.tile(np.array([[0.5, 0.0]], dtype=np.float32), (len(u.agents), 1))


def test_every_way_of_stepping_is_recorded():
    kw = {"n_groups": 1, "n_followers": 2, "max_cycles": 50}
    env = ReplayRecorder(make_env("evacuation", kw))
    env.reset(seed=0)
    u = env.unwrapped
    env.step_arrays(_walk_east(u))  # through the recorder
    u.step_arrays(_walk_east(u))  # on the env itself, past the recorder
    env.step({a: np.array([0.5, 0.0], dtype=np.float32) for a in env.agents})
    rep = env.replay
    assert rep.n_captures == 4
    np.testing.assert_allclose(rep.times, [0.0, u.config.dynamics.dt, 2 * u.config.dynamics.dt, u.time])
    for cap in range(1, 4):  # each capture holds the positions after its own step
        assert (rep.positions[cap][:, 0] > rep.positions[cap - 1][:, 0]).all()
    np.testing.assert_allclose(rep.positions[-1], u.positions, atol=1e-3)
    _, data, q = page_parts(build_page(rep))
    assert data["frames"] == 4 and data["times"][-1] > 0


def test_a_recorder_no_longer_held_stops_recording():
    import gc

    raw = make_env("evacuation", {"n_groups": 1, "n_followers": 0, "max_cycles": 20})
    rec = ReplayRecorder(raw)
    rec.reset(seed=0)
    u = raw.unwrapped
    assert len(u._step_watchers) == 1
    import pickle

    copy = pickle.loads(pickle.dumps(u))  # a watched env still pickles; the copy is watched by no one
    copy.step_arrays(_walk_east(copy))
    assert rec.replay.n_captures == 1 and copy._step_watchers == []
    del rec
    gc.collect()
    assert u._step_watchers == []
    u.step_arrays(_walk_east(u))  # nothing left to call


def test_scripted_agents_step_arrays_through_a_recorder_inside_is_recorded():
    kw = {"n_groups": 1, "n_followers": 3, "max_cycles": 30}
    inner = ReplayRecorder(make_env("evacuation", kw))
    env = ScriptedAgents(inner, {"follower_*": ScriptedFollower()})
    env.reset(seed=1)
    u = env.unwrapped
    for _ in range(5):
        u.step_arrays(_walk_east(u))
    assert inner.replay.n_captures == 6
    assert inner.replay.times[-1] == pytest.approx(u.time)


def test_people_waiting_at_an_inflow_source_are_drawn_waiting_not_evacuated():
    from antmarch.envs.evacuation import validation as crowd

    env = ReplayRecorder(crowd.crowd_env(crowd.corridor_scene(30.0), 6, max_cycles=12))
    env.reset(seed=4, options={"inflow": {"region": crowd.rect(0.0, 0.0, 2.0, 2.0), "rate": 1.0}})
    u = env.unwrapped
    while env.agents:
        env.step_arrays(_walk_east(u))
    rep = env.replay
    assert rep.waiting_code == u.waiting_status == 3
    status = np.stack(rep.status)
    assert (status[0] == 3).all()  # everyone waits at reset
    assert (status[-1] == 3).any() and (status[-1] == 0).any()  # some let in, some still waiting
    assert rep.truncated
    fig, data, _ = page_parts(build_page(rep, validate=True))
    # no one reached an outcome: nobody is drawn evacuated, whatever their status code
    assert data["outcome"] == [0] * 6 and data["finish"] == [-1] * 6
    entered = np.array(data["entered"])
    first_in = np.argmax(status != 3, axis=0)
    never = (status == 3).all(axis=0)
    np.testing.assert_array_equal(entered[~never], first_in[~never])
    assert (entered[never] == data["frames"]).all()
    waiting = np.array(data["waiting"])
    np.testing.assert_array_equal(waiting[:-1], (status[:-1] == 3).sum(axis=1))
    assert waiting[0] == 6 and waiting[-1] == 0  # at the truncated end they count as truncated
    walking, out, dead, trunc = data["counts"][-1]
    assert (walking, out, dead, trunc) == (0, 0, 0, 6)
    walking, out, dead, trunc = data["counts"][1]
    assert walking == int((status[1] == 0).sum()) and out == dead == trunc == 0
    names = [t.get("name") for t in fig["data"]]
    t_wait = data["traces"]["waiting"]
    assert t_wait is not None and names[t_wait] == "waiting"
    assert data["words"]["waiting"] == "waiting"


def test_a_page_without_anyone_waiting_has_no_waiting_trace(station_replay):
    fig, data, _ = page_parts(build_page(station_replay[0]))
    assert data["traces"]["waiting"] is None
    assert "waiting" not in [t.get("name") for t in fig["data"]]
    assert sum(data["waiting"]) == 0 and data["entered"] == [0] * data["n"]


# -- scenes are kinds of world; what differs per env is its spec's style ---------------------------
def test_each_env_page_takes_its_kind_and_style_from_its_spec(station_replay, march_replay):
    """The station is drawn as a floor plan and the march as a terrain, each with the heading, the
    palette of its pygame view and the words its spec's web3d_style gives; the recorder kept what
    the kind draws (fire and safe exits on the floor plan, ground heights over the terrain)."""
    from antmarch.envs import get_spec
    from antmarch.envs.evacuation import rendering as station_rendering
    from antmarch.envs.mountain_march import rendering as march_rendering

    station, march = station_replay[0], march_replay[0]
    assert station.kind == get_spec("evacuation").web3d_scene == "floor-plan"
    assert march.kind == get_spec("mountain-march").web3d_scene == "terrain"
    assert station.fires and station.safe_exits == ("N",) and not station.heights
    assert march.heights and not march.fires and march.safe_exits == ()
    for rep, rendering, title, words in (
        (station, station_rendering, "Station evacuation", {"walking": "walking", "out": "evacuated", "dead": "dead"}),
        (march, march_rendering, "Mountain march", {"walking": "marching", "out": "arrived", "dead": "casualties"}),
    ):  # fmt: skip
        text = build_page(rep)
        fig, data, _ = page_parts(text)
        assert {k: data["words"][k] for k in words} == words
        assert f"<h1>{title}</h1>" in text
        follower = next(t for t in fig["data"] if t.get("name") == "followers")
        palette = rendering.GROUP_COLOURS.tolist()
        groups = [rep.groups[i] for i in np.flatnonzero(~rep.leaders)]
        assert follower["marker"]["color"][0] == "rgb({},{},{})".format(*palette[groups[0] % len(palette)])


def test_a_bad_web3d_kind_or_style_is_refused_by_name(station_replay):
    from dataclasses import replace

    from antmarch.agents.replay.scenes import scene_class
    from antmarch.envs.registry import InputError

    rep = station_replay[0]
    with pytest.raises(InputError, match=r"EnvSpec.web3d_scene: unknown kind 'evacuation'"):
        scene_class("evacuation")
    with pytest.raises(InputError, match=r"EnvSpec.web3d_scene: 'numpy:ndarray' is not a Web3D scene"):
        scene_class("numpy:ndarray")
    with pytest.raises(InputError, match=r"EnvSpec.web3d_style: unknown key 'colour'"):
        build_page(replace(rep, style={"colour": "red"}))
    with pytest.raises(InputError, match=r"web3d_style\['palette'\]: expected RGB colours"):
        build_page(replace(rep, style={"palette": [[1.5, 2, 3]]}))
    with pytest.raises(InputError, match=r"web3d_style\['palette'\]: expected colours in 0..255"):
        build_page(replace(rep, style={"palette": [[0, 0, 300]]}))
    with pytest.raises(InputError, match=r"web3d_style\['time_unit'\]: expected one of s, h, got 'min'"):
        build_page(replace(rep, style={"time_unit": "min"}))
    with pytest.raises(InputError, match=r"web3d_style\['heading'\]: expected a non-empty string, got 3"):
        build_page(replace(rep, style={"heading": 3}))
