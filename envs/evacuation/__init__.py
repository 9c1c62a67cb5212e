"""The station evacuation env: world kernels, scene and fire handling, observations, rewards, rendering.

The versioned entry point is :mod:`antmarch.envs.evacuation_v0`.
"""

from antmarch.envs.evacuation.evacuation import EvacuationEnv
from antmarch.envs.evacuation.params import (
    EvacuationConfig,
    FireParams,
    PedestrianParams,
    RewardWeights,
    SensorParams,
    SpawnParams,
)

__all__ = [
    "EvacuationConfig",
    "EvacuationEnv",
    "FireParams",
    "PedestrianParams",
    "RewardWeights",
    "SensorParams",
    "SpawnParams",
]
