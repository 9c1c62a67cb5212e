"""Figures of a 3D plan: the path on a hillshaded elevation map (the seed's Fig. 9/13) and the
colony's convergence (Fig. 11). matplotlib is imported only here, and only when asked.

The map's image covers each grid cell whole (a node's cell reaches half a cell either side of
it), and the axes reach a margin beyond the map, so the start and goal markers at its edge are
drawn whole. A colour bar beside the map gives the elevation of the colours.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.plots.figures import new_figure, save_figure
from antmarch.planners.aco3d import Plan3DResult
from antmarch.planners.terrain import Terrain
from antmarch.planners.threats import Threat

__all__ = ["MAP_MARGIN", "draw_plan3d", "plot_plan3d"]

MAP_MARGIN = 0.05  # of the map's span, the axes reach this far beyond the map on each side


def draw_plan3d(fig, terrain: Terrain, result: Plan3DResult, objective: str, threats: Sequence[Threat] = ()):
    """Draw the map and the convergence curve on ``fig``; returns (map axes, convergence axes, colour bar)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LightSource, Normalize
    from matplotlib.patches import Circle

    h = terrain.heights
    nr, nc = terrain.shape
    if objective == "book":
        nodes = (1.0, float(nc), 1.0, float(nr))  # grid indices, as the book's path points
        half = 0.5
    else:
        xmin, ymin, xmax, ymax = terrain.extent
        nodes = (xmin, xmax, ymin, ymax)
        half = 0.5 * terrain.cell_size
    # The image's pixels are the cells round the nodes.
    extent = (nodes[0] - half, nodes[1] + half, nodes[2] - half, nodes[3] + half)
    ax_map, ax_conv = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.3, 1]})
    ls = LightSource(azdeg=315, altdeg=45)
    dx = terrain.cell_size
    cmap = colormaps["terrain"]
    shaded = ls.shade(h, cmap=cmap, vert_exag=1.0, dx=dx, dy=dx, blend_mode="overlay")
    ax_map.imshow(shaded, origin="lower", extent=extent, aspect="equal", interpolation="bilinear")
    ax_map.set_facecolor("0.93")
    span = max(extent[1] - extent[0], extent[3] - extent[2])
    pad = MAP_MARGIN * span
    ax_map.set_xlim(extent[0] - pad, extent[1] + pad)
    ax_map.set_ylim(extent[2] - pad, extent[3] + pad)
    colorbar = fig.colorbar(
        ScalarMappable(norm=Normalize(float(h.min()), float(h.max())), cmap=cmap),
        ax=ax_map,
        shrink=0.85,
        pad=0.02,
    )
    colorbar.set_label("elevation (m)")
    xs = np.linspace(nodes[0], nodes[1], nc)
    ys = np.linspace(nodes[2], nodes[3], nr)
    cs = ax_map.contour(xs, ys, h, levels=12, colors="k", linewidths=0.5, alpha=0.6)
    ax_map.clabel(cs, fontsize=6, fmt="%d")
    for t in threats:
        if objective == "book":
            continue
        ax_map.add_patch(Circle(t.position, t.range, color="red", alpha=0.12))
        ax_map.plot(
            *t.position, marker="^", color="red", markersize=11, markeredgecolor="k", linestyle="none"
        )
    opt = result.optimal
    if opt is not None:
        ax_map.plot(
            opt.path[:, 0],
            opt.path[:, 1],
            "--",
            color="black",
            lw=1.8,
            zorder=4,  # on top of the colony's route, which often shares most of it
            label=f"DP optimum {opt.cost:.1f}",
        )
    ax_map.plot(
        result.path[:, 0], result.path[:, 1], "-", color="blue", lw=2.0, label=f"ACO {result.cost:.1f}"
    )
    ax_map.plot(
        *result.path[0, :2], "o", color="lime", markeredgecolor="k", markersize=9, label="start", zorder=5
    )
    ax_map.plot(
        *result.path[-1, :2], "*", color="yellow", markeredgecolor="k", markersize=14, label="goal", zorder=5
    )
    ax_map.set_title(f"{terrain.name or 'terrain'}: {objective} path")
    ax_map.set_xlabel("x (grid index)" if objective == "book" else "x (m)")
    ax_map.set_ylabel("y (grid index)" if objective == "book" else "y (m)")
    ax_map.legend(loc="lower right", fontsize=7)
    it = np.arange(1, result.history.size + 1)
    ax_conv.plot(it, result.history, color="blue", label="ACO best so far")
    if opt is not None:
        ax_conv.axhline(opt.cost, color="k", ls="--", lw=1, label="DP optimum")
    ax_conv.axvline(
        result.best_iteration, color="grey", ls=":", lw=1, label=f"found at {result.best_iteration}"
    )
    ax_conv.set_xlabel("iteration")
    ax_conv.set_ylabel("best fitness" if objective == "book" else "best cost (m)")
    ax_conv.set_title("convergence")
    ax_conv.legend(fontsize=8)
    return ax_map, ax_conv, colorbar


def plot_plan3d(
    out: str | Path, terrain: Terrain, result: Plan3DResult, objective: str, threats: Sequence[Threat] = ()
) -> Path:
    """Write the map (left) and the convergence curve (right) to ``out`` (.png, .svg or .pdf), atomically."""
    fig = new_figure(figsize=(12.5, 5.2), layout="constrained")
    draw_plan3d(fig, terrain, result, objective, threats)
    return save_figure(fig, out, dpi=110)
