# ruff: noqa: E501
"""
# Mountain march

| Import             | `from antmarch.envs import mountain_march_v0`                 |
|--------------------|---------------------------------------------------------------|
| Actions            | Continuous `Box(-1, 1, (2,), float32)` or `Discrete(9)`       |
| Parallel API       | Yes                                                           |
| Manual control     | No                                                            |
| Agents             | `n_groups * (1 + n_followers)` (default 10)                   |
| Agent names        | `leader_<g>`, `follower_<g>_<i>`                              |
| Observation shape  | `(16 + 2 * patch_size ** 2,)` (default 66)                    |
| Observation values | normalised, each field within its documented range            |
| State shape        | `(8 * num_agents + 3,)`                                       |

Soldiers march over mountain terrain to a goal, past sniper zones (Yan 2017, the 3D section and
Fig. 13-14). Each group has a **leader**, who plans the route over the real terrain and the enemy
fire, and **followers** who march in a column behind it, each at its own random spacing: "the
army walking with a random distance". Every soldier is an agent of this env; the
`antmarch.agents` policies drive leaders by an ant colony route and followers by following the
agent ahead, and any agent can be driven by an RL policy instead.

### Terrain

`terrain="paper"` (default) is the seed's 21 km x 21 km map (1 km grid), resampled bilinearly to
100 m cells (`dynamics.walk_cell`) so the ground under a column is resolved at walking scale;
start (1000, 10000) m and goal (21000, 8000) m. `"generated:SEED[:SIZE[:CELL]]"` is a seeded
fractal map of any size (default 211 x 211 nodes at 100 m). A `.npy`/`.csv`/PNG/GeoTIFF file,
a JSON terrain spec (which may carry `start`, `goal` and `threats`), a dict or a `Terrain` work
too (see `antmarch.envs.terrains`). `start=` and `goal=` override the spec's.

### Agents

| agent              | role                                                              |
|--------------------|-------------------------------------------------------------------|
| `leader_<g>`       | heads group `g` (0 <= g < n_groups)                               |
| `follower_<g>_<i>` | i-th follower of group `g`; follows `follower_<g>_<i-1>`, or the leader for i = 0 |

The column is laid behind the start (or ahead of it, when the start is on the map's edge) on a
serpentine of lanes across the march direction, group after group, each follower its drawn
spacing (`spawn.follower_spacing`, default 2-5 m) behind the agent ahead. An agent within
`goal_radius` (150 m) of the goal has arrived; one whose health reaches 0 is a casualty;
either way it is terminated and leaves `env.agents`. A follower whose agent ahead has left
follows the next one up the column (with none left, its `has_ahead` flag turns 0). After
`max_cycles` steps every agent left is truncated (one that finishes on that very step is
terminated as well).

### Dynamics

A step is `dt` seconds of march time (default 10 s; seconds to a minute). An agent's speed is
Tobler's hiking function of the slope s along its heading, W = 6 exp(-3.5 |s + 0.05|) km/h,
times its fitness (drawn per agent at reset, uniform in 0.85-1.15), times the norm of its
action. Cells steeper than `cliff_limit_deg` (35 deg) are cliffs: every step is swept against
them, so an agent that would enter one stops at its edge and slides along it with the rest of
its step; no step ends on a cliff or passes through one, however long. Agents keep
`min_separation` (1 m) from each other (pushes from neighbours found on a uniform grid, swept
the same way). The height of an agent is the terrain's, bilinear.

### Threats

Sniper zones come from the terrain spec's `threats` (damage = `hinder_strength *
threat.damage_per_hinder` health/min) or from `snipers=[{"position": [x, y], "range": m,
"damage": health/min, "eye_height": m}]` (`[]` for none). An agent within a sniper's range and
in its line of sight over the terrain loses `damage` health per minute (health starts at 1).
The damage field (the cached viewsheds times the damage rates) is built once per terrain and
snipers, and a step looks it up bilinearly.

### Action space

Continuous (default): `Box(-1, 1, (2,), float32)`, the desired velocity as a fraction of the
agent's own top speed on the slope it faces, in world axes (x east, y north); norms above 1
walk at the top speed. With `continuous_actions=False`: `Discrete(9)`, 0 stands still and 1-8
walk at the top speed toward E, NE, N, NW, W, SW, S, SE.

A NaN, a value outside the space, a wrong shape, a missing action, or an action for an agent
that is no agent of the env raises a `ValueError` that names the agent; actions for agents
that have finished are ignored.

### Observation space

A flat `Box(float32)` per agent, in this order (P = `patch_size`, default 5; L = the map's
diagonal; F = `follow_range`, 50 m):

| index      | field              | meaning                                                                      | range    |
|------------|--------------------|------------------------------------------------------------------------------|----------|
| 0-1        | `goal_direction`   | unit vector toward the goal (0, 0 on it)                                     | [-1, 1]  |
| 2          | `goal_distance`    | straight-line distance to the goal / L                                       | [0, 1]   |
| 3          | `slope`            | local slope in degrees / 90                                                  | [0, 1]   |
| 4-5        | `gradient`         | dz/dx, dz/dy of the ground (uphill direction), saturating at +-2             | [-2, 2]  |
| 6-7        | `ahead_offset`     | position of the agent ahead minus own, / F, saturating; 0 with none          | [-1, 1]  |
| 8          | `ahead_gap_error`  | (distance to the agent ahead - own spacing) / F, saturating; 0 with none     | [-1, 1]  |
| 9          | `has_ahead`        | 1 if an agent ahead is still marching, 0 for a leader                        | {0, 1}   |
| 10         | `exposure`         | sniper damage rate here, health/min, saturating at 1                         | [0, 1]   |
| 11-12      | `sniper_direction` | unit vector toward the nearest sniper (0, 0 with none)                       | [-1, 1]  |
| 13         | `sniper_distance`  | distance to the nearest sniper / its range, saturating at 2 (2 with none)    | [0, 2]   |
| 14         | `health`           | 1 at the start, 0 is a casualty                                              | [0, 1]   |
| 15         | `time`             | steps so far / max_cycles                                                    | [0, 1]   |
| 16 to 16+P²-1 | `elevation_patch` | heights of a P x P grid around the agent (spacing `patch_spacing`, default the walking cell), minus own height, / 100 m, saturating at +-5; rows south to north, west to east | [-5, 5] |
| next P²    | `cliff_patch`      | 1 where that grid point lies on a cliff cell or off the map                 | {0, 1}   |

`env.unwrapped.observation_fields` gives each field's slice.

### Rewards

The reward of each agent is the sum of these terms, each already multiplied by its weight
(`rewards=` overrides the weights). `infos[agent]["reward_<term>"]` reports each with
`infos="full"`, and `env.unwrapped.step_reward_terms` always.

| term            | weight | per step                                                              |
|-----------------|--------|-----------------------------------------------------------------------|
| `progress`      | 0.01   | m of straight-line distance to the goal gained                        |
| `climb`         | -0.01  | m climbed (the energy of going up)                                    |
| `threat_damage` | -10.0  | health lost to sniper fire                                            |
| `casualty`      | -10.0  | 1 on the step health reaches 0                                        |
| `arrival`       | 10.0   | 1 on the step the agent reaches the goal region                       |
| `time`          | -0.01  | 1                                                                     |
| `spacing`       | -0.01  | followers: min(abs(distance to the agent ahead - own spacing), F), m  |

### Infos

By default (`infos="lean"`) `infos[agent]` is a plain dict of the outcome flags alone, `arrived`
and `casualty` (bools), the keys trainers read most, built in one C-level pass. With `infos="full"`
it also holds `reward_<term>` for each term above (weighted; they sum to the reward) and the floats
`time` (s marched: now, or when the agent finished), `path_length` (m walked, in 3D), `exposure` (s
spent in a sniper's view), `climb` (m climbed), `damage` (health lost) and `health`, in the order
of `env.unwrapped.info_keys`. Whichever is set, one table of every key is on the env after each
step: `env.unwrapped.step_info_values` `(n, len(info_keys))` (flags as 1.0/0.0), row `i` for the
agent `possible_agents[step_info_indices[i]]`; the metrics recorder reads it, so full infos are
only for trainers that want every key in the dicts.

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

`state()` is a flat float32 vector for centralised critics: for each of the `num_agents`
possible agents, position (scaled to [0, 1] over the map), height (scaled to [0, 1] over the
terrain's range), health, fitness / 2, and flags marching, arrived, casualty; then the goal
(scaled like positions) and steps / max_cycles.

### Arguments

``` python
from antmarch.envs import mountain_march_v0

env = mountain_march_v0.parallel_env(
    terrain="paper",            # "generated:SEED[:SIZE[:CELL]]", a file, a JSON spec, a dict or a Terrain
    start=None, goal=None,      # world (x, y) in m; None takes the terrain spec's
    snipers=None,               # None: the spec's threats; [] none; or [{"position", "range", "damage"}]
    n_groups=1,                 # groups of a leader and its followers
    n_followers=9,              # followers per group
    continuous_actions=True,    # False: Discrete(9)
    max_cycles=3000,            # steps (of dt = 10 s) before truncation
    render_mode=None,           # "human" or "rgb_array"
    render_view="topdown",      # or "perspective": a 3D view of the terrain mesh
    render_size=600,            # px, the side of a frame
    infos="lean",               # infos[agent]: "lean" (outcome flags) or "full" (every key)
    dynamics=None,              # MarchParams or dict (dt, fitness, cliff_limit_deg, min_separation, ...)
    threat=None,                # ThreatParams or dict (damage_per_hinder, target_height)
    sensors=None,               # SensorParams or dict (patch_size, patch_spacing, follow_range, ...)
    spawn=None,                 # SpawnParams or dict (follower_spacing=(2.0, 5.0), ...)
    rewards=None,               # RewardWeights or dict
)
observations, infos = env.reset(seed=42)
while env.agents:
    actions = {agent: env.action_space(agent).sample() for agent in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)
env.close()
```

An unknown argument or a bad value (terrain, start, goal, sniper, parameter) raises a
`ValueError` that names it.

### Reset options

`reset(seed=..., options=None)`: the march takes no reset options. `None` and `{}` start the
episode the arguments describe (only the placeholder key `"options"` that PettingZoo's API
test passes is ignored); any other key raises an `InputError` that names it, and a refused
reset leaves the env as it was. The start, goal, threats and spacings are arguments of the
env.

`env.unwrapped.step_arrays(actions)` is `step` without the dicts: an action array in the
order of `env.agents` in, arrays of observations, rewards and terminations out.

For policies, `env.unwrapped.view()` is the one interface: a frozen `MarchView`
(`antmarch.envs.mountain_march.view`) of read-only arrays indexed like `possible_agents`, live
as the env steps (`positions`, `elevations`, `health`, `status`, `active`), the episode's
`fitness` and spacings, the walking `terrain` with its `cliff` mask, the `threats` (as
`antmarch.planners.threats.Threat`) and their damage rates, `start`, `goal`, `goal_radius`,
`top_speed(rows, directions)` (the env's walking rule) and `set_planned_path(agent, path)` to
draw a planned route; it is built once per reset. `env.unwrapped.frame(view)` renders either
render view whatever `render_view` is.

### Version History

* v0: Initial version. Infos lean by default (the outcome flags); `infos="full"` for every key.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from antmarch.envs.common.base_env import WALKING, WalkingEnv, read_only
from antmarch.envs.mountain_march.observations import (
    observation_layout,
    observe,
    pack_args,
    patch_offsets,
    score_step,
    step_and_observe_kept,
)
from antmarch.envs.mountain_march.params import REWARD_TERMS, VIEWS, MarchConfig, kernel_params
from antmarch.envs.mountain_march.spawn import lay_column
from antmarch.envs.mountain_march.world import MarchWorld, build_world, kernel_world
from antmarch.planners.jit import KeptBundle
from antmarch.planners.terrain import Terrain, bilinear_heights
from antmarch.planners.threats import Threat

__all__ = ["MountainMarchEnv"]

# Per-agent metrics, columns of ``_metrics``; health is its last column, so that the infos read
# every metric from one array with no copy (``_health`` is a view of it, see _bind_views).
M_TIME, M_PATH, M_EXPOSURE, M_CLIMB, M_DAMAGE, M_HEALTH = range(6)
# Agent status.
MARCHING, ARRIVED, CASUALTY = WALKING, 1, 2


class MountainMarchEnv(WalkingEnv):
    """The mountain march as a PettingZoo parallel env (see the module docstring)."""

    metadata = {**WalkingEnv.metadata, "name": "mountain_march_v0"}
    reward_terms = REWARD_TERMS
    outcomes = (("arrived", ARRIVED), ("casualty", CASUALTY))
    info_metrics = (
        ("time", M_TIME),
        ("path_length", M_PATH),
        ("exposure", M_EXPOSURE),
        ("climb", M_CLIMB),
        ("damage", M_DAMAGE),
        ("health", M_HEALTH),
    )
    views = VIEWS
    path_dims = (2, 3)

    def __init__(self, **kwargs: Any) -> None:
        config = MarchConfig.from_kwargs(kwargs)
        dyn = config.dynamics
        self._init_agents(config, 1.0)
        self.render_view = config.render_view
        self.world: MarchWorld = build_world(
            config.terrain, config.start, config.goal, config.snipers, dyn, config.threat
        )
        sen = config.sensors
        spacing = sen.patch_spacing if sen.patch_spacing is not None else self.world.terrain.cell_size
        xmin, ymin, xmax, ymax = self.world.extent
        self._diagonal = float(np.hypot(xmax - xmin, ymax - ymin))
        # the kernels' parameters and world, each one argument (see dynamics.py)
        self._kp = kernel_params(config, self.world.goal, self._diagonal)
        # the step kernel's arguments that stay the same objects from step to step, in one
        self._kept = KeptBundle(pack_args)
        self._kw = kernel_world(self.world, patch_offsets(sen.patch_size, spacing))
        h = self.world.terrain.heights
        self._z_range = (float(h.min()), float(max(h.max() - h.min(), 1e-9)))
        n = self.layout.n_agents
        self.state_space = spaces.Box(0.0, 1.0, (8 * n + 3,), np.float32)
        self._z = np.zeros(n)
        self._fitness = np.ones(n)
        self._spacing = np.zeros(n)
        self._metrics = np.zeros((n, 6))
        self._metrics[:, M_HEALTH] = 1.0
        self._bind_views()
        self._active = np.zeros(n, dtype=np.bool_)

    def _bind_views(self) -> None:
        self._health = self._metrics[:, M_HEALTH]

    def _observation_layout(self):
        return observation_layout(self.config.sensors.patch_size)

    # -- kernels -------------------------------------------------------------------------------
    def _observe(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self._idx)
        obs = np.empty((n, self._obs_dim), dtype=np.float32)
        gap = np.empty(n)
        observe(
            obs, gap, self._idx, self._active, self.layout.column_ahead, self._pos, self._z,
            self._health, self._spacing, self._kp, self._kw, self._time_frac(),
        )  # fmt: skip
        return obs, gap

    def _time_frac(self) -> float:
        return min(self._cycles / self.max_cycles, 1.0)

    # -- the world ---------------------------------------------------------------------------------
    def _prepare_reset(self, rng: np.random.Generator, spacing: np.ndarray, options: Any) -> dict:
        spacing = super()._prepare_reset(rng, spacing, options)  # the march takes no options
        dyn = self.config.dynamics
        fitness = rng.uniform(dyn.fitness[0], dyn.fitness[1], size=self.layout.n_agents)
        pos = lay_column(self.world, self.layout, spacing, self.config.spawn, dyn.goal_radius)
        return {"spacing": spacing, "fitness": fitness, "positions": pos}

    def _reset_world(self, start: dict) -> None:
        self._spacing[:] = start["spacing"]
        self._fitness[:] = start["fitness"]
        self._pos[:] = start["positions"]
        t = self.world.terrain
        self._z[:] = bilinear_heights(
            t.heights, t.cell_size, t.origin[0], t.origin[1], self._pos[:, 0].copy(), self._pos[:, 1].copy()
        )
        self._metrics[:, :M_HEALTH] = 0.0
        self._health[:] = 1.0
        self._active[:] = True

    def _observe_reset(self) -> np.ndarray:
        return self._observe()[0]

    def _advance(self, act: np.ndarray, t: float):
        idx = self._idx
        n = len(idx)
        progress, climb, damage, length, gap = np.empty((5, n))
        in_view = np.empty(n, dtype=np.bool_)
        status = np.empty(n, dtype=np.int64)
        obs = self._dicts.new_observations(self._obs_dim)
        kept = self._kept.of(
            self._pos, self._z, self._health, self._fitness, self._active, self.layout.column_ahead,
            self._spacing, self._kp, self._kw,
        )  # fmt: skip
        step_and_observe_kept(
            kept, idx, act, self._time_frac(), obs, gap, progress, climb, damage, length, in_view, status
        )
        terms = np.empty((n, len(REWARD_TERMS)))
        rewards = np.empty(n)
        done = np.empty(n, dtype=np.bool_)
        if score_step(
            idx, self._metrics, self._time, self.config.dynamics.dt, self._weights,
            progress, climb, damage, length, in_view, gap, status, terms, rewards, done,
        ):  # fmt: skip
            self._status[idx] = status
        return obs, rewards, terms, done

    def _info_metric_source(self) -> np.ndarray:
        return self._metrics

    def _agent_state(self) -> np.ndarray:
        xmin, ymin, xmax, ymax = self.world.extent
        out = np.empty((self.layout.n_agents, 8), dtype=np.float64)
        out[:, 0] = (self._pos[:, 0] - xmin) / (xmax - xmin)
        out[:, 1] = (self._pos[:, 1] - ymin) / (ymax - ymin)
        out[:, 2] = np.clip((self._z - self._z_range[0]) / self._z_range[1], 0.0, 1.0)
        out[:, 3] = self._health
        out[:, 4] = np.clip(self._fitness / 2.0, 0.0, 1.0)
        out[:, 5] = self._status == MARCHING
        out[:, 6] = self._status == ARRIVED
        out[:, 7] = self._status == CASUALTY
        return out

    def _state_tail(self) -> list[float]:
        xmin, ymin, xmax, ymax = self.world.extent
        g = self.world.goal
        return [
            (g[0] - xmin) / (xmax - xmin),
            (g[1] - ymin) / (ymax - ymin),
            min(self._cycles / self.max_cycles, 1.0),
        ]

    def _make_viewer(self, view: str, mode: str) -> Any:
        if view == "topdown":
            from antmarch.envs.mountain_march.rendering import TopDownViewer

            return TopDownViewer(self, mode, self.config.render_size)
        from antmarch.envs.mountain_march.rendering_perspective import PerspectiveViewer

        return PerspectiveViewer(self, mode, self.config.render_size)

    # -- for policies and the renderer ---------------------------------------------------------------
    @property
    def terrain(self) -> Terrain:
        """The walking terrain (the source resampled to ``walk_cell``)."""
        return self.world.terrain

    @property
    def threats(self) -> tuple[Threat, ...]:
        """The sniper zones, as planners take them."""
        return self.world.threats

    @property
    def sniper_damage(self) -> np.ndarray:
        """(k,) health/min lost in view of each sniper."""
        return self.world.sniper_damage * 60.0

    @property
    def start(self) -> np.ndarray:
        return self.world.start

    @property
    def goal(self) -> np.ndarray:
        return self.world.goal

    @property
    def goal_radius(self) -> float:
        return self.config.dynamics.goal_radius

    @property
    def cliff_limit_deg(self) -> float:
        return self.config.dynamics.cliff_limit_deg

    @property
    def elevations(self) -> np.ndarray:
        """(N,) ground height (m) under each agent; read-only."""
        return read_only(self._z)

    @property
    def fitness(self) -> np.ndarray:
        """(N,) speed factor of each agent, drawn at reset; read-only."""
        return read_only(self._fitness)

    @property
    def ahead(self) -> np.ndarray:
        """(N,) index of the agent each one follows now (-1 for none), skipping agents that left."""
        out = self.layout.column_ahead.copy()
        for i in range(len(out)):
            j = out[i]
            while j >= 0 and not self._active[j]:
                j = self.layout.column_ahead[j]
            out[i] = j
        out.setflags(write=False)
        return out
