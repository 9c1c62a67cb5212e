"""The mountain march env: terrain and threats, dynamics kernels, observations, rendering, and the
view its policies read (``view.py``, from ``env.unwrapped.view()``).

The versioned entry point is :mod:`antmarch.envs.mountain_march_v0`.
"""

from antmarch.envs.mountain_march.mountain_march import MountainMarchEnv
from antmarch.envs.mountain_march.params import (
    MarchConfig,
    MarchParams,
    RewardWeights,
    SensorParams,
    SpawnParams,
    ThreatParams,
)

__all__ = [
    "MarchConfig",
    "MarchParams",
    "MountainMarchEnv",
    "RewardWeights",
    "SensorParams",
    "SpawnParams",
    "ThreatParams",
]
