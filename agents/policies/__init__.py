"""Policies that drive the agents of the antmarch envs.

- :class:`ACOLeader`: the paper's leader; plans with an ant colony and steers along the route.
- :class:`ScriptedFollower`: walks the breadcrumb trail of the agent ahead at its spacing.
- Baselines: :class:`RandomPolicy`, :class:`GreedyPolicy`, :class:`DistanceFieldPolicy`,
  :class:`IndependentPlanners` (every agent plans; no leader).

Every policy has ``reset(env, seed=None)`` and ``act_batch(agents, observations) -> actions``.
It reads the env only through the env's view, ``env.unwrapped.view()``
(:mod:`antmarch.envs.common.view`); what differs between the envs is one task per env
(:mod:`antmarch.envs.common.planning`).
:class:`antmarch.agents.team.Team` maps agent-name patterns to them.
"""

from antmarch.agents.policies.base import Policy, to_actions
from antmarch.agents.policies.baselines import (
    DistanceFieldPolicy,
    GreedyPolicy,
    IndependentPlanners,
    RandomPolicy,
)
from antmarch.agents.policies.followers import ScriptedFollower
from antmarch.agents.policies.leaders import ACOLeader, RoutePlanner

__all__ = [
    "ACOLeader",
    "DistanceFieldPolicy",
    "GreedyPolicy",
    "IndependentPlanners",
    "Policy",
    "RandomPolicy",
    "RoutePlanner",
    "ScriptedFollower",
    "to_actions",
]
