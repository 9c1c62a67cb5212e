"""Run ``antmarch bench`` and record its figures as the tables that docs/speed.md shows.

    python examples/record_speed.py --env evacuation [--runs 5] [--steps 100] [--record]
    python examples/record_speed.py --env mountain-march [--record]
    python examples/record_speed.py --vector [--record]
    python examples/record_speed.py --crowd [--counts 200] [--record]

The env bench (``antmarch bench --env NAME``) gives four tables, each named by the env:
``speed-<env>-consumers`` (the four consuming loops against MAgent2, runs alternating),
``speed-<env>`` (the rates at each agent count beside the dict-API floor), ``speed-<env>-peers``
(the peers and our ratio to each) and ``speed-<env>-costs`` (infos, the ScriptedAgents wrapper,
frames and memory). ``--vector`` gives ``speed-vector`` (``antmarch bench --vector``), and
``--crowd`` gives ``crowd-bench-<people>`` (``antmarch bench --crowd``: RiMEA 9 with each crowd
model beside JuPedSim). Each table is printed; ``--record`` saves it in docs/results/ and
re-renders the pages that show it. The measurements and the tables are the bench's own
(:mod:`antmarch.agents.benchmark.tables`: ``antmarch bench`` prints the same tables); this
script only records them.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.benchmark.tables import bench_tables
from antmarch.agents.cli import bench as cli_bench
from antmarch.agents.output.tables import add_record_option, command_of, publish

ROOT = Path(__file__).resolve().parents[1]


class _Here:
    """Stands in for argparse's subparsers, so the bench's own options land on this script's parser."""

    def __init__(self, parser: argparse.ArgumentParser) -> None:
        self.parser = parser

    def add_parser(self, *_: object, **__: object) -> argparse.ArgumentParser:
        return self.parser


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    cli_bench.add_parser(_Here(parser))
    add_record_option(parser)
    args = parser.parse_args(argv)
    command = command_of(__file__, argv)
    for table in bench_tables(cli_bench.run(args), args, command):
        publish(table, ROOT, args.record)


if __name__ == "__main__":
    main()
