"""mountain_march_v0: a column marching over mountain terrain past sniper zones, a PettingZoo parallel env.

``parallel_env(**kwargs)`` is the env, ``env(**kwargs)`` the same behind the AEC API, and
``raw_env`` the class. The spec (agents, spaces, rewards, arguments) is the docstring of
:mod:`antmarch.envs.mountain_march.mountain_march`, which this module shares.
"""

from antmarch.envs.common.base_env import entry_points
from antmarch.envs.mountain_march import mountain_march as _mountain_march
from antmarch.envs.mountain_march.mountain_march import MountainMarchEnv as raw_env
from antmarch.envs.mountain_march.spec import SPEC

__all__ = ["SPEC", "env", "parallel_env", "raw_env"]
__doc__ = _mountain_march.__doc__

env, parallel_env = entry_points(raw_env, __name__)
