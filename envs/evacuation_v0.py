"""evacuation_v0: the station evacuation, a PettingZoo parallel env.

``parallel_env(**kwargs)`` is the env, ``env(**kwargs)`` the same behind the AEC API, and
``raw_env`` the class. The spec (agents, spaces, rewards, arguments) is the docstring of
:mod:`antmarch.envs.evacuation.evacuation`, which this module shares.
"""

from antmarch.envs.common.base_env import entry_points
from antmarch.envs.evacuation import evacuation as _evacuation
from antmarch.envs.evacuation.evacuation import EvacuationEnv as raw_env
from antmarch.envs.evacuation.spec import SPEC

__all__ = ["SPEC", "env", "parallel_env", "raw_env"]
__doc__ = _evacuation.__doc__

env, parallel_env = entry_points(raw_env, __name__)
