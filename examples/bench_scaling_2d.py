"""Planning time against the number of obstacles: the MAKLINK graph and ``aco_improved``.

    python examples/bench_scaling_2d.py [--repeats 5] [--sizes 10 50 200 1000] [--clearance 0.9 [--join mitre]]

Scenes are ``antmarch.planners.random_scenes.grid_scene(n)``: one random convex obstacle
(3 to 6 corners) in each 20 m cell of a square grid, S left and T right. For each n: the
free space, the MAKLINK graph (links built automatically), ``aco_improved`` with 20 ants x
100 iterations on it, and their sum, as medians over ``--repeats`` fresh problems (wall
time and, as the machine may be shared, the process's CPU time), plus the growth exponent
b of time ~ n^b fitted between consecutive sizes and over all of them. The number of
obstacle vertices is capped by ``MAX_PLAN_VERTICES`` (planners/budget.py); sizes past it
are reported as refused. ``--clearance`` plans for a body of that radius (the obstacles grown
by it, ``--join`` the shape of their grown corners); the load average is printed with the table.
``--record`` also saves docs/results/scaling-2d.json (with a clearance: scaling-2d-clearance.json).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from
from antmarch.planners import PlanError, prepare_2d
from antmarch.planners.geometry import CLEARANCE_JOINS, DEFAULT_CLEARANCE_JOIN
from antmarch.planners.random_scenes import grid_scene

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def measure(n: int, repeats: int, clearance: float = 0.0, join: str = DEFAULT_CLEARANCE_JOIN) -> dict:
    polygons, bounds, start, goal = grid_scene(n, seed=0)
    prepare_2d(polygons, bounds, start, goal).solve("aco_improved", seed=0, with_optimum=False)  # warm-up
    rows = []
    for k in range(repeats):
        problem, w_free, c_free = _timed(
            lambda: prepare_2d(polygons, bounds, start, goal, clearance=clearance, clearance_join=join)
        )
        graph, w_graph, c_graph = _timed(lambda p=problem: p.graph)
        result, w_aco, c_aco = _timed(
            lambda p=problem, k=k: p.solve("aco_improved", seed=k, with_optimum=False)
        )
        rows.append((w_free, w_graph, w_aco, c_free, c_graph, c_aco))
    med = np.median(np.array(rows), axis=0)
    return {
        "n": n,
        "vertices": sum(len(p) for p in polygons),
        "links": graph.n_links,
        "free": med[0],
        "graph": med[1],
        "aco": med[2],
        "cpu_graph": med[4],
        "cpu_aco": med[5],
        "length": result.length,
        "gap": result.gap_to_point_set,
    }


def main(argv: Sequence[str] | None = None) -> None:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="fresh problems per size (default 5)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 50, 200, 1000], help="obstacle counts")
    parser.add_argument("--clearance", type=float, default=0.0, help="radius of the body, m (default 0)")
    parser.add_argument(
        "--join",
        choices=CLEARANCE_JOINS,
        default=DEFAULT_CLEARANCE_JOIN,
        help=f"grown corners (default {DEFAULT_CLEARANCE_JOIN}, as the planners')",
    )
    add_record_option(parser)
    args = parser.parse_args(argv)
    rows, cells = [], []
    load0 = os.getloadavg()[0]
    for n in args.sizes:
        try:
            r = measure(n, max(1, args.repeats), args.clearance, args.join)
        except (PlanError, ValueError) as e:
            cells.append([n, "-", "-", f"refused: {e}", "", "", "", "", ""])
            continue
        rows.append(r)
        cells.append(
            [n, r["vertices"], r["links"], f"{r['free']:.3f}", f"{r['graph']:.3f}", f"{r['aco']:.3f}"]
            + [
                f"{r['graph'] + r['aco']:.3f}",
                f"{r['cpu_graph'] + r['cpu_aco']:.3f}",
                f"{100 * r['gap']:.2f}%",
            ]
        )
        print(f"{n} obstacles done", file=sys.stderr, flush=True)
    columns = [
        "obstacles",
        "vertices",
        "links",
        "free space, s",
        "MAKLINK graph, s",
        "aco_improved 20x100, s",
        "graph + aco, s (wall)",
        "graph + aco, s (CPU)",
        "aco gap to its point-set optimum",
    ]
    note = ""
    if len(rows) >= 2:
        ns = np.array([r["n"] for r in rows], dtype=float)
        ts = np.array([r["cpu_graph"] + r["cpu_aco"] for r in rows])
        steps = ", ".join(
            f"{int(ns[i])}->{int(ns[i + 1])}: {math.log(ts[i + 1] / ts[i]) / math.log(ns[i + 1] / ns[i]):.2f}"
            for i in range(len(rows) - 1)
        )
        b = np.polyfit(np.log(ns), np.log(ts), 1)[0]
        note = f"Growth exponent b of CPU time (graph + aco) ~ n^b: {steps}; fitted over all sizes: {b:.2f}."
    caption = (
        f"clearance {args.clearance} m, {args.join} corners, median of {max(1, args.repeats)} fresh problems; "
        f"load average {load0:.2f} at the start, {os.getloadavg()[0]:.2f} at the end (read the CPU column)"
    )
    name = "scaling-2d" if args.clearance == 0 else "scaling-2d-clearance"
    publish(table_from(name, command_of(__file__, argv), columns, cells, caption, note), ROOT, args.record)


if __name__ == "__main__":
    main()
