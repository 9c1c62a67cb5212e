"""The station evacuation env: scene and fire handling, dynamics kernels, observations, rewards,
rendering, and the view its policies read (``view.py``, from ``env.unwrapped.view()``).

Files by role, as in the mountain march: ``world.py`` builds the static world (walls, exits,
grids) and ``walls.py`` sweeps moves against it, ``dynamics.py`` holds the step kernels,
``observations.py`` the observation kernel, ``rendering.py`` the view, ``params.py`` the frozen
parameters, ``spawn.py`` and ``options.py`` the start of an episode, ``measure.py`` the
measurement lines and areas, ``view.py`` what policies read.

The versioned entry point is :mod:`antmarch.envs.evacuation_v0`. Besides the env, this package
exports what crowd experiments need: the agent statuses, seeded placement in regions at a
minimum separation (``random_positions``), and ``walk_to_exits``.
"""

from antmarch.envs.evacuation.evacuation import EvacuationEnv
from antmarch.envs.evacuation.measure import walk_to_exits
from antmarch.envs.evacuation.params import (
    EvacuationConfig,
    FireParams,
    PedestrianParams,
    RewardWeights,
    SensorParams,
    SpawnParams,
)
from antmarch.envs.evacuation.spawn import random_positions
from antmarch.envs.evacuation.state import ACTIVE, DEAD, EVACUATED, WAITING

__all__ = [
    "ACTIVE",
    "DEAD",
    "EVACUATED",
    "WAITING",
    "EvacuationConfig",
    "EvacuationEnv",
    "FireParams",
    "PedestrianParams",
    "RewardWeights",
    "SensorParams",
    "SpawnParams",
    "random_positions",
    "walk_to_exits",
]
