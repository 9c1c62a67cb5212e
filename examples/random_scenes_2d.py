"""The two 2D colonies on generated scenes, where they do real work (the station is easy).

    python examples/random_scenes_2d.py                 # 30 scenes x 20 seeds
    python examples/random_scenes_2d.py --scenes 10 --seeds 5
    # the short corridors of the convergence test: greedy ant >= 3% off, <= 5 links, 20 x 500
    python examples/random_scenes_2d.py --obstacles 2 3 4 6 --scenes 150 --hard --max-links 5 --iterations 500
    # --record also saves docs/results/random-scenes-2d.json (with --hard: random-scenes-2d-hard.json)

Scenes are ``antmarch.planners.random_scenes.random_scene(k, n)`` for k = 0..scenes-1 and each
n of ``--obstacles`` (default 6): up to n random convex obstacles in 200 m x 200 m. ``--hard``
keeps the scenes where a greedy ant of each colony is >= 3% above its point-set optimum,
``--max-links`` those whose Dijkstra corridor has at most that many links. For each colony (``aco_improved``, Yan's as
the seed writes it; ``aco_plus``, ours), over all scenes and seeds: the gap of a single
greedy ant (one ant, one iteration, always the best pheromone x heuristic) to the colony's
point-set optimum (the exact best over the same division points, by DP), the median and
worst best iteration, the median and worst final gap to that optimum, and the share of runs
that end within 0.5 % of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import ResultTable, add_record_option, command_of, publish, table_from
from antmarch.planners import (
    ImprovedACOParams,
    PlusACOParams,
    guide_points,
    path_length,
    point_set_optimum,
    prepare_2d,
)
from antmarch.planners.random_scenes import random_scene

COLONIES = ("aco_improved", "aco_plus")


def greedy_gap(problem, method: str) -> float:
    """Gap of one greedy ant to the point-set optimum of ``method``'s own points.

    The plus colony's: one ant, one iteration, always the best pheromone x heuristic. The
    improved colony's greedy ant (flat pheromone) takes the point nearest O on every link:
    the direction rule's own path.
    """
    points = problem.link_points(method)
    best, _, _ = point_set_optimum(points)
    if method == "aco_plus":
        r = problem.solve(
            method, seed=0, params=PlusACOParams(n_ants=1, n_iterations=1, q0=1.0), with_optimum=False
        )
        return r.length / best - 1.0
    return path_length(points.path(0, guide_points(points)[0, : points.nlinks[0]])) / best - 1.0


def scenes(n_scenes: int, obstacles=(6,), hard: bool = False, max_links: int | None = None) -> list:
    """The prepared problems of the chosen generated scenes, with their greedy gaps per colony."""
    chosen = []
    for n in obstacles:
        for k in range(n_scenes):
            problem = prepare_2d(*random_scene(k, n))
            if max_links is not None and problem.link_points("aco_improved").nlinks[0] > max_links:
                continue
            greedy = {m: greedy_gap(problem, m) for m in COLONIES}
            if hard and min(greedy.values()) < 0.03:
                continue
            chosen.append((problem, greedy))
    return chosen


def measure(chosen: list, n_seeds: int, n_iterations: int = 100) -> dict[str, dict]:
    """Per colony: greedy gaps (per scene), best iterations and final gaps (per run), 20 ants."""
    out = {m: {"greedy": [], "iterations": [], "gaps": []} for m in COLONIES}
    params = {
        "aco_improved": ImprovedACOParams(n_iterations=n_iterations),
        "aco_plus": PlusACOParams(n_iterations=n_iterations),
    }
    for problem, greedy in chosen:
        for m in COLONIES:
            out[m]["greedy"].append(greedy[m])
            for seed in range(n_seeds):
                r = problem.solve(m, seed=seed, params=params[m], with_optimum=False)
                out[m]["iterations"].append(r.best_iteration)
                out[m]["gaps"].append(r.gap_to_point_set)
    return out


ROOT = Path(__file__).resolve().parents[1]


def table(
    res: dict[str, dict], n_scenes: int, n_seeds: int, n_iterations: int, name: str, command: str
) -> ResultTable:
    columns = [
        "colony",
        "greedy ant's gap (median / worst)",
        "best iteration (median / worst)",
        "final gap to point-set optimum (median / worst)",
        "runs within 0.5 %",
    ]
    cells = []
    for m in COLONIES:
        g = np.array(res[m]["greedy"])
        it = np.array(res[m]["iterations"])
        gap = np.array(res[m]["gaps"])
        cells.append(
            [
                m,
                f"{100 * np.median(g):.2f}% / {100 * g.max():.2f}%",
                f"{np.median(it):g} / {it.max()}",
                f"{100 * np.median(gap):.3f}% / {100 * gap.max():.2f}%",
                f"{100 * np.mean(gap <= 0.005):.1f}%",
            ]
        )
    caption = f"{n_scenes} random scenes x {n_seeds} seeds, 20 ants x {n_iterations} iterations"
    return table_from(name, command, columns, cells, caption)


def main(argv: Sequence[str] | None = None) -> None:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=30, help="generated scenes (default 30)")
    parser.add_argument("--seeds", type=int, default=20, help="seeds per scene and colony (default 20)")
    parser.add_argument("--obstacles", type=int, nargs="+", default=[6], help="obstacle counts (default 6)")
    parser.add_argument("--iterations", type=int, default=100, help="iterations of each colony (default 100)")
    parser.add_argument("--hard", action="store_true", help="only scenes where a greedy ant is >= 3%% off")
    parser.add_argument(
        "--max-links", type=int, default=None, help="only corridors of at most this many links"
    )
    add_record_option(parser)
    args = parser.parse_args(argv)
    if min(args.scenes, args.seeds, args.iterations, *args.obstacles) < 1:
        parser.error("--scenes, --seeds, --iterations and --obstacles: must be >= 1")
    chosen = scenes(args.scenes, args.obstacles, args.hard, args.max_links)
    if not chosen:
        parser.error("no generated scene meets --hard / --max-links; try more --scenes")
    res = measure(chosen, args.seeds, args.iterations)
    name = "random-scenes-2d-hard" if args.hard else "random-scenes-2d"
    out = table(res, len(chosen), args.seeds, args.iterations, name, command_of(__file__, argv))
    publish(out, ROOT, args.record)


if __name__ == "__main__":
    main()
