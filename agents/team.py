"""Teams of policies, and the wrapper that drives some agents inside the env.

``Team({"leader_*": ACOLeader(), "follower_*": ScriptedFollower()})`` maps agent-name patterns
(``fnmatch``, first match wins) to policies. Each step it hands every policy the live agents it
drives, with their stacked observations (None for a policy whose ``reads_observations`` is
False), in one call, so a policy can vectorise over them.

``ScriptedAgents(env, {pattern: policy})`` is a PettingZoo ParallelEnv: the agents matching a
pattern are driven by their policy inside ``step``, the others are exposed to the caller (an RL
trainer). So one can train only the leaders, or only the followers, with the rest scripted.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping
from typing import Any

import numpy as np
from pettingzoo.utils.env import ParallelEnv

from antmarch.planners.errors import InputError

__all__ = ["ScriptedAgents", "Team"]


class Team:
    """Agent-name patterns -> policies; turns observations into one action dict."""

    def __init__(self, policies: Mapping[str, Any]) -> None:
        if not isinstance(policies, Mapping) or not policies:
            raise InputError(f"policies: expected a non-empty dict pattern -> policy, got {policies!r}")
        for pattern, policy in policies.items():
            if not isinstance(pattern, str):
                raise InputError(f"policies: pattern {pattern!r} must be a string")
            for method in ("reset", "act_batch"):
                if not callable(getattr(policy, method, None)):
                    raise InputError(f"policies[{pattern!r}]: {type(policy).__name__} has no {method}()")
        self.patterns = list(policies)
        self.policies = list(policies.values())
        self._cache: dict[tuple[str, ...], list[list[str]]] = {}
        self.env: Any = None

    def __repr__(self) -> str:
        inner = ", ".join(f"{p!r}: {type(q).__name__}" for p, q in zip(self.patterns, self.policies))
        return f"Team({{{inner}}})"

    def match(self, agent: str) -> int | None:
        """Index of the first pattern that matches ``agent``, or None."""
        for k, pattern in enumerate(self.patterns):
            if fnmatch.fnmatchcase(agent, pattern):
                return k
        return None

    def covers(self, agent: str) -> bool:
        return self.match(agent) is not None

    def reset(self, env: Any, seed: int | None = None) -> None:
        """Start an episode: each distinct policy is reset with its own seed drawn from ``seed``."""
        unique = list({id(p): p for p in self.policies}.values())
        seeds = (
            np.random.SeedSequence(seed).generate_state(len(unique))
            if seed is not None
            else [None] * len(unique)
        )
        for policy, s in zip(unique, seeds):
            policy.reset(env, seed=None if s is None else int(s))
        self._cache.clear()
        self.env = env

    def _split(self, agents: list[str]) -> list[list[str]]:
        key = tuple(agents)
        groups = self._cache.get(key)
        if groups is None:
            groups = [[] for _ in self.policies]
            for agent in agents:
                k = self.match(agent)
                if k is None:
                    raise InputError(
                        f"agents: no policy pattern matches agent {agent!r} (patterns {self.patterns})"
                    )
                groups[k].append(agent)
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = groups
        return groups

    def actions(self, observations: Mapping[str, Any], agents: list[str] | None = None) -> dict[str, Any]:
        """The action of every agent in ``agents``; default the live ``env.agents`` of the env
        the team was reset on (a step's observations also hold the agents that just finished)."""
        if self.env is None:
            raise RuntimeError(
                "Team.actions: call team.reset(env, seed=...) first; the policies plan on the env's world"
            )
        agents = self.env.agents if agents is None else agents
        if not isinstance(agents, list | tuple):
            agents = list(agents)  # read twice below: once to split, once for the order
        out: dict[str, Any] = {}
        for policy, names in zip(self.policies, self._split(agents)):
            if not names:
                continue
            obs = (
                np.stack([np.asarray(observations[a]) for a in names])
                if getattr(policy, "reads_observations", True)
                else None
            )
            acts = policy.act_batch(names, obs)
            if len(names) == len(agents):  # one policy drives them all, in their order
                return dict(zip(agents, acts))
            out.update(zip(names, acts))
        return {a: out[a] for a in agents}

    def __call__(self, observations: Mapping[str, Any], agents: list[str] | None = None) -> dict[str, Any]:
        """``team(observations)`` is ``team.actions(observations)``."""
        return self.actions(observations, agents)

    @property
    def planning_cpu_s(self) -> float:
        """CPU seconds the team's policies spent planning this episode."""
        unique = {id(p): p for p in self.policies}.values()
        return float(sum(getattr(getattr(p, "clock", None), "cpu_s", 0.0) for p in unique))

    @property
    def planning_calls(self) -> int:
        unique = {id(p): p for p in self.policies}.values()
        return int(sum(getattr(getattr(p, "clock", None), "calls", 0) for p in unique))


class ScriptedAgents(ParallelEnv):
    """A ParallelEnv whose matching agents are driven inside by policies; the rest are exposed.

    env: a PettingZoo ParallelEnv (an antmarch env).
    policies: ``{pattern: policy}`` for the scripted agents (see :class:`Team`).
    seed: the policies' seed when ``reset`` gets none; a reset with ``seed`` reseeds them too.

    It keeps the env's conventions for its exposed agents: actions for exposed agents that have
    finished are ignored (a scripted or unknown name raises); once no exposed agent is left the
    episode is over for the caller, and a further ``step`` returns five empty dicts without
    moving the scripted agents; ``render`` accepts and ignores a mode argument.
    """

    def __init__(self, env: ParallelEnv, policies: Mapping[str, Any] | Team, seed: int | None = 0) -> None:
        self.env = env
        self.team = policies if isinstance(policies, Team) else Team(policies)
        self.possible_agents = [a for a in env.possible_agents if not self.team.covers(a)]
        self.scripted_agents = [a for a in env.possible_agents if self.team.covers(a)]
        if not self.possible_agents:
            raise InputError(
                f"policies: the patterns {self.team.patterns} cover every agent; none is left to expose"
            )
        self._scripted = frozenset(self.scripted_agents)
        self._exposed = frozenset(self.possible_agents)
        self.metadata = dict(getattr(env, "metadata", {}))
        self.metadata["name"] = f"scripted_{self.metadata.get('name', 'env')}"
        self.render_mode = getattr(env, "render_mode", None)
        self.agents: list[str] = []
        self._live: set[str] = set()
        self._env_agents: list[str] | None = None  # the env's agents list the two below were made from
        self._scripted_live: list[str] = []
        self._seed = seed
        self._episode = 0
        self._obs: Mapping[str, Any] = {}

    @property
    def unwrapped(self):
        return self.env.unwrapped

    def observation_space(self, agent: str):
        return self.env.observation_space(agent)

    def action_space(self, agent: str):
        return self.env.action_space(agent)

    def _set_agents(self) -> None:
        env_agents = self.env.agents
        if env_agents is self._env_agents:  # the env replaces its list only when agents finish
            return
        scripted = self._scripted
        self._env_agents = env_agents
        self.agents = [a for a in env_agents if a not in scripted]
        self._scripted_live = [a for a in env_agents if a in scripted]
        self._live = set(self.agents)

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        if seed is not None:
            policy_seed = seed
        else:
            policy_seed = None if self._seed is None else self._seed + self._episode
        self._episode += 1
        self.team.reset(self.env, seed=policy_seed)
        self._obs = obs
        self._env_agents = None
        self._set_agents()
        return {a: obs[a] for a in self.agents}, {a: infos[a] for a in self.agents}

    def _exposed_actions(self, actions: Mapping[str, Any]) -> Mapping[str, Any]:
        """``actions`` without those of finished exposed agents; ValueError for any other stranger."""
        if not isinstance(actions, Mapping):
            raise InputError(f"actions: expected a dict agent -> action, got {type(actions).__name__}")
        live = self._live
        if len(actions) == len(live) and all(a in live for a in actions):
            return actions
        for agent in actions:
            if agent not in live and agent not in self._exposed:
                why = "scripted by the policies" if agent in self._scripted else "not an agent of the env"
                raise InputError(
                    f"actions: unknown agent {agent!r} ({why}, not exposed by {self.metadata['name']})"
                )
        kept = {a: v for a, v in actions.items() if a in live}
        if len(kept) != len(live):
            missing = next(a for a in self.agents if a not in kept)
            raise InputError(f"actions: no action for agent {missing!r}")
        return kept

    def step(self, actions: Mapping[str, Any]):
        actions = self._exposed_actions(actions)
        if not self.agents:
            return {}, {}, {}, {}, {}
        returned = self.agents
        env_agents = self.env.agents
        if len(env_agents) == len(returned):
            all_actions = actions
        else:
            # the env reads its actions by name; given in its own order (as leaders then
            # followers usually are) it takes them in one pass
            all_actions = dict(actions)
            all_actions.update(self.team.actions(self._obs, self._scripted_live))
        obs, rewards, terms, truncs, infos = self.env.step(all_actions)
        self._obs = obs
        self._set_agents()
        out: tuple[dict, dict, dict, dict, dict] = ({}, {}, {}, {}, {})
        o, r, te, tr, inf = out
        for a in returned:  # one pass for the five dicts (usually a few agents of many)
            o[a] = obs[a]
            r[a] = rewards[a]
            te[a] = terms[a]
            tr[a] = truncs[a]
            inf[a] = infos[a]
        return out

    def render(self, mode: str | None = None):
        """The env's frame; ``mode`` is accepted (RLlib passes one) and ignored."""
        return self.env.render()

    def close(self):
        return self.env.close()

    def state(self):
        return self.env.state()
