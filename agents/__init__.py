"""antmarch.agents: the policies that drive the envs, how to run and measure them, and the CLI.

Rooms:

- :mod:`antmarch.agents.policies`: leaders (:class:`ACOLeader`), followers and baselines;
- :mod:`antmarch.agents.team`: :class:`Team` (agent-name patterns -> policies) and
  :class:`ScriptedAgents` (a ParallelEnv wrapper that drives some agents itself);
- :mod:`antmarch.agents.evaluation`: :func:`compare`, metrics, executors, scenarios;
- :mod:`antmarch.agents.rl`: the RL library adapters (extra ``rl``);
- :mod:`antmarch.agents.benchmark`: the envs' and the crowd's benchmarks (``antmarch bench``);
- :mod:`antmarch.agents.replay`: the Web3D replay (:class:`ReplayRecorder`);
- :mod:`antmarch.agents.plots` and :mod:`antmarch.agents.output`: figures, files and animations;
- :mod:`antmarch.agents.cli`: the ``antmarch`` command, which parses and prints.

The names below are imported on first use, so ``import antmarch.agents`` stays cheap and
the RL entry points do not import torch until they are called.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "ACOLeader": "antmarch.agents.policies",
    "DistanceFieldPolicy": "antmarch.agents.policies",
    "GreedyPolicy": "antmarch.agents.policies",
    "IndependentPlanners": "antmarch.agents.policies",
    "Policy": "antmarch.agents.policies",
    "RandomPolicy": "antmarch.agents.policies",
    "RoutePlanner": "antmarch.agents.policies",
    "ScriptedFollower": "antmarch.agents.policies",
    "Team": "antmarch.agents.team",
    "ScriptedAgents": "antmarch.agents.team",
    "compare": "antmarch.agents.evaluation.compare",
    "run_episode": "antmarch.agents.evaluation.compare",
    "make_env": "antmarch.agents.evaluation.compare",
    "train_ppo": "antmarch.agents.rl",
    "make_vec_env": "antmarch.agents.rl",
    "PPOPolicy": "antmarch.agents.rl",
    "InputError": "antmarch.planners.errors",
    "ReplayRecorder": "antmarch.agents.replay",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'antmarch.agents' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
