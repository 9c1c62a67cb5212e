"""What each addition of ``aco_plus`` buys: each removed in turn, 20 seeds, station and held-out scenes.

    python examples/ablation_2d.py                    # 20 seeds, 20 held-out scenes
    python examples/ablation_2d.py --seeds 5 --scenes 5
    python examples/ablation_2d.py --record           # also saves docs/results/ablation-2d.json

Rows: ``aco_plus`` with all its additions; then without one of them (the others kept):

* ``- ACS exploitation``: q0 = 0, roulette only (as the seed);
* ``- length-to-go heuristic``: the improved colony's direction heuristic instead of the
  length still to go to the 10th power;
* ``- guide pheromone``: flat starting pheromone;
* ``- corridor search``: Dijkstra's link sequence only (as the seed);

and ``aco_improved``, Yan's colony as the seed writes it (all four removed). Columns: on the
station, the median length, the median best iteration and the seeds reaching the optimum;
on held-out random scenes (``random_scene(k, 6)`` for k = 1000.., never used to choose a
parameter), the median and worst gap to the continuous optimum over all scenes and seeds,
and the share of runs within 0.5 % of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import ResultTable, add_record_option, command_of, publish, table_from
from antmarch.envs import load_scene
from antmarch.planners import ImprovedACOParams, PlusACOParams, Problem2D, prepare_2d
from antmarch.planners.random_scenes import random_scene

HELD_OUT = 1000  # first scene seed of the held-out set

VARIANTS = (
    ("aco_plus", "aco_plus", PlusACOParams()),
    ("- ACS exploitation (q0 = 0)", "aco_plus", PlusACOParams(q0=0.0)),
    ("- length-to-go heuristic (direction rule)", "aco_plus", PlusACOParams(heuristic="direction")),
    ("- guide pheromone (flat)", "aco_plus", PlusACOParams(guide_floor=1.0)),
    ("- corridor search (Dijkstra's only)", "aco_plus", PlusACOParams(n_corridors=1)),
    ("aco_improved (all four removed)", "aco_improved", ImprovedACOParams()),
)


def _runs(problem, method, params, n_seeds):
    return [problem.solve(method, seed=s, params=params) for s in range(n_seeds)]


def measure(n_seeds: int, n_scenes: int) -> list[dict]:
    station = Problem2D.from_scene(load_scene("station"))
    scenes = [prepare_2d(*random_scene(HELD_OUT + k, 6)) for k in range(n_scenes)]
    rows = []
    for name, method, params in VARIANTS:
        st = _runs(station, method, params, n_seeds)
        gaps = np.array([r.gap_to_optimal for p in scenes for r in _runs(p, method, params, n_seeds)])
        rows.append(
            {
                "name": name,
                "station_median": float(np.median([r.length for r in st])),
                "station_iteration": float(np.median([r.best_iteration for r in st])),
                "station_hits": sum(r.gap_to_optimal <= 1e-9 for r in st),
                "median_gap": float(np.median(gaps)),
                "worst_gap": float(gaps.max()),
                "within": float(np.mean(gaps <= 0.005)),
                "runs": len(st),
                "scene_runs": len(gaps),
            }
        )
    return rows


ROOT = Path(__file__).resolve().parents[1]


def table(rows: list[dict], n_scenes: int, command: str) -> ResultTable:
    n = rows[0]["runs"]
    columns = [
        "variant",
        "station: median length, m",
        "station: best iteration (median)",
        "station: seeds at the optimum",
        f"{n_scenes} held-out scenes: gap to optimal (median / worst)",
        "runs within 0.5 %",
    ]
    cells = [
        [
            r["name"],
            f"{r['station_median']:.2f}",
            f"{r['station_iteration']:g}",
            f"{r['station_hits']}/{n}",
            f"{100 * r['median_gap']:.2f}% / {100 * r['worst_gap']:.2f}%",
            f"{100 * r['within']:.1f}%",
        ]
        for r in rows
    ]
    caption = (
        f"aco_plus with each addition removed in turn, {n} seeds; held-out scenes random_scene(1000 + k)"
    )
    return table_from("ablation-2d", command, columns, cells, caption)


def main(argv: Sequence[str] | None = None) -> None:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="seeds per variant and scene (default 20)")
    parser.add_argument("--scenes", type=int, default=20, help="held-out random scenes (default 20)")
    add_record_option(parser)
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.scenes < 1:
        parser.error("--seeds and --scenes: must be >= 1")
    publish(
        table(measure(args.seeds, args.scenes), args.scenes, command_of(__file__, argv)), ROOT, args.record
    )


if __name__ == "__main__":
    main()
