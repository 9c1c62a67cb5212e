"""Pieces shared by the antmarch environments.

- :mod:`~antmarch.envs.common.base_env`: the PettingZoo parallel API of the walking-agent envs, one base class.
- :mod:`~antmarch.envs.common.view`: the one interface from an env to its policies, ``env.unwrapped.view()``:
  a frozen dataclass of read-only arrays and scalars with units, built per reset by the ``view.py`` of each
  env package (:class:`~antmarch.envs.common.view.AgentsView` holds what every env shares).
- :mod:`~antmarch.envs.common.naming`: groups of a leader and its followers, agent names, follower spacing.
- :mod:`~antmarch.envs.common.actions`: the action spaces and the check and conversion of an action dict.
- :mod:`~antmarch.envs.common.dicts`: fast building of the PettingZoo per-agent dicts (pooled observation views, plain infos).
- :mod:`~antmarch.envs.common.config`: frozen parameter dataclasses built from keyword arguments, the field
  checks, and the bases of the envs' argument and reward-weight dataclasses.
- :mod:`~antmarch.envs.common.neighbours`: uniform-grid neighbour search kernels (numba).
- :mod:`~antmarch.envs.common.raster`: numba stamps that draw many agents into a frame at once.
- :mod:`~antmarch.envs.common.viewer`: the pygame viewer base and the drawing every view shares (pygame is
  imported there only, lazily).
"""

from antmarch.envs.common.actions import ActionAdapter
from antmarch.envs.common.config import build_params, reject_unknown
from antmarch.envs.common.dicts import AgentDicts, InfoSchema
from antmarch.envs.common.naming import GroupLayout, draw_follower_spacing, follower_name, leader_name

__all__ = [
    "ActionAdapter",
    "AgentDicts",
    "GroupLayout",
    "InfoSchema",
    "build_params",
    "draw_follower_spacing",
    "follower_name",
    "leader_name",
    "reject_unknown",
]
