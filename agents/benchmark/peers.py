"""What an env's rates are measured against in ``antmarch bench``: the PettingZoo API's floor
(:class:`DictFloorEnv`, an env that only reads the actions and builds the dicts) and the peers,
MAgent2 battle_v4 and MPE2 simple_spread_v4 where installed (the ``bench`` extra), measured with
the same consuming loop (:mod:`antmarch.agents.benchmark.loops`) in the same process."""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from antmarch.agents.benchmark.loops import agent_steps_per_s, continuous, median_rate
from antmarch.envs.common.actions import ActionAdapter
from antmarch.envs.common.dicts import AgentDicts

__all__ = ["DictFloorEnv", "head_to_head", "peer_ratios", "peer_rates"]


class DictFloorEnv(ParallelEnv):
    """A ParallelEnv that does nothing but read the actions and build the step's dicts."""

    metadata = {"name": "dict_floor", "render_modes": []}

    def __init__(self, agents: Sequence[str], obs_dim: int, n_info: int = 2) -> None:
        self.possible_agents = list(agents)
        self._info_keys = tuple(f"info_{k}" for k in range(n_info))  # flags, as the lean infos
        self._adapter = ActionAdapter(True)
        self._dicts = AgentDicts()
        self._obs_dim = obs_dim
        self._obs_space = spaces.Box(-1.0, 1.0, (obs_dim,), np.float32)
        self._act_space = self._adapter.new_space()

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        self._dicts.set_agents(self.agents)
        obs = np.zeros((len(self.agents), self._obs_dim), np.float32)
        infos = self._dicts.lean_infos(self._info_keys, None)
        return self._dicts.observations(obs), infos

    def step(self, actions):
        d = self._dicts
        act = self._adapter.to_array(actions, self.agents, d.index)
        n = len(self.agents)
        obs = d.new_observations(self._obs_dim)
        obs[:] = 0.0
        rewards = act[:, 0] + np.zeros(n)
        infos = d.lean_infos(self._info_keys, None)
        return d.observations(obs), d.rewards(rewards), d.flags(None), d.flags(None), infos


def peer_rates(runs: int, steps: int, seed: int) -> dict:
    """Each peer's rates (:func:`~antmarch.agents.benchmark.loops.median_rate`) at two sizes: MAgent2
    battle_v4 at 128 and 968 agents, MPE2 simple_spread_v4 at 10 and 100; a peer not installed
    is reported as such, with the reason."""
    peers: dict[str, Any] = {}
    try:
        from magent2.environments import battle_v4
    except ImportError as exc:
        peers["magent2_battle_v4"] = {"installed": False, "reason": str(exc)}
    else:
        rows = []
        for map_size in (40, 112):  # 128 and 968 agents
            rows.append(
                median_rate(
                    lambda ms=map_size: battle_v4.parallel_env(map_size=ms, max_cycles=10**9),
                    runs,
                    steps,
                    seed,
                    sample=lambda rng, n: rng.integers(0, 21, n).tolist(),
                )
            )
        peers["magent2_battle_v4"] = {"installed": True, "steps": rows}
    try:
        from mpe2 import simple_spread_v4 as simple_spread
    except ImportError as exc:
        peers["mpe2_simple_spread_v4"] = {"installed": False, "reason": str(exc)}
    else:
        rows = []
        for n_agents, n_steps in ((10, steps), (100, max(5, steps // 20))):
            rows.append(
                median_rate(
                    lambda n=n_agents: simple_spread.parallel_env(
                        N=n, max_cycles=10**9, continuous_actions=True
                    ),
                    runs,
                    n_steps,
                    seed,
                    sample=lambda rng, n: rng.uniform(0.0, 1.0, (n, 5)).astype(np.float32),
                )
            )
        peers["mpe2_simple_spread_v4"] = {"installed": True, "steps": rows}
    return peers


def head_to_head(make_ours: Callable[[], Any], runs: int, steps: int, seed: int) -> dict | None:
    """Ours at the largest count against MAgent2 battle_v4 at 968 agents, their runs alternating.

    A shared machine's load drifts over a benchmark; alternating the two envs run by run puts
    both under the same load, so their ratio holds better than that of figures taken minutes apart.
    """
    try:
        from magent2.environments import battle_v4
    except ImportError:
        return None
    ours, peer = make_ours(), battle_v4.parallel_env(map_size=112, max_cycles=10**9)
    discrete = lambda rng, n: rng.integers(0, 21, n).tolist()  # noqa: E731
    a, b = [], []
    for r in range(runs):
        a.append(agent_steps_per_s(ours, seed + r, steps, continuous))
        b.append(agent_steps_per_s(peer, seed + r, steps, discrete))
    out = {
        "agents": len(ours.possible_agents),
        "peer": "magent2_battle_v4",
        "peer_agents": len(peer.possible_agents),
    }
    for k, name in ((0, "consuming"), (1, "step_only")):
        ratios = [x[k] / y[k] for x, y in zip(a, b)]
        out[name] = {"ratio": statistics.median(ratios), "runs": ratios}
    ours.close()
    peer.close()
    return out


def peer_ratios(ours: list[dict], peers: dict) -> list[dict]:
    """Ours over each peer's row, both loops, the env's row taken at the agent count nearest the
    peer's (on a log scale)."""
    out = []
    for name, peer in peers.items():
        for row in peer.get("steps", []):
            near = min(ours, key=lambda r: abs(np.log(r["agents"] / row["agents"])))
            out.append(
                {
                    "peer": name,
                    "peer_agents": row["agents"],
                    "env_agents": near["agents"],
                    "ratio": near["agent_steps_per_s"] / row["agent_steps_per_s"],
                    "step_only_ratio": near["step_only_agent_steps_per_s"]
                    / row["step_only_agent_steps_per_s"],
                }
            )
    return out
