"""``antmarch plan2d``: the 2D planners on a scene (Dijkstra, basic ACO, Yan's improved ACO, ours, optimum).

``antmarch plan2d --scene station --json`` prints
``{"scene": str, "results": {METHOD: {"length", "path", "elapsed_s", ...}}}``; the ACO
methods add ``best_iteration`` and ``history``. ``--plot out.png`` also draws the
convergence curves and the paths over the map (needs the ``plot`` extra).
"""

from __future__ import annotations

import argparse
import math
import sys

from antmarch.planners.errors import InputError
from antmarch.planners.result import METHODS_2D

__all__ = ["add_parser", "print_text", "run"]

TEXTBOOK_SCENE = "station"  # the built-in scene that is the seed's map


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``plan2d`` and its options on the CLI's subparsers."""
    p = subparsers.add_parser(
        "plan2d",
        help="plan a 2D path on a scene with MAKLINK + Dijkstra, basic, improved (Yan) and plus (ours) ACO, "
        "and the optimum",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument(
        "--scene", default="station", help="built-in scene name or path to a scene JSON (default: station)"
    )
    p.add_argument(
        "--method",
        action="append",
        choices=METHODS_2D,
        help="method to run (repeat for several; default: all five)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the ACO random generator (default: 0)")
    p.add_argument(
        "--clearance",
        type=float,
        default=None,
        help="distance kept from obstacles, scene units (default: the scene's)",
    )
    p.add_argument(
        "--plot",
        metavar="OUT.png",
        default=None,
        help="write convergence curves and paths to this image (.png, .svg or .pdf; missing folders are created)",
    )
    return p


def run(args: argparse.Namespace) -> dict:
    """Plan on ``--scene`` with the chosen methods; the dict of the ``plan2d`` contract (DESIGN.md)."""
    from antmarch.agents.output.files import check_output
    from antmarch.agents.plots.figures import FORMATS
    from antmarch.envs.scene import load_scene
    from antmarch.planners.plan2d import Problem2D

    if args.seed < 0:
        raise InputError(f"--seed: must be an integer >= 0, got {args.seed}")
    if args.clearance is not None and not (math.isfinite(args.clearance) and args.clearance >= 0):
        raise InputError(f"--clearance: must be a finite number >= 0, got {args.clearance}")
    if args.plot:
        check_output(args.plot, "--plot", tuple(FORMATS))  # before the work, so a bad path costs nothing
    scene = load_scene(args.scene)
    methods = list(dict.fromkeys(args.method)) if args.method else list(METHODS_2D)
    problem = Problem2D.from_scene(scene, clearance=args.clearance)
    results = {}
    for method in METHODS_2D:
        if method in methods:
            print(f"plan2d: {method} ...", file=sys.stderr, flush=True)
            results[method] = problem.solve(method, seed=args.seed)
    out = {
        "scene": scene.name,
        "seed": args.seed,
        "clearance": problem.clearance,
        "results": {m: r.to_dict() for m, r in results.items()},
    }
    if args.plot:
        from antmarch.agents.plots.plot2d import plot_plan2d

        plot_plan2d(scene, problem, results, args.plot)
        out["plot"] = args.plot
    return out


def print_text(result: dict, args: argparse.Namespace) -> None:
    """The human output: one row per method, and the Dijkstra legs as the textbook sums them."""
    rows = result["results"]
    print(f"scene {result['scene']}  (seed {result['seed']}, clearance {result['clearance']})")
    header = (
        f"{'method':<13} {'length':>10} {'best it':>8} {'gap to opt':>11} {'gap to pts':>11} {'time':>10}"
    )
    print(header)
    print("-" * len(header))
    for method, r in rows.items():
        best = str(r["best_iteration"]) if "best_iteration" in r else "-"
        gap = f"{100 * r['gap_to_optimal']:.2f}%" if "gap_to_optimal" in r else "-"
        gap_pts = f"{100 * r['gap_to_point_set']:.2f}%" if "gap_to_point_set" in r else "-"
        print(
            f"{method:<13} {r['length']:>10.3f} {best:>8} {gap:>11} {gap_pts:>11} {1e3 * r['elapsed_s']:>8.2f}ms"
        )
    if "dijkstra" in rows and "leg_lengths" in rows["dijkstra"]:
        d = rows["dijkstra"]
        line = f"dijkstra: {len(d['leg_lengths'])} legs, {d['length']:.3f} in total"
        # the textbook's partial sum is a figure of its station map only; on another scene it means nothing
        if args.scene == TEXTBOOK_SCENE and "book_length" in d:
            line += f"; without the last two legs (as the textbook sums them): {d['book_length']:.3f}"
        print(line)
    if "plot" in result:
        print(f"plot written to {result['plot']}")
