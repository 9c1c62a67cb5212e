"""The figure of ``antmarch compare --plot``: bars per metric with 95% CI, and the share out over time.

The top panel is the share of the agents out (the env spec's ``outcome``: evacuated, arrived) over time,
one curve per team: the mean over the seeds with its 95% confidence band. Below it, one panel
per metric of the table, one bar per team at the mean over the seeds, with the 95% CI
half-width as the error bar (none when a single seed gives no interval); a team without a
value for the metric gets "n/a" in place of a bar. A metric that is zero for every team (no
casualties, no replans) gets no panel of empty axes: the figure's foot names it instead. Every metric of the table is a count, a
time, a length ratio, a CPU time or a percentage, none of which can be negative, so an error
bar stops at zero (and a share's at 100 %) rather than claim values that cannot occur.

matplotlib (the ``plot`` extra) is imported only when a figure is drawn, through its object
API on an Agg canvas, so no pyplot state or backend of the caller is touched. The file is
written to a temporary file in the same folder, then moved into place.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from antmarch.agents.evaluation.compare import COLUMNS, columns_of
from antmarch.agents.evaluation.metrics import mean_ci
from antmarch.agents.output.files import atomic_write
from antmarch.envs.registry import get as get_spec
from antmarch.envs.registry import names as env_names
from antmarch.planners.errors import InputError

__all__ = ["BOUNDS", "PlotExtraMissing", "error_bar_ends", "panels", "plot_compare"]

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
_PANELS_PER_ROW = 4
# (least, greatest) value each metric of the table can take; None: no bound. The shares out of
# the built-in envs are here; another env's is added when its result is plotted.
_SHARES = ("spacing_in_range_pct",)
_OUTCOMES = {get_spec(name).outcome for name in env_names()}
BOUNDS: dict[str, tuple[float | None, float | None]] = {
    key: (0.0, 100.0 if key in _SHARES or key.rpartition("_")[0] in _OUTCOMES else None) for key, _ in COLUMNS
}


def error_bar_ends(key: str, mean: float, ci: float) -> tuple[float, float]:
    """(lower, upper) end of the error bar ``mean`` ± ``ci`` of metric ``key``, clipped to its ``BOUNDS``.

    A bound the mean itself lies beyond (it cannot, for a true mean) leaves that end at the mean.
    """
    lo, hi = BOUNDS.get(key, (None, None))
    lower, upper = mean - ci, mean + ci
    if lo is not None:
        lower = max(lower, min(lo, mean))
    if hi is not None:
        upper = min(upper, max(hi, mean))
    return lower, upper


class PlotExtraMissing(ImportError, InputError):
    """matplotlib is not installed: the ``plot`` extra is needed for figures."""


def _figure_api():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise PlotExtraMissing(
            "--plot: drawing figures needs matplotlib, which the 'plot' extra installs: "
            "pip install 'antmarch[plot]'"
        ) from exc
    return Figure, FigureCanvasAgg


def _metrics(result: dict, metrics: Sequence[str] | None) -> list[tuple[str, str]]:
    columns = columns_of(result.get("outcome") or _outcome_of(result.get("env")))
    titles = dict(columns)
    present = set()
    for team in result["teams"].values():
        present |= {k for k, v in team["summary"].items() if v["n"]}
    if metrics is None:
        return [(k, t) for k, t in columns if k in present]
    out = []
    for k in metrics:
        if k not in present:
            raise InputError(f"metrics: {k!r} has no value in this result (it has {sorted(present)})")
        out.append((k, titles.get(k, k)))
    return out


def _all_zero(result: dict, key: str) -> bool:
    """Every team that has a value of ``key`` has the mean 0 with no spread."""
    stats = [t["summary"].get(key) for t in result["teams"].values()]
    stats = [st for st in stats if st and st.get("n")]
    return bool(stats) and all(st["mean"] == 0 and not st.get("ci95") for st in stats)


def panels(result: dict, metrics: Sequence[str] | None = None) -> tuple[list[tuple[str, str]], list[str]]:
    """The (key, title) of each bar panel the figure draws, and the titles of the metrics left out
    because they are zero for every team. Metrics asked for by name are drawn whatever their values."""
    chosen = _metrics(result, metrics)
    if metrics is not None:
        return chosen, []
    drawn = [(k, t) for k, t in chosen if not _all_zero(result, k)]
    return drawn, [t for k, t in chosen if _all_zero(result, k)]


def episode_curves(team: dict, grid: np.ndarray) -> np.ndarray:
    """(episodes, len(grid)) share out (%) of each episode on ``grid`` (an agent out stays out)."""
    rows = []
    for ep in team["episodes"]:
        c = np.asarray(ep.get("curve") or [], dtype=np.float64).reshape(-1, 2)
        if len(c):
            rows.append(np.interp(grid, c[:, 0], c[:, 1], left=0.0, right=c[-1, 1]))
    return np.asarray(rows).reshape(-1, len(grid))


def _draw_curves(ax, result: dict, colors: dict[str, Any], share: str) -> None:
    for name, team in result["teams"].items():
        curve = np.asarray(team.get("curve") or [], dtype=np.float64).reshape(-1, 2)
        if not len(curve):
            continue
        grid = curve[:, 0]
        ax.plot(grid, curve[:, 1], color=colors[name], lw=1.8, label=name)
        per_ep = episode_curves(team, grid)
        if per_ep.shape[0] >= 2:
            stats = [mean_ci(per_ep[:, j]) for j in range(len(grid))]
            half = np.array([s["ci95"] for s in stats], dtype=np.float64)
            mid = np.array([s["mean"] for s in stats], dtype=np.float64)
            lo, hi = np.clip(mid - half, 0.0, 100.0), np.clip(mid + half, 0.0, 100.0)
            ax.fill_between(grid, lo, hi, color=colors[name], alpha=0.18, lw=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{share} % (mean, 95% CI)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"{share} over time")


def _draw_bars(ax, result: dict, key: str, title: str, colors: dict[str, Any]) -> None:
    names = list(result["teams"])
    x = np.arange(len(names))
    tops = [0.0]
    for i, name in enumerate(names):
        stat = result["teams"][name]["summary"].get(key)
        mean = None if not stat else stat["mean"]
        if mean is None or not math.isfinite(mean):
            ax.text(i, 0.0, "n/a", ha="center", va="bottom", fontsize=7, color="0.4")
            continue
        ci = stat["ci95"]
        ax.bar(i, mean, color=colors[name], width=0.7)
        lower, upper = error_bar_ends(key, mean, ci or 0.0)
        tops += [mean, lower, upper]
        if ci is not None:
            yerr = [[mean - lower], [upper - mean]]
            ax.errorbar(i, mean, yerr=yerr, color="black", capsize=3, lw=1)
    if max(tops) <= 0.0 and min(tops) >= 0.0:
        ax.set_ylim(0.0, 1.0)  # all zero: a flat axis from 0, not one centred on it
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=35, ha="right", fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.tick_params(axis="y", labelsize=7)
    ax.grid(axis="y", alpha=0.3)


def _outcome_of(env: Any) -> str:
    """The env's word for the agents that got out ("evacuated"), from its registry entry; "out"
    for a result of an env that is not registered here."""
    try:
        return get_spec(env).outcome
    except InputError:
        return "out"


def plot_compare(result: dict, out: str | Path, metrics: Sequence[str] | None = None) -> Path:
    """Draw a compare ``result`` (see :func:`antmarch.agents.evaluation.compare.compare`) to ``out``.

    out: a .png, .svg or .pdf path; its folder must exist. Written atomically.
    metrics: the metric keys to draw as bars, default every metric of the table with a value.

    Returns the path written. Raises :class:`PlotExtraMissing` (an ImportError and a
    ValueError) without matplotlib, and ValueError for a bad path or metric.
    """
    out = Path(out)
    fmt = FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise InputError(f"--plot: expected a {', '.join(FORMATS)} path, got {str(out)!r}")
    if not out.parent.is_dir():
        raise InputError(f"--plot: folder {str(out.parent)!r} does not exist")
    if not result.get("teams"):
        raise InputError("result: holds no teams to plot")
    chosen, zero = panels(result, metrics)
    figure_cls, canvas_cls = _figure_api()
    share = result.get("outcome") or _outcome_of(result.get("env"))
    BOUNDS.setdefault(f"{share}_pct", (0.0, 100.0))
    rows = 1 + math.ceil(len(chosen) / _PANELS_PER_ROW) if chosen else 1
    fig = figure_cls(figsize=(3.2 * _PANELS_PER_ROW, 3.0 + 2.6 * (rows - 1)), layout="constrained")
    canvas_cls(fig)
    grid = fig.add_gridspec(rows, _PANELS_PER_ROW, height_ratios=[1.3] + [1.0] * (rows - 1))
    palette = [f"C{i}" for i in range(10)]
    colors = {name: palette[i % len(palette)] for i, name in enumerate(result["teams"])}
    _draw_curves(fig.add_subplot(grid[0, :]), result, colors, share)
    for k, (key, title) in enumerate(chosen):
        ax = fig.add_subplot(grid[1 + k // _PANELS_PER_ROW, k % _PANELS_PER_ROW])
        _draw_bars(ax, result, key, title, colors)
    if zero:
        fig.supxlabel(f"zero for every team, so not drawn: {', '.join(zero)}", fontsize=9, color="0.3")
    seeds = result.get("seeds", [])
    fig.suptitle(f"{result.get('env', '')}: {len(seeds)} seeds, mean ± 95% CI", fontsize=11)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    atomic_write(out, buf.getvalue())
    return out
