"""antmarch.envs: simulation, scenes and terrains, PettingZoo adapters and rendering.

The environments are versioned modules, each exporting ``env`` (AEC), ``parallel_env`` and
``raw_env``::

    from antmarch.envs import evacuation_v0, mountain_march_v0

    env = evacuation_v0.parallel_env(n_groups=3, n_followers=9)

They are imported on first use, so that loading a scene does not load pettingzoo.

Each env declares itself once, in an :class:`~antmarch.envs.registry.EnvSpec` of its package
(``antmarch.envs.evacuation.spec``); the registry (``register``, ``get_spec``, ``env_names``,
:mod:`antmarch.envs.registry`) is what the tools in ``antmarch.agents`` read::

    from antmarch.envs import get_spec

    env = get_spec("evacuation").parallel_env(n_groups=3)

``antmarch.envs.vector`` is the batched API over them (``vector.make(name, num_envs, **kwargs)``).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from antmarch.envs.registry import EnvOption, EnvSpec, register
from antmarch.envs.registry import get as get_spec
from antmarch.envs.registry import names as env_names
from antmarch.envs.scene import Scene, SceneError, builtin_scenes, load_scene
from antmarch.planners.errors import InputError

#: Every environment module of the package, by name.
ENV_MODULES = ("evacuation_v0", "mountain_march_v0")

__all__ = [
    "ENV_MODULES",
    "EnvOption",
    "EnvSpec",
    "InputError",
    "Scene",
    "SceneError",
    "builtin_scenes",
    "env_names",
    "get_spec",
    "load_scene",
    "register",
    "vector",
    *ENV_MODULES,
]


def __getattr__(name: str) -> ModuleType:
    if name in ENV_MODULES or name == "vector":
        return importlib.import_module(f"antmarch.envs.{name}")
    raise AttributeError(f"module 'antmarch.envs' has no attribute {name!r}")
