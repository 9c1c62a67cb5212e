"""``antmarch compare``: every team on the same seeds, a table of mean +/- 95% CI per metric."""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path
from typing import Any

from antmarch.agents.cli.checks import check_at_least, check_executor, check_teams
from antmarch.agents.evaluation.compare import TEAMS, columns_of, compare, default_teams
from antmarch.agents.evaluation.scenarios import ENV_HELP, add_env_options, env_kwargs_from_args
from antmarch.agents.output.files import atomic_write, check_output
from antmarch.agents.plots.figures import FORMATS
from antmarch.planners.errors import InputError


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "compare",
        help="run teams of policies on the same seeds and tabulate their metrics",
        description="Run every team on the same seeds; print mean +/- 95% CI of each metric.",
    )
    p.add_argument("--env", default="evacuation", help=ENV_HELP)
    p.add_argument(
        "--policies",
        default=None,
        help=f"comma-separated teams: {', '.join(TEAMS)}, ppo:PATH "
        "(default: aco,independent,greedy,distance_field,random, those the env supports)",
    )
    p.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    p.add_argument("--seed-offset", type=int, default=0, help="first seed")
    p.add_argument("--executor", choices=("local", "serial", "ray"), default="local")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    p.add_argument("--csv", type=Path, default=None, help="write the summary table as CSV here")
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        help="write bars and the evacuated-over-time curve (.png, .svg or .pdf; missing folders are created)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_env_options(p)
    return p


def run(args) -> dict:
    if args.seeds < 1:
        raise InputError(f"--seeds: must be >= 1, got {args.seeds}")
    if args.policies is None:
        teams = default_teams(args.env)
    else:
        teams = [t.strip() for t in args.policies.split(",") if t.strip()]
    # Refuse in the flags as typed here: deeper down they are keyword names, or errors inside workers.
    check_at_least("--seed-offset", args.seed_offset, 0)
    check_at_least("--workers", args.workers, 1)
    check_executor(args.executor, args.address)
    check_teams("--policies", teams)
    # Refuse outputs that cannot be written before the runs, not after them.
    if args.csv is not None:
        check_output(args.csv, "--csv", (".csv",))
    if args.plot is not None:
        check_output(args.plot, "--plot", tuple(FORMATS))
    result = compare(
        args.env,
        teams,
        range(args.seed_offset, args.seed_offset + args.seeds),
        env_kwargs_from_args(args),
        executor=args.executor,
        max_workers=args.workers,
        address=args.address,
        progress=not args.no_progress,
    )
    if args.csv is not None:
        write_csv(result, args.csv)
        result["csv"] = str(args.csv)
    if args.plot is not None:
        from antmarch.agents.plots.plot_compare import plot_compare

        plot_compare(result, args.plot)
        result["plot"] = str(args.plot)
    return result


def _columns(result: dict) -> list[tuple[str, str]]:
    present = set()
    for team in result["teams"].values():
        present |= {k for k, v in team["summary"].items() if v["n"]}
    return [(k, title) for k, title in columns_of(result["outcome"]) if k in present]


def _cell(stat: dict) -> str:
    if not stat or stat["mean"] is None:
        return "n/a"
    m, ci = stat["mean"], stat["ci95"]
    digits = 3 if abs(m) < 10 else 1
    return f"{m:.{digits}f}" if ci is None else f"{m:.{digits}f} ± {ci:.{digits}f}"


def table_cells(result: dict) -> tuple[list[str], list[list[str]]]:
    """The summary's columns and its rows of printed cells, one row per team."""
    cols = _columns(result)
    rows = [
        [name] + [_cell(team["summary"].get(k, {})) for k, _ in cols]
        for name, team in result["teams"].items()
    ]
    return ["team"] + [t for _, t in cols], rows


def markdown_table(result: dict) -> str:
    """The summary as a markdown table, one row per team."""
    columns, rows = table_cells(result)
    lines = ["| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def write_csv(result: dict, path: Path) -> None:
    """One row per team, mean and ci95 columns per metric; written atomically."""
    cols = _columns(result)
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["team", "n_seeds"] + [f"{k}_{s}" for k, _ in cols for s in ("mean", "ci95")])
    for name, team in result["teams"].items():
        row: list[Any] = [name, len(result["seeds"])]
        for k, _ in cols:
            stat = team["summary"].get(k, {"mean": None, "ci95": None})
            row += [
                "" if stat["mean"] is None else stat["mean"],
                "" if stat["ci95"] is None else stat["ci95"],
            ]
        writer.writerow(row)
    atomic_write(path, buf.getvalue().encode())


def print_text(result: dict, args) -> None:
    print(f"{result['env']}: {len(result['seeds'])} seeds, env kwargs {result['env_kwargs']}")
    print(markdown_table(result))
