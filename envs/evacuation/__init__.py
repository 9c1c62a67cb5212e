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

from __future__ import annotations

import importlib
from typing import Any

# name -> the module of this package that defines it; imported on first use, so that reading
# the env's registry entry (spec.py) does not load the env.
_EXPORTS = {
    "ACTIVE": "state",
    "DEAD": "state",
    "EVACUATED": "state",
    "WAITING": "state",
    "EvacuationConfig": "params",
    "FireParams": "params",
    "PedestrianParams": "params",
    "RewardWeights": "params",
    "SensorParams": "params",
    "SpawnParams": "params",
    "EvacuationEnv": "evacuation",
    "random_positions": "spawn",
    "walk_to_exits": "measure",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'antmarch.envs.evacuation' has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
