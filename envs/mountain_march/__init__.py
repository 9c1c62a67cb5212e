"""The mountain march env: terrain and threats, dynamics kernels, observations, rendering, and the
view its policies read (``view.py``, from ``env.unwrapped.view()``).

Files by role, as in the evacuation: ``world.py`` builds the static world (the terrain, its
cliffs and the snipers' viewsheds), ``dynamics.py`` holds the step kernels,
``observations.py`` the observation kernel, ``rendering.py`` the default (top-down) view, with
``rendering_perspective.py`` beside it, ``params.py`` the frozen parameters, ``spawn.py`` the
column's start, and ``view.py`` what policies read.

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
