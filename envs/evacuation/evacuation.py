# ruff: noqa: E501
"""
# Evacuation

| Import             | `from antmarch.envs import evacuation_v0`                     |
|--------------------|---------------------------------------------------------------|
| Actions            | Continuous `Box(-1, 1, (2,), float32)` or `Discrete(9)`       |
| Parallel API       | Yes                                                           |
| Manual control     | No                                                            |
| Agents             | `n_groups * (1 + n_followers)` (default 10)                   |
| Agent names        | `leader_<g>`, `follower_<g>_<i>`                              |
| Observation shape  | `(11 + 5 * n_neighbours + 2 * n_rays,)` (default 47)          |
| Observation values | normalised, within [-1, 1]                                    |
| State shape        | `(8 * num_agents + 1 + n_fires,)`                             |

An underground station is on fire: the people must leave by a safe gangway. The built-in
`station` scene is the seed paper's 200 m x 200 m hall (Yan 2017, Fig. 2-3): four facilities
A (dining), B (business), C (entertainment) and D (retail), the start S = (20, 180), and two
stair gangways, M on the top border and N at (160, 90). A fire near M blocks it, so the people
must reach N.

The people walk in groups. Each group has a **leader**, who knows (or plans) the way, and
**followers** who walk in a column behind it, each at its own random spacing (the paper's
"random distance"). Every person is an agent of this env; the `antmarch.agents` policies drive
leaders by an ant colony route and followers by following the agent ahead, and any agent can
be driven by an RL policy instead.

### Agents

| agent              | role                                                              |
|--------------------|-------------------------------------------------------------------|
| `leader_<g>`       | heads group `g` (0 <= g < n_groups)                               |
| `follower_<g>_<i>` | i-th follower of group `g` (0 <= i < n_followers); follows `follower_<g>_<i-1>`, or the leader for i = 0 |

An agent that reaches an exit polygon is evacuated, and one whose health reaches 0 dies;
either way it is terminated and leaves `env.agents`. When the agent ahead of a follower has
left, the follower follows the next one ahead still walking (or, with none, leads: its
`is_leader` flag turns 1). After `max_cycles` steps every agent left is truncated (one that
finishes on that very step is terminated as well).

### Dynamics

Each person is a disc (radius 0.25 m) pushed by a social force toward its desired velocity
(Helbing & Molnar 1995): relaxation time 0.5 s, free walking speed 1.34 m/s (RiMEA), maximum
speed 2 m/s, an exponential push from neighbours within 1.5 m (found on a uniform grid, not
by all pairs) and a spring push between bodies in contact. Two bodies overlap by at most
`max_overlap` (5 cm; centres at least 0.45 m apart): closer pairs are set apart at the end of
each substep and lose their closing velocity (tests/test_evacuation_contact.py holds the bound
at a 1 m door; `max_overlap=None` leaves it to the forces, which let bodies press much further
into each other at the doors). Walls are hard:
no body ends a step inside an obstacle or outside the bounds; a body slides along walls, and a
step is shorter than a radius (checked), with a swept test on top, so nothing tunnels. Only
the isotropic share of the neighbours' push is a force between two bodies (equal and
opposite); the anisotropic rest bends the person's desired velocity, never backwards.

`dynamics={"model": "speed"}` walks the crowd by the collision-free speed model instead
(Tordeux, Chraibi & Seyfried 2016, as JuPedSim's): first order, each person walks at
min(v0, spacing ahead / `time_gap`) along its desired direction turned away from neighbours
and walls (bodies of 0.2 m and two substeps by default, JuPedSim's body), with the same walls,
overlap bound, actions, observations and rewards. See
`PedestrianParams` for every parameter.

### Fire

Fire zones come from the scene (the station's is a circle of radius 9 m at (110, 189)). They
are static by default, as in the paper; with `fire_spread_rate` (or a scene fire's
`spread_rate`) they grow, at random but seeded. Inside fire health drops by 0.5/s; within 3 m
of it by up to 0.05/s, falling linearly with distance. An exit with fire within 2 m is blocked.

### Action space

Continuous (default): `Box(-1, 1, (2,), float32)`, the desired velocity as a fraction of the
maximum speed (2 m/s), in world axes (x east, y north). Walking at the free speed is a norm of
0.67. With `continuous_actions=False`: `Discrete(9)`, 0 stands still and 1-8 walk at the free
speed toward E, NE, N, NW, W, SW, S, SE.

A NaN, a value outside the space, a wrong shape, a bool where a number belongs, a missing
action, or an action for an agent that is no agent of the env raises a `ValueError` (an
`InputError`) that names the agent; actions for agents that have finished are ignored.

### Observation space

A flat `Box(float32)` per agent, in this order (K = `n_neighbours`, R = `n_rays`):

| index            | field            | meaning                                                                                   | range   |
|------------------|------------------|-------------------------------------------------------------------------------------------|---------|
| 0-1              | `velocity`       | own velocity / max speed                                                                  | [-1, 1] |
| 2-3              | `exit_direction` | unit direction of steepest descent of the geodesic distance to the nearest safe exit (0, 0 if none is reachable) | [-1, 1] |
| 4                | `exit_distance`  | geodesic distance d to the nearest safe exit, as d / (d + L), L the scene's diagonal; 1 if none is reachable | [0, 1] |
| 5                | `is_leader`      | 1 if no agent is ahead (a leader, or a follower whose column ahead has left)              | {0, 1}  |
| 6-7              | `ahead_offset`   | position of the agent ahead minus own, divided by max(its length, 10 m); 0 for a leader   | [-1, 1] |
| 8-9              | `ahead_velocity` | velocity of the agent ahead minus own, / (2 max speed); 0 for a leader                    | [-1, 1] |
| 10 to 10+5K-1    | `neighbours`     | the K nearest agents within 2 m, nearest first, 5 values each: present (1 or 0), offset x and y / 2 m, relative velocity x and y / (2 max speed); all 0 if absent | [-1, 1] |
| next R           | `wall_rays`      | distance along ray q (angle 2 pi q / R from east) to the first wall or bound, / 10 m; 1 if none within 10 m | [0, 1] |
| next R           | `fire_rays`      | the same for fire; 0 inside fire                                                          | [0, 1]  |
| last             | `health`         | 1 at the start, 0 is death                                                                | [0, 1]  |

The geodesic distance comes from a field computed once (again when a spreading fire has grown
by 1 m) by fast marching on a 0.5 m grid over the free space, from the safe exits only.
`env.unwrapped.observation_fields` gives each field's slice.

### Rewards

The reward of each agent is the sum of these terms, each already multiplied by its weight
(`rewards=` overrides the weights). `infos[agent]["reward_<term>"]` reports each with
`infos="full"`, and `env.unwrapped.step_reward_terms` always.

| term          | weight | per step                                                              |
|---------------|--------|-----------------------------------------------------------------------|
| `progress`    | 1.0    | m of geodesic distance to the nearest safe exit gained                |
| `evacuation`  | 10.0   | 1 on the step the agent reaches an exit                               |
| `collision`   | -0.1   | contacts with other bodies and with walls                             |
| `fire_damage` | -10.0  | health lost to fire                                                   |
| `death`       | -10.0  | 1 on the step health reaches 0                                        |
| `time`        | -0.01  | 1                                                                     |
| `spacing`     | -0.05  | followers: abs(distance to the agent ahead - own spacing), in m       |

### Infos

By default (`infos="lean"`) `infos[agent]` is a plain dict of the outcome flags alone, `evacuated`
and `dead` (bools), the keys trainers read most, built in one C-level pass. With `infos="full"` it
also holds `reward_<term>` for each term above (weighted; they sum to the reward) and the floats
`time` (s: now, or when the agent left), `path_length` (m walked), `fire_exposure` (s spent in or
within 3 m of fire) and `health`, in the order of `env.unwrapped.info_keys`. Whichever is set, one
table of every key is on the env after each step: `env.unwrapped.step_info_values` `(n,
len(info_keys))` (flags as 1.0/0.0), row `i` for the agent `possible_agents[step_info_indices[i]]`;
the metrics recorder reads it, so full infos are only for trainers that want every key in the
dicts.

### Conventions for RL libraries

- **The last step.** On the step that reaches `max_cycles` every agent returned is truncated, and
  one that finishes on that very step is terminated as well (both flags). So
  `all(truncations.values())` holds on the last step of a truncated episode and
  `all(terminations.values())` on the last step of one whose last agents all finished: no episode
  ends with neither flag set for every agent (RLlib reads these as `__all__`).
- **After the end.** `step` with no agents left does nothing and returns five empty dicts, as
  PettingZoo's own envs do (SuperSuit's `black_death_v3` makes that call); `step_arrays` raises.
- **Finished agents.** Actions for agents that have already finished are ignored; a name that is
  no agent of the env, or a missing action of a live agent, still raises a `ValueError`.
- **Rendering.** `render()` accepts and ignores a mode argument (`render("rgb_array")`): the mode
  is the `render_mode` the env was made with.
- **Infos kept.** `infos[agent]` is a plain `dict` of flat values (see Infos), new each step:
  one kept (an episode buffer, `dict(info)` or not) holds its step's values for good, and a
  caller may write into it (SB3 adds `terminal_observation`). `env.unwrapped.step_reward_terms`
  is the reward terms of the last step as one `(n, n_terms)` array, rows in the order of the
  agents that step returned; `step_info_values` every info key likewise (read-only, a new array
  each step).
- **Observations kept.** `obs[agent]` is a view of its row of one array per step. A replay buffer
  may keep it, the step's whole dict, or any view or slice of it, without a copy: the env writes
  a step's observations only into an array that nothing refers to any more, neither it nor a
  view of one of its rows (it reuses a few arrays, and CPython's reference counts tell; where a
  probe at import finds they do not, every step's array is new). The same holds for the array
  `step_arrays` returns. Writing into a kept observation changes that step's alone.

### State

`state()` is a flat float32 vector for centralised critics: for each of the
`num_agents` possible agents, position (scaled to [0, 1] over the bounds), velocity / max
speed, health, and flags walking, evacuated, dead; then the time / (max_cycles * dt), and per
fire its growth g as g / (g + L).

### Arguments

``` python
from antmarch.envs import evacuation_v0

env = evacuation_v0.parallel_env(
    scene="station",            # built-in name, scene JSON path, dict or Scene
    n_groups=1,                 # groups of a leader and its followers
    n_followers=9,              # followers per group
    continuous_actions=True,    # False: Discrete(9)
    max_cycles=3000,            # steps (of dt = 0.1 s) before truncation
    render_mode=None,           # "human" or "rgb_array"
    render_size=700,            # px, the longer side of a frame
    infos="lean",               # infos[agent]: "lean" (outcome flags) or "full" (every key)
    fire_spread_rate=None,      # m/s; None keeps the scene's fires' rates (0: static)
    dynamics=None,              # PedestrianParams or dict of overrides
    fire=None,                  # FireParams or dict
    sensors=None,               # SensorParams or dict (n_neighbours, n_rays, ...)
    spawn=None,                 # SpawnParams or dict (follower_spacing=(1.0, 2.0), ...)
    rewards=None,               # RewardWeights or dict
)
observations, infos = env.reset(seed=42)
while env.agents:
    actions = {agent: env.action_space(agent).sample() for agent in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)
env.close()
```

An unknown argument or a bad value raises a `ValueError` that names it. Groups start in the
scene's spawn regions (or around S), in columns laid along lanes that grow to fit when there
are many people; 1000+ agents work.

`env.unwrapped.step_arrays(actions)` is `step` without the dicts: an action array in the
order of `env.agents` in, arrays of observations, rewards and terminations out.

For policies, `env.unwrapped` exposes the `scene`, `distance_field_direction(positions)`,
read-only `positions`, `velocities`, `health`, `follower_spacing`, `ahead` and `status` (0
walking, 1 evacuated, 2 dead, 3 waiting for an inflow source) arrays indexed like `possible_agents`, and
`set_planned_path(agent, path)` to draw a planned route. `env.unwrapped.frame()` renders a
frame whatever the render mode.

### Reset options

`reset(seed=..., options={...})` sets up one episode; every key is optional, an unknown key
or a bad value raises an `InputError` (a `ValueError`) naming it and the value (only the
placeholder key `"options"` that PettingZoo's API test passes is ignored), and what is not
given is the env's default. Values are what they say: positions and numbers are real numbers
(a string, a bool or a complex number is refused, not converted). A reset is all or nothing:
one refused, even while it places the people, leaves the env as it was (the episode under way,
its agents and the generator's state), so `step()` goes on as if it had not been called.

| key               | value                                                                                       |
|-------------------|---------------------------------------------------------------------------------------------|
| `positions`       | the start of every agent: an `(N, 2)` array in the order of `possible_agents`, or a dict `{agent: [x, y]}` naming all of them. Each must be a radius inside the bounds and clear of the obstacles, and no two bodies may overlap (centres >= 2 radii apart) |
| `spawn_regions`   | a list of polygons (`[[x, y], ...]`): the people are placed uniformly at random over their union (less the obstacles, exits and fires, with `spawn.wall_margin`), each at least `min_separation` from the others, drawn from the env's seeded `np_random`; a crowd well beyond what the regions hold when random placement jams is refused before any placement |
| `min_separation`  | m, between the centres of randomly placed people (default 2 * radius + 0.05 m); random placement jams near 0.55 / (pi s² / 4) P/m² (2.7 P/m² at 0.5 m), so denser crowds need `positions` |
| `closed_exits`    | names of exits closed for the episode: reaching one evacuates no one and the distance field leads to the others (the doorway stays open floor); at least one exit must stay open |
| `fires`           | the episode's fire zones instead of the scene's, as in the scene JSON (`{"center", "radius"}` or `{"polygon"}`, plus `spread_rate`); as many as the scene has, since `state()` has a slot per fire |
| `follower_spacing`| m, the followers' spacing for the episode: a number, or a range `(lo, hi)` drawn from; columns longer than the spawn lanes get lanes laid for them (grown within the free space), and columns no lanes of the scene can hold are refused |
| `inflow`          | `{"region": polygon, "rate": P/s, "min_separation": m}`: an inflow source. Everyone starts waiting (status 3: in `env.agents`, but not moving, felt by no one, on no measurement line); agent k of `possible_agents` (from 0) is let in on the first step starting at or after (k + 1) / `rate` s, at a uniform random spot of the region's free floor (seeded) at least `min_separation` (default 2 * radius + 0.05 m) from every body walking, or a step later when there is no room. Excludes `positions` and `spawn_regions` |
| `periodic`        | `[x0, x1]` m: a periodic corridor. A body that walks past x1 comes back at x0 (and the other way), keeping its y and velocity, and feels the people and the obstacles across the seam: distances are to the nearest image, so a body just left of x1 is stopped by an obstacle just past x0, and no wrap lands a body in an obstacle; x is open there (the bounds stop no one at x0 or x1). Every agent must start in x0 <= x < x1, clear of the obstacles and of the others across the seam too; spawn regions and an inflow source must lie within the strip, and keep half their separation clear of each seam. Refused, naming `periodic[i]`: an obstacle across or touching either seam, or outside the strip within `radius` + `max_speed` `dt` of a seam (it would be felt on one side only); obstacles outside the strip further off have no image. The corridor must be longer than 2 (`interaction_range` + 2 `max_speed` `dt`). Rays see the obstacles across the seam; observations do not see neighbours across it, and fires and the exit distance field do not wrap; a measurement line counts a move across a seam where it was walked |

`positions` and `spawn_regions` exclude each other. Without them the groups are laid out on
the serpentine lanes of the scene's spawn regions; if those cannot hold them, the error
(raised on that reset) names the spawn parameter that takes the most room.

### Measurements

The scene's `measure` list holds measurement lines `{"name", "line": [[x1, y1], [x2, y2]]}`
and areas `{"name", "polygon"}`. Each step a kernel finds the moves that cross each line and
records the agent, the direction (+1 crossing from the right of the line to its left, looking
from its first point to its second; -1 the other way) and the time (s), interpolated within
the step; and it counts the people in each area and their speeds. `env.unwrapped`:

- `measurements(t_from=None, t_to=None)` -> `{"lines": {name: {"forward", "backward", "width"
  (m), "flow" (P/s), "specific_flow" (P/(m s))}}, "areas": {name: {"area" (m²), "density"
  (P/m², mean over the steps), "speed" (m/s, mean over the people inside), "steps"}}}`. The
  flow is the net crossings over the window; without one it is (n - 1) / (t_last - t_first)
  over the n net crossings, the rate at which the people passed.
- `crossings(line)` -> arrays `time`, `agent` (index in `possible_agents`), `direction`.
- `area_series(area)` -> per step `time`, `count`, `density` (P/m²), `speed` (m/s).

A scene without `measure` pays nothing for it.

### Version History

* v0: Initial version. Infos lean by default (the outcome flags); `infos="full"` for every key.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from antmarch.envs.common.base_env import WalkingEnv, read_only
from antmarch.envs.common.naming import draw_follower_spacing
from antmarch.envs.crowd.measure import Measurements
from antmarch.envs.crowd.seams import check_seam_start
from antmarch.envs.crowd.state import (
    ACTIVE,
    DEAD,
    ENDS,
    EVACUATED,
    F_DIST,
    F_EXPOSURE,
    F_HEALTH,
    F_PATH,
    F_SPACING,
    F_TIME,
    NF,
    WAITING,
)
from antmarch.envs.crowd.world import kernel_world
from antmarch.envs.evacuation.observations import observation_layout, observe, ray_tables
from antmarch.envs.evacuation.options import parse_options
from antmarch.envs.evacuation.params import REWARD_TERMS, EvacuationConfig, kernel_params
from antmarch.envs.evacuation.spawn import inflow_spot, random_positions
from antmarch.envs.evacuation.step import pack_args, world_step_kept
from antmarch.envs.evacuation.worlds import Worlds
from antmarch.envs.scene import load_scene
from antmarch.envs.values import number_array
from antmarch.planners.errors import InputError
from antmarch.planners.jit import KeptBundle

__all__ = ["EvacuationEnv"]


class EvacuationEnv(WalkingEnv):
    """The station evacuation as a PettingZoo parallel env (see the module docstring)."""

    metadata = {**WalkingEnv.metadata, "name": "evacuation_v0"}
    reward_terms = REWARD_TERMS
    outcomes = (("evacuated", EVACUATED), ("dead", DEAD))
    waiting_status = WAITING
    info_metrics = (
        ("time", F_TIME),
        ("path_length", F_PATH),
        ("fire_exposure", F_EXPOSURE),
        ("health", F_HEALTH),
    )

    def __init__(self, **kwargs: Any) -> None:
        config = EvacuationConfig.from_kwargs(kwargs)
        dyn = config.dynamics
        self._init_agents(config, dyn.desired_speed / dyn.max_speed)
        self.scene = load_scene(config.scene)
        if not self.scene.exits:
            raise InputError(f"scene: {self.scene.name!r} has no exits; an evacuation needs at least one")
        self._worlds = Worlds(self.scene, config, self.layout)
        self._use_world(self.world_variant((), None))
        self._measure = Measurements(self.scene)
        self._episode: dict = {}
        self._diagonal = float(np.hypot(self.scene.width, self.scene.height))
        self._kp = kernel_params(config, self._diagonal)
        # the step kernel's arguments that stay the same objects from step to step, in one
        self._kept = KeptBundle(pack_args)
        n = self.layout.n_agents
        self.state_space = spaces.Box(-1.0, 1.0, (8 * n + 1 + len(self.scene.fires),), np.float32)
        self._vel = np.zeros((n, 2))
        self._fs = np.zeros((n, NF))
        self._bind_views()
        self._ahead = self.layout.column_ahead.copy()
        self._grown_at_field = 0.0

    # -- the episode's world: the scene less its closed exits, with its fires ------------------------
    @property
    def base_scene(self):
        """The scene as loaded, before any reset option closed an exit or changed a fire."""
        return self._worlds.base_scene

    def world_variant(self, closed: tuple[str, ...], fires: list | None) -> dict:
        """Geometry, fire and exit field of a variant of the scene: the exits ``closed`` (names)
        closed, and the fire zones ``fires`` (as in the scene JSON; None keeps the scene's).

        For the reset options: it changes nothing of the episode under way (variants are built
        once and kept, see :class:`~antmarch.envs.evacuation.worlds.Worlds`), and a bad fire
        zone is an InputError naming it (``fires[i]...``).
        """
        return self._worlds.variant(closed, fires)

    def _use_world(self, world: dict) -> None:
        self._world = world
        self.scene = world["scene"]
        self._geo = world["geo"]
        self._fire = world["fire"]
        self._field = world["field"]
        self._field_at_reset = world["field_at_reset"]

    # -- measurements ------------------------------------------------------------------------------
    def measurements(self, t_from: float | None = None, t_to: float | None = None) -> dict:
        """Flows over the scene's measurement lines and densities over its areas (see Measurements)."""
        return self._measure.summary(t_from, t_to)

    def crossings(self, line: str) -> dict[str, np.ndarray]:
        """Each crossing of measurement line ``line``: ``time`` (s), ``agent``, ``direction`` (+1/-1)."""
        return self._measure.crossings(line)

    def area_series(self, area: str) -> dict[str, np.ndarray]:
        """Per step in measurement area ``area``: ``time``, ``count``, ``density`` (P/m²), ``speed``."""
        return self._measure.series(area)

    def _bind_views(self) -> None:
        self._health = self._fs[:, F_HEALTH]
        self._spacing = self._fs[:, F_SPACING]

    def _observation_layout(self):
        return observation_layout(self.config.sensors.n_neighbours, self.config.sensors.n_rays)

    # -- the world's arrays for the kernels ---------------------------------------------------------
    def _pack_world(self) -> None:
        period = self._episode.get("periodic")
        geo = self._worlds.geometry(self._world, period)
        self._kw = kernel_world(geo, self._fire.arrays(), self._field.arrays(), period)
        self._rays = ray_tables(self._kp.n_rays, self._kw)

    # -- the world ---------------------------------------------------------------------------------
    def _prepare_reset(self, rng: np.random.Generator, spacing: np.ndarray, options: Any) -> dict:
        """The episode's set-up from ``options`` and its start, drawn from ``rng``; the env is
        left as it is until :meth:`_reset_world` (a refused reset changes nothing)."""
        ep = parse_options(self, options)
        world = ep.get("world") or self.world_variant((), None)
        n = self.layout.n_agents
        if "follower_spacing" in ep:
            spacing = draw_follower_spacing(rng, self.layout, ep["follower_spacing"])
        if "inflow" in ep:
            if ep.get("periodic") is not None and "inflow_area" not in ep:
                area, _, sep = ep["inflow"]
                ep["inflow_area"] = self._worlds.seam_clear(world, area, sep, "inflow.region", ep["periodic"])
                if ep["inflow_area"].is_empty:
                    raise InputError("inflow.region: no free floor in it clear of the periodic seams")
            # everyone waits at the source until let in (see _let_in); nobody feels a waiting body
            pos = np.tile(np.array(ep["inflow"][0].representative_point().coords[0]), (n, 1))
        elif "positions" in ep:
            pos = ep["positions"]
        elif "regions" in ep:
            area, sep = ep["regions"]
            if ep.get("periodic") is not None:
                area = self._worlds.seam_clear(world, area, sep, "spawn_regions", ep["periodic"])
            pos = random_positions(rng, area, n, sep, "spawn_regions")
        else:
            spawner = self._worlds.spawner(world)
            if "follower_spacing" in ep and not spawner.fits(spacing):
                # longer columns than the spawn argument's lanes were laid for: lanes for the option's
                spawner = self._worlds.spawner(world, ep["follower_spacing"])
            pos = spawner.positions(rng, spacing)
        period = ep.get("periodic")
        if period is not None:
            outside = np.flatnonzero((pos[:, 0] < period[0]) | (pos[:, 0] >= period[1]))
            if len(outside):
                a = outside[0]
                raise InputError(
                    f"periodic: {self.possible_agents[a]!r} starts at x = {pos[a, 0]:.6g}, outside "
                    f"the periodic corridor [{period[0]}, {period[1]})"
                )
            if "inflow" not in ep:  # a waiting body is felt by no one; _let_in places it clear
                check_seam_start(
                    pos, world["scene"].polygons, period, self.config.dynamics.radius, self.possible_agents
                )
        return {"episode": ep, "world": world, "spacing": spacing, "positions": pos}

    def _reset_world(self, start: dict) -> None:
        self._episode = ep = start["episode"]
        self._use_world(start["world"])
        self._pos[:] = start["positions"]
        spacing = start["spacing"]
        if "inflow" in ep:
            self._entered = 0
        self._measure.reset()
        self._vel[:] = 0.0
        self._fs[:] = 0.0
        self._fs[:, F_HEALTH] = 1.0
        self._fs[:, F_SPACING] = spacing
        if "inflow" in ep:
            self._status[:] = WAITING
        self._ahead[:] = self.layout.column_ahead
        self._fire.reset()
        if self._fire.spreading:
            self._field.restore(self._field_at_reset)
        self._grown_at_field = 0.0
        self._pack_world()

    def _observe_reset(self) -> np.ndarray:
        n = len(self._idx)
        obs = np.empty((n, self._obs_dim), dtype=np.float32)
        dirs, self._fs[:, F_DIST] = self._field.query(self._pos)
        observe(
            self._pos,
            self._vel,
            self._fs,
            self._status,
            self._ahead,
            self._idx,
            self._kp,
            self._kw,
            self._rays,
            dirs,
            np.zeros((n, 1), dtype=np.int64),
            np.zeros(n, dtype=np.int64),
            False,
            obs,
        )
        return obs

    def _let_in(self, t_end: float) -> None:
        """The inflow source lets in, in index order, everyone due by ``t_end`` (agent k at
        (k + 1) / rate s), each at a uniform random free spot of its region at least the least
        separation from every body walking; one for whom there is no room waits a step."""
        area, rate, sep = self._episode["inflow"]
        area = self._episode.get("inflow_area", area)
        period = self._episode.get("periodic")
        n = self.layout.n_agents
        while self._entered < n and (self._entered + 1) / rate <= t_end + 1e-9:
            pt = inflow_spot(self.np_random, area, self._pos[self._status == ACTIVE], sep, period)
            if pt is None:
                return
            i = self._entered
            self._pos[i] = pt
            self._status[i] = ACTIVE
            self._fs[i, F_TIME] = t_end
            self._fs[i, F_DIST] = self._field.query(pt[None])[1][0]  # no progress for being let in
            self._entered += 1

    def _advance(self, act: np.ndarray, t: float):
        dt = self._dt
        if "inflow" in self._episode:
            self._let_in(t)
        refresh = False
        if self._fire.spreading and self._fire.advance(dt, self.np_random):
            grown = float(self._fire.offsets.max(initial=0.0))
            if grown - self._grown_at_field >= self.config.fire.field_refresh:
                self._field.compute(self._fire)
                self._grown_at_field = grown
                refresh = True
                self._invalidate_viewers()
            self._pack_world()
        n = len(self.agents)
        obs = self._dicts.new_observations(self._obs_dim)
        terms = np.empty((n, len(REWARD_TERMS)))
        measuring = self._measure.active
        if measuring:
            before = self._pos[self._idx]
        kept = self._kept.of(
            self._pos, self._vel, self._fs, self._status, self._ahead,
            self._kp, self._weights, self._kw, self._rays,
        )  # fmt: skip
        rewards = world_step_kept(kept, self._idx, act, t, refresh, obs, terms)
        if measuring:
            after = self._pos
            period = self._episode.get("periodic")
            if period is not None:  # a move across a seam counts where it was walked, not as a jump back
                after = after.copy()
                length = period[1] - period[0]
                jump = after[self._idx, 0] - before[:, 0]
                after[self._idx, 0] -= length * np.round(jump / length)
            rec = self._status[self._idx] != WAITING  # a waiting body is on no line and in no area
            self._measure.record(before[rec], after, self._vel, self._idx[rec], t, dt, act[rec])
        return obs, rewards, terms, ENDS[self._status[self._idx]]

    def _info_metric_source(self) -> np.ndarray:
        return self._fs

    def _agent_state(self) -> np.ndarray:
        b = self._geo.bounds
        out = np.empty((self.layout.n_agents, 8), dtype=np.float64)
        out[:, 0] = (self._pos[:, 0] - b[0]) / (b[2] - b[0])
        out[:, 1] = (self._pos[:, 1] - b[1]) / (b[3] - b[1])
        out[:, 2:4] = self._vel / self.config.dynamics.max_speed
        out[:, 4] = self._fs[:, F_HEALTH]
        out[:, 5] = self._status == ACTIVE
        out[:, 6] = self._status == EVACUATED
        out[:, 7] = self._status == DEAD
        return out

    def _state_tail(self) -> list[float]:
        tail = [min(self._time / (self.max_cycles * self._dt), 1.0)]
        return tail + [g / (g + self._diagonal) for g in self._fire.offsets]

    def _make_viewer(self, view: str, mode: str) -> Any:
        from antmarch.envs.evacuation.rendering import EvacuationViewer

        return EvacuationViewer(self, mode, self.config.render_size)

    # -- for policies and the renderer ---------------------------------------------------------------
    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) velocities (m/s); read-only."""
        return read_only(self._vel)

    @property
    def ahead(self) -> np.ndarray:
        """(N,) index of the agent each one follows now, -1 for none; read-only."""
        return read_only(self._ahead)

    @property
    def safe_exits(self) -> list[str]:
        """Names of the exits the distance field leads to (those not blocked by fire)."""
        return [name for name, ok in zip(self._field.exit_names, self._field.safe) if ok]

    @property
    def fire_spreading(self) -> bool:
        return self._fire.spreading

    @property
    def fire_rings(self) -> list[np.ndarray]:
        """The current fire outlines, each (k, 2)."""
        return self._fire.rings

    def distance_field_direction(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit directions (n, 2) down the geodesic distance field, and the distances (n,) in m.

        At each point of ``positions`` (n, 2): the way toward the nearest safe exit, and how far
        it is along free space (inf, with direction (0, 0), where no exit can be reached).
        """
        positions = number_array(positions, "positions", depth=2, finite=False)  # numbers only
        if positions.ndim != 2 or positions.shape[1] != 2 or not np.isfinite(positions).all():
            raise InputError(f"positions: expected a finite (n, 2) array, got shape {positions.shape}")
        return self._field.query(positions)
