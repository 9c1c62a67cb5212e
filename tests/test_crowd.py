"""Crowd experiments on evacuation_v0: reset options (placing people, closing exits, fires,
follower spacing), the spawn error, and measurement lines and areas."""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.envs import evacuation_v0
from antmarch.envs.crowd.measure import walk_to_exits
from antmarch.envs.scene import SceneError, load_scene

EXIT_E = [[29.5, 9], [30, 9], [30, 11], [29.5, 11]]
EXIT_W = [[0, 9], [0.5, 9], [0.5, 11], [0, 11]]


def room(**extra):
    """A 30 m x 20 m room with an exit in the middle of each short side and a pillar."""
    scene = {
        "bounds": [0, 0, 30, 20],
        "obstacles": [{"polygon": [[14, 14], [16, 14], [16, 16], [14, 16]]}],
        "start": [5, 10],
        "goal": [29, 10],
        "exits": [{"name": "E", "polygon": EXIT_E}, {"name": "W", "polygon": EXIT_W}],
    }
    scene.update(extra)
    return scene


def env_of(n=10, **kw):
    return evacuation_v0.parallel_env(scene=kw.pop("scene", room()), n_groups=n, n_followers=0, **kw)


# -- positions ---------------------------------------------------------------------------------
def test_explicit_positions_as_array_and_as_dict():
    env = env_of(3)
    pts = np.array([[3.0, 3.0], [3.6, 3.0], [20.0, 5.0]])
    env.reset(seed=0, options={"positions": pts})
    assert np.array_equal(env.unwrapped.positions, pts)
    names = env.possible_agents
    env.reset(seed=0, options={"positions": {names[2]: [4, 4], names[0]: [5, 5], names[1]: [6, 6]}})
    assert env.unwrapped.positions.tolist() == [[5, 5], [6, 6], [4, 4]]
    # a reset without options goes back to the lanes of the spawn region around S
    env.reset(seed=0)
    assert np.abs(env.unwrapped.positions - [5, 10]).max() <= 10.0


@pytest.mark.parametrize(
    "positions,message",
    [
        ([[3, 3], [4, 4]], r"positions: expected an \(3, 2\) array"),
        ([[3, 3], [4, 4], [np.nan, 1]], r"positions\[2\] \(leader_2\): not finite"),
        ([[3, 3], [3.3, 3], [8, 8]], r"positions\[1\] \(leader_1\).*overlaps positions\[0\].*0\.3 m apart"),
        ([[3, 3], [15, 15], [8, 8]], r"positions\[1\] \(leader_1\).*from an obstacle"),
        ([[0.1, 3], [5, 5], [8, 8]], r"positions\[0\] \(leader_0\).*inside the bounds"),
        ({"leader_0": [3, 3], "leader_1": [5, 5]}, "positions: no position for 'leader_2'"),
        ({"leader_0": [3, 3], "leader_1": [5, 5], "leader_2": [7, 7], "bob": [1, 1]}, "'bob' is no agent"),
        ("here", "positions: expected"),
    ],
)
def test_bad_positions_are_named(positions, message):
    env = env_of(3)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options={"positions": positions})


@pytest.mark.parametrize(
    "options,message",
    [
        ({"position": []}, "options: unknown key.*'position'"),
        ({"closed_exits": ["N"]}, "closed_exits: no exit 'N'"),
        ({"closed_exits": "E"}, "closed_exits: expected a list"),
        ({"closed_exits": ["E", "W"]}, "closes every exit"),
        ({"fires": [{"center": [5, 5], "radius": 1}]}, r"fires: expected 0 fire zone"),
        ({"follower_spacing": (2.0, 1.0)}, "follower_spacing: need lo <= hi"),
        ({"follower_spacing": 0.3}, r"follower_spacing: must be >= 2 \* radius"),
        ({"spawn_regions": []}, "spawn_regions: expected a non-empty list"),
        ({"spawn_regions": [[[1, 1], [2, 2]]]}, r"spawn_regions\[0\].polygon: a polygon needs at least 3"),
        ({"spawn_regions": [[[1, 1], [5, 1], [5, 5]]], "min_separation": 0.2}, "min_separation: must be >="),
        ({"min_separation": 1.0}, "min_separation: applies to 'spawn_regions'"),
        ({"positions": [[1, 1]] * 3, "spawn_regions": [[[1, 1], [5, 1], [5, 5]]]}, "either 'positions'"),
        ("fast", "options: expected a dict"),
    ],
)
def test_bad_options_are_named(options, message):
    env = env_of(3)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


def test_random_placement_is_seeded_separated_and_inside_the_regions():
    regions = [[[2, 2], [12, 2], [12, 18], [2, 18]], [[18, 2], [28, 2], [28, 8], [18, 8]]]
    env = env_of(300)
    opts = {"spawn_regions": regions, "min_separation": 0.6}
    env.reset(seed=5, options=opts)
    a = env.unwrapped.positions.copy()
    env.reset(seed=5, options=opts)
    assert np.array_equal(a, env.unwrapped.positions)
    env.reset(seed=6, options=opts)
    assert not np.array_equal(a, env.unwrapped.positions)
    d = np.hypot(*(a[:, None, :] - a[None, :, :]).transpose(2, 0, 1))
    d[np.diag_indices(len(a))] = np.inf
    assert d.min() >= 0.6
    in_left = (a[:, 0] >= 2) & (a[:, 0] <= 12) & (a[:, 1] >= 2) & (a[:, 1] <= 18)
    in_right = (a[:, 0] >= 18) & (a[:, 0] <= 28) & (a[:, 1] >= 2) & (a[:, 1] <= 8)
    assert (in_left | in_right).all()
    # uniform over the union: the counts follow the areas (160 m² and 60 m²) within sampling noise
    assert abs(in_right.sum() / len(a) - 60 / 220) < 0.08


def test_a_thousand_people_fill_a_room_the_lanes_cannot_hold():
    scene = room(obstacles=[])
    # The lanes of the default spawn cannot hold them: one-person groups need the group gaps.
    env = env_of(1000, scene=scene)
    with pytest.raises(
        ValueError, match=r"spawn.group_gap: n_groups=1000 groups of 1 need 1998.0 m.*group_gap 2.0"
    ):
        env.reset(seed=0)
    env.reset(seed=0, options={"spawn_regions": [[[0, 0], [30, 0], [30, 20], [0, 20]]]})
    assert len(env.agents) == 1000
    with pytest.raises(
        ValueError, match="spawn_regions: only .* of 3000 people fit at min_separation 0.55 m"
    ):
        env_of(3000, scene=scene).reset(
            seed=0, options={"spawn_regions": [[[0, 0], [30, 0], [30, 20], [0, 20]]]}
        )


def test_the_spawn_error_names_follower_spacing_for_long_columns():
    env = evacuation_v0.parallel_env(scene=room(obstacles=[]), n_groups=30, n_followers=20)
    with pytest.raises(
        ValueError, match=r"spawn.follower_spacing: n_groups=30 groups of 21 need .* of it the columns"
    ):
        env.reset(seed=0)


def test_follower_spacing_is_overridden_for_the_episode():
    env = evacuation_v0.parallel_env(scene=room(), n_groups=2, n_followers=3)
    env.reset(seed=0, options={"follower_spacing": 0.8})
    sp = env.unwrapped.follower_spacing
    followers = np.array(["follower" in a for a in env.possible_agents])
    assert np.all(sp[followers] == 0.8) and np.all(sp[~followers] == 0.0)
    env.reset(seed=0, options={"follower_spacing": [0.6, 0.7]})
    assert sp[followers].min() >= 0.6 and env.unwrapped.follower_spacing[followers].max() <= 0.7
    env.reset(seed=0)
    assert env.unwrapped.follower_spacing[followers].min() >= 1.0


# -- closed exits and fires ------------------------------------------------------------------------
def test_a_closed_exit_evacuates_no_one_and_the_others_take_the_crowd():
    line_w = {"name": "W", "line": [[1.0, 8.0], [1.0, 12.0]]}
    line_e = {"name": "E", "line": [[29.0, 8.0], [29.0, 12.0]]}
    env = env_of(40, scene=room(measure=[line_w, line_e]), max_cycles=900)
    # people in the west half: with both exits open most leave by W (the lines are drawn
    # northward, so walking west crosses W forward, walking east crosses E backward)
    opts = {"spawn_regions": [[[2, 4], [10, 4], [10, 16], [2, 16]]]}
    env.reset(seed=1, options=opts)
    walk_to_exits(env)
    both = env.unwrapped.measurements()["lines"]
    assert both["W"]["forward"] >= 30 and env.unwrapped.safe_exits == ["E", "W"]
    env.reset(seed=1, options={**opts, "closed_exits": ["W"]})
    assert env.unwrapped.safe_exits == ["E"]
    walk_to_exits(env)
    m = env.unwrapped.measurements()["lines"]
    u = env.unwrapped
    assert (u.status == 1).sum() == 40  # all evacuated, every one by E
    assert m["E"]["forward"] == 0 and m["E"]["backward"] == 40
    assert np.all(u.positions[:, 0] >= 29.5)
    # and the next reset without options opens it again
    env.reset(seed=1, options=opts)
    assert env.unwrapped.safe_exits == ["E", "W"]


def test_fires_start_where_the_options_say():
    scene = room(fires=[{"center": [25, 3], "radius": 1.0}])
    env = env_of(1, scene=scene)
    env.reset(seed=0, options={"positions": [[20, 10]]})
    obs_far = env.unwrapped.state()[-1]
    assert env.unwrapped.fire_rings[0].mean(axis=0) == pytest.approx([25, 3], abs=0.05)
    env.reset(seed=0, options={"positions": [[20, 10]], "fires": [{"center": [20, 10.5], "radius": 1.0}]})
    assert env.unwrapped.fire_rings[0].mean(axis=0) == pytest.approx([20, 10.5], abs=0.05)
    env.step({"leader_0": np.zeros(2, np.float32)})
    assert env.unwrapped.health[0] < 1.0  # inside the new fire
    assert env.unwrapped.state()[-1] == obs_far  # same slot, static fire
    with pytest.raises(ValueError, match=r"fires\[0\].radius: expected a number > 0"):
        env.reset(seed=0, options={"fires": [{"center": [20, 10], "radius": -1}]})


# -- measurement lines and areas ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "measure,message",
    [
        ([{"name": "a", "line": [[1, 1], [1, 1]]}], r"measure\[0\].line: the two endpoints coincide"),
        ([{"name": "a", "line": [[1, 1], [40, 1]]}], r"measure\[0\].line: .* leaves the bounds"),
        ([{"name": "a", "line": [[1, 1], [2, 1], [3, 1]]}], r"measure\[0\].line: expected \[\[x1, y1\]"),
        ([{"line": [[1, 1], [2, 1]]}], r"measure\[0\].name: required"),
        (
            [{"name": "a", "line": [[1, 1], [2, 1]]}, {"name": "a", "line": [[1, 2], [2, 2]]}],
            "already the name",
        ),
        ([{"name": "a"}], "give either 'line'"),
        ([{"name": "a", "line": [[1, 1], [2, 1]], "width": 2}], "unknown key.*'width'"),
        ([{"name": "a", "polygon": [[1, 1], [2, 1]]}], r"measure\[0\].polygon: a polygon needs"),
    ],
)
def test_bad_measure_entries_are_named(measure, message):
    with pytest.raises(SceneError, match=message):
        load_scene(room(measure=measure))


def test_crossings_have_direction_and_time_and_give_the_flow():
    # One file of walkers along y = 10 toward E, 2 m apart (beyond the repulsion cut-off), crossing a line at x = 20 drawn
    # upward (so walking east crosses from its left to its right: direction -1), and a
    # second line drawn downward (+1).
    lines = [{"name": "up", "line": [[20, 5], [20, 15]]}, {"name": "down", "line": [[22, 15], [22, 5]]}]
    area = {"name": "box", "polygon": [[9, 9], [13, 9], [13, 11], [9, 11]]}
    env = env_of(5, scene=room(obstacles=[], measure=[*lines, area]))
    x0 = np.array([18.0, 16.0, 14.0, 12.0, 10.0])
    env.reset(seed=0, options={"positions": np.column_stack([x0, np.full(5, 10.0)])})
    u = env.unwrapped
    v = 1.0  # walk at 1 m/s: action 0.5 of the 2 m/s max, reached after the relaxation
    path = {i: [(0.0, x0[i])] for i in range(5)}
    while u.agents:
        u.step_arrays(np.tile([[0.5, 0.0]], (len(u.agents), 1)).astype(np.float32))
        for i in u.live_indices.tolist():
            path[i].append((u.time, u.positions[i, 0]))
    c = u.crossings("up")
    assert c["direction"].tolist() == [-1] * 5 and sorted(c["agent"].tolist()) == [0, 1, 2, 3, 4]
    # each crossing time lies where that agent's x passed 20 (interpolated within the step)
    for t, i in zip(c["time"], c["agent"]):
        ts, xs = np.array(path[i]).T
        assert t == pytest.approx(np.interp(20.0, xs, ts), abs=1e-9)
    assert u.crossings("down")["direction"].tolist() == [1] * 5
    m = u.measurements()["lines"]
    assert m["up"]["backward"] == 5 and m["up"]["forward"] == 0 and m["down"]["forward"] == 5
    # 5 people 2 m apart at v: 4 gaps in 8 / v seconds
    assert m["up"]["flow"] == pytest.approx(-4 / (c["time"][-1] - c["time"][0]), rel=1e-9)
    assert m["down"]["flow"] == pytest.approx(v / 2.0, rel=0.05)
    assert m["down"]["specific_flow"] == pytest.approx(m["down"]["flow"] / 10.0)
    # a window that holds the first two
    t0, t1 = c["time"][0] - 0.01, c["time"][1] + 0.01
    w = u.measurements(t0, t1)["lines"]["up"]
    assert w["backward"] == 2 and w["flow"] == pytest.approx(-2 / (t1 - t0))
    # the area: its count per step matches the positions at that step
    s = u.area_series("box")
    assert s["time"][0] == pytest.approx(0.1)
    assert s["count"][0] == 2  # the walkers from x = 10 and 12 are in it after the first step
    assert s["density"][0] == pytest.approx(2 / 8.0)
    assert u.measurements()["areas"]["box"]["area"] == pytest.approx(8.0)
    with pytest.raises(ValueError, match="line: no measurement line 'nope'"):
        u.crossings("nope")
    with pytest.raises(ValueError, match="t_to: must be > t_from"):
        u.measurements(5.0, 1.0)


def test_measurements_are_reset_and_cost_nothing_without_lines():
    env = env_of(2, scene=room(obstacles=[], measure=[{"name": "L", "line": [[20, 0.5], [20, 19.5]]}]))
    env.reset(seed=0, options={"positions": [[19.5, 5], [19.5, 7]]})
    for _ in range(10):
        env.step({a: np.array([0.5, 0], np.float32) for a in env.agents})
    assert env.unwrapped.measurements()["lines"]["L"]["backward"] == 2
    env.reset(seed=0, options={"positions": [[19.5, 5], [19.5, 7]]})
    assert env.unwrapped.measurements()["lines"]["L"]["backward"] == 0
    plain = env_of(2)
    plain.reset(seed=0)
    assert plain.unwrapped.measurements() == {"lines": {}, "areas": {}}


def test_the_crowd_bench_refuses_too_few_runs_and_people():
    import argparse

    from antmarch.envs.evacuation import validation as bench_crowd

    with pytest.raises(ValueError, match="--runs: medians need at least 3 runs, got 2"):
        bench_crowd.run(argparse.Namespace(runs=2, counts=[1000], seed=0))
    with pytest.raises(ValueError, match="--counts: the crowd bench needs at least 2 people, got 1"):
        bench_crowd.run(argparse.Namespace(runs=3, counts=[1], seed=0))


# -- the crowd walks the way it wants at every density ------------------------------------------------
@pytest.mark.parametrize("model", ["social_force", "speed"])
@pytest.mark.parametrize(
    "density",
    # the densest crowds take seconds each: the quick loop leaves them to CI (the drift was at 3-4 P/m²,
    # so 3.0 stays in the quick loop)
    [
        0.5,
        1.0,
        2.0,
        3.0,
        pytest.param(4.0, marks=pytest.mark.slow),
        pytest.param(5.0, marks=pytest.mark.slow),
    ],
)
def test_a_held_crowd_never_drifts_against_where_it_walks(density, model):
    # A periodic corridor held at a density, everyone walking east: read from the positions
    # (across the seam as walked), the crowd's mean x-velocity from 10 s to 30 s lies between 0
    # and the desired speed, for both operational models. 5 P/m² is closer than the social force
    # model's discs of 0.25 m pack, so there its bodies are 0.22 m (the speed model's are 0.2 m).
    from antmarch.envs.evacuation import validation as crowd

    dynamics = {"model": model, **({"radius": 0.22} if density > 4.5 and model == "social_force" else {})}
    r = crowd.run_periodic(density, **dynamics)
    v0 = float(np.float32(1.34 / 2.0)) * 2.0  # the desired speed as a float32 action asks it
    assert r["density"] == pytest.approx(density, abs=0.1), r
    assert 0.0 <= r["vx"] <= v0, r
    # the area's signed velocity (a sample of the crowd) says the same, and is no more than its
    # unsigned speed
    assert abs(r["velocity"]) <= r["speed"] + 1e-12, r
    assert r["velocity"] == pytest.approx(r["vx"], abs=0.05), r


# -- the speed model -------------------------------------------------------------------------------------
def _two_in_a_corridor(gap, model="speed", **dyn):
    """A standing person at x = 10 and one walking east behind it, ``gap`` m between the bodies,
    in a 4 m wide corridor; returns the env after one step of one substep (0.25 m bodies)."""
    scene = {
        "bounds": [0, 0, 30, 4],
        "obstacles": [],
        "start": [1, 2],
        "goal": [29, 2],
        "exits": [{"name": "E", "polygon": [[29.5, 0], [30, 0], [30, 4], [29.5, 4]]}],
    }
    env = evacuation_v0.parallel_env(
        scene=scene,
        n_groups=2,
        n_followers=0,
        dynamics={"model": model, "radius": 0.25, "substeps": 1, **dyn},
    )
    r = env.unwrapped.config.dynamics.radius
    env.reset(seed=0, options={"positions": [[10.0, 2.0], [10.0 - 2 * r - gap, 2.0]]})
    v0 = env.unwrapped.config.dynamics.desired_speed / env.unwrapped.config.dynamics.max_speed
    env.unwrapped.step_arrays(np.array([[0.0, 0.0], [v0, 0.0]], dtype=np.float32))
    return env.unwrapped


@pytest.mark.parametrize("gap", [0.3, 0.6, 2.0])
def test_the_speed_model_walks_at_the_spacing_over_the_time_gap(gap):
    # Tordeux et al.: speed = min(v0, spacing / T) toward the one ahead; the one who stands stays.
    u = _two_in_a_corridor(gap)
    dyn = u.config.dynamics
    want = min(dyn.desired_speed, gap / dyn.time_gap)
    # the turn away from the one ahead is straight back along the line, and weaker than the
    # desire at these gaps, so it only slows
    assert u.velocities[1] == pytest.approx([want, 0.0], abs=1e-6), (u.velocities[1], want)
    assert u.velocities[0].tolist() == [0.0, 0.0]
    assert u.positions[1, 0] == pytest.approx(10.0 - 2 * dyn.radius - gap + want * dyn.dt, abs=1e-6)
    # and with a longer time gap the same spacing gives a slower walk
    slow = _two_in_a_corridor(gap, time_gap=2 * dyn.time_gap)
    assert slow.velocities[1, 0] == pytest.approx(min(dyn.desired_speed, gap / (2 * dyn.time_gap)), abs=1e-6)


def test_the_speed_model_settles_where_the_turn_away_meets_the_desire():
    # Walking into a standing body the walker slows as the gap closes, until the neighbour's turn
    # a exp(-gap / D) outweighs the pull of its desired direction (gap D ln a); then it steps
    # back, as in the model (first order, no inertia). It stays within a step of that gap,
    # never touching.
    u = _two_in_a_corridor(0.6)
    dyn = u.config.dynamics
    v0 = dyn.desired_speed / dyn.max_speed
    gaps = []
    for _ in range(150):
        u.step_arrays(np.array([[0.0, 0.0], [v0, 0.0]], dtype=np.float32))
        gaps.append(u.positions[0, 0] - u.positions[1, 0] - 2 * dyn.radius)
    rest = dyn.neighbour_repulsion_range * np.log(dyn.neighbour_repulsion)
    assert min(gaps) > 0.0
    step = dyn.desired_speed * dyn.dt
    assert np.abs(np.array(gaps[-50:]) - rest).max() <= step + 1e-6, (gaps[-5:], rest)
    assert min(gaps[-50:]) < rest < max(gaps[-50:])
    assert u.positions[0].tolist() == [10.0, 2.0]


@pytest.mark.parametrize(
    "dynamics,message",
    [
        ({"model": "helbing"}, "model: expected one of 'social_force', 'speed', got 'helbing'"),
        ({"model": 1}, "model: expected one of .* got 1"),
        ({"model": "speed", "time_gap": 0}, "time_gap: must be > 0"),
        ({"model": "speed", "time_gap": True}, "time_gap: expected a number, got True"),
        ({"model": "speed", "neighbour_repulsion": -1}, "neighbour_repulsion: must be >= 0"),
        (
            {"model": "speed", "substeps": 1},
            r"dt: max_speed \* dt / substeps = 0.2 m must be < radius = 0.2 m",
        ),
    ],
)
def test_bad_model_settings_are_named(dynamics, message):
    with pytest.raises(ValueError, match=message):
        evacuation_v0.parallel_env(dynamics=dynamics)


def test_each_model_has_its_own_body_unless_one_is_given():
    assert evacuation_v0.parallel_env().unwrapped.config.dynamics.radius == 0.25
    speed = evacuation_v0.parallel_env(dynamics={"model": "speed"}).unwrapped.config.dynamics
    assert (speed.radius, speed.substeps) == (0.2, 2)
    given = evacuation_v0.parallel_env(dynamics={"model": "speed", "radius": 0.3}).unwrapped.config.dynamics
    assert (given.radius, given.substeps) == (0.3, 2)
