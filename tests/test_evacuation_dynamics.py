"""Validity of the evacuation dynamics on scenes of our own: RiMEA tests 1 and 6, hard walls under
10^5 random steps, fire, and the station evacuated by agents walking down the distance field."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from env_helpers import assert_last_step_flags, assert_step_arrays_is_step
from shapely.geometry import Polygon

from antmarch.envs import evacuation_v0


def box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


# A room with a door on the west wall and a fire spreading from the east: within 20 s some
# people walk out and some burn.
BURNING_ROOM = {
    "name": "burning-room",
    "bounds": [0, 0, 30, 10],
    "obstacles": [],
    "start": [5, 5],
    "goal": [0.2, 5],
    "exits": [{"name": "door", "polygon": box(0, 3, 0.5, 7)}],
    "fires": [{"name": "blaze", "center": [16, 5], "radius": 2, "spread_rate": 1.0}],
    "spawn": [{"polygon": box(1, 2, 9, 8)}],
}


def field_actions(env):
    """Walk down the distance field at the free walking speed (as a fraction of max speed)."""
    u = env.unwrapped
    idx = u.live_indices
    dirs, _ = u.distance_field_direction(u.positions[idx])
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    return dict(zip(env.agents, (dirs * frac).astype(np.float32)))


@pytest.mark.crowd
def test_rimea_1_one_person_walks_40_m_of_corridor_in_26_to_34_s():
    scene = {
        "name": "rimea-1",
        "bounds": [0, 0, 41, 2],
        "obstacles": [],
        "start": [0.5, 1],
        "goal": [40.5, 1],
        "exits": [{"name": "end", "polygon": box(40.35, 0, 41, 2)}],
        "spawn": [{"polygon": box(0.3, 0.9, 0.4, 1.1)}],
    }
    env = evacuation_v0.parallel_env(scene=scene, n_followers=0, max_cycles=600, infos="full")
    env.reset(seed=0)
    start = env.unwrapped.positions[0].copy()
    assert 0.35 <= start[0] <= 0.4
    info = None
    while env.agents:
        _, _, terms, _, infos = env.step(field_actions(env))
        info = infos["leader_0"]
    assert info["evacuated"]
    walked = 40.35 - start[0]
    assert 39.9 <= walked <= 40.0
    assert 26.0 <= info["time"] <= 34.0
    assert info["path_length"] >= walked


@pytest.mark.crowd
def test_rimea_6_twenty_people_round_a_left_corner_never_enter_it():
    # An L-shaped corridor 2 m wide: east along y in [0, 2], then north along x in [12, 14].
    inner = box(0, 2, 12, 14)
    scene = {
        "name": "rimea-6",
        "bounds": [0, 0, 14, 14],
        "obstacles": [{"name": "corner", "polygon": inner}],
        "start": [1, 1],
        "goal": [13, 13.5],
        "exits": [{"name": "end", "polygon": box(12, 13, 14, 14)}],
        "spawn": [{"polygon": box(0, 0, 8, 2)}],
    }
    env = evacuation_v0.parallel_env(
        scene=scene,
        n_followers=19,
        max_cycles=1200,
        spawn={"follower_spacing": (0.55, 0.65), "lane_spacing": 0.6},
    )
    env.reset(seed=0)
    assert len(env.agents) == 20
    corner = Polygon(inner)
    radius = env.unwrapped.config.dynamics.radius
    points = []
    evacuated = 0
    while env.agents:
        idx = env.unwrapped.live_indices.copy()
        _, _, _, _, infos = env.step(field_actions(env))
        points.append(env.unwrapped.positions[idx].copy())
        evacuated += sum(infos[a]["evacuated"] for a in infos)
    trajectory = np.vstack(points)
    assert not shapely.contains_xy(corner, trajectory[:, 0], trajectory[:, 1]).any()
    # Not even a body overlaps the corner by more than a millimetre.
    assert shapely.distance(corner, shapely.points(trajectory)).min() >= radius - 1e-3
    assert evacuated == 20
    # The corner was really taken: people were north of it, in the second leg.
    assert (trajectory[:, 1] > 8).sum() > 20


@pytest.mark.slow
def test_1e5_random_steps_of_200_agents_stay_out_of_obstacles_and_observe_no_nan():
    obstacles = [
        box(5, 5, 9, 9),
        [[14, 4], [20, 4], [17, 9]],  # triangle
        box(24, 3, 24.3, 12),  # a slab thinner than a body
        [[4, 14], [12, 14], [12, 16], [6, 16], [6, 22], [4, 22]],  # concave L
        [[15, 15], [22, 16], [25, 22], [18, 24], [14, 20]],
        box(28, 18, 34, 19),
        [[8, 26], [12, 30], [8, 34], [4, 30]],  # diamond
        box(20, 28, 22, 36),
        [[27, 27], [35, 27], [35, 35], [33, 35], [33, 29], [27, 29]],
    ]
    scene = {
        "name": "obstacle-course",
        "bounds": [0, 0, 40, 40],
        "obstacles": [{"polygon": p} for p in obstacles],
        "start": [2, 2],
        "goal": [38, 38],
        "exits": [{"name": "corner", "polygon": box(39.5, 39.5, 40, 40)}],
        "spawn": [{"polygon": box(0, 0, 40, 40)}],
    }
    steps = 100_000
    env = evacuation_v0.parallel_env(scene=scene, n_groups=20, n_followers=9, max_cycles=steps)
    env.reset(seed=0)
    assert len(env.agents) == 200
    union = shapely.union_all([Polygon(p) for p in obstacles])
    shapely.prepare(union)
    u = env.unwrapped
    r = u.config.dynamics.radius
    rng = np.random.default_rng(0)
    touching = 0
    for step in range(steps):
        if not env.agents:
            break
        # The array API is the dict API's own step without the dicts (tested to agree below).
        obs, *_ = env.step_arrays(rng.uniform(-1, 1, (len(env.agents), 2)))
        assert np.isfinite(obs).all(), step
        if step % 10 == 0:
            pos = u.positions
            # Distance 0 would be inside; a body keeps its radius clear of every obstacle.
            gap = shapely.distance(union, shapely.points(pos))
            assert gap.min() >= r - 1e-6, (step, gap.min())
            assert (pos >= r - 1e-9).all() and (pos <= 40 - r + 1e-9).all(), step
            touching += int((gap < r + 0.02).sum())
    assert step == steps - 1
    # The walkers did press against the walls, many times.
    assert touching >= 1000, touching


def test_step_arrays_is_step_without_the_dicts():
    kwargs = {"scene": BURNING_ROOM, "n_groups": 3, "n_followers": 4}
    assert_step_arrays_is_step(lambda: evacuation_v0.parallel_env(**kwargs), seed=3, steps=200)


def test_people_who_get_out_on_the_last_step_are_terminated_and_everyone_truncated():
    assert_last_step_flags(
        lambda cycles: evacuation_v0.parallel_env(
            scene=BURNING_ROOM, n_groups=2, n_followers=4, max_cycles=cycles
        ),
        lambda env, obs: field_actions(env),
        seed=0,
        limit=400,
    )


def test_fire_hurts_inside_and_near_and_kills():
    scene = {
        "name": "fire-room",
        "bounds": [0, 0, 30, 10],
        "obstacles": [],
        "start": [2, 5],
        "goal": [28, 5],
        "exits": [{"name": "far", "polygon": box(29, 0, 30, 10)}],
        "fires": [{"name": "blaze", "center": [15, 5], "radius": 2}],
        "spawn": [{"polygon": box(9, 4.5, 10, 5.5)}],
    }
    env = evacuation_v0.parallel_env(scene=scene, n_followers=0, max_cycles=400, infos="full")
    env.reset(seed=0)
    health = []
    rays = env.unwrapped.observation_fields["fire_rays"]
    obs = None
    while env.agents:
        obs, _, terms, _, infos = env.step({"leader_0": np.array([0.3, 0.0], dtype=np.float32)})
        health.append(infos["leader_0"]["health"])
        if terms["leader_0"]:
            break
        if len(health) == 1:
            # Ray 0 points east, at the fire's western vertex (13, 5), within its 10 m range.
            x = env.unwrapped.positions[0, 0]
            assert abs(obs["leader_0"][rays][0] * 10.0 - (13.0 - x)) < 1e-4
    info = infos["leader_0"]
    assert info["dead"] and not info["evacuated"] and info["health"] == 0.0
    assert info["reward_death"] == -10.0
    drops = -np.diff([1.0, *health])
    assert (drops >= 0).all() and drops.max() == pytest.approx(0.05)  # 0.5/s inside, dt = 0.1 s
    assert drops[0] == 0  # over 3 m away at first
    first_inside = int(np.argmax(drops > 0.05 - 1e-9))
    near = drops[:first_inside]
    assert ((near > 0) & (near < 0.05)).sum() >= 5  # then hurt less, and less the farther
    assert info["fire_exposure"] > 2.0


def test_spreading_fire_grows_and_blocks_an_exit():
    scene = {
        "name": "two-doors",
        "bounds": [0, 0, 40, 10],
        "obstacles": [],
        "start": [20, 5],
        "goal": [1, 5],
        "exits": [
            {"name": "west", "polygon": box(0, 0, 1, 10)},
            {"name": "east", "polygon": box(39, 0, 40, 10)},
        ],
        "fires": [{"name": "blaze", "center": [32, 5], "radius": 2, "spread_rate": 1.0}],
        "spawn": [{"polygon": box(22, 4, 24, 6)}],
    }
    env = evacuation_v0.parallel_env(scene=scene, n_followers=0, max_cycles=200)
    env.reset(seed=4)
    u = env.unwrapped
    assert sorted(u.safe_exits) == ["east", "west"]
    _, dist0 = u.distance_field_direction(np.array([[25.0, 5.0]]))
    for _ in range(60):
        env.step({"leader_0": np.zeros(2, dtype=np.float32)})
    assert u.safe_exits == ["west"]
    dirs, dist = u.distance_field_direction(np.array([[25.0, 5.0]]))
    assert dirs[0, 0] < -0.9 and dist[0] > dist0[0] + 5
    area = Polygon(u.fire_rings[0]).area
    assert area > np.pi * 6**2  # grew by about 1 m/s for 6 s
    # Seeded: the same seed grows the same fire.
    env.reset(seed=4)
    for _ in range(60):
        env.step({"leader_0": np.zeros(2, dtype=np.float32)})
    assert Polygon(u.fire_rings[0]).area == area


def test_station_people_walking_down_the_field_evacuate_through_n():
    env = evacuation_v0.parallel_env(n_groups=6, n_followers=9)
    env.reset(seed=0)
    n = len(env.agents)
    evacuated = dead = 0
    while env.agents:
        _, _, _, _, infos = env.step(field_actions(env))
        for a in infos:
            evacuated += infos[a]["evacuated"]
            dead += infos[a]["dead"]
    assert evacuated >= 0.95 * n and dead == 0
    # They left through N (160, 90), not the burning M.
    pos = env.unwrapped.positions
    assert (np.abs(pos - [160, 90]).max(axis=1) <= 4.0 + 1e-9).mean() >= 0.95


def test_a_reset_puts_back_the_exit_field_a_spreading_fire_changed():
    # The field a spreading fire recomputed mid-episode (ExitField.compute) is the reset's again
    # after the next reset (ExitField.restore), exits and distances alike.
    scene = {
        "name": "two-doors",
        "bounds": [0, 0, 40, 10],
        "obstacles": [],
        "start": [20, 5],
        "goal": [1, 5],
        "exits": [
            {"name": "west", "polygon": box(0, 0, 1, 10)},
            {"name": "east", "polygon": box(39, 0, 40, 10)},
        ],
        "fires": [{"name": "blaze", "center": [32, 5], "radius": 2, "spread_rate": 1.0}],
        "spawn": [{"polygon": box(22, 4, 24, 6)}],
    }
    env = evacuation_v0.parallel_env(scene=scene, n_followers=0, max_cycles=200)
    u = env.unwrapped
    probe = np.array([[25.0, 5.0], [5.0, 5.0], [36.0, 2.0]])
    env.reset(seed=4)
    dirs0, dist0 = u.distance_field_direction(probe)
    for _ in range(60):
        env.step({"leader_0": np.zeros(2, dtype=np.float32)})
    _, dist_mid = u.distance_field_direction(probe)
    assert u.safe_exits == ["west"] and not np.allclose(dist_mid, dist0)  # the fire moved the field
    env.reset(seed=5)
    assert sorted(u.safe_exits) == ["east", "west"]
    dirs, dist = u.distance_field_direction(probe)
    np.testing.assert_array_equal(dist, dist0)
    np.testing.assert_array_equal(dirs, dirs0)
