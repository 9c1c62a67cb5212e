"""``antmarch plan3d``: the 3D ant colony and its exact DP optimum on a terrain.

Objectives: ``book`` (the textbook's altitude-level model; points are (x, y, altitude m)
with x, y 1-based grid indices) and ``march`` (walking on the ground; points are world
(x, y, z) in metres). ``--start``/``--goal`` are ``Y,H`` (1-based row and level) for
``book`` and ``X,Y`` world metres for ``march``; they default to the terrain spec's, and
for ``book`` on the paper terrain to the book's (10, 4) and (8, 5). ``--threat
X,Y,RANGE,HINDER`` (repeatable, ``march`` only) adds a sniper zone to the spec's.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from antmarch.agents.output.files import check_output
from antmarch.agents.plots.figures import FORMATS
from antmarch.envs.terrains import TerrainSpec, load_terrain_spec
from antmarch.planners.aco3d import ACO3D, ACO3DParams, plan_march_coarse_to_fine, warm_up_kernels
from antmarch.planners.errors import InputError
from antmarch.planners.plane_lattice import BOOK_LEVEL_HEIGHT_M, MarchModel, book_lattice, march_lattice
from antmarch.planners.threats import Threat


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{what}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{what}: expected {n} comma-separated finite numbers, got {text!r}")
    return vals


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``plan3d`` and its options on the CLI's subparsers."""
    d = ACO3DParams()
    m = MarchModel()
    p = subparsers.add_parser("plan3d", help="plan over a terrain with the 3D ant colony and the exact DP optimum",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument(
        "--terrain",
        default="paper",
        help="paper | generated:SEED[:SIZE[:CELL]] | .json/.npy/.csv/.png/.tif path",
    )
    p.add_argument(
        "--objective", choices=("book", "march"), default="book", help="cost model (default: book)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the colony's random generator (default: 0)")
    p.add_argument("--ants", type=int, default=d.n_ants, help=f"ants per iteration (default: {d.n_ants})")
    p.add_argument(
        "--iterations", type=int, default=d.n_iterations, help=f"iterations (default: {d.n_iterations})"
    )
    p.add_argument(
        "--heuristic",
        choices=("eq6", "book"),
        default=d.heuristic,
        help="eq6 (default) or the textbook's q = S*M*D",
    )
    p.add_argument("--init", choices=("uniform", "coarse"), default="uniform",
                   help="pheromone start: uniform (default, the seed) or coarse-to-fine (march)")  # fmt: skip
    p.add_argument(
        "--start", default=None, help="book: Y,H (1-based); march: X,Y in metres (default: the terrain's)"
    )
    p.add_argument(
        "--goal", default=None, help="book: Y,H (1-based); march: X,Y in metres (default: the terrain's)"
    )
    p.add_argument(
        "--threat", action="append", default=[], metavar="X,Y,RANGE,HINDER", help="add a sniper zone (march)"
    )
    p.add_argument(
        "--cell-size",
        type=float,
        default=None,
        help="metres per cell, required for raw .npy/.csv/.png heightmaps (default: none; a GeoTIFF carries its own)",
    )
    p.add_argument(
        "--max-lateral",
        type=int,
        default=m.max_lateral,
        help=f"march: lateral positions per plane (default: {m.max_lateral})",
    )
    p.add_argument(
        "--max-grade",
        type=float,
        default=m.max_grade_deg,
        help=f"march: steepest step, degrees (default: {m.max_grade_deg})",
    )
    p.add_argument(
        "--cliff-slope",
        type=float,
        default=m.cliff_slope_deg,
        help=f"march: cliff slope, degrees (default: {m.cliff_slope_deg})",
    )
    p.add_argument(
        "--climb-weight",
        type=float,
        default=m.climb_weight,
        help=f"march: metres per metre climbed (default: {m.climb_weight})",
    )
    p.add_argument(
        "--plot",
        default=None,
        metavar="OUT.png",
        help="write the path map and the convergence curve (.png, .svg or .pdf; missing folders are created)",
    )
    return p


def _book_endpoint(
    spec: TerrainSpec, text: str | None, default_paper, which: str, n_levels: int
) -> tuple[int, int]:
    if text is not None:
        y, h = _floats(text, 2, which)
        if y != int(y) or h != int(h):
            raise InputError(f"{which}: book start/goal are integer Y,H grid indices, got {text!r}")
        return int(y), int(h)
    if spec.name == "paper":
        return default_paper
    point = spec.start if which == "start" else spec.goal
    if point is None:
        raise InputError(f"{which}: the terrain names none; give --{which} Y,H")
    t = spec.terrain
    r, c = t.nearest_node(point[0], point[1])
    col = 0 if which == "start" else t.shape[1] - 1
    ground = t.heights[int(r), col]
    h = int(math.floor(ground / BOOK_LEVEL_HEIGHT_M)) + 1
    if h > n_levels:
        raise InputError(f"{which}: the ground ({ground} m) is above the top level {n_levels}")
    return int(r) + 1, h


def run(args: argparse.Namespace) -> dict:
    """Plan on ``--terrain`` with ACO3D and the exact DP; the dict of the ``plan3d`` contract (DESIGN.md)."""
    for option, value in (("--seed", args.seed), ("--ants", args.ants), ("--iterations", args.iterations)):
        low = 0 if option == "--seed" else 1
        if value < low:
            raise InputError(f"{option}: must be an integer >= {low}, got {value}")
    if args.plot:
        check_output(args.plot, "--plot", tuple(FORMATS))  # before the work, so a bad path costs nothing
    spec = load_terrain_spec(args.terrain, cell_size=args.cell_size)
    threats = tuple(spec.threats) + _cli_threats(args.threat, spec.terrain)
    # Timings below exclude the JIT: compile or cache-load first, and report it apart.
    warmup_s = warm_up_kernels()
    params = ACO3DParams(n_ants=args.ants, n_iterations=args.iterations, heuristic=args.heuristic)
    rng = np.random.default_rng(args.seed)
    plan = _plan_book if args.objective == "book" else _plan_march
    start, goal, result = plan(args, spec, threats, params, rng)
    out = {
        "terrain": spec.name or str(args.terrain),
        "objective": args.objective,
        "seed": args.seed,
        "start": list(start),
        "goal": list(goal),
        "threats": [
            {
                "position": list(t.position),
                "range": t.range,
                "hinder_strength": t.hinder_strength,
                "eye_height": t.eye_height,
                "name": t.name,
            }
            for t in threats
        ],  # fmt: skip
        "jit_warmup_s": warmup_s,
        "results": {"aco": result.to_dict(), "optimal": result.optimal.to_dict()},
    }
    if args.plot:
        from antmarch.agents.plots.plot3d import plot_plan3d

        plot_plan3d(args.plot, spec.terrain, result, args.objective, threats)
        out["plot"] = args.plot
    return out


def _cli_threats(texts: list[str], terrain) -> tuple[Threat, ...]:
    """The ``--threat X,Y,RANGE,HINDER`` zones, each checked on the terrain."""
    out = []
    for i, text in enumerate(texts):
        x, y, rng_m, hinder = _floats(text, 4, f"--threat[{i}]")
        try:
            t = Threat((x, y), rng_m, hinder, name=f"cli{i}")
            t.check_on(terrain)
        except ValueError as exc:
            raise InputError(f"--threat[{i}] {text!r}: {exc}") from None
        out.append(t)
    return tuple(out)


def _plan_book(args, spec, threats, params, rng):
    """The book's objective on its 21-level lattice: (start, goal, result)."""
    if threats:
        raise InputError(
            "--threat: sniper zones (given or from the terrain spec) belong to the march objective; the book's fitness has none"
        )
    if args.init == "coarse":
        raise InputError("--init: coarse-to-fine applies to the march objective only")
    n_levels = 21
    start = _book_endpoint(spec, args.start, (10, 4), "start", n_levels)
    goal = _book_endpoint(spec, args.goal, (8, 5), "goal", n_levels)
    lattice = book_lattice(spec.terrain, start, goal, n_levels)
    return start, goal, ACO3D(lattice, params).plan(rng)


def _plan_march(args, spec, threats, params, rng):
    """A march on the ground: (start, goal, result)."""
    model = MarchModel(
        max_lateral=args.max_lateral, max_grade_deg=args.max_grade, cliff_slope_deg=args.cliff_slope,
        climb_weight=args.climb_weight,
    )  # fmt: skip
    start = _floats(args.start, 2, "start") if args.start else spec.start
    goal = _floats(args.goal, 2, "goal") if args.goal else spec.goal
    if start is None or goal is None:
        raise InputError("start, goal: the terrain names none; give --start X,Y and --goal X,Y in metres")
    lattice = march_lattice(spec.terrain, start, goal, threats, model)
    if args.init == "coarse":
        result = plan_march_coarse_to_fine(
            spec.terrain, start, goal, threats, model, params, rng, fine=lattice
        )
    else:
        result = ACO3D(lattice, params).plan(rng)
    return start, goal, result


def print_text(result: dict, args: argparse.Namespace) -> None:
    """The human output: the colony's cost, iteration and gap, and the optimum."""
    aco, opt = result["results"]["aco"], result["results"]["optimal"]
    print(f"terrain {result['terrain']}, objective {result['objective']}, seed {result['seed']}")
    print(
        f"  aco      cost {aco['cost']:.4f}  best iteration {aco['best_iteration']}  "
        f"gap {100 * aco['gap']:.2f}%  {1000 * aco['elapsed_s']:.1f} ms"
    )
    print(f"  optimal  cost {opt['cost']:.4f}  {1000 * opt['elapsed_s']:.2f} ms")
    if "plot" in result:
        print(f"  plot written to {result['plot']}")
