"""The policies on mountain_march_v0: the ACO column arrives, survives the snipers, keeps off cliffs."""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.agents.evaluation.compare import make_env, make_team, run_episode
from antmarch.agents.policies import ACOLeader
from antmarch.agents.policies.steering import PurePursuit
from antmarch.envs.mountain_march.spec import PAPER_SNIPERS
from antmarch.planners.plane_lattice import MarchModel
from antmarch.planners.terrain import segment_hits_mask

PAPER_SNIPED = {"terrain": "paper", "snipers": PAPER_SNIPERS}


def test_pure_pursuit_keeps_up_with_long_steps():
    # 15 m per call, as a march step of 10 s: the projection must follow, never lag behind.
    pp = PurePursuit(np.array([[0.0, 0.0], [1000.0, 0.0]]), lookahead=40.0)
    for k in range(1, 40):
        pp.steer(np.array([15.0 * k, 0.3]), 1.0)
        assert pp.progress == pytest.approx(15.0 * k, abs=1e-9)


def test_pure_pursuit_aim_shrinks_until_the_walk_is_clear():
    pp = PurePursuit(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), lookahead=8.0)

    def clear(a, b):  # a wall at x > 9 everywhere below y = 1: no corner may be cut into it
        return not (b[0] > 9.0 and b[1] > 1.0 and a[1] < 1.0)

    v = pp.steer(np.array([6.0, 0.0]), 1.0, clear)
    assert v[1] == pytest.approx(0.0) and v[0] > 0  # aims along the first leg, not across
    v = pp.steer(np.array([6.0, 0.0]), 1.0)
    assert v[1] > 0  # unchecked, pure pursuit cuts toward the second leg


def test_march_plan_is_in_the_world_frame_and_clear_of_the_envs_cliffs():
    env = make_env("mountain-march", {"terrain": "generated:2:101", "dynamics": {"cliff_limit_deg": 30.0}})
    obs, _ = env.reset(seed=0)
    leader = ACOLeader(march_model=MarchModel(cliff_slope_deg=60.0))  # more permissive than the env
    leader.reset(env, seed=0)
    leader.act_batch(["leader_0"], np.stack([obs["leader_0"]]))
    u = env.unwrapped
    path = u.planned_paths["leader_0"]
    assert np.allclose(path[0], u.positions[0]) and np.allclose(path[-1], u.goal)
    t = u.terrain
    mask = t.cliff_mask(u.cliff_limit_deg)
    assert mask.mean() > 0.05
    for a, b in zip(path[:-1], path[1:]):
        assert not segment_hits_mask(mask, t.cell_size, *t.origin, a[0], a[1], b[0], b[1])


def test_planning_threats_weigh_sniper_damage():
    env = make_env("mountain-march", PAPER_SNIPED)
    env.reset(seed=0)
    leader = ACOLeader()
    leader.reset(env, seed=0)
    threats = leader.task.planning_threats(leader)
    w = leader.world
    straight = float(np.hypot(*(w.goal - env.unwrapped.start)))
    per_metre = 0.05 / 60.0 / leader.task.march_speed  # health lost per metre walked in view
    assert leader.task.march_speed == pytest.approx(0.9 * 6.0 / 3.6 * np.exp(-3.5 * 0.05))
    assert [t.hinder_strength for t in threats] == pytest.approx([straight * per_metre] * 2)
    blind = ACOLeader(health_value=0.0)
    blind.reset(env, seed=0)
    assert [t.hinder_strength for t in blind.task.planning_threats(blind)] == [0.0, 0.0]
    with pytest.raises(ValueError, match="health_value"):
        ACOLeader(health_value=-1.0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_aco_column_arrives_on_paper_with_snipers_and_greedy_dies(seed):
    aco = run_episode("mountain-march", PAPER_SNIPED, "aco", seed)
    greedy = run_episode("mountain-march", PAPER_SNIPED, "greedy", seed)
    assert aco["arrived_pct"] >= 95.0 and aco["casualties"] < greedy["casualties"]
    assert aco["cliff_agent_steps"] == 0
    assert aco["replans"] <= 2 and aco["steps"] < 3000
    assert aco["spacing_in_range_pct"] >= 70.0


def test_aco_column_crosses_a_cliffy_map_without_touching_a_cliff():
    kwargs = {"terrain": "generated:2:101", "dynamics": {"cliff_limit_deg": 30.0}, "n_followers": 4}
    env = make_env("mountain-march", kwargs)
    obs, _ = env.reset(seed=0)
    team = make_team("aco")
    team.reset(env, seed=0)
    u = env.unwrapped
    t = u.terrain
    mask = t.cliff_mask(30.0)
    steps = 0
    while env.agents:
        old = u.positions.copy()
        live = u.live_indices.copy()
        obs, *_ = env.step(team.actions(obs, env.agents))
        new = u.positions
        for i in live:
            assert not segment_hits_mask(mask, t.cell_size, *t.origin, *old[i], *new[i])
        steps += 1
    assert u.counts() == (5, 0) and steps < u.max_cycles
