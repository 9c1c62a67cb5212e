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

from __future__ import annotations

import importlib
from typing import Any

# name -> the module that defines it; imported on first use, so that reading the env's registry
# entry (spec.py) does not load the env.
_EXPORTS = {
    "ACTIVE": "antmarch.envs.crowd.state",
    "DEAD": "antmarch.envs.crowd.state",
    "EVACUATED": "antmarch.envs.crowd.state",
    "WAITING": "antmarch.envs.crowd.state",
    "EvacuationConfig": "antmarch.envs.evacuation.params",
    "FireParams": "antmarch.envs.crowd.params",
    "PedestrianParams": "antmarch.envs.crowd.params",
    "RewardWeights": "antmarch.envs.evacuation.params",
    "SensorParams": "antmarch.envs.evacuation.params",
    "SpawnParams": "antmarch.envs.evacuation.params",
    "EvacuationEnv": "antmarch.envs.evacuation.evacuation",
    "random_positions": "antmarch.envs.evacuation.spawn",
    "walk_to_exits": "antmarch.envs.crowd.measure",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'antmarch.envs.evacuation' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
