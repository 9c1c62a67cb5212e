"""What the evacuation shows its policies: :class:`EvacuationView`, from ``env.unwrapped.view()``.

A policy for the evacuation is written against this view alone (the mechanism, and the fields
every env shares, are in :mod:`antmarch.envs.common.view`): the episode's scene (walls, exits,
spawn regions), the fire as it is now and how it grows, the rules by which fire hurts and
blocks an exit, the bodies' size and walking speed, each agent's velocity, and the env's own
geodesic distance field to the nearest safe exit. Lengths are metres (scene units), times
seconds, health in [0, 1].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from antmarch.envs.common.view import AgentsView, agents_fields
from antmarch.envs.scene import Scene

__all__ = ["EvacuationView", "build_view"]


@dataclass(frozen=True, eq=False)
class EvacuationView(AgentsView):
    """The evacuation as its policies see it (see the module docstring).

    On top of :class:`~antmarch.envs.common.view.AgentsView`: ``velocities`` (live), and the
    world below, static for the episode except what the two functions return.
    """

    scene: Scene  # the episode's scene: polygons, bounds, exits (less those closed), fires as at reset
    radius: float  # m, body radius
    desired_speed: float  # m/s, the free walking speed
    fire_spreads: bool  # True when the fire zones grow during the episode
    fire_spread_rate: float  # m/s the fastest fire zone grows at (0 for static fire)
    fire_near_range: float  # m from a fire within which it still hurts
    exit_margin: float  # m; an exit with fire this close is blocked
    fire_rings: Callable[[], list[np.ndarray]]  # the fire zones as they are now, each (k, 2) m
    # positions (n, 2) m -> (unit directions (n, 2) down the geodesic distance to the nearest safe
    # exit, distances (n,) m); inf and (0, 0) where no exit can be reached
    distance_field_direction: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def build_view(env: Any) -> EvacuationView:
    """The view of the evacuation ``env`` (an ``EvacuationEnv``) for the episode just reset."""
    cfg = env.config
    scene = env.scene
    rate = cfg.fire_spread_rate
    if rate is None:
        rate = max((float(f.spread_rate) for f in scene.fires), default=0.0)

    def fire_rings() -> list[np.ndarray]:
        return [np.asarray(r, dtype=np.float64) for r in env.fire_rings]

    return EvacuationView(
        **agents_fields(env, "fire_exposure", env.velocities),
        scene=scene,
        radius=float(cfg.dynamics.radius),
        desired_speed=float(cfg.dynamics.desired_speed),
        fire_spreads=bool(env.fire_spreading),
        fire_spread_rate=float(rate),
        fire_near_range=float(cfg.fire.near_range),
        exit_margin=float(cfg.fire.exit_margin),
        fire_rings=fire_rings,
        distance_field_direction=env.distance_field_direction,
    )
