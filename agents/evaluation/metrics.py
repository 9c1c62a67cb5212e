"""Episode metrics of a team on an env, and their summary over seeds as mean +/- 95% CI.

:class:`EpisodeRecorder` watches one episode step by step (it reads the env, never changes
it) and :meth:`EpisodeRecorder.finish` returns a flat dict of numbers. :func:`summarise` turns
a list of such dicts into ``{metric: {"mean", "ci95", "n"}}`` with Student's t interval.

The recorder reads the env through its view (``env.unwrapped.view()``) alone: the share that got
out is named after the view's ``success_flag`` (``evacuated_pct``, ``arrived_pct``), and
``exposure`` is the mean per agent of the info the view names ``exposure_key`` (evacuation:
seconds in or near fire; march: seconds in a sniper's view). The env's task adds its own counts
(march: ``cliff_agent_steps``, live agents on a cliff cell, summed over steps). Follower spacing is measured between a follower and the agent ahead of it in its column (both
still walking): the error is ``|distance - own spacing|``, and a step is *in range* when the
distance lies within the env's spacing range ``[lo, hi]`` widened by ``spacing_tolerance``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from antmarch.envs.common.planning import task_of

__all__ = ["EpisodeRecorder", "mean_ci", "summarise"]

# Student's t 97.5% quantiles for 1..30 degrees of freedom; beyond, the normal 1.96 is within 2%.
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
    2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
    2.045, 2.042,
)  # fmt: skip


def mean_ci(values: Sequence[float]) -> dict[str, float | int | None]:
    """``{"mean", "ci95", "n"}`` of the finite values (ci95 is the half-width; None for n < 2)."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
    n = int(arr.size)
    if n == 0:
        return {"mean": None, "ci95": None, "n": 0}
    mean = float(arr.mean())
    if n < 2:
        return {"mean": mean, "ci95": None, "n": n}
    t = _T975[n - 2] if n - 1 <= len(_T975) else 1.96
    return {"mean": mean, "ci95": float(t * arr.std(ddof=1) / math.sqrt(n)), "n": n}


def summarise(episodes: Sequence[dict[str, Any]]) -> dict[str, dict]:
    """Mean +/- 95% CI of every numeric metric over ``episodes`` (lists are left out)."""
    keys: list[str] = []
    for ep in episodes:
        keys += [
            k
            for k, v in ep.items()
            if isinstance(v, int | float) and not isinstance(v, bool) and k not in keys
        ]
    return {k: mean_ci([ep.get(k) for ep in episodes]) for k in keys}


class EpisodeRecorder:
    """Collects one episode's metrics from the env's state and its info table.

    It reads ``env.unwrapped.step_info_values`` (every info key, whatever the env's ``infos``
    setting), so it works the same with lean and with full infos.

    curve_points: samples of the evacuated (arrived) share over time kept for the curve.
    spacing_tolerance: metres the spacing range is widened by for the in-range count.
    """

    def __init__(self, env: Any, curve_points: int = 60, spacing_tolerance: float = 0.25) -> None:
        self.env = env
        self.view = view = env.unwrapped.view()
        self.task = task_of(view)
        self.names = list(view.names)
        self.n = len(self.names)
        self.ahead = view.column_ahead
        self.followers = np.nonzero(self.ahead >= 0)[0]
        self.curve_points = int(curve_points)
        self.tol = float(spacing_tolerance)
        self.spacing_range = view.spacing_range
        self.collision_weight = float(view.reward_weights.get("collision", 0.0))
        u = env.unwrapped
        self.info_column = {key: j for j, key in enumerate(u.info_keys)}
        # each agent's info values at its last step returned so far (NaN before its first)
        self.last_values = np.full((len(u.possible_agents), len(u.info_keys)), math.nan)
        self.time_limit = float(view.dt) * int(env.unwrapped.max_cycles)
        self.steps = 0
        self.done_curve: list[tuple[float, int]] = []
        self.spacing_err_sum = 0.0
        self.spacing_in = 0
        self.spacing_total = 0
        self.contacts = 0.0
        self.counts = [0] * len(self.task.counters)

    def observe(self, infos: dict[str, dict] | None = None) -> None:
        """Call after every ``env.step``; it reads the step's info table from the env (``infos``,
        the step's dicts, are not needed: lean ones lack the metrics)."""
        view = self.view
        self.steps += 1
        u = self.env.unwrapped
        values = u.step_info_values
        self.last_values[u.step_info_indices] = values
        if self.collision_weight and "reward_collision" in self.info_column:
            for term in values[:, self.info_column["reward_collision"]].tolist():  # summed in agent order
                self.contacts += term / self.collision_weight
        pos = view.positions
        live = view.active
        f = self.followers[live[self.followers] & live[self.ahead[self.followers]]]
        if f.size:
            gap = np.hypot(*(pos[f] - pos[self.ahead[f]]).T)
            spacing = view.spacing[f]
            self.spacing_err_sum += float(np.abs(gap - spacing).sum())
            lo, hi = self.spacing_range
            self.spacing_in += int(((gap >= lo - self.tol) & (gap <= hi + self.tol)).sum())
            self.spacing_total += int(f.size)
        if self.counts and live.any():
            for k, c in enumerate(self.task.count(pos[live])):
                self.counts[k] += c
        ok = int(np.count_nonzero(view.status == view.success_status))
        self.done_curve.append((float(view.clock()), ok))

    def finish(self, team: Any = None, optimal_lengths: dict[str, float] | None = None) -> dict[str, Any]:
        """The episode's metrics; ``optimal_lengths`` maps agents to their optimal route length."""
        view = self.view
        row_of = {a: i for i, a in enumerate(self.env.unwrapped.possible_agents)}
        order = [row_of[a] for a in self.names]
        last = self.last_values[order]

        def column(key: str) -> np.ndarray:
            j = self.info_column.get(key)
            return np.full(len(order), math.nan) if j is None else last[:, j]

        ok = column(view.success_flag) == 1.0  # NaN (never returned) is not a success
        dead = column(view.casualty_flag) == 1.0
        times = column("time")
        walked = column("path_length")
        expo = column(view.exposure_key)
        out: dict[str, Any] = {
            f"{view.success_flag}_pct": 100.0 * ok.mean(),
            "casualties": int(dead.sum()),
            "mean_time_s": float(times[ok].mean()) if ok.any() else math.nan,
            # every agent's time to leave, one that never left counted at the episode's length
            "time_to_safety_s": float(np.where(ok, times, self.time_limit).mean()),
            "max_time_s": float(times[ok].max()) if ok.any() else math.nan,
            "collisions": self.contacts,
            "exposure": float(np.nanmean(expo)),
            "spacing_error_m": self.spacing_err_sum / self.spacing_total if self.spacing_total else math.nan,
            "spacing_in_range_pct": 100.0 * self.spacing_in / self.spacing_total
            if self.spacing_total
            else math.nan,
            "steps": self.steps,
        }
        out.update(zip(self.task.counters, self.counts))
        if optimal_lengths:
            ratios = {
                a: walked[self.names.index(a)] / L
                for a, L in optimal_lengths.items()
                if ok[self.names.index(a)]
            }
            lead = [r for a, r in ratios.items() if a.startswith("leader_")]
            foll = [r for a, r in ratios.items() if not a.startswith("leader_")]
            out["walked_vs_optimal"] = float(np.mean(list(ratios.values()))) if ratios else math.nan
            out["leader_walked_vs_optimal"] = float(np.mean(lead)) if lead else math.nan
            out["follower_walked_vs_optimal"] = float(np.mean(foll)) if foll else math.nan
        if team is not None:
            out["planning_cpu_s"] = team.planning_cpu_s
            out["planning_calls"] = team.planning_calls
            plans = [p for policy in team.policies for p in getattr(policy, "plans", [])]
            first = [p for p in plans if p["reason"] == "start" and p.get("optimal")]
            if first:
                gaps = [
                    100.0 * (p["length"] / p["optimal"] - 1.0)
                    for p in first
                    if p["agent"].startswith("leader_")
                ]
                if gaps:
                    out["leader_plan_gap_pct"] = float(np.mean(gaps))
            out["replans"] = sum(1 for p in plans if p["reason"] != "start")
        out["curve"] = self.curve()
        return out

    def curve(self) -> list[list[float]]:
        """``[[t, share %], ...]`` at ``curve_points`` evenly spaced steps (last step included)."""
        if not self.done_curve:
            return []
        idx = np.unique(np.linspace(0, len(self.done_curve) - 1, self.curve_points).round().astype(int))
        return [[self.done_curve[i][0], 100.0 * self.done_curve[i][1] / self.n] for i in idx]
