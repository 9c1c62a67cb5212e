"""The one interface from an env to its policies: a frozen view of read-only arrays and scalars.

Every walking-agent env publishes ``env.unwrapped.view()``: a frozen dataclass that policies
and metrics read, and nothing else of the env. It is built once per reset (on the first call
after it) by ``build_view(env)`` of the module ``view`` of the env's own package
(``antmarch.envs.evacuation.view``, ``antmarch.envs.mountain_march.view``), and its arrays are
live read-only views of the env's state: they change as the env steps, so a policy reads them
without a copy and without a call, and can never write them. The same object comes back until
the next reset.

:class:`AgentsView` holds what every env shares; each env's view adds its world (a scene and
its fire, a terrain and its snipers) with units on every field. To write a policy for a new
env, read its view module: the fields there are everything the env shows. To add an env, give
its package a ``view.py`` with a frozen subclass of :class:`AgentsView` and ``build_view(env)``
(or, for an env in one file, override ``_build_view``), and name the view class in its registry
entry (:class:`~antmarch.envs.registry.EnvSpec` ``view``), through which policies find its task.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from antmarch.envs.common.base_env import read_only

__all__ = ["AgentsView", "agents_fields"]


@dataclass(frozen=True, eq=False)
class AgentsView:
    """What every walking-agent env shows its policies. Arrays are indexed like ``possible_agents``.

    Static for the episode: ``names``, ``index``, ``column_ahead``, ``group``, ``rank``,
    ``spacing`` and the scalars. Live (read-only views that follow the env): ``positions``,
    ``health``, ``status`` and ``active``.
    """

    names: tuple[str, ...]  # possible_agents
    index: Mapping[str, int]  # agent name -> row of the arrays
    column_ahead: np.ndarray  # (N,) int64, the agent ahead in the column as laid out, -1 for a leader
    group: np.ndarray  # (N,) int64, the group of each agent
    rank: np.ndarray  # (N,) int64, place in the column: 0 for the leader, i + 1 for follower i
    spacing: np.ndarray  # (N,) float64 m, each follower's spacing to the agent ahead (0 for leaders)
    spacing_range: tuple[float, float]  # m, the range the spacings are drawn from
    positions: np.ndarray  # (N, 2) float64 m, world x (east) and y (north); live
    health: np.ndarray  # (N,) float64 in [0, 1], 0 is a casualty; live
    status: np.ndarray  # (N,) int64, 0 while walking, else the code of how the agent finished; live
    active: np.ndarray  # (N,) bool, True while the agent is in env.agents; live
    velocities: np.ndarray | None  # (N, 2) float64 m/s; live; None where the env integrates none
    dt: float  # s of simulated time per env step
    max_speed: float  # m/s, the fastest any agent moves
    success_flag: str  # the info flag of an agent that got out: "evacuated", "arrived"
    success_status: int  # its code in ``status``
    casualty_flag: str  # the info flag of an agent whose health reached 0: "dead", "casualty"
    exposure_key: str  # the info key of the seconds an agent spent exposed to harm
    reward_weights: Mapping[str, float]  # reward term -> weight
    action_space: Callable[[str], Any]  # agent -> its gymnasium action space
    set_planned_path: Callable[[str, np.ndarray], None]  # agent, (k, 2|3) world m: draw a planned route
    clock: Callable[[], float]  # s of simulated time since reset

    def top_speed(self, rows: np.ndarray, directions: np.ndarray) -> np.ndarray | float:
        """m/s agents ``rows`` walk at with a full action toward ``directions`` (n, 2): ``(n,)``,
        or one float that holds for all of them.

        Here ``max_speed``, the same for every agent; an env whose speed depends on more (the
        ground under the agent) overrides it with its own rule.
        """
        return self.max_speed

    @property
    def step_length(self) -> float:
        """Metres the fastest agent covers in one env step (the scale of a steering decision)."""
        return self.max_speed * self.dt

    @property
    def dead(self) -> np.ndarray:
        """(N,) bool, True for casualties: health at 0."""
        return self.health <= 0.0

    @property
    def finished_ok(self) -> np.ndarray:
        """(N,) bool, True for agents that got out (an exit, the goal)."""
        return ~self.active & ~self.dead


def agents_fields(env: Any, exposure_key: str, velocities: np.ndarray | None) -> dict[str, Any]:
    """The :class:`AgentsView` fields of the walking env ``env`` (an unwrapped ``WalkingEnv``)."""
    layout = env.layout
    names = tuple(env.possible_agents)
    (success, success_status), (casualty, _) = env.outcomes
    weights = {term: float(getattr(env.config.rewards, term)) for term in env.reward_terms}
    dyn = env.config.dynamics
    return {
        "names": names,
        "index": MappingProxyType({name: i for i, name in enumerate(names)}),
        "column_ahead": read_only(np.asarray(layout.column_ahead, dtype=np.int64)),
        "group": read_only(np.asarray(layout.group, dtype=np.int64)),
        "rank": read_only(np.asarray(layout.rank, dtype=np.int64)),
        "spacing": env.follower_spacing,
        "spacing_range": tuple(float(x) for x in env.config.spawn.follower_spacing),
        "positions": env.positions,
        "health": env.health,
        "status": env.status,
        "active": env.active_mask,
        "velocities": velocities,
        "dt": float(dyn.dt),
        "max_speed": float(dyn.max_speed),
        "success_flag": success,
        "success_status": int(success_status),
        "casualty_flag": casualty,
        "exposure_key": exposure_key,
        "reward_weights": MappingProxyType(weights),
        "action_space": env.action_space,
        "set_planned_path": env.set_planned_path,
        "clock": lambda: env.time,
    }
