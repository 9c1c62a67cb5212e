"""The frame the example experiments share: their options, the teams they run, and their targets.

An experiment runs :func:`~antmarch.agents.evaluation.compare.compare` on one scenario, prints the
table, and holds the ``aco`` team to targets, each a ``(what, measured, met)`` check::

    parser = experiment_parser(__doc__, "agents in the group, the leader included", TEAMS)
    args = parser.parse_args(argv)
    result = compare("evacuation", teams_of(parser, args), range(args.seeds), kwargs, **executor_of(args))
    report(result, checks(result))
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import add_record_option, command_of, publish, table_from

__all__ = ["Check", "executor_of", "experiment_parser", "publish_result", "report", "teams_of"]

Check = tuple[str, str, bool]  # (what is held, what was measured, whether it is met)


def experiment_parser(doc: str, agents_help: str, teams: str) -> argparse.ArgumentParser:
    """The options every experiment takes: --seeds, --agents, --policies, --executor, --workers, --record."""
    parser = Parser(description=doc.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--agents", type=int, default=10, help=agents_help)
    parser.add_argument("--policies", default=teams, help=f"comma-separated teams (default {teams})")
    parser.add_argument("--executor", choices=("local", "serial", "ray"), default="local")
    parser.add_argument("--workers", type=int, default=None)
    add_record_option(parser)
    return parser


def publish_result(
    result: dict, name: str, caption: str, script: str, argv: Sequence[str] | None, record: bool
) -> None:
    """Print the comparison's table; with ``record``, save it as docs/results/<name>.json (see
    :mod:`antmarch.agents.output.tables`) in the checkout that holds ``script``."""
    from pathlib import Path

    from antmarch.agents.cli.compare import table_cells

    columns, rows = table_cells(result)
    root = Path(script).resolve().parents[1]
    publish(table_from(name, command_of(script, argv), columns, rows, caption), root, record)


def teams_of(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[str]:
    """The teams of --policies; the targets are the aco team's, so it must be among them."""
    teams = [t for t in args.policies.split(",") if t]
    if "aco" not in teams:
        parser.error("--policies: the targets are the aco team's; include aco")
    return teams


def executor_of(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of compare() that --executor and --workers set."""
    return {"executor": args.executor, "max_workers": args.workers}


def report(result: dict, checks: Sequence[Check]) -> dict:
    """Print each check as met / NOT MET and keep them in ``result["checks"]``."""
    result["checks"] = list(checks)
    for what, measured, met in result["checks"]:
        print(f"{'met' if met else 'NOT MET'}: {what} ({measured})")
    return result
