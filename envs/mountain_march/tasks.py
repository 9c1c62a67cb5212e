"""The mountain march's benchmark tasks, as plain data for the benchmark
(:mod:`antmarch.agents.benchmark.suite`, which finds this module through the env's registry entry,
``EnvSpec.bench_tasks``).

``TASKS`` holds each suite's task declarations (the keyword arguments of a ``BenchTask``, the env
aside; the terrains are the env's own names, ``paper-snipers`` and ``generated:SEED:N:CELL``), and
:func:`draw_start` an episode's start from its seeded generator, a pure function of its arguments.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from antmarch.planners.errors import InputError

__all__ = ["MAP_GENERATORS", "MARCH_METRICS", "TASKS", "draw_start", "start_goal"]

MAP_GENERATORS: dict[str, Callable[[str], Any]] = {}  # every terrain is named by the env's own option


def draw_start(
    starts: str, kwargs: dict, rng: np.random.Generator, *, area: float, far: float
) -> tuple[dict, dict | None]:
    """(env kwargs to update, reset options) of an episode whose start is drawn ``starts``:
    ``"start-goal"``, the terrain's start and goal jittered (:func:`start_goal`); ``area`` and
    ``far`` are the spawn region's, which a march has none of."""
    if starts != "start-goal":
        raise InputError(f"starts: the mountain march draws 'start-goal' starts, got {starts!r}")
    return start_goal(kwargs, rng), None


def start_goal(kwargs: dict, rng: np.random.Generator) -> dict[str, tuple[float, float]]:
    """Start and goal moved by up to a tenth of the terrain's side from the terrain's own, each
    onto a node no steeper than the walking limit, so every episode's route differs."""
    from antmarch.envs.terrains import load_terrain_spec

    spec = load_terrain_spec(kwargs["terrain"])
    t = spec.terrain
    h = np.asarray(t.heights, dtype=np.float64)
    gy, gx = np.gradient(h, t.cell_size)
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    ny, nx = h.shape
    out = {}
    for key, base in (("start", spec.start), ("goal", spec.goal)):
        bx = (base[0] - t.origin[0]) / t.cell_size
        by = (base[1] - t.origin[1]) / t.cell_size
        reach = max(1.0, 0.1 * min(nx, ny))
        for _ in range(500):
            ix = int(np.clip(round(bx + rng.uniform(-reach, reach)), 1, nx - 2))
            iy = int(np.clip(round(by + rng.uniform(-reach, reach)), 1, ny - 2))
            if slope[iy, ix] < 20.0:
                break
        out[key] = (float(t.origin[0] + ix * t.cell_size), float(t.origin[1] + iy * t.cell_size))
    return out


# ---- suite v0 ---------------------------------------------------------------------------------

MARCH_METRICS = ("arrived_pct", "casualties", "mean_time_s", "exposure", "cliff_agent_steps")

TASKS: dict[str, tuple[dict[str, Any], ...]] = {
    "v0": (
        dict(
            name="march-paper-snipers",
            version=0,
            summary="the paper terrain with two snipers on the straight line; start and goal jittered",
            env_kwargs={"n_groups": 1, "n_followers": 9},
            map_kwarg="terrain",
            train_maps=("paper-snipers",),
            eval_maps=("paper-snipers",),
            starts="start-goal",
            level="medium",
            quick=True,
            metrics=MARCH_METRICS,
        ),
        dict(
            name="march-generated-small",
            version=0,
            summary="generated terrains 6.4 km across: trained on 50 seeds, evaluated on 20 others",
            env_kwargs={"n_groups": 1, "n_followers": 9},
            map_kwarg="terrain",
            train_maps=tuple(f"generated:{i}:65:100" for i in range(50)),
            eval_maps=tuple(f"generated:{1000 + i}:65:100" for i in range(20)),
            starts="start-goal",
            level="medium",
            metrics=MARCH_METRICS,
        ),
        dict(
            name="march-generated-large",
            version=0,
            summary="generated terrains 21 km across, two groups: trained on 50 seeds, evaluated on 20 others",
            env_kwargs={"n_groups": 2, "n_followers": 9},
            map_kwarg="terrain",
            train_maps=tuple(f"generated:{i}:211:100" for i in range(50)),
            eval_maps=tuple(f"generated:{1000 + i}:211:100" for i in range(20)),
            starts="start-goal",
            level="hard",
            metrics=MARCH_METRICS,
        ),
    )
}
