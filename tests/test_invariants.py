"""Invariants of the env dynamics under adversarial random walking (issue 12).

Evacuation: no agent moves faster than its maximum speed (1 % slack) and no body overlaps a wall
by more than 1 mm, in scenes of spikes (acute corners, down to a few millimetres thin), wedges
closing to less than a body, slots and acute notches. Mountain march: no pair of marching agents
ends a step closer than 99 % of the minimum separation, and no step enters or crosses a cliff,
on cliffy terrain where long steps pile the agents up against cliff edges and into the corners
where cliff cells meet. Each env gets over 10^5 random agent-steps: 2 scenes x 100 agents x
500-odd steps in the evacuation, 100 agents x (600 + 400) steps on the mountains.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from _march_checks import steps_touching
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from antmarch.envs import evacuation_v0, mountain_march_v0


def box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def ccw(points) -> list[list[float]]:
    points = [[float(x), float(y)] for x, y in points]
    return points if Polygon(points).exterior.is_ccw else points[::-1]


def spike(tip, angle_deg, length, width) -> list[list[float]]:
    """A thin isosceles triangle pointing along ``angle_deg``: its tip at ``tip``, its base
    ``length`` behind it and ``width`` wide."""
    a = np.deg2rad(angle_deg)
    back = -np.array([np.cos(a), np.sin(a)])
    side = np.array([-back[1], back[0]]) * width / 2
    tip = np.asarray(tip, dtype=float)
    base = tip + back * length
    return ccw([tip, base + side, base - side])


def spike_scene() -> list[list[list[float]]]:
    """Sixteen spikes, 2 mm to 0.6 m wide at the base, pointing every which way."""
    rng = np.random.default_rng(12)
    out = []
    for cx in (6.0, 14.0, 22.0, 30.0):
        for cy in (6.0, 14.0, 22.0, 30.0):
            out.append(spike((cx, cy), rng.uniform(0, 360), rng.uniform(2.0, 3.5), rng.uniform(0.002, 0.6)))
    # The spike of the report (see test_one_agent_at_a_spike_tip_...), in a corner.
    out.append(spike((35.0, 35.0), 231.5, 5.0, 0.1))
    return out


def gap_scene() -> list[list[list[float]]]:
    """Wedges closing from 1.5 m to 0.1 m, slots narrower than a body, and acute notches."""
    out = []
    for k, cx in enumerate((7.0, 20.0, 33.0)):
        # A wedge along x: the gap closes from 1.6 m at the west end to 0.1 m at the east end.
        cy = 6.0
        out.append(ccw([[cx - 4, cy + 0.8], [cx + 4, cy + 0.05], [cx + 4, cy + 3], [cx - 4, cy + 3]]))
        out.append(ccw([[cx - 4, cy - 3], [cx + 4, cy - 3], [cx + 4, cy - 0.05], [cx - 4, cy - 0.8]]))
        # A slot 0.3 m wide (a body is 0.5 m) between two boxes.
        cy = 18.0
        out.append(box(cx - 4, cy + 0.15, cx + 4, cy + 3))
        out.append(box(cx - 4, cy - 3, cx + 4, cy - 0.15))
        # A block with a V notch open to the north, 0.2 to 1.2 m wide at its mouth, 6 m deep.
        cy = 31.0
        a = (0.1, 0.35, 0.6)[k]
        out.append(
            ccw(
                [
                    [cx - 4, cy - 4],
                    [cx + 4, cy - 4],
                    [cx + 4, cy + 4],
                    [cx + a, cy + 4],
                    [cx, cy - 2],
                    [cx - a, cy + 4],
                    [cx - 4, cy + 4],
                ]
            )  # fmt: skip
        )
    return out


def evacuation_env(obstacles, n_groups, n_followers, cycles, spawn=None, **kwargs):
    scene = {
        "name": "adversarial",
        "bounds": [0, 0, 40, 40],
        "obstacles": [{"polygon": p} for p in obstacles],
        "start": [0.5, 0.5],
        "goal": [39.8, 39.8],
        "exits": [{"name": "corner", "polygon": box(39.7, 39.7, 40, 40)}],
        "spawn": [{"polygon": spawn or box(0, 0, 40, 40)}],
    }
    return evacuation_v0.parallel_env(
        scene=scene, n_groups=n_groups, n_followers=n_followers, max_cycles=cycles, **kwargs
    )


def walk_evacuation(env, obstacles, steps, seed, actions):
    """Step ``env`` with ``actions(rng, n_live)``; check speed and wall overlap after every step.

    Returns (agent-steps, fastest speed seen in m/s, deepest overlap in m, agent-steps in contact,
    fastest velocity in m/s). The fastest speed is the step's displacement over dt.
    """
    env.reset(seed=seed)
    u = env.unwrapped
    dyn = u.config.dynamics
    r = dyn.radius
    union = shapely.union_all([Polygon(p) for p in obstacles])
    shapely.prepare(union)
    rng = np.random.default_rng(seed)
    agent_steps = 0
    fastest = fastest_v = 0.0
    deepest = -np.inf
    contact = 0
    for _ in range(steps):
        if not env.agents:
            break
        idx = u.live_indices.copy()
        before = u.positions[idx].copy()
        env.step_arrays(actions(rng, idx))
        after = u.positions[idx]
        agent_steps += len(idx)
        speed = np.hypot(*(after - before).T) / dyn.dt
        fastest = max(fastest, float(speed.max()))
        fastest_v = max(fastest_v, float(np.hypot(*u.velocities[idx].T).max()))
        gap = shapely.distance(union, shapely.points(after))
        # Distance 0 is inside an obstacle: the overlap is then at least a radius.
        deepest = max(deepest, float((r - gap).max()))
        contact += int((gap < r + 0.02).sum())
    return agent_steps, fastest, deepest, contact, fastest_v


def headings(n, hold, seed):
    """Actions that keep a random heading at or past full speed for ``hold`` steps, so that bodies
    run into walls and corners, and are pressed into them."""
    state = {"t": 0, "a": None, "rng": np.random.default_rng(seed)}

    def act(rng, idx):
        if state["t"] % hold == 0:
            ang = state["rng"].uniform(0, 2 * np.pi, n)
            mag = state["rng"].uniform(0.8, 1.4, n)
            state["a"] = np.clip(np.column_stack([np.cos(ang), np.sin(ang)]) * mag[:, None], -1, 1)
        state["t"] += 1
        jitter = rng.uniform(-0.2, 0.2, (len(idx), 2))
        return np.clip(state["a"][idx] + jitter, -1, 1)

    return act


@pytest.mark.parametrize("bound", ["no contact bound", "contact bound"])
@pytest.mark.parametrize("scene", ["spikes", "gaps"])
def test_evacuation_agents_keep_to_max_speed_and_out_of_walls_in_5e4_agent_steps(scene, bound):
    """Walking never outruns max_speed, and no body enters a wall. The contact bound
    (``max_overlap``) sets squeezed pairs apart: a displacement, not a walk, so with it on the
    velocities stay capped while a body may be set further than a step (documented in dynamics)."""
    obstacles = spike_scene() if scene == "spikes" else gap_scene()
    steps = 530  # a few agents reach the exit and leave
    max_overlap = None if bound == "no contact bound" else 0.05
    env = evacuation_env(
        obstacles, n_groups=10, n_followers=9, cycles=steps, dynamics={"max_overlap": max_overlap}
    )
    dyn = env.unwrapped.config.dynamics
    n = len(env.possible_agents)
    assert n == 100
    agent_steps, fastest, deepest, contact, fastest_v = walk_evacuation(
        env, obstacles, steps, 0, headings(n, 25, 1)
    )
    assert agent_steps >= 50_000, agent_steps
    assert fastest_v <= 1.01 * dyn.max_speed, f"{fastest_v:.4f} m/s against max_speed {dyn.max_speed} m/s"
    if max_overlap is None:
        assert fastest <= 1.01 * dyn.max_speed, f"{fastest:.4f} m/s against max_speed {dyn.max_speed} m/s"
    assert deepest <= 1e-3, f"a body overlapped a wall by {deepest:.4f} m"
    # Not vacuous: bodies were pressed against the walls, spikes and notches thousands of times.
    assert contact >= 2000, contact


def test_one_agent_at_a_spike_tip_walks_no_faster_than_max_speed():
    # The reproduction: one thin spike pointing south-west, one agent south-east of its tip,
    # action (-0.2, 0.9). It used to jump 0.587 m across the tip in one 0.1 s step (5.9 m/s).
    obstacles = [spike((10.0, 10.0), 231.5, 5.0, 0.1)]
    scene_env = evacuation_v0.parallel_env(
        scene={
            "name": "spike",
            "bounds": [0, 0, 20, 20],
            "obstacles": [{"polygon": p} for p in obstacles],
            "start": [1, 1],
            "goal": [19, 19],
            "exits": [{"name": "x", "polygon": box(19.5, 19.5, 20, 20)}],
            "spawn": [{"polygon": box(10.3, 9.35, 10.301, 9.351)}],
        },
        n_followers=0,
        max_cycles=40,
    )
    agent_steps, fastest, deepest, contact, _ = walk_evacuation(
        scene_env, obstacles, 40, 0, lambda rng, idx: np.array([[-0.2, 0.9]])
    )
    assert agent_steps == 40
    assert fastest <= 1.01 * 2.0, fastest
    assert deepest <= 1e-3, deepest
    # It did meet the spike, and got past it (it slides round the tip, it does not stop).
    assert contact >= 3
    assert scene_env.unwrapped.positions[0, 1] > 11.0


@pytest.mark.parametrize(
    "terrain,cliff_deg,steps",
    [("generated:3:211:100", 20.0, 600), ("generated:2:101", 30.0, 400)],
)
def test_mountain_pairs_keep_99_percent_of_min_separation_and_nobody_crosses_a_cliff(
    terrain, cliff_deg, steps
):
    # 60 s steps walk up to ~115 m, a whole cell: agents pile up against cliff edges and in the
    # corners where cliff cells meet, where the separation pushes are cut short.
    env = mountain_march_v0.parallel_env(
        terrain=terrain,
        n_groups=10,
        n_followers=9,
        max_cycles=steps,
        dynamics={"dt": 60.0, "cliff_limit_deg": cliff_deg},
        spawn={"lane_width": 200.0},
    )
    env.reset(seed=0)
    u = env.unwrapped
    t = u.terrain
    min_sep = u.config.dynamics.min_separation
    cliff = t.cliff_mask(cliff_deg)
    assert cliff.mean() > 0.05
    rng = np.random.default_rng(0)
    n = len(env.possible_agents)
    heading = rng.uniform(0, 2 * np.pi, n)
    agent_steps = 0
    closest = np.inf
    crowded = 0
    crossed = 0
    for _ in range(steps):
        if not env.agents:
            break
        turn = rng.random(n) < 0.05
        heading[turn] = rng.uniform(0, 2 * np.pi, int(turn.sum()))
        idx = u.live_indices.copy()
        old = u.positions[idx].copy()
        env.step_arrays(np.column_stack([np.cos(heading[idx]), np.sin(heading[idx])]))
        new = np.ascontiguousarray(u.positions[idx])
        agent_steps += len(idx)
        crossed += steps_touching(cliff, t.cell_size, t.origin[0], t.origin[1], old, new)
        pos = u.positions[u.live_indices]
        if len(pos) > 1:
            d = cKDTree(pos).query(pos, k=2)[0][:, 1]
            closest = min(closest, float(d.min()))
            crowded += int((d < 1.05 * min_sep).sum())
    assert agent_steps >= 0.99 * n * steps, agent_steps
    assert closest >= 0.99 * min_sep, f"closest pair {closest:.6f} m, min_separation {min_sep} m"
    assert crossed == 0, "a step entered or crossed a cliff cell"
    # Not vacuous: thousands of agent-steps ended touching a neighbour.
    assert crowded >= 1000, crowded


# -- periodic corridors with obstacles at and near the seam (issue 25) -----------------------------
# The strip x0 <= x < x1 closes on itself in x: distances are taken to the nearest image, and an
# obstacle near one seam must be felt across it by a body at the other.


def seam_scene(x0, x1, height=8.0):
    """Obstacles 1 cm to 0.6 m from each seam of the strip [x0, x1]: boxes, a thin wall, a spike
    pointing at the seam, and two blocks that leave a gap narrower than a body across it."""
    e = x1
    return [
        box(x0 + 0.01, 1.0, x0 + 1.5, 2.0),  # at the west seam
        box(e - 1.2, 0.6, e - 0.02, 1.4),  # at the east seam, facing the one above
        box(e - 0.3, 2.6, e - 0.28, 4.0),  # a 2 cm wall 0.28 m from the east seam
        spike((x0 + 0.05, 5.0), 180.0, 2.0, 0.4),  # a spike whose tip is 5 cm from the west seam
        box(e - 0.8, 6.0, e - 0.05, 6.6),  # with the next: a 0.4 m gap across the seam, 0.1 m wide
        box(x0 + 0.05, 6.7, x0 + 0.8, 7.3),
        box(0.5 * (x0 + x1) - 1.0, 3.0, 0.5 * (x0 + x1) + 1.0, 5.0),  # one in the middle
    ]


def seam_env(obstacles, bounds, n_groups, n_followers, cycles):
    scene = {
        "name": "periodic corridor",
        "bounds": bounds,
        "obstacles": [{"polygon": p} for p in obstacles],
        "start": [bounds[0] + 3.0, 0.5],
        "goal": [bounds[0] + 3.0, bounds[3] - 0.15],
        # a slot high up in the middle: the walkers, in the strip, seldom meet it
        "exits": [
            {"name": "slot", "polygon": box(bounds[0] + 3.0, bounds[3] - 0.2, bounds[0] + 3.5, bounds[3])}
        ],
    }
    return evacuation_v0.parallel_env(
        scene=scene, n_groups=n_groups, n_followers=n_followers, max_cycles=cycles
    )


def with_images(obstacles, period):
    """The obstacles, and the copies shifted by the period either way of those in the strip (the
    corridor's own; one outside it, beyond a body's reach of a seam, is in no image)."""
    length = period[1] - period[0]
    polys = [Polygon(p) for p in obstacles]
    own = [p for p in polys if period[0] <= p.bounds[0] and p.bounds[2] <= period[1]]
    polys += [shapely.affinity.translate(p, xoff=s) for p in own for s in (length, -length)]
    union = shapely.union_all(polys)
    shapely.prepare(union)
    return union


def min_image_pairs(pos, period):
    """The least centre distance (m) over pairs by the nearest image, and the least over the
    pairs whose nearest image is across the seam."""
    length = period[1] - period[0]
    raw = pos[:, None, 0] - pos[None, :, 0]
    dx = raw - length * np.round(raw / length)
    d = np.hypot(dx, pos[:, None, 1] - pos[None, :, 1])
    np.fill_diagonal(d, np.inf)
    if len(pos) < 2:
        return np.inf, np.inf
    across = np.abs(raw) > 0.5 * length
    return float(d.min()), float(d[across].min()) if across.any() else np.inf


def walk_seams(env, obstacles, period, steps, seed, actions):
    """Step ``env`` (reset with ``period``, people at random over the strip); after reset and every
    step check the walls and the pairs by the min-image metric. Returns (agent-steps, deepest
    overlap of a wall in m, closest pair in m, closest pair across the seam in m, crossings of
    a seam, agent-steps touching an obstacle across the seam)."""
    x0, x1 = period
    b = env.unwrapped.scene.bounds
    env.reset(seed=seed, options={"periodic": list(period), "spawn_regions": [box(x0, b[1], x1, b[3])]})
    u = env.unwrapped
    r = u.config.dynamics.radius
    walls = with_images(obstacles, period)
    length = x1 - x0
    across = shapely.union_all(
        [shapely.affinity.translate(Polygon(p), xoff=s) for p in obstacles for s in (length, -length)]
    )
    rng = np.random.default_rng(seed)
    agent_steps = crossings = touching_across = 0
    pos = u.positions[u.live_indices]
    deepest = float((r - shapely.distance(walls, shapely.points(pos))).max())
    closest, closest_across = min_image_pairs(pos, period)
    for _ in range(steps):
        if not env.agents:
            break
        idx = u.live_indices.copy()
        before = u.positions[idx, 0].copy()
        env.step_arrays(actions(rng, idx))
        after = u.positions[idx]
        agent_steps += len(idx)
        crossings += int((np.abs(after[:, 0] - before) > 0.5 * length).sum())
        assert ((after[:, 0] >= x0) & (after[:, 0] < x1)).all()
        gap = shapely.distance(walls, shapely.points(after))
        deepest = max(deepest, float((r - gap).max()))
        touching_across += int((shapely.distance(across, shapely.points(after)) < r + 0.02).sum())
        near, near_across = min_image_pairs(u.positions[u.live_indices], period)
        closest, closest_across = min(closest, near), min(closest_across, near_across)
    return agent_steps, deepest, closest, closest_across, crossings, touching_across


def along_x(n, hold, seed):
    """Actions mostly east or west at or past full speed, turned every ``hold`` steps, so that
    bodies cross the seams and run into the obstacles at them."""
    state = {"t": 0, "a": None, "rng": np.random.default_rng(seed)}

    def act(rng, idx):
        if state["t"] % hold == 0:
            g = state["rng"]
            ang = np.where(g.random(n) < 0.5, 0.0, np.pi) + g.normal(0.0, 0.5, n)
            mag = g.uniform(0.8, 1.4, n)
            state["a"] = np.clip(np.column_stack([np.cos(ang), np.sin(ang)]) * mag[:, None], -1, 1)
        state["t"] += 1
        return np.clip(state["a"][idx] + rng.uniform(-0.2, 0.2, (len(idx), 2)), -1, 1)

    return act


@pytest.mark.parametrize(
    ("bounds", "period"),
    [([0.0, 0.0, 24.0, 8.0], (0.0, 24.0)), ([0.0, 0.0, 26.0, 8.0], (1.0, 25.0))],
    ids=["seams-at-the-bounds", "seams-inside-the-bounds"],
)
def test_periodic_seams_keep_bodies_out_of_obstacles_and_apart_in_1e5_agent_steps(bounds, period):
    obstacles = seam_scene(*period)
    steps = 1010
    env = seam_env(obstacles, bounds, n_groups=10, n_followers=9, cycles=steps)
    dyn = env.unwrapped.config.dynamics
    agent_steps, deepest, closest, closest_across, crossings, touching = walk_seams(
        env, obstacles, period, steps, 0, along_x(100, 30, 1)
    )
    assert agent_steps >= 100_000, agent_steps
    assert deepest <= 1e-3, f"a body overlapped an obstacle (min-image) by {deepest:.4f} m"
    # The overlap bound holds where its passes converge (see dynamics): within 1 mm, as the walls,
    # where a pair is squeezed against a wall; across the seam as anywhere else.
    bound = 2 * dyn.radius - dyn.max_overlap - 1e-3
    assert closest >= bound, f"closest pair (min-image) {closest:.5f} m"
    assert bound <= closest_across < 2 * dyn.radius, f"closest pair across the seam {closest_across:.5f} m"
    # Not vacuous: people crossed the seams and pressed against obstacles across them.
    assert crossings >= 200, crossings
    assert touching >= 1000, touching


def test_a_body_walking_past_x1_stops_at_an_obstacle_just_past_x0():
    # The report: an obstacle 5 cm inside the west seam; one body walks east into the east
    # seam at its height. It used to come back at x0 inside the obstacle and walk on in it.
    period = (0.0, 20.0)
    obstacles = [box(0.05, 1.5, 2.0, 3.5)]
    env = seam_env(obstacles, [0.0, 0.0, 20.0, 5.0], n_groups=1, n_followers=0, cycles=60)
    env.reset(seed=0, options={"periodic": list(period), "positions": [[18.0, 2.5]]})
    u = env.unwrapped
    r = u.config.dynamics.radius
    walls = with_images(obstacles, period)
    for _ in range(40):
        env.step_arrays(np.array([[1.0, 0.0]]))
        gap = float(shapely.distance(walls, shapely.points(u.positions[:1]))[0])
        assert gap >= r - 1e-9, (u.positions[0], gap)
    # it stopped against the obstacle across the seam, just left of x1
    assert u.positions[0, 0] == pytest.approx(period[1] - (r - 0.05), abs=1e-6)
    assert gap <= r + 1e-6
