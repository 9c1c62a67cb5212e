"""The mountain march env: terrain and threats, dynamics kernels, observations, rendering, and the
view its policies read (``view.py``, from ``env.unwrapped.view()``).

Files by role, as in the evacuation: ``world.py`` builds the static world (the terrain, its
cliffs and the snipers' viewsheds), ``dynamics.py`` holds the step kernels,
``observations.py`` the observation kernel, ``rendering.py`` the default (top-down) view, with
``rendering_perspective.py`` beside it, ``params.py`` the frozen parameters, ``spawn.py`` the
column's start, and ``view.py`` what policies read.

The versioned entry point is :mod:`antmarch.envs.mountain_march_v0`.
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> the module of this package that defines it; imported on first use, so that reading
# the env's registry entry (spec.py) does not load the env.
_EXPORTS = {
    "MountainMarchEnv": "mountain_march",
    "MarchConfig": "params",
    "MarchParams": "params",
    "RewardWeights": "params",
    "SensorParams": "params",
    "SpawnParams": "params",
    "ThreatParams": "params",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'antmarch.envs.mountain_march' has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
