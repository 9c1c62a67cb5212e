"""Helpers for testing any antmarch parallel env: seeded rollouts, their digests, pickling.

A rollout takes its actions from its own generator (seeded apart from the env), so two runs
of the same env, seed and length must give the same trace; the digest of a trace is a
sha256 over every observation, reward, flag and info, so a run in another process can be
compared by one string.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import json
import os
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

TESTS_DIR = Path(__file__).resolve().parent


def random_actions(env: Any, rng: np.random.Generator) -> dict:
    """One action per live agent, from ``rng`` (not from the spaces' own generators)."""
    agents = env.agents
    space = env.action_space(agents[0])
    if hasattr(space, "n"):
        return dict(zip(agents, rng.integers(0, space.n, len(agents)).tolist()))
    values = rng.uniform(-1.0, 1.0, (len(agents), 2)).astype(np.float32)
    return dict(zip(agents, values))


def _jsonable(obj: Any):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(type(obj).__name__)


class Trace:
    """Accumulates the digest of a rollout, and keeps the raw steps for error messages."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()
        self.steps = 0

    def add_obs(self, agents: list[str], obs: dict) -> None:
        self._h.update(json.dumps(agents).encode())
        for a in agents:
            self._h.update(np.ascontiguousarray(obs[a]).tobytes())

    def add_step(self, obs, rewards, terms, truncs, infos) -> None:
        agents = list(obs)
        self.add_obs(agents, obs)
        self._h.update(np.array([rewards[a] for a in agents], dtype=np.float64).tobytes())
        self._h.update(json.dumps([[terms[a], truncs[a]] for a in agents]).encode())
        self._h.update(json.dumps({a: infos[a] for a in agents}, sort_keys=True, default=_jsonable).encode())
        self.steps += 1

    def add_info_table(self, env: Any) -> None:
        """Every info key of every agent, whatever the env's ``infos`` setting puts in the dicts."""
        u = env.unwrapped
        if hasattr(u, "step_info_values"):
            self._h.update(np.ascontiguousarray(u.step_info_indices).tobytes())
            self._h.update(np.ascontiguousarray(u.step_info_values).tobytes())

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def rollout_digest(
    env_fn: Callable[[], Any],
    seed: int,
    steps: int,
    policy: Callable[[Any, np.random.Generator], dict] = random_actions,
) -> str:
    """Digest of ``steps`` steps (or until no agent is left) from ``reset(seed=seed)``."""
    env = env_fn()
    rng = np.random.default_rng(seed + 1_000_003)
    obs, infos = env.reset(seed=seed)
    trace = Trace()
    trace.add_obs(list(obs), obs)
    trace._h.update(json.dumps(dict(infos), sort_keys=True, default=_jsonable).encode())
    trace.add_info_table(env)
    for _ in range(steps):
        if not env.agents:
            break
        trace.add_step(*env.step(policy(env, rng)))
        trace.add_info_table(env)
    env.close()
    return trace.hexdigest()


def digest_in_subprocess(module: str, kwargs: dict, seed: int, steps: int) -> str:
    """``rollout_digest`` of ``module.parallel_env(**kwargs)`` run in a fresh Python process."""
    code = (
        "import json, sys, importlib\n"
        f"sys.path.insert(0, {str(TESTS_DIR)!r})\n"
        "from env_helpers import rollout_digest\n"
        f"m = importlib.import_module({module!r})\n"
        f"kw = json.loads({json.dumps(kwargs)!r})\n"
        f"print(rollout_digest(lambda: m.parallel_env(**kw), {seed}, {steps}))\n"
    )
    env = dict(os.environ, PYTHONHASHSEED="12345")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def digest_here(module: str, kwargs: dict, seed: int, steps: int) -> str:
    m = importlib.import_module(module)
    return rollout_digest(lambda: m.parallel_env(**kwargs), seed, steps)


def assert_pickle_roundtrip(env: Any, seed: int, steps: int) -> None:
    """Pickle a stepped env; the copy and the original then step identically."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(steps):
        env.step(random_actions(env, rng))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.agents == env.agents
    for _ in range(steps):
        if not env.agents:
            break
        actions = random_actions(env, rng)
        a = env.step(actions)
        b = clone.step(actions)
        for x, y in zip(a[:4], b[:4]):
            assert x.keys() == y.keys()
            for k in x:
                np.testing.assert_array_equal(np.asarray(x[k]), np.asarray(y[k]))
        assert dict(a[4]) == dict(b[4])


def assert_step_arrays_is_step(make_env: Callable[[], Any], seed: int, steps: int) -> None:
    """``step_arrays`` gives what ``step`` gives, in the order of ``env.agents``, and checks actions."""
    a, b = make_env(), make_env()
    a.reset(seed=seed)
    b.reset(seed=seed)
    rng = np.random.default_rng(seed)
    finished = 0
    for _ in range(steps):
        if not a.agents:
            break
        acts = rng.uniform(-1, 1, (len(a.agents), 2)).astype(np.float32)
        names = list(a.agents)
        obs, rewards, terms, truncs, _ = a.step(dict(zip(names, acts)))
        obs2, rewards2, terms2, trunc2 = b.unwrapped.step_arrays(acts)
        np.testing.assert_array_equal(np.array([obs[n] for n in names]), obs2)
        np.testing.assert_array_equal(np.array([rewards[n] for n in names]), rewards2)
        assert [terms[n] for n in names] == terms2.tolist() and trunc2 == any(truncs.values())
        assert a.agents == b.agents
        finished += int(terms2.sum())
    assert finished > 0, "no agent finished: the retiring of agents went untested"
    c = make_env()
    c.reset(seed=seed)
    with pytest.raises(ValueError, match="shape"):
        c.unwrapped.step_arrays(np.zeros((len(c.agents) + 1, 2)))
    bad = np.zeros((len(c.agents), 2))
    bad[-1, 1] = np.nan
    with pytest.raises(ValueError, match=c.agents[-1]):
        c.unwrapped.step_arrays(bad)


def assert_last_step_flags(
    make_env: Callable[[int], Any], policy: Callable[[Any, dict], dict], seed: int, limit: int
) -> None:
    """At ``max_cycles`` every agent is truncated, and one that finishes on that step is terminated too.

    So ``all(truncations.values())`` marks the end (what RLlib reads as ``__all__``). After it a
    step returns five empty dicts, ignoring actions for the finished agents; an unknown name
    still raises. ``make_env(max_cycles)`` builds the env and ``policy(env, obs)`` gives
    deterministic actions: a first run finds the step k on which some agent first finishes,
    and a run with ``max_cycles = k`` checks the flags of that last step.
    """
    env = make_env(limit)
    obs, _ = env.reset(seed=seed)
    k = 0
    while True:
        k += 1
        assert k <= limit, f"no agent finished within {limit} steps"
        obs, _, terms, _, _ = env.step(policy(env, obs))
        if any(terms.values()):
            break
    env = make_env(k)
    obs, _ = env.reset(seed=seed)
    for _ in range(k):
        live = list(env.agents)
        obs, _, terms, truncs, _ = env.step(policy(env, obs))
    assert env.agents == [] and set(terms) == set(live) == set(truncs)
    finished = {a for a in live if terms[a]}
    walking = set(live) - finished
    assert finished and walking, (finished, walking)
    assert all(truncs.values()), "every agent of the last step is truncated"
    assert not any(terms[a] for a in walking)
    time = env.unwrapped.time
    last_actions = {a: env.action_space(a).sample() for a in live}
    assert env.step(last_actions) == ({}, {}, {}, {}, {})
    assert env.unwrapped.time == time, "a step after the end does nothing"
    with pytest.raises(ValueError, match="unknown agent 'leader_99'"):
        env.step({"leader_99": last_actions[live[0]]})


def assert_finished_agents_actions_are_ignored(
    make_env: Callable[[], Any], policy: Callable[[Any, dict], dict], seed: int, limit: int
) -> None:
    """Once an agent has finished, an action for it is dropped, not refused (TorchRL sends them).

    ``policy(env, obs)`` must make some agent finish within ``limit`` steps while others walk.
    """
    env = make_env()
    obs, _ = env.reset(seed=seed)
    for _ in range(limit):
        obs, _, terms, _, _ = env.step(policy(env, obs))
        if any(terms.values()) and env.agents:
            break
    gone = set(env.possible_agents) - set(env.agents)
    assert gone and env.agents, "no agent finished while others walked"
    live = list(env.agents)
    actions = {a: env.action_space(a).sample() for a in env.possible_agents}
    obs, rewards, *_ = env.step(actions)
    assert list(obs) == live and list(rewards) == live


def assert_infos_are_flat(env: Any, infos: dict, rewards: dict) -> None:
    """Every info holds flat numbers (floats, and bools for the outcome flags), the reward terms
    as ``reward_<term>`` keys summing to the reward, and behaves as a plain dict."""
    u = env.unwrapped
    keys = [f"reward_{t}" for t in u.reward_terms]
    flags = [name for name, _ in u.outcomes]
    assert list(u.info_keys) == keys + flags + [k for k, _ in u.info_metrics]
    terms = u.step_reward_terms
    assert terms.shape == (len(rewards), len(u.reward_terms)) and not terms.flags.writeable
    for row, agent in enumerate(rewards):
        info = infos[agent]
        assert list(info) == list(u.info_keys)
        for key, value in info.items():
            assert type(value) is (bool if key in flags else float), (key, value)
        assert sum(info[k] for k in keys) == pytest.approx(rewards[agent], abs=1e-9)
        np.testing.assert_allclose([info[k] for k in keys], terms[row], rtol=0, atol=0)
    agent = next(iter(infos))
    info = infos[agent]
    plain = dict(info)
    assert type(plain) is dict and plain == info and info.copy() == plain and {**info} == plain
    assert copy.copy(info) == plain and copy.deepcopy(info) == plain
    assert pickle.loads(pickle.dumps(info)) == plain and type(pickle.loads(pickle.dumps(info))) is dict
    assert json.loads(json.dumps(plain)) == plain
    assert pickle.loads(pickle.dumps(infos)) == {a: dict(v) for a, v in infos.items()}
    # A caller may add keys (SuperSuit adds terminal_observation); the env's own stay put.
    info["terminal_observation"] = np.zeros(2)
    assert "terminal_observation" in info and len(info) == len(u.info_keys) + 1
    assert isinstance(info, dict) and all(isinstance(v, dict) for v in infos.values())
    with pytest.raises(KeyError):
        info["no_such_key"]


# Bad actions of each kind, with what the error says besides the agent's name.
BAD_CONTINUOUS = [
    (np.array([np.nan, 0.0], dtype=np.float32), "finite"),
    (np.array([0.1, 0.2, 0.3], dtype=np.float32), "Box"),
    (np.array([1.5, 0.0], dtype=np.float32), "outside"),
    (0.5, "Box"),
    ("north", "Box"),
]
BAD_DISCRETE = [9, -1, 2.0, 1.5, np.array([1, 2]), None, "3"]


def assert_bad_actions_are_refused(make_env: Callable[..., Any]) -> None:
    """Every kind of bad action raises a ValueError that names the agent, and nothing moves.

    ``make_env(continuous_actions=...)`` builds an env of at least two agents.
    """
    env = make_env(continuous_actions=True)
    env.reset(seed=0)
    u = env.unwrapped
    before = u.positions.copy()
    victim = env.agents[-1]
    zeros = {a: np.zeros(2, dtype=np.float32) for a in env.agents}
    for bad, message in BAD_CONTINUOUS:
        with pytest.raises(ValueError, match=rf"{victim}.*{message}|{message}.*{victim}"):
            env.step({**zeros, victim: bad})
    # lengths that add up to two per agent are still the wrong shape, for the first of them
    first = env.agents[0]
    with pytest.raises(ValueError, match=rf"{first}.*Box"):
        env.step({**zeros, first: np.array([0.1], np.float32), victim: np.array([0.1, 0.2, 0.3], np.float32)})
    with pytest.raises(ValueError, match="unknown agent 'leader_99'"):
        env.step({**zeros, "leader_99": np.zeros(2, dtype=np.float32)})
    missing = dict(zeros)
    del missing[victim]
    with pytest.raises(ValueError, match=f"no action for agent '{victim}'"):
        env.step(missing)
    with pytest.raises(ValueError, match="dict"):
        env.step([np.zeros(2)] * len(env.agents))
    for space in (env.action_space, env.observation_space):
        with pytest.raises(ValueError, match="unknown agent 'sniper_0'"):
            space("sniper_0")
    # The checks come before the step.
    np.testing.assert_array_equal(u.positions, before)
    assert u.time == 0.0
    env = make_env(continuous_actions=False)
    env.reset(seed=0)
    for bad in BAD_DISCRETE:
        with pytest.raises(ValueError, match=victim):
            env.step({**dict.fromkeys(env.agents, 0), victim: bad})
