"""The policies: action conversion, pure pursuit, the leader's planning problem, and episodes."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from shapely.geometry import LineString, Polygon

from antmarch.agents.evaluation.compare import run_episode
from antmarch.agents.policies import ACOLeader, to_actions
from antmarch.agents.policies.steering import PurePursuit
from antmarch.envs import evacuation_v0
from antmarch.envs.evacuation.planning import blocked_polygons, length_into, plan_evacuation, route_blocked
from antmarch.envs.evacuation.spec import scene_for
from antmarch.envs.scene import load_scene
from antmarch.planners import PlanError, free_space, path_length


def test_to_actions_continuous_and_discrete():
    v = np.array([[2.0, 0.0], [0.1, 0.5], [0.0, -0.9], [0.01, 0.0]])
    box = to_actions(v, spaces.Box(-1, 1, (2,), np.float32))
    assert np.allclose(box[0], [1, 0]) and np.allclose(box[1], [0.1, 0.5]) and box[0].dtype == np.float32
    disc = to_actions(v, spaces.Discrete(9))
    assert disc == [1, 3, 7, 0]  # E, N, S, stand
    with pytest.raises(ValueError, match="velocity"):
        to_actions(np.array([[np.nan, 0.0]]), spaces.Discrete(9))


@pytest.mark.parametrize("space", [spaces.Box(-1, 1, (2,), np.float32), spaces.Discrete(9)])
def test_to_actions_divides_by_the_top_speed_per_row_or_for_all(space):
    v = np.array([[3.0, 0.0], [0.0, 0.5], [-0.2, 0.0]])  # m/s
    per_row = to_actions(v, space, np.array([1.5, 1.0, 2.0]))
    for_all = to_actions(v, space, 2.0)
    if isinstance(space, spaces.Box):
        np.testing.assert_allclose(per_row, [[1.0, 0.0], [0.0, 0.5], [-0.1, 0.0]], rtol=1e-6)
        np.testing.assert_allclose(for_all, [[1.0, 0.0], [0.0, 0.25], [-0.1, 0.0]], rtol=1e-6)
        assert per_row.dtype == np.float32 and per_row.shape == (3, 2)
    else:
        assert per_row == [1, 3, 0] and for_all == [1, 3, 0]  # E, N, then 0.1 of the speed: stand
    with pytest.raises(ValueError, match="top_speed: must be finite and positive, got 0.0"):
        to_actions(v, space, np.array([1.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="top_speed: expected 3 speeds"):
        to_actions(v, space, np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="top_speed: expected a number or an"):
        to_actions(v, space, True)
    with pytest.raises(ValueError, match=r"velocity / top_speed: not finite, got \[3.0, 0.0\] / 1e-320"):
        to_actions(v, space, 1e-320)  # 3 / 1e-320 overflows to inf: no heading or row can come of it
    np.testing.assert_array_equal(to_actions(v, space, np.asarray(2.0)), to_actions(v, space, 2.0))


def test_pure_pursuit_moves_forward_and_aims_ahead():
    pp = PurePursuit(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), lookahead=2.0)
    v = pp.steer(np.array([5.0, 1.0]), 1.0)
    assert pp.progress == pytest.approx(5.0)
    assert v[0] > 0 and v[1] < 0 and np.hypot(*v) == pytest.approx(1.0)
    pp.steer(np.array([9.5, 0.0]), 1.0)
    v = pp.steer(np.array([10.0, 0.5]), 1.0)
    assert v[1] > 0.9  # turned onto the second leg
    pp.steer(np.array([2.0, 0.0]), 1.0)
    assert pp.progress >= 10.0  # the projection never goes back


def test_fire_overlapping_obstacles_and_border_is_merged():
    scene = load_scene("station")
    fires = [np.array([[95.0, 130.0], [115.0, 130.0], [115.0, 150.0], [95.0, 150.0]]), scene.fires[0].polygon]
    polys = blocked_polygons(scene, fires, fire_margin=12.0)  # the M fire grown past the top border
    shapes = [Polygon(p) for p in polys]
    assert all(s.is_valid for s in shapes)
    assert sum(a.intersects(b) for i, a in enumerate(shapes) for b in shapes[i + 1 :]) == 0
    assert max(p[:, 1].max() for p in polys) <= 200.0 + 1e-9
    route = plan_evacuation(
        scene, fires, scene.start, clearance=0.5, rng=np.random.default_rng(0), fire_margin=12.0
    )  # the margin the obstacles above were grown by, so the route is checked against what it planned around
    assert route.exit_name == "N"
    assert route.length == pytest.approx(path_length(route.path), rel=1e-12)
    free = free_space(polys, scene.bounds, 0.5)
    assert free.path_free(route.path)
    for f in fires:
        assert LineString(route.path).distance(Polygon(f)) > 0.5


def test_nearest_open_exit_and_all_blocked():
    scene = load_scene("station")
    near_m = np.array([60.0, 190.0])
    route = plan_evacuation(scene, [], near_m, clearance=0.5, method="optimal", with_optimum=True)
    assert route.exit_name == "M"  # no fire: M is nearer
    route = plan_evacuation(scene, [scene.fires[0].polygon], near_m, clearance=0.5, method="optimal")
    assert route.exit_name == "N"  # the fire at M blocks it
    walls = [e.polygon for e in scene.exits]
    with pytest.raises(PlanError, match="exits"):
        plan_evacuation(scene, walls, near_m, clearance=0.5, method="optimal")
    assert route_blocked(route.path, [np.array([[x - 1, y - 1], [x + 1, y - 1], [x + 1, y + 1], [x - 1, y + 1]])
                                      for x, y in [route.path[1]]], 0.5)  # fmt: skip


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("team", ["aco", "aco_improved"])
def test_aco_teams_evacuate_the_station(team, seed):
    r = run_episode("evacuation", {}, team, seed)
    assert r["evacuated_pct"] >= 95.0 and r["casualties"] == 0
    # the roulette colony's route bends more, so the column keeps its spacing a little less often
    assert r["spacing_in_range_pct"] >= (90.0 if team == "aco" else 80.0)
    assert r["planning_calls"] == 1 and r["replans"] == 0
    if team == "aco":  # our colony (aco_plus)
        assert r["leader_plan_gap_pct"] <= 2.0
    else:
        # Yan's roulette colony on Dijkstra's corridor of the env's auto links (some 27 of them): it
        # walks a longer route than ours, still a valid one
        assert 0.0 <= r["leader_plan_gap_pct"] <= 60.0


def test_aco_team_with_discrete_actions():
    r = run_episode("evacuation", {"continuous_actions": False, "n_followers": 4}, "aco", 0)
    assert r["evacuated_pct"] >= 95.0 and r["casualties"] == 0


@pytest.mark.slow
def test_spreading_fire_leader_replans_and_greedy_does_worse():
    kwargs = {"scene": scene_for("station-spreading"), "n_followers": 5}
    aco = run_episode("evacuation", kwargs, "aco", 0)
    greedy = run_episode("evacuation", kwargs, "greedy", 0)
    assert aco["replans"] >= 1 and any(p["reason"] == "fire on route" for p in aco["plans"])
    assert aco["evacuated_pct"] >= 90.0
    assert greedy["evacuated_pct"] <= aco["evacuated_pct"] - 30.0


def test_independent_planners_plan_once_per_agent():
    r = run_episode("evacuation", {"n_followers": 3}, "independent", 0)
    assert r["planning_calls"] == 4
    assert r["evacuated_pct"] >= 75.0


def test_fire_margin_covers_the_spread_while_the_column_passes():
    env = evacuation_v0.parallel_env(scene=scene_for("station-spreading"), n_followers=4)
    env.reset(seed=0)
    u = env.unwrapped
    leader = ACOLeader()
    leader.reset(env, seed=0)
    base, full = leader.task.fire_margins(leader, "leader_0")
    column = float(u.follower_spacing[u.layout.group == 0].sum())
    assert base == u.config.fire.near_range
    assert full == pytest.approx(base + 0.25 * (1.0 + column / u.config.dynamics.desired_speed))
    fixed = _reset(ACOLeader(fire_margin=1.0, fire_lead_time=10.0), env)
    assert fixed.task.fire_margins(fixed, "leader_0") == (1.0, pytest.approx(1.0 + 0.25 * 10.0))
    static = evacuation_v0.parallel_env(n_followers=4)
    static.reset(seed=0)
    plain = _reset(ACOLeader(), static)
    assert plain.task.fire_margins(plain, "leader_0") == (base, base)


def _reset(policy, env):
    policy.reset(env, seed=0)
    return policy


def test_length_into_stops_where_the_path_enters_the_exit():
    exit_square = np.array([[10.0, -1.0], [12.0, -1.0], [12.0, 1.0], [10.0, 1.0]])
    assert length_into(np.array([[0.0, 0.0], [20.0, 0.0]]), exit_square) == pytest.approx(10.0)
    assert length_into(np.array([[0.0, 5.0], [11.0, 5.0], [11.0, 0.0]]), exit_square) == pytest.approx(15.0)
    assert length_into(np.array([[0.0, 0.0], [5.0, 0.0]]), exit_square) == pytest.approx(5.0)  # never in


@pytest.mark.parametrize("name", ["evacuation", "mountain-march"])
def test_the_view_is_read_only_live_and_made_once_per_reset(name):
    import dataclasses
    import pickle

    from antmarch.agents.evaluation.compare import make_env
    from antmarch.envs.common.planning import task_of

    env = make_env(name, {"n_followers": 3})
    with pytest.raises(ValueError, match="reset"):
        env.unwrapped.view()
    env.reset(seed=0)
    view = env.unwrapped.view()
    assert env.unwrapped.view() is view and dataclasses.is_dataclass(view)
    with pytest.raises(dataclasses.FrozenInstanceError):
        view.dt = 1.0
    for field in ("positions", "health", "status", "active", "spacing", "column_ahead"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(view, field)[0] = 0
    before = view.positions.copy()
    act = {a: np.array([0.5, 0.5], np.float32) for a in env.agents}
    env.step(act)
    assert not np.array_equal(view.positions, before)  # live: it follows the env without a call
    np.testing.assert_array_equal(view.positions, env.unwrapped.positions)
    assert view.clock() == pytest.approx(view.dt)
    assert view.success_flag in env.unwrapped.info_keys and view.exposure_key in env.unwrapped.info_keys
    assert task_of(view).pace == pytest.approx(task_of(view).desired_speed / view.max_speed)
    clone = pickle.loads(pickle.dumps(env))  # a copy gets a view of its own arrays
    assert not np.shares_memory(clone.unwrapped.view().positions, view.positions)
    env.reset(seed=1)
    assert env.unwrapped.view() is not view and view.active.all()


def test_a_view_no_task_knows_is_refused_by_name():
    from antmarch.envs.common.planning import task_of

    with pytest.raises(ValueError, match="no policy task for a float"):
        task_of(1.0)


def test_a_planners_periodic_check_is_due_once_per_check_interval():
    env = evacuation_v0.parallel_env(n_groups=2, n_followers=0)
    env.reset(seed=0)
    planner = ACOLeader(check_interval=1.0)
    planner.reset(env, seed=0)
    due = [planner.check_due("leader_0", 0.25) for _ in range(9)]
    assert due == [False, False, False, True, False, False, False, True, False]
    assert not planner.check_due("leader_1", 0.5) and planner.check_due("leader_1", 0.5)  # counted apart
    env.close()
