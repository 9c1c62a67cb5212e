"""The comparison users run: every team on the same seeds, metrics as mean +/- 95% CI.

A *team name* says who drives whom:

| name          | leaders                         | followers          |
|---------------|---------------------------------|--------------------|
| `aco`         | ACOLeader (improved ACO)        | ScriptedFollower   |
| `aco_basic`   | ACOLeader(method="aco_basic")   | ScriptedFollower   |
| `dijkstra`    | ACOLeader(method="dijkstra")    | ScriptedFollower   |
| `optimal`     | ACOLeader(method="optimal")     | ScriptedFollower   |
| `independent` | IndependentPlanners: every agent plans its own improved-ACO route |
| `greedy`      | GreedyPolicy for every agent                                      |
| `distance_field` | DistanceFieldPolicy for every agent (envs with a distance field) |
| `random`      | RandomPolicy for every agent                                      |
| `ppo:PATH`    | PPOPolicy(PATH) for the agents it was trained on (extra `rl`)     |

A PPO model trained through a scripted-agents wrapper records the agents it drove. Trained on
leaders only, ``ppo:PATH`` drives the leaders and ScriptedFollower the followers; trained on
followers only, ACOLeader leads them; otherwise the model drives every agent.

One task runs one team on one seed (:func:`run_episode`); tasks go through
:func:`antmarch.agents.evaluation.executors.run_tasks`, so the local pool and Ray return the same numbers.
Each worker warms the planners' numba kernels once before its first episode, so planning CPU
time (the planning thread's CPU time around every planning call) holds no JIT compilation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from antmarch.agents.evaluation.executors import Task, run_tasks
from antmarch.agents.evaluation.metrics import EpisodeRecorder, summarise
from antmarch.agents.policies import (
    ACOLeader,
    DistanceFieldPolicy,
    GreedyPolicy,
    IndependentPlanners,
    RandomPolicy,
    ScriptedFollower,
)
from antmarch.agents.team import Team
from antmarch.envs.common.planning import task_of
from antmarch.envs.registry import get as get_spec
from antmarch.envs.registry import load_attr, registered
from antmarch.envs.registry import names as env_names
from antmarch.planners.errors import InputError

__all__ = [
    "ENVS",
    "TEAMS",
    "check_team_for_env",
    "columns_of",
    "compare",
    "default_teams",
    "make_env",
    "make_team",
    "run_episode",
]

ENVS = env_names()  # the built-in envs; any registered env, or module:NAME, runs too
TEAMS = (
    "aco",
    "aco_improved",
    "aco_basic",
    "dijkstra",
    "optimal",
    "independent",
    "greedy",
    "distance_field",
    "random",
)
# the planner each leader team runs (each env's planning.py): aco leads with our colony
# (aco_plus), aco_improved with Yan's as the seed writes it
_LEADER_METHOD = {
    "aco": "aco_plus",
    "aco_improved": "aco_improved",
    "aco_basic": "aco_basic",
    "dijkstra": "dijkstra",
    "optimal": "optimal",
}
_WARM: set[str] = set()

# (metric, column title) in table order, after the env's share out (see columns_of); a metric a
# table lacks is left out.
METRIC_COLUMNS = (
    ("casualties", "casualties"),
    ("mean_time_s", "mean time s"),
    ("max_time_s", "max time s"),
    ("walked_vs_optimal", "path / optimal"),
    ("follower_walked_vs_optimal", "followers' path / optimal"),
    ("leader_plan_gap_pct", "leader plan gap %"),
    ("collisions", "collisions"),
    ("exposure", "exposure"),
    ("spacing_error_m", "spacing error m"),
    ("spacing_in_range_pct", "spacing in range %"),
    ("cliff_agent_steps", "cliff agent-steps"),
    ("replans", "replans"),
    ("planning_cpu_s", "planning CPU s"),
)


def columns_of(outcome: str) -> tuple[tuple[str, str], ...]:
    """The table's (metric, title) columns for an env whose agents out are ``outcome``
    (its spec's word: ``evacuated_pct``, "evacuated %" first)."""
    return ((f"{outcome}_pct", f"{outcome} %"), *METRIC_COLUMNS)


def __getattr__(name: str) -> Any:
    # COLUMNS: the columns of every built-in env in one table, made on first use, so that
    # importing this module reads no env's spec
    if name == "COLUMNS":
        shares = [columns_of(get_spec(env).outcome)[0] for env in env_names()]
        return (*dict.fromkeys(shares), *METRIC_COLUMNS)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_env(env_name: str, env_kwargs: dict[str, Any] | None = None, render_mode: str | None = None):
    """The ParallelEnv ``env_name`` (a registered env, or ``module:NAME``) with ``env_kwargs``."""
    kwargs = dict(env_kwargs or {})
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    return get_spec(env_name).parallel_env(**kwargs)


def check_team_name(name: str) -> str:
    """``name`` if it is a team name (see the module docstring), else ValueError."""
    if name in TEAMS or (name.startswith("ppo:") and len(name) > 4):
        return name
    raise InputError(f"policies: unknown team {name!r}; choose from {', '.join(TEAMS)} or ppo:PATH")


# Teams that need a feature only some envs have (EnvSpec.features): team -> (feature, what it is).
_NEEDS = {"distance_field": ("distance_field", "the env's geodesic distance field")}


def _lacks(name: str, spec: Any) -> str | None:
    """What team ``name`` needs and the env ``spec`` lacks, or None when it can run there: every
    team needs the env's task (the policies and the metrics read it), the planners its ``plan``,
    the greedy baseline its ``greedy_targets``, some teams a feature too."""
    need = _NEEDS.get(name)
    if need is not None and need[0] not in spec.features:
        having = [s.name for s in registered() if need[0] in s.features]
        return f"{need[1]}, which only --env {' or '.join(having)} has"
    if spec.task is None:
        return f"a policy task, and env {spec.name!r} declares none (EnvSpec.task)"
    method = "plan" if name in _LEADER_METHOD or name == "independent" else None
    method = "greedy_targets" if name == "greedy" else method
    if method is not None and not hasattr(load_attr(spec.task), method):
        return f"a task with {method}(), which env {spec.name!r}'s {spec.task} has not"
    return None


def default_teams(env_name: str) -> list[str]:
    """The teams ``antmarch compare`` runs when none are named: every heuristic the env supports."""
    spec = get_spec(env_name)
    teams = ["aco", "independent", "greedy", "distance_field", "random"]
    return [t for t in teams if _lacks(t, spec) is None]


def check_team_for_env(name: str, env_name: str) -> str:
    """``name`` if the team can run on ``env_name``, else ValueError naming what it lacks."""
    check_team_name(name)
    lacks = _lacks(name, get_spec(env_name))
    if lacks is not None:
        raise InputError(f"policies: team {name!r} needs {lacks}")
    return name


def make_team(name: str) -> Team:
    """A fresh :class:`Team` for the team name ``name``."""
    check_team_name(name)
    if name in _LEADER_METHOD:
        return Team({"leader_*": ACOLeader(_LEADER_METHOD[name]), "follower_*": ScriptedFollower()})
    if (
        name == "independent"
    ):  # every agent plans with the aco team's planner, so the two compare like for like
        return Team({"*": IndependentPlanners(_LEADER_METHOD["aco"])})
    if name == "greedy":
        return Team({"*": GreedyPolicy()})
    if name == "distance_field":
        return Team({"*": DistanceFieldPolicy()})
    if name == "random":
        return Team({"*": RandomPolicy()})
    from antmarch.agents.rl.sb3 import PPOPolicy

    policy = PPOPolicy(name[4:])
    trained = list(policy.metadata.get("agents") or [])
    if trained and all(a.startswith("leader_") for a in trained):
        return Team({"leader_*": policy, "follower_*": ScriptedFollower()})
    if trained and all(a.startswith("follower_") for a in trained):
        return Team({"leader_*": ACOLeader(), "follower_*": policy})
    return Team({"*": policy})


def _warm_up(env_name: str, env: Any) -> None:
    """Compile or load the planners' kernels once per process, off every planning clock."""
    if env_name in _WARM:
        return
    task_of(env.unwrapped.view()).warm_up()
    _WARM.add(env_name)


def _optimal_lengths(env: Any, sample: int) -> dict[str, float]:
    """Each sampled agent's optimal route length from its start (same clearance as the leader)."""
    view = env.unwrapped.view()
    task = task_of(view)
    names = list(view.names)
    chosen = [n for n in names if n.startswith("leader_")]
    followers = [n for n in names if not n.startswith("leader_")]
    if len(followers) > sample:
        followers = [followers[i] for i in np.linspace(0, len(followers) - 1, sample).round().astype(int)]
    chosen += followers
    out = {}
    margin = ACOLeader().margin
    for n in chosen:
        length = task.optimal_length(view.positions[view.index[n]], margin)
        if length is not None:
            out[n] = length
    return out


def run_episode(
    env_name: str,
    env_kwargs: dict[str, Any],
    team_name: str,
    seed: int,
    *,
    optimal_sample: int = 20,
    frames_every: int = 0,
    render_mode: str | None = None,
    progress: Any = None,
    wrap_env: Any = None,
    options: dict[str, Any] | None = None,
    team: Team | None = None,
) -> dict[str, Any]:
    """One episode of ``team_name`` on ``env_name`` from ``reset(seed=seed, options=options)``;
    returns its metrics. ``team``, when given, drives the agents instead of the team the name
    makes (the benchmark builds its teams for the agents a task exposes).

    ``progress(steps, env)``, when given, is called after every step (the CLI logs from it).

    With ``frames_every > 0`` (and ``render_mode="rgb_array"``) every such step's frame is kept in
    ``result["frames"]``. ``wrap_env(env)``, when given, wraps the env before the episode (the
    CLI's ``--html`` records it through :class:`antmarch.agents.replay.recorder.ReplayRecorder`).
    """
    env = make_env(env_name, env_kwargs, render_mode)
    if wrap_env is not None:
        env = wrap_env(env)
    team = make_team(team_name) if team is None else team
    try:
        observations, _ = env.reset(seed=int(seed), options=options)
        _warm_up(env_name, env)
        optimal = _optimal_lengths(env, optimal_sample)
        team.reset(env, seed=int(seed))
        recorder = EpisodeRecorder(env)
        frames = []
        if frames_every:
            frames.append(env.render())
        while env.agents:
            actions = team.actions(observations, env.agents)
            observations, _, _, _, infos = env.step(actions)
            recorder.observe(infos)
            if progress is not None:
                progress(recorder.steps, env)
            if frames_every and (recorder.steps % frames_every == 0 or not env.agents):
                frames.append(env.render())
        result = _json_ready(recorder.finish(team, optimal))
        result.update(
            {
                "team": team_name,
                "seed": int(seed),
                "agents": len(env.possible_agents),
                "outcome": recorder.view.success_flag,
            }
        )
        if frames_every:
            result["frames"] = frames
        plans = [p for policy in team.policies for p in getattr(policy, "plans", [])]
        result["plans"] = [{k: v for k, v in p.items()} for p in plans if p["agent"].startswith("leader_")][
            :20
        ]
        return result
    finally:
        env.close()


def _json_ready(metrics: dict[str, Any]) -> dict[str, Any]:
    """Plain floats, with None for a metric that has no value (NaN is not JSON)."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


def compare(
    env_name: str,
    teams: Sequence[str],
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    *,
    executor: str = "local",
    max_workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every team on every seed; ``{"teams": {name: {"summary", "episodes"}}, ...}``.

    The summary holds each metric's mean and 95% CI half-width over the seeds, and ``curve``
    the mean evacuated (arrived) share over time.
    """
    spec = get_spec(env_name)  # an unknown env is refused before any team is checked
    teams = [check_team_for_env(t, env_name) for t in teams]
    if not teams:
        raise InputError("policies: give at least one team")
    if len(set(teams)) != len(teams):
        raise InputError(f"policies: a team is listed twice in {teams}")
    seeds = [int(s) for s in seeds]
    kwargs = dict(env_kwargs or {})
    tasks = [
        Task(run_episode, (env_name, kwargs, team, seed), name=f"{team}/seed={seed}")
        for team in teams
        for seed in seeds
    ]
    results = run_tasks(
        tasks, executor=executor, max_workers=max_workers, address=address, progress=progress, desc="compare"
    )
    out: dict[str, Any] = {
        "env": env_name,
        "outcome": spec.outcome,
        "env_kwargs": kwargs,
        "seeds": seeds,
        "teams": {},
    }
    for k, team in enumerate(teams):
        episodes = results[k * len(seeds) : (k + 1) * len(seeds)]
        out["teams"][team] = {
            "summary": summarise(episodes),
            "curve": _mean_curve(episodes),
            "episodes": episodes,
        }
    return out


def _mean_curve(episodes: Sequence[dict]) -> list[list[float]]:
    """The mean evacuated share (%) on a common time grid (an agent out stays out)."""
    curves = [np.asarray(ep["curve"], dtype=np.float64) for ep in episodes if ep.get("curve")]
    if not curves:
        return []
    t_end = max(c[-1, 0] for c in curves)
    grid = np.linspace(0.0, t_end, 60)
    ys = [np.interp(grid, c[:, 0], c[:, 1], left=0.0, right=c[-1, 1]) for c in curves]
    return np.column_stack([grid, np.mean(ys, axis=0)]).tolist()


def is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
