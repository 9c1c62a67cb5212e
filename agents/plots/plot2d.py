"""Figures of the 2D planners, like the seed's Fig. 6 (paths over the map) and Fig. 7 (convergence).

matplotlib (the ``plot`` extra) is imported only when a plot is asked for.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from antmarch.agents.plots.figures import new_figure, save_figure

__all__ = ["plot_plan2d"]

_STYLE = {
    "dijkstra": {"color": "#d62728", "label": "Dijkstra"},
    "aco_basic": {"color": "#1f77b4", "label": "basic ACO"},
    "aco_improved": {"color": "#2ca02c", "label": "improved ACO (Yan)"},
    "aco_plus": {"color": "#9467bd", "label": "ACO plus (ours)"},
    "optimal": {"color": "#000000", "label": "optimal (visibility graph)"},
}


def plot_plan2d(scene: Any, problem: Any, results: dict, out: str | Path) -> Path:
    """Write the map with the paths (left) and the convergence curves (right) to ``out``.

    ``scene`` gives the obstacles, exits and fires; ``problem`` the MAKLINK links;
    ``results`` maps method names to PlanResult. ``out`` ends in .png, .svg or .pdf and
    its folder exists; it is written atomically (a temporary file, then a rename).
    """
    fig = new_figure(figsize=(13, 6))
    ax_map, ax_conv = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.1]})
    _draw_map(ax_map, scene, problem, results)
    _draw_convergence(ax_conv, results)
    fig.tight_layout()
    return save_figure(fig, out, dpi=120)


def _draw_map(ax, scene, problem, results) -> None:
    xmin, ymin, xmax, ymax = scene.bounds
    ax.add_patch(_border(xmin, ymin, xmax, ymax))
    for obs in scene.obstacles:
        poly = np.vstack([obs.polygon, obs.polygon[:1]])
        ax.fill(poly[:, 0], poly[:, 1], color="#b0b0b0", zorder=1)
        cx, cy = obs.polygon.mean(axis=0)
        text = obs.name if not obs.label else f"{obs.name}\n{obs.label}"
        ax.text(cx, cy, text, ha="center", va="center", fontsize=9, zorder=5)
    for ex in scene.exits:
        poly = np.vstack([ex.polygon, ex.polygon[:1]])
        ax.fill(poly[:, 0], poly[:, 1], color="#9edae5", zorder=1)
        cx, cy = ex.polygon.mean(axis=0)
        ax.text(cx, cy, ex.name, ha="center", va="center", fontsize=9, weight="bold", zorder=5)
    for fire in scene.fires:
        poly = np.vstack([fire.polygon, fire.polygon[:1]])
        ax.fill(poly[:, 0], poly[:, 1], color="#ff9896", alpha=0.7, zorder=1)
    links = problem.graph.links
    for k, (p, q) in enumerate(links):
        ax.plot([p[0], q[0]], [p[1], q[1]], ls="--", lw=0.8, color="#ff7f0e", zorder=2)
        if len(links) <= 40:
            m = 0.5 * (p + q)
            ax.text(m[0], m[1], f"v{k + 1}", fontsize=6, color="#ff7f0e", zorder=3)
    for method, res in results.items():
        style = _STYLE[method]
        path = res.path
        # the optimum is drawn wide and pale underneath, so a path that reaches it stays visible
        wide = method == "optimal"
        ax.plot(path[:, 0], path[:, 1], "-" if wide else "-o", ms=2.5, lw=5 if wide else 1.6,
                alpha=0.3 if wide else 1.0, color=style["color"], zorder=3 if wide else 4,
                label=f"{style['label']}: {res.length:.1f}")  # fmt: skip
    s, t = problem.start, problem.goal
    ax.plot(*s, "k^", ms=8, zorder=6)
    ax.plot(*t, "k*", ms=11, zorder=6)
    ax.annotate("S", s, textcoords="offset points", xytext=(5, 5))
    ax.annotate("T", t, textcoords="offset points", xytext=(5, 5))
    # a margin beyond the bounds, so labels of exits on the border are drawn whole
    pad = 0.03 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_title(f"{scene.name}: paths over the MAKLINK graph")
    # below the map, so it covers none of it
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=3, fontsize=8, frameon=False)


def _border(xmin, ymin, xmax, ymax):
    from matplotlib.patches import Rectangle

    return Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, lw=1.2, color="black")


def _draw_convergence(ax, results) -> None:
    n = max((len(r.history) for r in results.values() if r.history is not None), default=1)
    iters = np.arange(1, n + 1)
    for method in ("dijkstra", "optimal"):
        if method in results:
            style = _STYLE[method]
            ax.plot(iters, np.full(n, results[method].length), "--", color=style["color"],
                    label=f"{style['label']}: {results[method].length:.1f}")  # fmt: skip
    for method in ("aco_basic", "aco_improved", "aco_plus"):
        if method in results:
            r = results[method]
            style = _STYLE[method]
            ax.plot(np.arange(1, len(r.history) + 1), r.history, color=style["color"],
                    label=f"{style['label']}: {r.length:.1f} (iteration {r.best_iteration})")  # fmt: skip
    ax.set_xlabel("iteration")
    ax.set_ylabel("best path length so far")
    ax.set_title("convergence")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
