"""What every scripted policy shares: the protocol, the view of the env it reads, and actions.

A policy is an object with ``reset(env, seed=None)`` at the start of an episode and
``act_batch(agents, observations) -> actions`` once per step, for the agents it drives
(``observations`` is the ``(n, obs_dim)`` stack of theirs). Scripted policies read the world
through :class:`WorldView` (positions, spacings, fire, goal) from ``env.unwrapped``; they never
change the env, except to hand a planned path over for rendering.

Actions are desired velocities as a fraction of the maximum speed, ``(n, 2)``; :func:`to_actions`
turns them into the env's action space: ``Box(-1, 1, (2,))`` rows, or ``Discrete(9)`` indices of
the nearest of the eight headings (0, stand, for a slow request).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["PlanningClock", "Policy", "WorldView", "to_actions"]

# Unit headings of Discrete(9) actions 1..8 (E, NE, N, NW, W, SW, S, SE); 0 stands still.
_HEADINGS = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])
# A request slower than this fraction of the discrete speed becomes "stand".
_STAND_BELOW = 0.25
# On a march, the share of its top speed an agent walks at: a column led at 90% of its slowest
# soldier's speed keeps an 11% margin to close gaps, and still arrives within the env's default
# 3000 steps of 10 s on the paper terrain.
MARCH_PACE = 0.9


class Policy:
    """Base of the scripted policies: the episode's env and the planning CPU time it cost."""

    #: short name used in tables
    name = "policy"

    def __init__(self) -> None:
        self.env: Any = None
        self.world: WorldView | None = None
        self.clock = PlanningClock()

    def reset(self, env: Any, seed: int | None = None) -> None:
        """Start an episode on ``env`` (after ``env.reset``); ``seed`` seeds the policy's rng."""
        self.env = env
        self.world = WorldView(env)
        self.rng = np.random.default_rng(seed)
        self.clock = PlanningClock()

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> list:
        """Actions of ``agents`` (live agents of the env) in the env's action space."""
        raise NotImplementedError


class PlanningClock:
    """CPU seconds spent in planning calls (``time.process_time``), and how many calls."""

    def __init__(self) -> None:
        self.cpu_s = 0.0
        self.calls = 0
        self.last = 0.0

    def __enter__(self) -> PlanningClock:
        self._t0 = time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.last = time.process_time() - self._t0
        self.cpu_s += self.last
        self.calls += 1


def to_actions(velocity: np.ndarray, space: spaces.Space) -> list:
    """Desired velocities ``(n, 2)`` (fractions of max speed) as actions of ``space``.

    Continuous: each row scaled into the unit disc, float32. Discrete(9): the heading nearest the
    request, or 0 when the request is below a quarter of the discrete speed.
    """
    v = np.asarray(velocity, dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(v)):
        raise ValueError(f"velocity: must be finite, got {v[~np.isfinite(v).all(axis=1)][:1].tolist()}")
    speed = np.hypot(v[:, 0], v[:, 1])
    if isinstance(space, spaces.Box):
        scale = np.where(speed > 1.0, 1.0 / np.maximum(speed, 1e-12), 1.0)
        out = np.clip(v * scale[:, None], -1.0, 1.0).astype(np.float32)
        return list(out)
    if isinstance(space, spaces.Discrete) and space.n == 9:
        best = np.argmax(v @ _HEADINGS.T, axis=1) + 1
        return np.where(speed < _STAND_BELOW, 0, best).astype(np.int64).tolist()
    raise ValueError(f"action space: expected Box(-1, 1, (2,)) or Discrete(9), got {space}")


class WorldView:
    """Read-only view of the env state a scripted policy needs, through ``env.unwrapped``.

    Arrays are indexed like ``possible_agents``. ``kind`` is ``"evacuation"`` (a ``scene``) or
    ``"march"`` (a ``terrain``).
    """

    def __init__(self, env: Any) -> None:
        u = getattr(env, "unwrapped", env)
        self.env = env
        self.u = u
        if getattr(u, "scene", None) is not None:
            self.kind = "evacuation"
        elif getattr(u, "terrain", None) is not None:
            self.kind = "march"
        else:
            raise ValueError(f"env: {type(u).__name__} has neither a scene nor a terrain to plan on")
        self.names = list(u.possible_agents)
        self.index = {name: i for i, name in enumerate(self.names)}
        layout = getattr(u, "layout", None)
        if layout is None:
            raise ValueError(f"env: {type(u).__name__} has no group layout (env.unwrapped.layout)")
        self.layout = layout
        self.column_ahead = np.asarray(layout.column_ahead, dtype=np.int64)
        self.group = np.asarray(layout.group, dtype=np.int64)
        self.rank = np.asarray(layout.rank, dtype=np.int64)

    # --- state, read each step
    @property
    def positions(self) -> np.ndarray:
        """(N, 2) float64 positions of every possible agent (finished agents keep their last one)."""
        return np.asarray(self.u.positions, dtype=np.float64)[:, :2]

    @property
    def active(self) -> np.ndarray:
        """(N,) bool, True for agents still in ``env.agents``."""
        out = np.zeros(len(self.names), dtype=bool)
        live = getattr(self.u, "live_indices", None)
        if live is not None:
            out[np.asarray(live, dtype=np.int64)] = True
        else:
            out[[self.index[a] for a in self.u.agents]] = True
        return out

    @property
    def spacing(self) -> np.ndarray:
        """(N,) float64 follower spacing drawn at reset (m), 0 for leaders."""
        return np.asarray(self.u.follower_spacing, dtype=np.float64)

    @property
    def _dynamics(self):
        return self.u.config.dynamics

    @property
    def dt(self) -> float:
        """Seconds per env step."""
        return float(self._dynamics.dt)

    @property
    def max_speed(self) -> float:
        return float(self._dynamics.max_speed)

    @property
    def desired_speed(self) -> float:
        """m/s a walking agent asks for; on a march, 90% of the top speed, so followers can catch up."""
        if self.kind == "march":
            return MARCH_PACE * self.max_speed
        return float(self._dynamics.desired_speed)

    @property
    def pace(self) -> float:
        """The fraction of an agent's top speed it walks at when it asks for ``desired_speed``."""
        return self.desired_speed / self.max_speed

    @property
    def step_length(self) -> float:
        """Metres the fastest agent covers in one env step (the scale of a steering decision)."""
        return self.max_speed * self.dt

    @property
    def radius(self) -> float:
        return float(self._dynamics.radius)

    def top_speed(self, rows: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(n,) m/s agents ``rows`` walk at with a full action toward ``directions`` (n, 2).

        Evacuation: the env's ``max_speed``. March: the env's rule, Tobler's speed on the slope
        along the heading times the agent's fitness, so a request in m/s becomes the action
        that really walks it.
        """
        rows = np.asarray(rows, dtype=np.int64)
        if self.kind != "march":
            return np.full(len(rows), self.max_speed)
        from antmarch.envs.mountain_march.dynamics import tobler_speed
        from antmarch.planners.terrain import bilinear_heights

        t = self.u.terrain
        gx, gy = t.gradient
        p = self.positions[rows]
        x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
        d = np.asarray(directions, dtype=np.float64).reshape(len(rows), 2)
        n = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
        slope = (
            bilinear_heights(gx, t.cell_size, t.origin[0], t.origin[1], x, y) * d[:, 0]
            + bilinear_heights(gy, t.cell_size, t.origin[0], t.origin[1], x, y) * d[:, 1]
        ) / n
        dyn = self._dynamics
        fit = np.asarray(self.u.fitness, dtype=np.float64)[rows]
        tob = np.array([tobler_speed(s, dyn.tobler_peak_kmh, dyn.tobler_decay) for s in slope.tolist()])
        return tob * fit

    def action_fraction(self, rows: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Desired velocities (n, 2) in m/s as fractions of each agent's top speed on its heading."""
        v = np.asarray(velocity, dtype=np.float64).reshape(-1, 2)
        return v / self.top_speed(rows, v)[:, None]

    def fitness_of(self, rows: np.ndarray) -> np.ndarray:
        """(n,) speed factor of each agent (1 where the env draws none)."""
        fit = getattr(self.u, "fitness", None)
        rows = np.asarray(rows, dtype=np.int64)
        return np.ones(len(rows)) if fit is None else np.asarray(fit, dtype=np.float64)[rows]

    def action_space(self, agent: str) -> spaces.Space:
        return self.env.action_space(agent)

    def set_planned_path(self, agent: str, path: np.ndarray) -> None:
        hook = getattr(self.u, "set_planned_path", None)
        if hook is not None:
            hook(agent, np.asarray(path, dtype=np.float64))

    @property
    def velocities(self) -> np.ndarray | None:
        """(N, 2) float64 velocities (m/s), or None when the env does not expose them."""
        vel = getattr(self.u, "velocities", None)
        return None if vel is None else np.asarray(vel, dtype=np.float64)[:, :2]

    @property
    def dead(self) -> np.ndarray:
        """(N,) bool, True for casualties (fire or snipers): health at 0."""
        return np.asarray(self.u.health, dtype=np.float64) <= 0.0

    @property
    def finished_ok(self) -> np.ndarray:
        """(N,) bool, True for agents that left through an exit or arrived at the goal."""
        return ~self.active & ~self.dead

    def fire_polygons(self) -> list[np.ndarray]:
        """The fire zones as they are now ((k, 2) arrays); the scene's when the env gives none."""
        rings = getattr(self.u, "fire_rings", None)
        if rings is None:
            return [f.polygon for f in self.u.scene.fires]
        return [np.asarray(r, dtype=np.float64) for r in rings]

    @property
    def fire_spreads(self) -> bool:
        """True when the fire zones grow during the episode."""
        return bool(getattr(self.u, "fire_spreading", False))

    @property
    def fire_near_range(self) -> float | None:
        """Metres from a fire within which it still hurts, or None when the env says not."""
        fire = getattr(getattr(self.u, "config", None), "fire", None)
        r = getattr(fire, "near_range", None)
        return None if r is None else float(r)

    @property
    def fire_spread_rate(self) -> float:
        """m/s the fastest fire zone grows at (0 for static fire)."""
        override = getattr(getattr(self.u, "config", None), "fire_spread_rate", None)
        if override is not None:
            return float(override)
        return max((float(f.spread_rate) for f in self.u.scene.fires), default=0.0)

    @property
    def exit_margin(self) -> float:
        """Metres within which fire blocks an exit (the env's rule, so leader and env agree)."""
        cfg = getattr(self.u, "config", None)
        return float(cfg.fire.exit_margin) if cfg is not None else 2.0

    # --- march
    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self.u.goal, dtype=np.float64)[:2]

    @property
    def threats(self) -> tuple:
        return tuple(self.u.threats)

    @property
    def cliff_slope_deg(self) -> float:
        return float(self.u.cliff_limit_deg)

    @property
    def sniper_damage_rate(self) -> np.ndarray | None:
        """(k,) health/s each sniper takes from an agent in its view, or None when the env says not."""
        dmg = getattr(self.u, "sniper_damage", None)
        return None if dmg is None else np.asarray(dmg, dtype=np.float64) / 60.0

    @property
    def target_height(self) -> float | None:
        """Metres above the ground a sniper must see, or None when the env says not."""
        threat = getattr(getattr(self.u, "config", None), "threat", None)
        h = getattr(threat, "target_height", None)
        return None if h is None else float(h)

    @property
    def march_speed(self) -> float:
        """m/s an agent of fitness 1 walks on flat ground at the march pace (Tobler's rule)."""
        from antmarch.envs.mountain_march.dynamics import tobler_speed

        dyn = self._dynamics
        return self.pace * tobler_speed(0.0, dyn.tobler_peak_kmh, dyn.tobler_decay)
