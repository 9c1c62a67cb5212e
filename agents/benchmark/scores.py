"""The benchmark's scores: normalised per task, aggregated with honest statistics.

Each cell's primary score is its time to safety (s, lower is better; see
:mod:`~antmarch.agents.benchmark.suite`). On each task it is normalised as

    score = (T_random - T) / (T_random - T_reference),

with T_random and T_reference the means over the task's evaluation seeds of the ``random`` team
and of the task's reference team (``optimal`` unless the task names another): 0 is the random team, 1 the reference, and tasks can be added up. A
failed cell scores 0 on its task (it counts as no better than random) and is listed.

Across tasks, a team's runs are its evaluation seeds (the k-th seed of every task is run k), so
the scores form a (runs x tasks) matrix per team. A learned team trained with several seeds
(its cells carry ``train_seed``) has one run per training seed and evaluation seed: PPO's three
training seeds on 20 evaluation seeds are 60 runs, and its intervals hold the spread of training
as well as of the episodes. :func:`aggregate` gives the mean and the
interquartile mean (IQM) with 95% stratified-bootstrap confidence intervals over runs,
:func:`improvement` the probability that one team beats another on a task drawn at random,
and :func:`profiles` the performance profiles (the share of runs whose score exceeds tau).
The statistics are rliable's (Agarwal et al., 2021), with a seeded stratified bootstrap.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from antmarch.agents.benchmark.suite import PRIMARY, RANDOM_TEAM, REFERENCE_TEAM
from antmarch.planners.errors import InputError

__all__ = ["aggregate", "improvement", "load_cells", "normalised", "profiles", "run_key", "score_matrix"]

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0


def _rliable():
    try:
        from rliable import library, metrics
    except ImportError as exc:
        raise InputError(
            f"benchmark report: the statistics need rliable (pip install 'antmarch[stats]'): {exc}"
        ) from None
    return library, metrics


def load_cells(sources: Iterable[str | Path | dict]) -> list[dict[str, Any]]:
    """Every cell in the result folders and files ``sources``, checked to be of one behaviour.

    A folder is searched for ``*.json`` cell files; a file may be a cell or a published
    collection (``{"cells": [...]}``), which may also be given as that dict. Two results of one task with different behaviour
    digests, or two versions of one task, are refused with a message naming both.
    """
    cells: list[dict[str, Any]] = []
    origin: dict[int, str] = {}
    for src in sources:
        if isinstance(src, dict):  # a collection already read (a publication merging sources)
            for c in src["cells"]:
                origin[len(cells)] = "cells given"
                cells.append(c)
            continue
        src = Path(src)
        if src.is_dir():
            files = sorted(src.rglob("*.json"))
        elif src.is_file():
            files = [src]
        else:
            raise InputError(f"report: no results at {str(src)!r}")
        for f in files:
            try:
                data = json.loads(f.read_text())
            except (OSError, ValueError) as exc:
                raise InputError(f"report: {f}: not a results file: {exc}") from None
            items = data["cells"] if isinstance(data, dict) and "cells" in data else [data]
            for c in items:
                if not isinstance(c, dict) or not {"task", "team", "seed", "status", "digest"} <= set(c):
                    raise InputError(f"report: {f}: not a benchmark cell")
                origin[len(cells)] = str(f)
                cells.append(c)
    if not cells:
        raise InputError("report: no benchmark cells found")
    seen: dict[str, tuple[str, str]] = {}
    names: dict[str, tuple[str, str]] = {}
    for i, c in enumerate(cells):
        tid, digest = c["task"], c["digest"]
        name = tid.rsplit("-v", 1)[0]
        if tid in seen and seen[tid][0] != digest:
            raise InputError(
                f"report: {tid} has results of two behaviours: digest {seen[tid][0]} ({seen[tid][1]}) "
                f"and {digest} ({origin[i]}); rerun one of them"
            )
        if name in names and names[name][0] != tid:
            raise InputError(
                f"report: two versions of one task: {names[name][0]} ({names[name][1]}) and {tid} "
                f"({origin[i]}); report each version on its own"
            )
        seen.setdefault(tid, (digest, origin[i]))
        names.setdefault(name, (tid, origin[i]))
    return cells


def _primary(cell: dict[str, Any]) -> float | None:
    if cell["status"] != "ok":
        return None
    return float(cell["metrics"][PRIMARY])


def normalised(cells: Sequence[dict[str, Any]], references: Sequence[dict[str, Any]] = ()) -> dict:
    """``{task: {team: {seed: score}}}``, and the two anchors of each task.

    The anchors come from ``cells``, else from ``references`` (the published results) for a task
    whose random or reference team is not among ``cells``.
    """
    anchors: dict[str, dict[str, float]] = {}
    for task in sorted({c["task"] for c in cells}):
        row = {}
        reference = next(c.get("reference", REFERENCE_TEAM) for c in cells if c["task"] == task)
        for team in (RANDOM_TEAM, reference):
            for pool in (cells, references):
                vals = [_primary(c) for c in pool if c["task"] == task and c["team"] == team]
                vals = [v for v in vals if v is not None]
                if vals:
                    row[team] = float(np.mean(vals))
                    break
            else:
                raise InputError(
                    f"report: {task} has no '{team}' cells to normalise against; run --teams {team} too"
                )
        if not row[RANDOM_TEAM] > row[reference]:
            raise InputError(
                f"report: {task}: the reference team {reference!r} is no better than random "
                f"({row[reference]:.6g} s against {row[RANDOM_TEAM]:.6g} s)"
            )
        anchors[task] = {"random": row[RANDOM_TEAM], "reference": row[reference], "reference_team": reference}
    scores: dict[str, dict[str, dict[Any, float]]] = {}
    for c in cells:
        a = anchors[c["task"]]
        t = _primary(c)
        s = 0.0 if t is None else (a["random"] - t) / (a["random"] - a["reference"])
        by_run = scores.setdefault(c["task"], {}).setdefault(c["team"], {})
        key = run_key(c)
        if key in by_run:
            raise InputError(f"report: {c['task']}: team {c['team']!r} has two cells of run {key}")
        by_run[key] = s
    return {"scores": scores, "anchors": anchors}


def run_key(cell: dict[str, Any]) -> int | tuple[int, int]:
    """A cell's run: its evaluation seed, or (training seed, evaluation seed) for a learned team
    trained with several seeds (its cells carry ``train_seed``), every pair one run."""
    if "train_seed" in cell:
        return (int(cell["train_seed"]), int(cell["seed"]))
    return int(cell["seed"])


def score_matrix(scores: dict, team: str, tasks: Sequence[str]) -> np.ndarray:
    """The (runs x tasks) scores of ``team``: run k is the k-th run (:func:`run_key`) of each task."""
    cols = []
    for task in tasks:
        by_seed = scores[task][team]
        cols.append([by_seed[s] for s in sorted(by_seed)])
    runs = min(len(c) for c in cols)
    return np.array([c[:runs] for c in cols], dtype=np.float64).T


def _resample(a: np.ndarray, reps: int, rng: np.random.Generator) -> np.ndarray:
    """(reps, runs, tasks): ``a``'s runs resampled with replacement within each task (column)."""
    idx = rng.integers(0, a.shape[0], size=(reps, *a.shape))
    return np.take_along_axis(np.broadcast_to(a, (reps, *a.shape)), idx, axis=1)


def _interval(values: np.ndarray) -> list[float]:
    lo, hi = np.percentile(values, [2.5, 97.5])
    return [float(lo), float(hi)]


def mean_of(samples: np.ndarray) -> np.ndarray:
    """rliable's ``aggregate_mean`` of each (runs, tasks) sample of a (reps, runs, tasks) stack."""
    return samples.reshape(samples.shape[0], -1).mean(axis=1)


def iqm_of(samples: np.ndarray) -> np.ndarray:
    """rliable's ``aggregate_iqm`` (the 25% trimmed mean of all scores) of each sample."""
    from scipy.stats import trim_mean

    return trim_mean(samples.reshape(samples.shape[0], -1), proportiontocut=0.25, axis=1)


# The intervals use the stratified bootstrap, each array's runs resampled with replacement
# within each task, from a generator seeded with BOOTSTRAP_SEED so that a report is the same
# every time: rliable's own bootstrap draws through arch, which ignores the random state it is
# handed, so its intervals change from run to run. The statistics are rliable's.


def aggregate(matrices: dict[str, np.ndarray]) -> dict[str, dict[str, list[float] | float]]:
    """Mean and IQM with 95% stratified-bootstrap CIs, per team."""
    _, metrics = _rliable()
    out = {}
    for team, m in matrices.items():
        samples = _resample(m, BOOTSTRAP_REPS, np.random.default_rng(BOOTSTRAP_SEED))
        out[team] = {
            "mean": float(metrics.aggregate_mean(m)),
            "mean_ci": _interval(mean_of(samples)),
            "iqm": float(metrics.aggregate_iqm(m)),
            "iqm_ci": _interval(iqm_of(samples)),
            "runs": int(m.shape[0]),
            "tasks": int(m.shape[1]),
        }
    return out


def improvement(
    x: np.ndarray, y: np.ndarray, reps: int = BOOTSTRAP_REPS // 4
) -> dict[str, float | list[float]]:
    """P(X > Y): the chance a run of X beats a run of Y on a task drawn at random, with its CI."""
    _, metrics = _rliable()
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    xs, ys = _resample(x, reps, rng), _resample(y, reps, rng)
    values = np.array([metrics.probability_of_improvement(a, b) for a, b in zip(xs, ys)])
    return {"p": float(metrics.probability_of_improvement(x, y)), "ci": _interval(values)}


def profiles(matrices: dict[str, np.ndarray], taus: np.ndarray) -> dict[str, list[float]]:
    """The share of each team's (run, task) scores above each tau (its performance profile)."""
    # rliable's run-score distribution, without the bootstrap it would draw from numpy's global RNG
    return {team: [float(np.mean(m > tau)) for tau in taus] for team, m in matrices.items()}
