"""Reproduce the seed's 3D experiment: the paper terrain, the book model, population 20, 120 iterations.

Prints a markdown table over 20 seeds: the colony's best fitness, the iteration it was
found, the exact DP optimum and the gap; once with our eq. 6 heuristic (the default) and
once with the textbook's q = S*M*D. The seed reports "best fitness 126 at iteration 69".

    python examples/reproduce_paper_3d.py [--seeds 20] [--record]

``--record`` also saves the summary as docs/results/paper-3d.json.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from
from antmarch.envs.terrains import load_terrain
from antmarch.planners.aco3d import ACO3D, ACO3DParams, warm_up_kernels
from antmarch.planners.plane_lattice import book_lattice

ROOT = Path(__file__).resolve().parents[1]


def main(argv: Sequence[str] | None = None) -> None:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    add_record_option(parser)
    args = parser.parse_args(argv)
    warm_up_kernels()
    lattice = book_lattice(load_terrain("paper"))
    variants = {"eq6 (default)": ACO3DParams(), "textbook q=S*M*D": ACO3DParams.textbook()}
    runs = {
        name: [ACO3D(lattice, p).plan(np.random.default_rng(s)) for s in range(args.seeds)]
        for name, p in variants.items()
    }
    optimum = next(iter(runs.values()))[0].optimal.cost
    print(f"Paper terrain, book model, population 20, 120 iterations; DP optimum **{optimum:.4f}**\n")
    print("| seed | " + " | ".join(f"{n}: best (iter) | gap" for n in runs) + " |")
    print("|---:|" + "---:|---:|" * len(runs))
    for s in range(args.seeds):
        cells = [f"{r[s].cost:.4f} ({r[s].best_iteration}) | {100 * r[s].gap:.2f}%" for r in runs.values()]
        print(f"| {s} | " + " | ".join(cells) + " |")
    print()
    cells = []
    for name, rs in runs.items():
        costs = np.array([r.cost for r in rs])
        gaps = np.array([r.gap for r in rs])
        its = np.array([r.best_iteration for r in rs])
        at_opt = int(np.sum(gaps < 1e-12))
        cells.append(
            [name, f"{np.median(costs):.4f}", f"{costs.min():.4f}", f"{np.median(its):.0f}"]
            + [f"{100 * np.median(gaps):.2f}%", f"{100 * gaps.max():.2f}%", f"{at_opt}/{len(rs)}"]
        )
    columns = ["heuristic", "median best", "min best", "median iteration found", "median gap", "max gap"]
    columns.append("runs at optimum")
    caption = f"Paper terrain, book model, population 20, 120 iterations, {args.seeds} seeds; DP optimum {optimum:.4f}"
    note = (
        "Iterations are 1-based, as the seed counts them. The seed reports best fitness 126 at iteration 69."
    )
    publish(
        table_from("paper-3d", command_of(__file__, argv), columns, cells, caption, note), ROOT, args.record
    )


if __name__ == "__main__":
    main()
