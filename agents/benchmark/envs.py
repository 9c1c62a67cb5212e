"""Benchmarks of the antmarch envs: ``antmarch bench --env NAME`` measures any registered env.

What an env is measured on (its agent layouts, views, goals, frame size, extra keyword
arguments) is its registry entry's ``bench`` (:class:`~antmarch.envs.registry.BenchDefaults`);
:func:`get_benchmark` reads it and returns the function that runs :func:`bench_env` on the
env, with ``runs``, ``steps_per_run``, ``seed`` and ``counts``. The dict it returns is what
:func:`~antmarch.agents.benchmark.report.print_table` prints. A new env needs nothing here.

The figures (``bench_env``):
- ``consumers``: the headline: agent-steps/s of the env at the largest count and of MAgent2
  battle_v4 (968 agents, where installed and ``peers``) under the four consuming loops of
  :data:`~antmarch.agents.benchmark.consumers.CONSUMERS` (step only, SB3-like, every info key
  read, the step's dicts kept), runs alternating, the medians and their ratios, and the load
  average before and after (:func:`~antmarch.agents.benchmark.consumers.consumer_loops`); with
  a peer, each consumer's ``step_us_for_goal``, the env.step (µs) its goal needs
  (:func:`~antmarch.agents.benchmark.consumers.add_step_budgets`).
- ``jit_warmup_s``: the first construction, reset and step in this process (numba compiles, or
  loads its cache), and the first rgb_array frame of each view.
- ``steps``: agent-steps/s of the **consuming loop** with random actions, at 10, 100 and 1000
  agents: ``env.step``, then what a training loop does with its result (what SuperSuit's vector
  env does): the observations stacked into one array over ``possible_agents`` (zeros for agents
  that have left), and the rewards, terminations, truncations and every agent's info fetched for
  each possible agent (the infos are fetched, not read key by key). ``agent_steps_per_s`` is that
  loop; ``step_only_agent_steps_per_s``, timed in the same loop, is ``env.step`` alone. The
  actions are drawn, and each step's action dict built, outside the clock. Medians over ``runs``
  runs of ``steps_per_run`` steps, each after a reset and one warm-up step.
- ``floor``: the same for a no-op ParallelEnv with the env's agents, observation size and lean
  info keys that only reads the actions and builds the dicts the way the envs do: the cost of the
  PettingZoo API itself.
- ``peers``: MAgent2 battle_v4 (about 100 and 1000 agents) and MPE2 simple_spread_v4 (10 and
  100 agents) measured the same way (the same consuming loop, and step-only) in the same
  process, where installed (the ``bench`` extra), with the env's ratio to each at the nearest
  agent count, for both loops. ``head_to_head``: the env at the largest count and battle_v4 at
  968 agents with their runs alternating, the median of the per-run ratios (robust to a load
  that drifts over the benchmark).
- ``scripted`` (envs whose bench defaults ask for it): env-steps/s at 5 agents of the raw env
  and of ``ScriptedAgents`` exposing the leader (ScriptedFollower drives the followers), their runs alternating; ``cost_ratio`` is the
  median of the per-pair ratios (``cost_ratios``), and ``policy_share`` the share of the
  wrapper's step spent in the followers' policy.
- ``render``: rgb_array frames/s of each view at the largest agent count, medians over
  ``runs`` (the background, drawn once per reset, is drawn before the clock starts).
- ``rss_mb``: the peak resident memory of a fresh Python process that imports the env, builds
  it at the largest agent count, resets it and runs ``steps_per_run`` steps of random actions,
  and nothing else (no other env, no peer, no renderer). ``rss`` gives its parts: the peak
  after the imports, the private and the shared-library part at the end (shared-library pages,
  numba's LLVM most of all, are shared with every other process that maps them), and the peak
  once the same process has also drawn rgb_array frames of each view.
"""

from __future__ import annotations

import functools
import importlib
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from antmarch.agents.benchmark.consumers import DIFFERENCE_PAIRS, add_step_budgets, consumer_loops
from antmarch.agents.benchmark.infos import infos_cost
from antmarch.agents.benchmark.loops import LOOPS, agent_steps_per_s, continuous, median_rate
from antmarch.agents.benchmark.memory import rss_in_fresh_process
from antmarch.agents.benchmark.peers import DictFloorEnv, head_to_head, peer_rates, peer_ratios
from antmarch.agents.benchmark.report import print_table
from antmarch.envs.registry import EnvSpec
from antmarch.envs.registry import get as get_spec
from antmarch.envs.registry import names as env_names
from antmarch.planners.errors import InputError

__all__ = ["BENCHMARKS", "bench_env", "bench_spec", "get_benchmark", "print_table"]

BENCHMARKS = env_names()  # the built-in envs; any registered env (or module:NAME) with bench defaults runs


def get_benchmark(env: str) -> tuple[Callable[..., dict], Callable[..., None]]:
    """The (benchmark, printer) functions of ``env``, from its registry entry's bench defaults."""
    spec = get_spec(env)
    if spec.bench is None:
        raise InputError(f"--env: env {spec.name!r} declares no bench defaults (EnvSpec.bench)")
    return functools.partial(bench_spec, spec), print_table


def _scripted(env_module: Any, env_kwargs: Mapping[str, Any], runs: int, steps: int, seed: int) -> dict:
    """Env-steps/s at 5 agents: the raw env, and ScriptedAgents exposing the leader."""
    from antmarch.agents.policies import ScriptedFollower
    from antmarch.agents.team import ScriptedAgents

    def make() -> Any:
        return env_module.parallel_env(**env_kwargs, n_groups=1, n_followers=4, max_cycles=10**9)

    policy = ScriptedFollower()
    act_batch = policy.act_batch
    spent = [0.0]

    def timed(*a: Any, **k: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return act_batch(*a, **k)
        finally:
            spent[0] += time.perf_counter() - t0

    policy.act_batch = timed  # type: ignore[method-assign]
    raw_env, wrapped_env = make(), ScriptedAgents(make(), {"follower_*": policy})
    agent_steps_per_s(
        wrapped_env, seed, 3, continuous
    )  # the followers' kernels compiled (or loaded) off the clock
    spent[0] = 0.0
    raw_runs, wrapped_runs, stepping = [], [], 0.0
    for r in range(runs):  # alternating, so that both see the same machine; env-steps/s
        raw_runs.append(
            agent_steps_per_s(raw_env, seed + r, steps, continuous)[1] / len(raw_env.possible_agents)
        )
        rate = agent_steps_per_s(wrapped_env, seed + r, steps, continuous)[1] / len(
            wrapped_env.possible_agents
        )
        wrapped_runs.append(rate)
        stepping += (steps + 1) / rate  # the wrapper's stepping time (no agent finishes in these runs)
    raw_env.close()
    wrapped_env.close()
    ratios = [a / b for a, b in zip(raw_runs, wrapped_runs)]
    return {
        "agents": len(raw_env.possible_agents),
        "env_steps_per_s": statistics.median(raw_runs),
        "scripted_env_steps_per_s": statistics.median(wrapped_runs),
        "cost_ratio": statistics.median(ratios),
        "cost_ratios": ratios,
        "policy_share": min(1.0, spent[0] / stepping),
    }


def bench_env(
    module: str,
    layout: Callable[[int], dict],
    views: Sequence[str],
    info: Mapping[str, Any],
    goals: Mapping[str, float],
    runs: int = 5,
    steps_per_run: int = 200,
    seed: int = 0,
    counts: Sequence[int] = (10, 100, 1000),
    frames: int = 100,
    render_size: int = 700,
    peers: bool = True,
    rss: bool = True,
    env_kwargs: Mapping[str, Any] | None = None,
    scripted: bool = False,
    consumers_only: bool = False,
) -> dict:
    """Benchmark the env of ``module`` (a versioned env module); the module docstring says what.

    ``layout(count)`` gives the keyword arguments (groups and followers) for about ``count``
    agents; ``env_kwargs`` are passed to every env built. ``info`` (such as the scene) and
    ``goals`` are copied into the result. ``peers=False`` leaves the peers out, ``rss=False``
    the memory probe; ``scripted=True`` adds the ScriptedAgents figure; ``consumers_only=True``
    measures the four consumers alone (``consumers``, ``env``, ``goals`` and the run sizes).
    """
    if runs < 3 or steps_per_run < 1 or frames < 1 or not counts:
        raise InputError("runs must be >= 3 (medians), steps_per_run and frames >= 1, counts non-empty")
    env_module = importlib.import_module(module)
    base = dict(env_kwargs or {})

    def make(count: int, **kw: Any):
        return env_module.parallel_env(**base, **layout(count), **kw)

    if consumers_only:
        _first_step(make(counts[-1]), seed).close()  # the kernels load (or compile) off the clock
    else:
        warmup = _warm_up(make, counts[0], views, render_size, seed)
    consumers = consumer_loops(lambda: make(counts[-1], max_cycles=10**9), runs, steps_per_run, seed, peers)
    add_step_budgets(consumers, dict(goals))
    if consumers_only:
        return {
            "env": env_module.raw_env.metadata["name"],
            **info,
            "runs": runs,
            "steps_per_run": steps_per_run,
            "consumers": consumers,
            "goals": dict(goals),
        }
    steps, floor = _step_rates(make, counts, runs, steps_per_run, seed)
    render = _render_rates(make, counts[-1], views, runs, frames, render_size, seed)

    # a difference of two noisy loops: at least DIFFERENCE_PAIRS run pairs, whatever --runs says
    infos = infos_cost(
        lambda: make(counts[-1], max_cycles=10**9), max(runs, DIFFERENCE_PAIRS), min(steps_per_run, 40), seed
    )
    result = {
        "consumers": consumers,
        "infos_cost": infos,
        "env": env_module.raw_env.metadata["name"],
        "loops": dict(LOOPS),
        **info,
        "jit_warmup_s": warmup,
        "runs": runs,
        "steps_per_run": steps_per_run,
        "steps": steps,
        "floor": floor,
        "render": render,
        "goals": dict(goals),
    }
    if rss:
        kwargs = {**base, **layout(counts[-1]), "max_cycles": 10**9, "render_size": render_size}
        probe_mb = rss_in_fresh_process(module, kwargs, steps_per_run, seed, views)
        result["rss_mb"] = probe_mb["env_mb"]
        result["rss"] = {"agents": counts[-1], **probe_mb}
    if peers:
        result["peers"] = peer_rates(runs, steps_per_run, seed)
        result["ratios"] = peer_ratios(steps, result["peers"])
        h2h = head_to_head(lambda: make(counts[-1], max_cycles=10**9), runs, steps_per_run, seed)
        if h2h is not None:
            result["head_to_head"] = h2h
    if scripted:
        # short runs at 5 agents last ~0.1 s, which a noisy machine orders at random: longer runs, and more
        result["scripted"] = _scripted(env_module, base, max(runs, 9), max(steps_per_run, 1500), seed)
    return result


def _first_step(env: Any, seed: int) -> Any:
    """``env`` after a reset and one step of every agent standing still; returns it.

    numba loads (or compiles) a kernel at its first call, and the step kernels are first called
    by the first step, not by the reset: a loop timed after a reset alone would pay it."""
    from antmarch.agents.policies.base import to_actions

    env.reset(seed=seed)
    agents = env.agents
    # a desired velocity of zero, as the action space takes it (zeros in a Box, 0 of a Discrete)
    env.step(dict(zip(agents, to_actions(np.zeros((len(agents), 2)), env.action_space(agents[0])))))
    return env


def _warm_up(make: Callable[..., Any], count: int, views: Sequence[str], render_size: int, seed: int) -> dict:
    """Seconds to the first step (JIT load or compile included) and to each view's first frame."""
    t0 = time.perf_counter()
    env = _first_step(make(count, render_mode="rgb_array", render_size=render_size), seed)
    warmup: dict[str, Any] = {"env": time.perf_counter() - t0, "first_frame": {}}
    for view in views:
        t0 = time.perf_counter()
        env.unwrapped.frame(view)
        warmup["first_frame"][view] = time.perf_counter() - t0
    env.close()
    return warmup


def _step_rates(
    make: Callable[..., Any], counts: Sequence[int], runs: int, steps_per_run: int, seed: int
) -> tuple[list, list]:
    """The consuming loop's rates at each agent count, and the dict-API floor's at the same sizes."""
    steps, floor = [], []
    for count in counts:
        row = median_rate(lambda c=count: make(c, max_cycles=10**9), runs, steps_per_run, seed)
        probe = make(count)
        names, obs_dim = probe.possible_agents, probe.observation_space(probe.possible_agents[0]).shape[0]
        n_info = len(probe.unwrapped.outcomes)  # the lean infos' keys
        f = median_rate(lambda n=names, d=obs_dim, k=n_info: DictFloorEnv(n, d, k), runs, steps_per_run, seed)
        row["steps_per_s"] = row["agent_steps_per_s"] / row["agents"]
        row["share_of_floor"] = row["agent_steps_per_s"] / f["agent_steps_per_s"]
        steps.append(row)
        floor.append(f)
    return steps, floor


def _render_rates(
    make: Callable[..., Any],
    count: int,
    views: Sequence[str],
    runs: int,
    frames: int,
    render_size: int,
    seed: int,
) -> dict:
    """rgb_array frames per second of each view at ``count`` agents (medians over ``runs``)."""
    env = make(count, render_mode="rgb_array", render_size=render_size, max_cycles=10**9)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        env.step(dict(zip(env.agents, continuous(rng, len(env.agents)))))
    render: dict[str, Any] = {"agents": len(env.possible_agents)}
    for view in views:
        shape = env.unwrapped.frame(view).shape  # the background is drawn once per reset
        rates = []
        for _ in range(runs):
            t0 = time.perf_counter()
            for _ in range(frames):
                env.unwrapped.frame(view)
            rates.append(frames / (time.perf_counter() - t0))
        render[view] = {"shape": list(shape), "frames_per_s": statistics.median(rates), "runs": rates}
    env.close()
    return render


def bench_spec(
    spec: EnvSpec,
    runs: int = 5,
    steps_per_run: int = 200,
    seed: int = 0,
    counts: Sequence[int] = (10, 100, 1000),
    frames: int | None = None,
    render_size: int | None = None,
    peers: bool = True,
    rss: bool = True,
    consumers_only: bool = False,
    env_kwargs: Mapping[str, Any] | None = None,
) -> dict:
    """The benchmark of the env ``spec`` on its bench defaults (see the module docstring);
    ``frames`` and ``render_size`` default to those, and ``env_kwargs`` update the defaults'
    (a key of the result's info, such as ``terrain``, reports the value given)."""
    b = spec.bench
    given = dict(env_kwargs or {})
    return bench_env(
        spec.module,
        b.layout,
        b.views,
        {k: given.get(k, v) for k, v in b.info.items()},
        dict(b.goals),
        runs=runs,
        steps_per_run=steps_per_run,
        seed=seed,
        counts=counts,
        frames=b.frames if frames is None else frames,
        render_size=b.render_size if render_size is None else render_size,
        peers=peers,
        rss=rss,
        env_kwargs={**b.env_kwargs, **given},
        scripted=b.scripted and peers,
        consumers_only=consumers_only,
    )
