"""The RiMEA suite (RiMEA guideline 3.0, the tests the 2D scene format allows) and a bottleneck
flow test, on evacuation_v0 with the crowd walking down the exit distance field.

Not here, because a scene is one level without stairs: RiMEA 2 and 3 (walking up and down a
staircase) and RiMEA 8 (a three-storey building). The scenes are built in
antmarch.agents.benchmark.crowd, shared with examples/rimea.py and ``antmarch bench --crowd``.

Each test runs for both operational models (``dynamics={"model": ...}``), but RiMEA 9 for the
social force model alone: under the speed model closing two of the four doors takes 3.0 times
as long (137 s against 414 s), outside the guideline's "about 2" (see examples/rimea.py). RiMEA
4 checks each model against what it claims: the speed model within 0.10 m/s of Weidmann from
0.5 to 4 P/m², the social force model within 0.35 m/s up to 2 P/m².
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from antmarch.agents.benchmark import crowd
from antmarch.envs import evacuation_v0
from antmarch.envs.crowd.measure import walk_to_exits
from antmarch.envs.crowd.state import EVACUATED

pytestmark = pytest.mark.crowd
MODELS = ["social_force", "speed"]


@pytest.mark.parametrize("model", MODELS)
def test_rimea_1_forty_metres_of_corridor_in_26_to_34_s(model):
    # RiMEA 1: a person at 1.33 m/s walks 40 m of a 2 m corridor in 26-34 s.
    t = crowd.run_rimea1(40.0, model=model)
    assert 26.0 <= t <= 34.0, t
    # and the time is the walk, not a constant: 20 m take about half
    assert crowd.run_rimea1(20.0, model=model) == pytest.approx(t / 2, rel=0.05)


@pytest.mark.slow
def test_rimea_4_speed_falls_with_density_near_weidmann():
    # RiMEA 4: the speed at held densities follows the empirical fundamental diagram. The
    # guideline leaves the tolerance to the user; for the social force model the mean speed must
    # fall as the density rises and stay within 0.35 m/s of Weidmann's curve from 0.5 to 2 P/m².
    rows = crowd.run_fundamental_diagram(densities=(0.5, 1.0, 2.0))
    dens = np.array([r["density"] for r in rows])
    speed = np.array([r["speed"] for r in rows])
    assert np.allclose(dens, [0.5, 1.0, 2.0], atol=0.05), dens  # the areas held the density
    assert np.all(np.diff(speed) < 0), speed
    assert np.all(np.abs(speed - crowd.weidmann_speed(dens)) <= 0.35), (speed, crowd.weidmann_speed(dens))


@pytest.mark.slow
def test_rimea_4_the_speed_model_within_a_tenth_of_weidmann_up_to_4_per_square_metre():
    # RiMEA 4 for the speed model: the velocity along the walking direction (signed) at held
    # densities from 0.5 to 4 P/m² within 0.10 m/s of Weidmann's curve, and never rising with
    # the density.
    sets = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
    rows = crowd.run_fundamental_diagram(densities=sets, model="speed")
    dens = np.array([r["density"] for r in rows])
    v = np.array([r["velocity"] for r in rows])
    assert np.allclose(dens, sets, atol=0.05), dens
    assert np.all(np.diff(v) <= 1e-9), v
    assert np.all(np.abs(v - crowd.weidmann_speed(dens)) <= 0.10), (v, crowd.weidmann_speed(dens))


@pytest.mark.parametrize("model", MODELS)
def test_rimea_6_twenty_people_round_a_corner_and_none_through_its_wall(model):
    # RiMEA 6: 20 people walk round a left corner of a 2 m corridor (12 m, then 12 m north)
    # and must pass it without walking through the walls.
    corner = [[0, 2], [12, 2], [12, 14], [0, 14]]
    scene = {
        "bounds": [0, 0, 14, 14],
        "obstacles": [{"polygon": corner}],
        "start": [1, 1],
        "goal": [13, 13.75],
        "exits": [{"name": "top", "polygon": [[12, 13.5], [14, 13.5], [14, 14], [12, 14]]}],
    }
    env = evacuation_v0.parallel_env(
        scene=scene, n_groups=20, n_followers=0, max_cycles=600, dynamics={"model": model}
    )
    env.reset(seed=3, options={"spawn_regions": [[[0, 0], [6, 0], [6, 2], [0, 2]]]})
    u = env.unwrapped
    wall = Polygon(corner)
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    closest = np.inf
    while u.agents:
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        live = u.live_indices
        if len(live):
            closest = min(closest, float(shapely.distance(shapely.points(u.positions[live]), wall).min()))
    assert (u.status == EVACUATED).sum() == 20
    assert closest >= u.config.dynamics.radius - 1e-9, closest
    assert closest < 0.5  # they did cut the corner close, so the wall was tested


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("length", [4.0, 0.5])
def test_bottleneck_specific_flow_in_seyfrieds_range(length, model):
    # A 1 m wide bottleneck: Seyfried et al. (2009) measured 1.6-1.9 P/(m s); design guides use
    # 1.3-1.6. The flow through a line in the bottleneck while the crowd stands before it must
    # lie in 1.3-1.9, for a 4 m long corridor and for a 0.5 m deep door.
    r = crowd.run_bottleneck(width=1.0, length=length, n=150, seed=0, model=model)
    assert r["crossed"] == 150
    assert 1.3 <= r["specific_flow"] <= 1.9, r


@pytest.mark.slow
def test_rimea_9_closing_two_of_four_exits_about_doubles_the_time():
    # RiMEA 9: 1000 people leave a 30 m x 20 m room by four 1 m doors; with two of them closed
    # the evacuation takes about twice as long (taken as 1.7-2.3 times).
    people = crowd.rimea9_people(1000, seed=0)
    a = crowd.run_rimea9(people)
    b = crowd.run_rimea9(people, closed=("L1", "L2"))
    assert a["evacuated"] == b["evacuated"] == 1000
    assert 1.7 <= b["time"] / a["time"] <= 2.3, (a["time"], b["time"])
    assert b["doors"]["L1"] == b["doors"]["L2"] == 0
    assert b["doors"]["R1"] + b["doors"]["R2"] == 1000
    # with all four open, each takes a fair share (the people are spread evenly)
    assert min(a["doors"].values()) >= 200, a["doors"]


def _box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def rimea12_scene() -> dict:
    """RiMEA 12: room 1 (10 m x 10 m) opens by a 1 m door into room 2 (10 m x 10 m), which opens
    by a door as wide into the exit; an area of 2 m x 3 m before each door."""
    obstacles = []
    for x0 in (10.0, 20.5):
        obstacles += [{"polygon": _box(x0, 0, x0 + 0.5, 4.5)}, {"polygon": _box(x0, 5.5, x0 + 0.5, 10)}]
    return {
        "bounds": [0, 0, 22, 10],
        "obstacles": obstacles,
        "start": [5, 5],
        "goal": [21.75, 5],
        "exits": [{"name": "out", "polygon": _box(21.5, 0, 22, 10)}],
        "measure": [
            {"name": "before 1", "polygon": _box(8, 3.5, 10, 6.5)},
            {"name": "before 2", "polygon": _box(18.5, 3.5, 20.5, 6.5)},
        ],
    }


def test_rimea_12_a_queue_forms_at_the_first_bottleneck_only():
    # RiMEA 12: 150 people leave room 1 through a 1 m door into room 2, whose exit is as wide:
    # the first door meters the flow, so the crowd queues before it and not before the second.
    # Taken as: before door 1 the density is above 2 P/m² for most of the run; before door 2 it
    # never reaches 2 P/m². For the speed model: the social force model queues before door 2 too
    # (above 2 P/m² for 23 % of the run, at most 2.67 P/m²; see the module docstring).
    env = evacuation_v0.parallel_env(
        scene=rimea12_scene(), n_groups=150, n_followers=0, max_cycles=6000, dynamics={"model": "speed"}
    )
    env.reset(seed=0, options={"spawn_regions": [_box(0, 0, 10, 10)]})
    walk_to_exits(env)
    u = env.unwrapped
    assert (u.status == EVACUATED).sum() == 150
    first = u.area_series("before 1")["density"]
    second = u.area_series("before 2")["density"]
    assert (first > 2.0).mean() > 0.5, (first > 2.0).mean()
    assert second.max() < 2.0, second.max()
    assert second.max() > 0.0  # the people did pass through it


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_rimea_15_five_hundred_people_round_a_corner(model):
    # RiMEA 15: a large crowd (500 people, 2 P/m² over a 25 m x 10 m start area) walks round a
    # left corner into a 4 m wide corridor 24 m long; everyone must get out, and no body may
    # come nearer a wall than its radius (none walks through the corner).
    block = [[0, 10], [30, 10], [30, 34], [0, 34]]
    scene = {
        "bounds": [0, 0, 34, 34],
        "obstacles": [{"polygon": block}],
        "start": [2, 5],
        "goal": [32, 33.75],
        "exits": [{"name": "top", "polygon": _box(30, 33.5, 34, 34)}],
    }
    env = evacuation_v0.parallel_env(
        scene=scene, n_groups=500, n_followers=0, max_cycles=4000, dynamics={"model": model}
    )
    env.reset(seed=0, options={"spawn_regions": [_box(0, 0, 25, 10)]})
    u = env.unwrapped
    wall = Polygon(block)
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    closest = np.inf
    while u.agents:
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        live = u.live_indices
        if len(live):
            closest = min(closest, float(shapely.distance(shapely.points(u.positions[live]), wall).min()))
    assert (u.status == EVACUATED).sum() == 500
    assert closest >= u.config.dynamics.radius - 1e-9, closest
    assert closest < u.config.dynamics.radius + 0.1  # the crowd pressed on the corner


@pytest.mark.parametrize("model", MODELS)
def test_rimea_7_each_age_group_walks_at_its_own_speed(model):
    # RiMEA 7: a population's walking speeds are spread by age (the guideline's figure after
    # Weidmann), and the simulation must reproduce them. Without the figure's data, 50 people
    # get speeds spread over 0.6-1.6 m/s (seeded), each in its own lane 1 m apart, and each
    # must walk 30 m (between lines at 10 m and 40 m, past its start-up) at its speed within
    # 0.02 m/s, so the simulated distribution is the one assigned.
    n = 50
    scene = {
        "bounds": [0, 0, 45, n + 1],
        "obstacles": [],
        "start": [0.5, 1],
        "goal": [44.75, 1],
        "exits": [{"name": "end", "polygon": _box(44.5, 0, 45, n + 1)}],
        "measure": [
            {"name": "from", "line": [[10, 0], [10, n + 1]]},
            {"name": "to", "line": [[40, 0], [40, n + 1]]},
        ],
    }
    speeds = np.random.default_rng(7).uniform(0.6, 1.6, n)
    env = evacuation_v0.parallel_env(
        scene=scene, n_groups=n, n_followers=0, max_cycles=1000, dynamics={"model": model}
    )
    env.reset(seed=0, options={"positions": [[0.5, 1.0 + i] for i in range(n)]})
    u = env.unwrapped
    act = np.zeros((n, 2), dtype=np.float32)
    act[:, 0] = speeds / u.config.dynamics.max_speed
    while u.agents:
        u.step_arrays(act[u.live_indices])
    a, b = u.crossings("from"), u.crossings("to")
    t_from = np.empty(n)
    t_to = np.empty(n)
    t_from[a["agent"]] = a["time"]
    t_to[b["agent"]] = b["time"]
    assert len(a["agent"]) == len(b["agent"]) == n
    walked = 30.0 / (t_to - t_from)
    assert np.abs(walked - speeds).max() <= 0.02, np.abs(walked - speeds).max()
