"""Benchmarks of the antmarch envs, and the registry ``antmarch bench --env NAME`` runs from.

``BENCHMARKS`` maps an env name to the function that benchmarks it (``"module:function"``,
imported only when that env is asked for). Each function takes ``runs``, ``steps_per_run``
and ``seed`` and returns one JSON-able dict; a new env needs one entry here.

The evacuation benchmark (``bench_evacuation``):
- ``jit_warmup_s``: the first construction, reset and step in this process (numba compiles, or
  loads its cache), and the first rgb_array frame.
- ``steps``: agent-steps/s through ``env.step`` with random actions, at 10, 100 and 1000
  agents. The actions are drawn, and each step's action dict built, outside the clock: what is
  timed is ``env.step`` (the env's work and the dicts it builds). Medians over ``runs`` runs of
  ``steps_per_run`` steps, each after a reset and one warm-up step.
- ``floor``: the same for a no-op ParallelEnv that only reads the actions and builds the
  dicts the way evacuation_v0 does: the cost of the PettingZoo API itself.
- ``peers``: MAgent2 battle_v4 (about 100 and 1000 agents) and MPE2 simple_spread_v3 (10 and
  100 agents) measured the same way in the same process, where installed (the ``bench``
  extra), with evacuation's ratio to each at the nearest agent count.
- ``render``: rgb_array frames/s at 1000 agents, medians over ``runs``.
- ``rss_mb``: peak resident memory once the 1000-agent env has run, before any peer.
"""

from __future__ import annotations

import importlib
import resource
import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from antmarch.envs.common.actions import ActionAdapter
from antmarch.envs.common.dicts import AgentDicts, LazyInfos

__all__ = ["BENCHMARKS", "DictFloorEnv", "bench_evacuation", "get_benchmark", "print_evacuation"]

BENCHMARKS: dict[str, str] = {
    "evacuation": "antmarch.agents.bench_envs:bench_evacuation",
    "mountain-march": "antmarch.agents.bench_march:bench_mountain_march",
}
PRINTERS: dict[str, str] = {
    "evacuation": "antmarch.agents.bench_envs:print_evacuation",
    "mountain-march": "antmarch.agents.bench_march:print_text",
}


def _load(spec: str) -> Callable:
    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


def get_benchmark(env: str) -> tuple[Callable[..., dict], Callable[[dict], None]]:
    """The (benchmark, printer) functions registered for ``env``."""
    if env not in BENCHMARKS:
        raise ValueError(f"--env: unknown env {env!r}; known: {', '.join(BENCHMARKS)}")
    return _load(BENCHMARKS[env]), _load(PRINTERS[env])


class DictFloorEnv(ParallelEnv):
    """A ParallelEnv that does nothing but read the actions and build the step's dicts."""

    metadata = {"name": "dict_floor", "render_modes": []}

    def __init__(self, agents: Sequence[str], obs_dim: int) -> None:
        self.possible_agents = list(agents)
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
        return self._dicts.observations(obs), LazyInfos(self.agents, dict)

    def step(self, actions):
        d = self._dicts
        act = self._adapter.to_array(actions, self.agents, d.index)
        n = len(self.agents)
        obs = np.zeros((n, self._obs_dim), np.float32)
        terms = np.zeros((n, 7))
        rewards = act[:, 0] + terms[:, 0]
        names = self.agents
        infos = LazyInfos(names, lambda: {a: {"rewards": {}} for a in names})
        return d.observations(obs), d.rewards(rewards), d.flags(None), d.flags(None), infos


def _agent_steps_per_s(
    env, seed: int, steps: int, sample: Callable[[np.random.Generator, int], Any]
) -> float:
    """Agent-steps/s of ``env.step`` over ``steps`` steps after a reset and a warm-up step.

    The actions are drawn before and their dict built outside the clock, so only ``env.step``
    (the env's own work and dict building) is timed.
    """
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n = len(env.agents)
    pool = [sample(rng, n) for _ in range(steps + 1)]
    env.step(dict(zip(env.agents, pool[0])))
    done = 0
    elapsed = 0.0
    for k in range(1, steps + 1):
        agents = env.agents
        if not agents:
            break
        actions = dict(zip(agents, pool[k][: len(agents)]))
        t0 = time.perf_counter()
        env.step(actions)
        elapsed += time.perf_counter() - t0
        done += len(agents)
    return done / elapsed


def _continuous(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32)


def _median_rate(make: Callable[[], Any], runs: int, steps: int, seed: int, sample=_continuous) -> dict:
    env = make()
    rates = [_agent_steps_per_s(env, seed + r, steps, sample) for r in range(runs)]
    n = len(env.possible_agents)
    env.close()
    return {"agents": n, "agent_steps_per_s": statistics.median(rates), "runs": rates}


def _layout(count: int) -> tuple[int, int]:
    """Groups of 10 (a leader and 9 followers), as in the default env."""
    return max(1, count // 10), min(9, count - 1)


def _peers(runs: int, steps: int, seed: int) -> dict:
    peers: dict[str, Any] = {}
    try:
        from magent2.environments import battle_v4
    except ImportError as exc:
        peers["magent2_battle_v4"] = {"installed": False, "reason": str(exc)}
    else:
        rows = []
        for map_size in (40, 112):  # 128 and 968 agents
            rows.append(
                _median_rate(
                    lambda ms=map_size: battle_v4.parallel_env(map_size=ms, max_cycles=10**9),
                    runs,
                    steps,
                    seed,
                    sample=lambda rng, n: rng.integers(0, 21, n).tolist(),
                )
            )
        peers["magent2_battle_v4"] = {"installed": True, "steps": rows}
    try:
        from mpe2 import simple_spread_v3
    except ImportError as exc:
        peers["mpe2_simple_spread_v3"] = {"installed": False, "reason": str(exc)}
    else:
        rows = []
        for n_agents, n_steps in ((10, steps), (100, max(5, steps // 20))):
            rows.append(
                _median_rate(
                    lambda n=n_agents: simple_spread_v3.parallel_env(
                        N=n, max_cycles=10**9, continuous_actions=True
                    ),
                    runs,
                    n_steps,
                    seed,
                    sample=lambda rng, n: rng.uniform(0.0, 1.0, (n, 5)).astype(np.float32),
                )
            )
        peers["mpe2_simple_spread_v3"] = {"installed": True, "steps": rows}
    return peers


def _ratios(ours: list[dict], peers: dict) -> list[dict]:
    out = []
    for name, peer in peers.items():
        for row in peer.get("steps", []):
            near = min(ours, key=lambda r: abs(np.log(r["agents"] / row["agents"])))
            out.append(
                {
                    "peer": name,
                    "peer_agents": row["agents"],
                    "evacuation_agents": near["agents"],
                    "ratio": near["agent_steps_per_s"] / row["agent_steps_per_s"],
                }
            )
    return out


def bench_evacuation(
    runs: int = 5,
    steps_per_run: int = 200,
    seed: int = 0,
    counts: Sequence[int] = (10, 100, 1000),
    frames: int = 100,
    render_size: int = 700,
    peers: bool = True,
) -> dict:
    """Run the evacuation benchmark; the module docstring says what each figure means."""
    if runs < 3 or steps_per_run < 1 or frames < 1 or not counts:
        raise ValueError("runs must be >= 3 (medians), steps_per_run and frames >= 1, counts non-empty")
    from antmarch.envs import evacuation_v0

    t0 = time.perf_counter()
    env = evacuation_v0.parallel_env(render_mode="rgb_array", render_size=render_size)
    env.reset(seed=seed)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    warm_env = time.perf_counter() - t0
    t0 = time.perf_counter()
    env.render()
    warm_frame = time.perf_counter() - t0
    env.close()

    steps, floor = [], []
    for count in counts:
        groups, followers = _layout(count)

        def make(g=groups, f=followers):
            return evacuation_v0.parallel_env(n_groups=g, n_followers=f, max_cycles=10**9)

        steps.append(_median_rate(make, runs, steps_per_run, seed))
        names = make().possible_agents
        obs_dim = evacuation_v0.parallel_env().observation_space("leader_0").shape[0]
        floor.append(_median_rate(lambda n=names, d=obs_dim: DictFloorEnv(n, d), runs, steps_per_run, seed))
    for row, f in zip(steps, floor):
        row["steps_per_s"] = row["agent_steps_per_s"] / row["agents"]
        row["share_of_floor"] = row["agent_steps_per_s"] / f["agent_steps_per_s"]

    groups, followers = _layout(counts[-1])
    env = evacuation_v0.parallel_env(
        n_groups=groups, n_followers=followers, render_mode="rgb_array", render_size=render_size
    )
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        env.step(dict(zip(env.agents, _continuous(rng, len(env.agents)))))
    shape = env.render().shape  # the background is drawn once per reset
    rates = []
    for _ in range(runs):
        t0 = time.perf_counter()
        for _ in range(frames):
            env.render()
        rates.append(frames / (time.perf_counter() - t0))
    render = {
        "agents": len(env.possible_agents),
        "shape": list(shape),
        "frames_per_s": statistics.median(rates),
        "runs": rates,
    }
    env.close()
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    result = {
        "env": "evacuation",
        "scene": "station",
        "jit_warmup_s": {"env": warm_env, "first_frame": warm_frame},
        "runs": runs,
        "steps_per_run": steps_per_run,
        "steps": steps,
        "floor": floor,
        "render": render,
        "rss_mb": rss_mb,
        "goals": {
            "agent_steps_per_s_at_1000": 1_000_000,
            "steps_per_s_at_10": 30_000,
            "frames_per_s_at_1000": 300,
            "rss_mb_at_1000": 200,
            "ratio_to_magent2": 2.0,
        },
    }
    if peers:
        result["peers"] = _peers(runs, steps_per_run, seed)
        result["ratios"] = _ratios(steps, result["peers"])
    return result


def print_evacuation(result: dict, args: Any = None) -> None:
    """The evacuation benchmark as a table."""
    w = result["jit_warmup_s"]
    print(
        f"evacuation_v0 on {result['scene']}: JIT warm-up {w['env']:.2f} s, first frame {w['first_frame']:.2f} s "
        f"(medians of {result['runs']} runs of {result['steps_per_run']} steps)"
    )
    print(f"{'agents':>7} {'agent-steps/s':>14} {'steps/s':>10} {'API floor':>14} {'of floor':>9}")
    for row, f in zip(result["steps"], result["floor"]):
        print(
            f"{row['agents']:>7} {row['agent_steps_per_s']:>14,.0f} {row['steps_per_s']:>10,.0f} "
            f"{f['agent_steps_per_s']:>14,.0f} {row['share_of_floor']:>8.0%}"
        )
    for name, peer in result.get("peers", {}).items():
        if not peer["installed"]:
            print(f"{name}: not installed ({peer['reason']})")
            continue
        for row in peer["steps"]:
            print(f"{name:>22} {row['agents']:>5} agents {row['agent_steps_per_s']:>14,.0f} agent-steps/s")
    for r in result.get("ratios", []):
        print(
            f"evacuation at {r['evacuation_agents']} / {r['peer']} at {r['peer_agents']} agents: {r['ratio']:.2f}x"
        )
    r = result["render"]
    print(
        f"rgb_array at {r['agents']} agents, {r['shape'][1]}x{r['shape'][0]}: {r['frames_per_s']:,.0f} frames/s"
    )
    print(f"peak RSS {result['rss_mb']:.0f} MB")
