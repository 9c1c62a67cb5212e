"""Contact and periodic corridors on evacuation_v0: the overlap bound (``max_overlap``) holds
where the crowd presses hardest, and a periodic corridor holds its density with no seam."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from antmarch.envs import evacuation_v0
from antmarch.envs.evacuation import validation as crowd

PERIOD = list(crowd.FD_PERIOD)


def _door_run(max_overlap):
    """150 people out of a room through a 1 m x 0.5 m door: worst overlap (m), closest approach
    to a wall (m) and the specific flow through the door (P/(m s))."""
    env = crowd.crowd_env(
        crowd.bottleneck_scene(1.0, 0.5), 150, max_cycles=6000, dynamics={"max_overlap": max_overlap}
    )
    env.reset(seed=0, options={"spawn_regions": [crowd.rect(0, 0, 10, 10)]})
    u = env.unwrapped
    walls = shapely.union_all([shapely.Polygon(p) for p in u.scene.polygons])
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    worst, closest = 0.0, np.inf
    while u.agents:
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        live = u.positions[u.live_indices]
        worst = max(worst, crowd.worst_overlap(live, u.config.dynamics.radius))
        if len(live):
            closest = min(closest, float(shapely.distance(shapely.points(live), walls).min()))
    t = u.crossings("bottleneck")["time"]
    a, b = int(0.1 * len(t)), int(0.9 * len(t))
    return worst, closest, (b - a) / (t[b] - t[a])


@pytest.mark.slow
@pytest.mark.crowd
def test_overlap_is_bounded_at_a_door_and_the_flow_kept():
    bounded, wall_b, flow_b = _door_run(0.05)
    free, wall_f, flow_f = _door_run(None)
    assert bounded <= 0.05 + 1e-9, bounded
    assert free > 0.1, free  # without the bound the door presses bodies 13.6 cm into each other
    assert min(wall_b, wall_f) >= 0.25 - 1e-9  # and no body enters a wall either way
    # the bound does not slow the crowd: the flow stays in Seyfried's range and within 5 %
    assert 1.3 <= flow_b <= 1.9 and flow_b == pytest.approx(flow_f, rel=0.05), (flow_b, flow_f)


def test_max_overlap_is_checked():
    for bad, message in (
        (-0.01, "max_overlap: must be >= 0"),
        (0.5, r"max_overlap: must be < 2 \* radius"),
        ("x", "max_overlap: expected a number"),
    ):
        with pytest.raises(ValueError, match=message):
            evacuation_v0.parallel_env(dynamics={"max_overlap": bad})


@pytest.mark.crowd
def test_a_periodic_corridor_holds_its_density_and_people_cross_the_seam():
    pts = crowd.corridor_lattice(1.0)
    env = crowd.crowd_env(crowd.fd_corridor_scene(), len(pts), max_cycles=200)
    env.reset(seed=0, options={"positions": pts, "periodic": PERIOD})
    u = env.unwrapped
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    wrapped = 0
    for _ in range(150):
        before = u.positions[:, 0].copy()
        d, _ = u.distance_field_direction(u.positions)
        u.step_arrays((d * frac).astype(np.float32))
        wrapped += int((u.positions[:, 0] < before - 20.0).sum())
        assert len(u.agents) == len(pts)  # nobody leaves: the exit beyond x1 is never reached
        assert ((u.positions[:, 0] >= PERIOD[0]) & (u.positions[:, 0] < PERIOD[1])).all()
    assert wrapped >= 40  # 15 s at ~1.1 m/s: the people near the end crossed the seam
    s = u.measurements(5.0, 15.0)["areas"]["middle"]
    assert s["density"] == pytest.approx(1.0, abs=0.05), s
    assert s["speed"] == pytest.approx(float(crowd.weidmann_speed(1.0)), abs=0.15), s


def test_the_seam_pushes_as_the_middle_does():
    # Two people 0.55 m apart, the second walking into the first: once in the middle of the
    # corridor, once astride the seam. Their moves must be the same, step after step.
    def run(first, second):
        env = crowd.crowd_env(crowd.fd_corridor_scene(), 2, max_cycles=50)
        env.reset(seed=0, options={"positions": np.array([first, second]), "periodic": PERIOD})
        u = env.unwrapped
        path = []
        for _ in range(20):
            u.step_arrays(np.array([[0.1, 0.0], [0.67, 0.0]], dtype=np.float32))
            path.append(u.positions.copy())
        return np.array(path)

    middle = run([20.3, 2.0], [19.75, 2.0])
    seam = run([40.3, 2.0], [39.75, 2.0])
    length = PERIOD[1] - PERIOD[0]
    shift = np.mod(seam[..., 0] - middle[..., 0] - 20.0 + length / 2, length) - length / 2
    assert np.abs(shift).max() < 1e-9, np.abs(shift).max()
    assert np.allclose(seam[..., 1], middle[..., 1], atol=1e-9)
    assert (seam[:, 0, 0] < 20).any()  # the first one did cross the seam


@pytest.mark.parametrize(
    ("periodic", "positions", "message"),
    [
        ([5.0], None, r"periodic: expected \[x0, x1\]"),
        (["a", 10.0], None, r"periodic\[0\]: expected a number"),
        ([30.0, 10.0], None, "periodic: need xmin <= x0 < x1 <= xmax"),
        ([0.5, 4.0], None, "periodic: the corridor must be longer than"),
        ([0.5, 40.5], [[0.3, 1.0]], "periodic: 'leader_0' starts at x = 0.3"),
    ],
)
def test_bad_periodic_options_are_named(periodic, positions, message):
    env = crowd.crowd_env(crowd.fd_corridor_scene(), 1, max_cycles=10)
    options = {"periodic": periodic}
    if positions is not None:
        options["positions"] = positions
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options=options)


def test_a_seam_across_an_obstacle_is_refused():
    scene = crowd.fd_corridor_scene()
    scene["obstacles"] = [{"polygon": crowd.rect(9.5, 1.0, 10.5, 2.0)}]
    env = crowd.crowd_env(scene, 1, max_cycles=10)
    with pytest.raises(ValueError, match=r"periodic\[0\]: the seam x = 10.0 crosses obstacle"):
        env.reset(seed=0, options={"periodic": [10.0, 40.0], "positions": [[20.0, 3.0]]})


def _inflow_run(rate=1.5, n=60, steps=1000):
    scene = crowd.corridor_scene(30.0)
    scene["measure"].append({"name": "mid", "line": [[15.0, 2.0], [15.0, 0.0]]})  # eastward counts +1
    env = crowd.crowd_env(scene, n, max_cycles=2000)
    region = crowd.rect(0.0, 0.0, 2.0, 2.0)
    env.reset(seed=4, options={"inflow": {"region": region, "rate": rate}})
    u = env.unwrapped
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    entered, worst = [], 0.0
    for _ in range(steps):
        if not u.agents:
            break
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        walking = u.status == 0
        entered.append((u.time, int((u.status != 3).sum())))
        worst = max(worst, crowd.worst_overlap(u.positions[walking], 0.25))
    return u, np.array(entered), worst


def test_an_inflow_source_lets_people_in_at_its_rate():
    u, entered, worst = _inflow_run()
    t, count = entered[:, 0], entered[:, 1]
    # agent k is let in on the first step from (k + 1) / rate s: the count follows the rate
    assert np.all(np.abs(count - np.minimum(np.floor(1.5 * (t - 0.1) + 1e-9), 60)) <= 1), (t[:20], count[:20])
    assert count[-1] == 60 and (u.status == 1).sum() == 60  # all let in, all out by the exit
    assert worst <= 0.05 + 1e-9  # nobody is let in on top of someone
    # the flow through the middle is the source's: 1.5 P/s
    assert u.measurements()["lines"]["mid"]["flow"] == pytest.approx(1.5, rel=0.05)
    assert u.measurements()["lines"]["mid"]["forward"] + u.measurements()["lines"]["mid"]["backward"] == 60


def test_waiting_people_stay_out_of_the_way_and_are_seeded():
    env = crowd.crowd_env(crowd.corridor_scene(30.0), 5, max_cycles=100)
    region = crowd.rect(0.0, 0.0, 2.0, 2.0)
    env.reset(seed=1, options={"inflow": {"region": region, "rate": 0.5}})
    u = env.unwrapped
    assert (u.status == 3).all() and len(u.agents) == 5  # waiting, but agents of the episode
    parked = u.positions[1:].copy()
    u.step_arrays(np.tile([[0.67, 0.0]], (5, 1)).astype(np.float32))
    assert (u.status == 3).all()  # the first is due at 2 s
    for _ in range(20):
        u.step_arrays(np.tile([[0.67, 0.0]], (len(u.agents), 1)).astype(np.float32))
    assert u.status[0] == 0 and (u.status[1:] == 3).all()
    assert np.array_equal(u.positions[1:], parked)  # a waiting body does not move
    first = u.positions[0].copy()
    env.reset(seed=1, options={"inflow": {"region": region, "rate": 0.5}})
    for _ in range(21):
        u.step_arrays(np.tile([[0.67, 0.0]], (len(u.agents), 1)).astype(np.float32))
    assert np.array_equal(u.positions[0], first)  # the same seed lets them in at the same spots


@pytest.mark.parametrize(
    ("inflow", "message"),
    [
        ({"rate": 1.0}, "inflow: expected"),
        ({"region": [[0, 0], [2, 0], [2, 2], [0, 2]], "rate": 0}, "inflow.rate: must be > 0"),
        (
            {"region": [[0, 0], [2, 0], [2, 2], [0, 2]], "rate": 1, "min_separation": 0.3},
            "inflow.min_separation",
        ),
        ({"region": [[0, 0], [2, 0]], "rate": 1}, r"spawn_regions\[0\]"),
    ],
)
def test_bad_inflow_is_named(inflow, message):
    env = crowd.crowd_env(crowd.corridor_scene(30.0), 2, max_cycles=10)
    with pytest.raises(ValueError, match=message):
        env.reset(seed=0, options={"inflow": inflow})
    with pytest.raises(ValueError, match="inflow: the source places every person"):
        env.reset(
            seed=0,
            options={
                "inflow": {"region": [[0, 0], [2, 0], [2, 2], [0, 2]], "rate": 1},
                "positions": [[1, 1], [3, 1]],
            },
        )


# -- the seams measure across themselves: start positions, obstacles near a seam (issue 25) ----------
def test_start_positions_overlapping_across_the_seam_are_refused():
    env = crowd.crowd_env(crowd.fd_corridor_scene(), 2, max_cycles=10)
    x0, x1 = PERIOD
    with pytest.raises(ValueError, match=r"periodic: 'leader_1' at \[40\.49, 2\.0\] overlaps 'leader_0' .* across the seam: centres 0\.02 m apart"):  # fmt: skip
        env.reset(seed=0, options={"positions": [[x0 + 0.01, 2.0], [x1 - 0.01, 2.0]], "periodic": PERIOD})
    # 2 radii apart across the seam is touching, not overlapping
    env.reset(seed=0, options={"positions": [[x0 + 0.25, 2.0], [x1 - 0.25, 2.0]], "periodic": PERIOD})


def test_a_start_position_in_an_obstacle_across_the_seam_is_refused():
    scene = crowd.fd_corridor_scene()
    scene["obstacles"] = [{"name": "pillar", "polygon": crowd.rect(0.6, 1.0, 2.0, 3.0)}]
    scene["start"] = [20.0, 2.0]
    env = crowd.crowd_env(scene, 1, max_cycles=10)
    with pytest.raises(ValueError, match=r"periodic: 'leader_0' starts at \[40\.45, 2\.0\], 0\.15 m across the seam from an obstacle"):  # fmt: skip
        env.reset(seed=0, options={"positions": [[40.45, 2.0]], "periodic": PERIOD})
    env.reset(seed=0, options={"positions": [[40.3, 2.0]], "periodic": PERIOD})  # 0.35 m: clear


def test_an_obstacle_outside_the_corridor_near_a_seam_is_refused():
    scene = crowd.fd_corridor_scene()
    scene["obstacles"] = [{"name": "post", "polygon": crowd.rect(40.6, 1.0, 40.8, 1.2)}]
    env = crowd.crowd_env(scene, 1, max_cycles=10)
    with pytest.raises(ValueError, match=r"periodic\[1\]: obstacle 'post' lies outside the corridor 0\.1 m from the seam x = 40\.5"):  # fmt: skip
        env.reset(seed=0, options={"periodic": PERIOD, "positions": [[20.0, 2.0]]})
    env.reset(
        seed=0, options={"periodic": [0.5, 40.0], "positions": [[20.0, 2.0]]}
    )  # 0.6 m away: felt by no one


def test_random_starts_keep_clear_of_the_seams_obstacles_and_bodies():
    # spawn regions and an inflow source over the whole strip, with a pillar 5 cm inside each
    # seam: no one starts (or is let in) overlapping an obstacle or a body across the seam
    from shapely.affinity import translate

    scene = crowd.fd_corridor_scene()
    x0, x1 = PERIOD
    pillars = [crowd.rect(x0 + 0.05, 0.5, x0 + 1.0, 2.0), crowd.rect(x1 - 1.0, 2.5, x1 - 0.05, 3.5)]
    scene["obstacles"] = [{"polygon": p} for p in pillars]
    scene["start"] = [20.0, 2.0]
    length = x1 - x0
    walls = shapely.union_all(
        [translate(shapely.Polygon(p), xoff=s) for p in pillars for s in (0.0, length, -length)]
    )
    strip = crowd.rect(x0, 0.0, x1, 4.0)
    env = crowd.crowd_env(scene, 120, max_cycles=200)
    u = env.unwrapped
    r = u.config.dynamics.radius

    def check(pos, sep):
        assert (shapely.distance(walls, shapely.points(pos)) >= r - 1e-9).all()
        dx = pos[:, None, 0] - pos[None, :, 0]
        dx -= length * np.round(dx / length)
        d = np.hypot(dx, pos[:, None, 1] - pos[None, :, 1])
        np.fill_diagonal(d, np.inf)
        assert d.min(initial=np.inf) >= sep - 1e-9, d.min()

    for seed in range(3):
        env.reset(seed=seed, options={"spawn_regions": [strip], "periodic": PERIOD})
        check(u.positions, 2 * r + 0.05)
    # a source along the west seam, across it from the east pillar: all 120 due by 0.6 s, as many
    # let in as there is room for, each clear of the pillar's image and of those before it
    source = crowd.rect(x0, 2.0, x0 + 1.2, 4.0)
    for seed in range(3):
        env.reset(seed=seed, options={"inflow": {"region": source, "rate": 200.0}, "periodic": PERIOD})
        for _ in range(15):
            u.step_arrays(np.zeros((len(u.agents), 2), dtype=np.float32))
            live = u.status == 0
            check(u.positions[live], 2 * r - u.config.dynamics.max_overlap)
        assert live.sum() >= 5, live.sum()


def test_the_east_ray_sees_an_obstacle_across_the_seam_as_one_in_the_strip():
    from antmarch.envs.evacuation.observations import observation_layout

    scene = crowd.fd_corridor_scene()
    scene["start"] = [20.0, 1.0]
    x0, x1 = PERIOD
    # the same block twice: 5 cm past the west seam, and in the middle of the strip
    scene["obstacles"] = [{"polygon": crowd.rect(x0 + 0.05, 2.0, x0 + 2.0, 3.0)}, {"polygon": crowd.rect(20.05, 2.0, 22.0, 3.0)}]  # fmt: skip
    env = crowd.crowd_env(scene, 2, max_cycles=10)
    # each 1.05 m west of its block, across the seam and not
    obs, _ = env.reset(seed=0, options={"positions": [[x1 - 1.0, 2.5], [19.0, 2.5]], "periodic": PERIOD})
    layout = observation_layout(
        env.unwrapped.config.sensors.n_neighbours, env.unwrapped.config.sensors.n_rays
    )
    start = 0
    for name, size, _, _ in layout:
        if name == "wall_rays":
            break
        start += size
    seam, middle = obs["leader_0"][start], obs["leader_1"][start]  # ray 0 points east
    assert (
        seam == pytest.approx(middle, abs=1e-6)
        and middle < 1.05 / env.unwrapped.config.sensors.ray_range + 1e-6
    )


def test_a_spawn_or_inflow_region_reaching_outside_the_corridor_is_refused():
    env = crowd.crowd_env(crowd.fd_corridor_scene(), 4, max_cycles=10)
    whole = crowd.rect(0.0, 0.0, 41.0, 4.0)  # the scene's floor, wider than the strip [0.5, 40.5)
    with pytest.raises(ValueError, match=r"spawn_regions: its free floor spans x = 0\.35 \.\. 40\.15, outside the periodic corridor \[0\.5, 40\.5\)"):  # fmt: skip
        env.reset(seed=0, options={"spawn_regions": [whole], "periodic": PERIOD})
    with pytest.raises(ValueError, match=r"inflow\.region: its free floor spans x = 0\.35 \.\. 2, outside the periodic corridor"):  # fmt: skip
        env.reset(seed=0, options={"inflow": {"region": crowd.rect(0.0, 0.0, 2.0, 4.0), "rate": 1.0}, "periodic": PERIOD})  # fmt: skip
    env.reset(seed=0, options={"spawn_regions": [crowd.rect(0.5, 0.0, 40.5, 4.0)], "periodic": PERIOD})
