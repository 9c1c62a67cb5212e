"""What the mountain march shows its policies: :class:`MarchView`, from ``env.unwrapped.view()``.

A policy for the march is written against this view alone (the mechanism, and the fields
every env shares, are in :mod:`antmarch.envs.common.view`): the walking terrain with its
cliffs, the snipers, the start and the goal, each soldier's fitness and height, and
:meth:`MarchView.top_speed`, the env's own walking rule, so that a speed asked for in m/s
becomes the action that really walks it. Lengths are metres in the world frame (x east,
y north), times seconds, health in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from antmarch.envs.common.base_env import read_only
from antmarch.envs.common.view import AgentsView, agents_fields
from antmarch.envs.mountain_march.dynamics import tobler_speed
from antmarch.planners.terrain import Terrain, bilinear_heights
from antmarch.planners.threats import Threat

__all__ = ["MarchView", "build_view"]


@dataclass(frozen=True, eq=False)
class MarchView(AgentsView):
    """The march as its policies see it (see the module docstring); ``velocities`` is None.

    On top of :class:`~antmarch.envs.common.view.AgentsView`: the world (static for the
    episode) and ``fitness``, ``elevations`` (live).
    """

    terrain: Terrain  # the walking terrain (heights in m on a grid of cell_size m)
    cliff: np.ndarray  # (H, W) bool, the terrain's cells steeper than cliff_limit_deg (no agent enters one)
    cliff_limit_deg: float  # degrees
    threats: tuple[Threat, ...]  # the sniper zones, as planners take them
    sniper_damage_rate: np.ndarray  # (k,) health/s lost in view of each sniper
    target_height: float  # m above the ground a sniper must see to hit
    start: np.ndarray  # (2,) m, where the column was laid
    goal: np.ndarray  # (2,) m
    goal_radius: float  # m, an agent this close to the goal has arrived
    fitness: np.ndarray  # (N,) speed factor of each agent, drawn at reset
    elevations: np.ndarray  # (N,) m, the ground's height under each agent; live
    tobler_peak_kmh: float  # km/h, the top of Tobler's hiking function (on a 5 % downhill)
    tobler_decay: float  # Tobler's exponent per unit of |slope + 0.05|

    @property
    def flat_speed(self) -> float:
        """m/s an agent of fitness 1 walks on flat ground with a full action (Tobler's rule)."""
        return tobler_speed(0.0, self.tobler_peak_kmh, self.tobler_decay)

    def top_speed(self, rows: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(n,) m/s agents ``rows`` walk at with a full action toward ``directions`` (n, 2): the
        env's rule, Tobler's speed on the slope along the heading times the agent's fitness."""
        rows = np.asarray(rows, dtype=np.int64)
        t = self.terrain
        gx, gy = t.gradient
        p = self.positions[rows]
        x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
        d = np.asarray(directions, dtype=np.float64).reshape(len(rows), 2)
        n = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
        slope = (
            bilinear_heights(gx, t.cell_size, t.origin[0], t.origin[1], x, y) * d[:, 0]
            + bilinear_heights(gy, t.cell_size, t.origin[0], t.origin[1], x, y) * d[:, 1]
        ) / n
        fit = self.fitness[rows]
        tob = np.array([tobler_speed(s, self.tobler_peak_kmh, self.tobler_decay) for s in slope.tolist()])
        return tob * fit


def build_view(env: Any) -> MarchView:
    """The view of the march ``env`` (a ``MountainMarchEnv``) for the episode just reset."""
    w = env.world
    dyn = env.config.dynamics
    return MarchView(
        **agents_fields(env, "exposure", None),
        terrain=w.terrain,
        cliff=read_only(w.cliff),
        cliff_limit_deg=float(dyn.cliff_limit_deg),
        threats=tuple(w.threats),
        sniper_damage_rate=read_only(np.asarray(env.sniper_damage, dtype=np.float64) / 60.0),
        target_height=float(env.config.threat.target_height),
        start=read_only(np.asarray(w.start, dtype=np.float64)[:2]),
        goal=read_only(np.asarray(w.goal, dtype=np.float64)[:2]),
        goal_radius=float(dyn.goal_radius),
        fitness=env.fitness,
        elevations=env.elevations,
        tobler_peak_kmh=float(dyn.tobler_peak_kmh),
        tobler_decay=float(dyn.tobler_decay),
    )
