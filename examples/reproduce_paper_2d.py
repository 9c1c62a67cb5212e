"""Reproduce the seed's 2D experiment on the station map and print a markdown table.

    python examples/reproduce_paper_2d.py            # 20 seeds
    python examples/reproduce_paper_2d.py --seeds 5
    python examples/reproduce_paper_2d.py --record   # also saves docs/results/paper-2d.json

For each method: the path length (min / median / max over the seeds for the colonies),
the median length at iteration 20 (where the seed reads its improved colony), the median
and worst best iteration, the median gap to the continuous optimum, and the seed's own
figure beside it. ``aco_improved`` is Yan's colony as the seed writes it; ``aco_plus`` is
ours (planners/aco2d.py lists its additions; examples/ablation_2d.py measures them). The seed's "181 m" for Dijkstra is the textbook's sum of the first 5 of
the path's 7 legs; both that sum and the true length are printed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import ResultTable, add_record_option, command_of, publish, table_from
from antmarch.envs import load_scene
from antmarch.planners import METHODS_2D, Problem2D

PAPER = {
    "dijkstra": "181 m",
    "aco_basic": "174 m @ iteration 380",
    "aco_improved": "172.5 m @ iteration 20",
    "aco_plus": "(ours, not in the seed)",
    "optimal": "(not reported)",
}


def summary(n_seeds: int = 20) -> tuple[list[dict], dict]:
    """Rows of the table, and the Dijkstra facts (true length, legs, the book's partial sum)."""
    problem = Problem2D.from_scene(load_scene("station"))
    rows = []
    dijkstra = problem.solve("dijkstra")
    opt = problem.optimal
    for method in METHODS_2D:
        if method.startswith("aco_"):
            runs = [problem.solve(method, seed=s) for s in range(n_seeds)]
        else:
            runs = [dijkstra if method == "dijkstra" else opt]
        lengths = np.array([r.length for r in runs])
        iters = [r.best_iteration for r in runs if r.best_iteration is not None]
        pts = [r.point_set_optimum for r in runs if r.point_set_optimum is not None]
        rows.append(
            {
                "method": method,
                "min": lengths.min(),
                "median": float(np.median(lengths)),
                "max": lengths.max(),
                "best_iteration": float(np.median(iters)) if iters else None,
                "worst_iteration": max(iters) if iters else None,
                "at_20": float(np.median([r.history[min(19, len(r.history) - 1)] for r in runs]))
                if iters
                else None,
                "gap": float(np.median([(x - opt.length) / opt.length for x in lengths])),
                "point_set_optimum": pts[0] if pts else None,
                "hits": sum(abs(r.length - r.point_set_optimum) <= 1e-9 * r.length for r in runs)
                if pts
                else None,
                "runs": len(runs),
            }
        )
    facts = {
        "true_length": dijkstra.length,
        "legs": dijkstra.extras["leg_lengths"],
        "book_length": dijkstra.extras["book_length"],
    }
    return rows, facts


ROOT = Path(__file__).resolve().parents[1]


def table(rows: list[dict], facts: dict, command: str) -> ResultTable:
    n = max(r["runs"] for r in rows)
    columns = [
        "method",
        f"length, m (min / median / max over {n} seeds)",
        "at iteration 20, m (median)",
        "best iteration (median / worst)",
        "gap to optimal (median)",
        "optimum of its point set, m (seeds reaching it)",
        "seed paper",
    ]
    cells = []
    for r in rows:
        if r["runs"] > 1:
            length = f"{r['min']:.2f} / {r['median']:.2f} / {r['max']:.2f}"
        else:
            length = f"{r['median']:.2f}"
        if r["method"] == "dijkstra":
            length += f" (the book's 5-leg sum: {facts['book_length']:.2f})"
        it = "-" if r["best_iteration"] is None else f"{r['best_iteration']:g} / {r['worst_iteration']}"
        at20 = "-" if r["at_20"] is None else f"{r['at_20']:.2f}"
        pts = (
            "-"
            if r["point_set_optimum"] is None
            else f"{r['point_set_optimum']:.2f} ({r['hits']}/{r['runs']})"
        )
        cells.append([r["method"], length, at20, it, f"{100 * r['gap']:.2f}%", pts, PAPER[r["method"]]])
    legs = " + ".join(f"{x:.2f}" for x in facts["legs"])
    note = f"Dijkstra's path has {len(facts['legs'])} legs: {legs} = {facts['true_length']:.2f} m."
    caption = "the station map: each method's path from the entrance to the exit"
    return table_from("paper-2d", command, columns, cells, caption, note)


def main(argv: Sequence[str] | None = None) -> None:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds per colony (default 20)")
    add_record_option(parser)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds: must be >= 1")
    rows, facts = summary(args.seeds)
    publish(table(rows, facts, command_of(__file__, argv)), ROOT, args.record)


if __name__ == "__main__":
    main()
