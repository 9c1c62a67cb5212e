"""What the scripted policies do differently in each env: a *task*, one per env.

A policy reads the env only through its view (``env.unwrapped.view()``, see
:mod:`antmarch.envs.common.view`). Most of what it does is the same in every env: it steers
along a route, follows the agent ahead, turns a speed into an action through the view's
``top_speed``. What is not the same (what a leader plans on and when it replans, the speed a
walker asks for, where "straight at the goal" points) is the env's task, chosen once per reset
by :func:`task_of`: the env's registry entry (:class:`~antmarch.envs.registry.EnvSpec`) whose
``view`` is the view's class names the task class (``task``, a ``"module:Class"`` path),
imported on first use. The tasks live with their envs (``planning.py`` of each env package), so
that the policies in ``antmarch.agents`` name no env.

A task is built from the view (``Task(view)``) and has ``desired_speed`` (m/s), ``pace``,
``counters`` and ``distance_field`` (a function or None), and the methods ``plan``,
``replan_reason``, ``clear_walk``, ``column_pace`` (leaders), ``greedy_targets`` (the greedy
baseline), ``count``, ``optimal_length`` and ``warm_up`` (evaluation): see
:mod:`antmarch.envs.evacuation.planning` for one. The ``planner`` that ``plan`` and the other
leader methods take is the planning leader's ``RoutePlanner`` (its ``method``, ``rng``,
``margin``, ``clock``, ...), and ``route`` its pure-pursuit route (``remaining()``). A policy
for a new env needs a view for it, and a task that its spec names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from antmarch.envs.registry import EnvSpec, load_attr, loaded, registered
from antmarch.planners.errors import InputError

__all__ = ["METHODS", "Plan", "spec_of_view", "task_of"]

# The planner names every planning leader takes; each env's task runs its own planner of each name.
METHODS = ("aco_improved", "aco_plus", "aco_basic", "dijkstra", "optimal")


@dataclass(frozen=True)
class Plan:
    """A leader's planned route, as its task made it."""

    path: np.ndarray  # (n, 2) m, the waypoints it steers along
    drawn: np.ndarray  # (n, 2 or 3) m, the path handed to the env for rendering
    length: float  # the planner's length or cost of the route
    optimal: float | None  # the exact optimum of the same problem, if measured
    cpu_s: float  # CPU seconds of the planning call
    lookahead: float  # m of pure-pursuit lookahead along it
    extra: dict[str, Any]  # task-specific items of the plan record


_TASKS: dict[type, type] = {}  # view class -> its task class, once looked up


def spec_of_view(view: Any) -> EnvSpec | None:
    """The registry entry whose view class is ``type(view)``; None when no env has it.

    The envs registered so far are searched first, so that an env's view finds its spec without
    importing another env's."""
    path = f"{type(view).__module__}:{type(view).__qualname__}"
    for specs in (loaded, registered):
        for spec in specs():
            if spec.view == path:
                return spec
    return None


def task_of(view: Any) -> Any:
    """The task of the env whose view is ``view``; InputError for a view no task knows."""
    cls = _TASKS.get(type(view))
    if cls is None:
        spec = spec_of_view(view)
        if spec is None or spec.task is None:
            known = ", ".join(s.view.rpartition(":")[2] for s in registered() if s.task is not None)
            raise InputError(f"env: no policy task for a {type(view).__name__}; the policies know {known}")
        cls = load_attr(spec.task)
        _TASKS[type(view)] = cls
    return cls(view)
