"""The planners' and the comparison's figures: markers whole inside the map, a colour bar, and
error bars that never reach below zero (or above 100 %) for metrics that cannot."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from antmarch.agents.evaluation.compare import COLUMNS  # noqa: E402
from antmarch.agents.plots.figures import new_figure  # noqa: E402
from antmarch.agents.plots.plot3d import draw_plan3d  # noqa: E402
from antmarch.agents.plots.plot_compare import (  # noqa: E402
    BOUNDS,
    _draw_bars,
    error_bar_ends,
    plot_compare,
)
from antmarch.planners.terrain import Terrain  # noqa: E402


def fake_plan(path: np.ndarray, opt_path: np.ndarray) -> SimpleNamespace:
    """What the plot reads of a Plan3DResult."""
    optimal = SimpleNamespace(path=opt_path, cost=10.0)
    history = np.linspace(14.0, 10.5, 30)
    return SimpleNamespace(path=path, cost=10.5, optimal=optimal, history=history, best_iteration=25)


def marker_boxes_inside(fig, ax) -> list[tuple[str, bool]]:
    """For the start and goal markers: is each marker's whole disc inside the axes (in pixels)?"""
    fig.canvas.draw()
    box = ax.get_window_extent()
    out = []
    for line in ax.get_lines():
        if line.get_label() not in ("start", "goal"):
            continue
        xy = ax.transData.transform(np.column_stack([line.get_xdata(), line.get_ydata()]))[0]
        r = 0.5 * line.get_markersize() * fig.dpi / 72.0 + 0.5 * line.get_markeredgewidth() * fig.dpi / 72.0
        inside = box.x0 <= xy[0] - r and xy[0] + r <= box.x1 and box.y0 <= xy[1] - r and xy[1] + r <= box.y1
        out.append((line.get_label(), bool(inside)))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["book", "march"])
def test_start_and_goal_markers_at_the_map_corners_are_drawn_whole_and_there_is_a_colour_bar(objective):
    rng = np.random.default_rng(0)
    # 81 nodes a side: half a cell is too thin a margin for a marker, so the axes must add one.
    terrain = Terrain(rng.uniform(0.0, 900.0, (81, 81)), 25.0, name="t")
    if objective == "book":
        corners = np.array([[1.0, 1.0, 0.0], [41.0, 39.0, 0.0], [81.0, 81.0, 0.0]])
    else:
        corners = np.array([[0.0, 0.0, 0.0], [1000.0, 900.0, 0.0], [2000.0, 2000.0, 0.0]])
    fig = new_figure(figsize=(12.5, 5.2), layout="constrained")
    ax_map, _, colorbar = draw_plan3d(fig, terrain, fake_plan(corners, corners), objective)
    found = marker_boxes_inside(fig, ax_map)
    assert [name for name, _ in found] == ["start", "goal"]
    assert all(inside for _, inside in found), found
    # The markers are inside the axes limits, with room to spare.
    (x0, x1), (y0, y1) = ax_map.get_xlim(), ax_map.get_ylim()
    assert x0 < corners[:, 0].min() and corners[:, 0].max() < x1
    assert y0 < corners[:, 1].min() and corners[:, 1].max() < y1
    assert colorbar.ax.get_ylabel() == "elevation (m)"
    lo, hi = colorbar.mappable.get_clim()
    assert lo == pytest.approx(terrain.heights.min()) and hi == pytest.approx(terrain.heights.max())


def test_every_metric_of_the_table_has_bounds_and_shares_stop_at_100():
    assert set(BOUNDS) == {key for key, _ in COLUMNS}
    assert all(lo == 0.0 for lo, _ in BOUNDS.values())
    assert BOUNDS["evacuated_pct"] == (0.0, 100.0) and BOUNDS["replans"] == (0.0, None)
    assert error_bar_ends("replans", 0.8, 2.0) == (0.0, 2.8)
    assert error_bar_ends("planning_cpu_s", 0.3, 0.9) == (0.0, pytest.approx(1.2))
    assert error_bar_ends("evacuated_pct", 95.0, 10.0) == (85.0, 100.0)
    assert error_bar_ends("mean_time_s", 50.0, 5.0) == (45.0, 55.0)  # within bounds: unchanged
    assert error_bar_ends("some_signed_metric", 0.5, 2.0) == (-1.5, 2.5)  # unknown: no bound


def compare_result() -> dict:
    def team(replans, cpu, evac):
        return {
            "summary": {
                "replans": {"mean": replans[0], "ci95": replans[1], "n": 3},
                "planning_cpu_s": {"mean": cpu[0], "ci95": cpu[1], "n": 3},
                "evacuated_pct": {"mean": evac[0], "ci95": evac[1], "n": 3},
            },
            "curve": [[0.0, 0.0], [10.0, evac[0]]],
            "episodes": [{"curve": [[0.0, 0.0], [10.0, evac[0]]]}] * 3,
        }

    return {
        "env": "evacuation",
        "seeds": [0, 1, 2],
        "teams": {
            "aco": team((0.7, 1.9), (0.2, 0.8), (96.0, 9.0)),
            "greedy": team((0.0, 0.0), (0.0, 0.0), (60.0, 20.0)),
        },
    }


def test_compare_error_bars_stop_at_zero_and_at_100_percent():
    result = compare_result()
    for key, title in [
        ("replans", "replans"),
        ("planning_cpu_s", "planning CPU s"),
        ("evacuated_pct", "evacuated %"),
    ]:
        fig = new_figure()
        ax = fig.add_subplot()
        _draw_bars(ax, result, key, title, {"aco": "C0", "greedy": "C1"})
        ends = []
        for container in ax.containers:
            if hasattr(container, "has_yerr") and container.has_yerr:
                for coll in container.lines[2]:
                    for seg in coll.get_segments():
                        ends += [seg[:, 1].min(), seg[:, 1].max()]
        assert ends, key
        assert min(ends) >= 0.0, (key, min(ends))
        if key == "evacuated_pct":
            assert max(ends) <= 100.0
        else:
            assert max(ends) > result["teams"]["aco"]["summary"][key]["mean"]  # the upper half stays
        assert ax.get_ylim()[0] >= 0.0


def test_compare_plot_is_written(tmp_path):
    import imageio.v3 as iio

    out = plot_compare(compare_result(), tmp_path / "c.png")
    image = iio.imread(out)
    assert image.ndim == 3 and image.std() > 10
    assert [p.name for p in tmp_path.iterdir()] == ["c.png"]


def test_a_metric_zero_for_every_team_gets_no_panel_but_a_mention(tmp_path):
    from antmarch.agents.plots.plot_compare import panels

    result = compare_result()
    for team in result["teams"].values():
        team["summary"]["casualties"] = {"mean": 0.0, "ci95": 0.0, "n": 3}
    drawn, zero = panels(result)
    keys = [k for k, _ in drawn]
    assert "casualties" not in keys and "replans" in keys and "evacuated_pct" in keys
    assert zero == [dict(COLUMNS)["casualties"]]
    # one team above zero, and the panel is back
    result["teams"]["aco"]["summary"]["casualties"] = {"mean": 0.3, "ci95": 0.5, "n": 3}
    assert "casualties" in [k for k, _ in panels(result)[0]]
    # asked for by name, it is drawn even at zero
    result["teams"]["aco"]["summary"]["casualties"] = {"mean": 0.0, "ci95": 0.0, "n": 3}
    assert [k for k, _ in panels(result, ["casualties"])[0]] == ["casualties"]
    assert plot_compare(result, tmp_path / "c.png").is_file()
