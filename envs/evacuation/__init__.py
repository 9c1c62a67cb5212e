"""The station evacuation env: a scenario on the crowd engine (:mod:`antmarch.envs.crowd`).

The engine walks the people (walls, exits, fire, the social force); this package adds what
makes it the evacuation: ``evacuation.py`` the env, ``step.py`` its step kernel (the engine's
move, then scoring and observing), ``observations.py`` and ``rewards.py`` their kernels,
``params.py`` the config, ``spawn.py`` and ``options.py`` the start of an episode,
``rendering.py`` the picture and ``view.py`` what policies read.

The versioned entry point is :mod:`antmarch.envs.evacuation_v0`. Besides the env, this package
exports what crowd experiments need: the agent statuses, seeded placement in regions at a
minimum separation (``random_positions``), and ``walk_to_exits``.
"""

from antmarch.envs.crowd.measure import walk_to_exits
from antmarch.envs.crowd.state import ACTIVE, DEAD, EVACUATED, WAITING
from antmarch.envs.evacuation.evacuation import EvacuationEnv
from antmarch.envs.evacuation.params import (
    EvacuationConfig,
    FireParams,
    PedestrianParams,
    RewardWeights,
    SensorParams,
    SpawnParams,
)
from antmarch.envs.evacuation.spawn import random_positions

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
