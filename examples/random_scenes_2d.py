"""The two 2D colonies on generated scenes, where they do real work (the station is easy).

    python examples/random_scenes_2d.py                 # 30 scenes x 20 seeds
    python examples/random_scenes_2d.py --scenes 10 --seeds 5

Scenes are ``antmarch.planners.random_scenes.random_scene(k, 6)`` for k = 0..scenes-1: up to
six random convex obstacles in 200 m x 200 m. For each colony (``aco_improved``, Yan's as
the seed writes it; ``aco_plus``, ours), over all scenes and seeds: the gap of a single
greedy ant (one ant, one iteration, always the best pheromone x heuristic) to the colony's
point-set optimum (the exact best over the same division points, by DP), the median and
worst best iteration, the median and worst final gap to that optimum, and the share of runs
that end within 0.5 % of it.
"""

from __future__ import annotations

import argparse

import numpy as np

from antmarch.planners import PlusACOParams, guide_points, path_length, point_set_optimum, prepare_2d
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


def measure(n_scenes: int, n_seeds: int, first: int = 0) -> dict[str, dict]:
    """Per colony: greedy gaps (per scene), best iterations and final gaps (per run)."""
    out = {m: {"greedy": [], "iterations": [], "gaps": []} for m in COLONIES}
    for k in range(first, first + n_scenes):
        polygons, bounds, start, goal = random_scene(k, 6)
        problem = prepare_2d(polygons, bounds, start, goal)
        for m in COLONIES:
            out[m]["greedy"].append(greedy_gap(problem, m))
            for seed in range(n_seeds):
                r = problem.solve(m, seed=seed, with_optimum=False)
                out[m]["iterations"].append(r.best_iteration)
                out[m]["gaps"].append(r.gap_to_point_set)
    return out


def markdown(res: dict[str, dict], n_scenes: int, n_seeds: int) -> str:
    lines = [
        f"{n_scenes} random scenes x {n_seeds} seeds, 20 ants x 100 iterations",
        "",
        "| colony | greedy ant's gap (median / worst) | best iteration (median / worst) "
        "| final gap to point-set optimum (median / worst) | runs within 0.5 % |",
        "|---|---|---|---|---|",
    ]
    for m in COLONIES:
        g = np.array(res[m]["greedy"])
        it = np.array(res[m]["iterations"])
        gap = np.array(res[m]["gaps"])
        lines.append(
            f"| {m} | {100 * np.median(g):.2f}% / {100 * g.max():.2f}% | {np.median(it):g} / {it.max()} "
            f"| {100 * np.median(gap):.3f}% / {100 * gap.max():.2f}% | {100 * np.mean(gap <= 0.005):.1f}% |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=30, help="generated scenes (default 30)")
    parser.add_argument("--seeds", type=int, default=20, help="seeds per scene and colony (default 20)")
    args = parser.parse_args()
    if args.scenes < 1 or args.seeds < 1:
        parser.error("--scenes and --seeds: must be >= 1")
    print(markdown(measure(args.scenes, args.seeds), args.scenes, args.seeds))


if __name__ == "__main__":
    main()
