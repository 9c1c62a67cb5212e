"""The record every 2D planner returns, and the error planners raise on bad input."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from antmarch.planners.errors import InputError

__all__ = ["METHODS_2D", "PlanError", "PlanResult", "relative_gap"]

# The 2D methods, in the order the CLI reports them.
METHODS_2D = ("dijkstra", "aco_basic", "aco_improved", "aco_plus", "optimal")


class PlanError(InputError):
    """Bad planner input (the message names the argument), or a problem with no path."""


def relative_gap(value: float, reference: float) -> float:
    """``(value - reference) / reference``; 0 when they are equal (also when both are 0, start == goal)."""
    if value == reference:
        return 0.0
    return (value - reference) / reference if reference > 0 else math.inf


@dataclass(frozen=True)
class PlanResult:
    """One planner's answer.

    ``length`` is always the length of ``path`` as returned (recomputed, never a running
    sum kept by the search). Gaps are relative: ``(length - optimum) / optimum``.
    """

    method: str  # one of METHODS_2D
    path: np.ndarray  # (n, 2) float64, scene units, start first and goal last
    length: float  # scene units, == path_length(path)
    elapsed_s: float  # wall time of the method on a prepared problem, seconds
    best_iteration: int | None = None  # ACO: 1-based iteration where the final best was found
    history: np.ndarray | None = None  # ACO: best length so far after each iteration
    optimal_length: float | None = None  # continuous optimum (visibility graph) of the same problem
    gap_to_optimal: float | None = None  # (length - optimal_length) / optimal_length
    point_set_optimum: float | None = None  # ACO: exact optimum over the same division points (DP)
    gap_to_point_set: float | None = None  # (length - point_set_optimum) / point_set_optimum
    link_sequence: tuple[int, ...] | None = None  # MAKLINK links crossed, 0-based
    extras: dict[str, Any] = field(default_factory=dict)  # method-specific facts (JSON-ready)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with the keys of the ``plan2d`` contract (DESIGN.md)."""
        out: dict[str, Any] = {
            "length": float(self.length),
            "path": np.asarray(self.path, dtype=np.float64).tolist(),
            "elapsed_s": float(self.elapsed_s),
        }
        if self.best_iteration is not None:
            out["best_iteration"] = int(self.best_iteration)
        if self.history is not None:
            out["history"] = np.asarray(self.history, dtype=np.float64).tolist()
        for key in ("optimal_length", "gap_to_optimal", "point_set_optimum", "gap_to_point_set"):
            value = getattr(self, key)
            if value is not None:
                out[key] = float(value)
        if self.link_sequence is not None:
            out["link_sequence"] = [int(k) for k in self.link_sequence]
        out.update(self.extras)
        return out
