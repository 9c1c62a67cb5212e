"""evacuation_v0: the station evacuation, a PettingZoo parallel env.

``parallel_env(**kwargs)`` is the env, ``env(**kwargs)`` the same behind the AEC API, and
``raw_env`` the class. The spec (agents, spaces, rewards, arguments) is the docstring of
:mod:`antmarch.envs.evacuation.evacuation`, which this module shares.
"""

from pettingzoo.utils.conversions import parallel_to_aec

from antmarch.envs.evacuation import evacuation as _evacuation
from antmarch.envs.evacuation.evacuation import EvacuationEnv as raw_env

__all__ = ["env", "parallel_env", "raw_env"]
__doc__ = _evacuation.__doc__


def parallel_env(**kwargs) -> raw_env:
    """The evacuation env (parallel API); see the module docstring for the arguments."""
    return raw_env(**kwargs)


def env(**kwargs):
    """The evacuation env behind the AEC API."""
    return parallel_to_aec(raw_env(**kwargs))
