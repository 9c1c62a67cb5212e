"""How ``antmarch bench`` prints a benchmark's result: its tables, as the docs show them.

The tables (:mod:`antmarch.agents.benchmark.tables`) are the ones ``examples/record_speed.py``
records for docs/speed.md, printed for a terminal (:meth:`ResultTable.text`): an env bench's
four consuming loops against MAgent2 and what each consumes, the rates at each agent count beside
the dict-API floor, the peers and our ratio to each, and what the infos, the ScriptedAgents
wrapper, the frames and the memory of a fresh process cost; or the batched API's cases.
"""

from __future__ import annotations

import shlex
import sys
from typing import Any

from antmarch.agents.benchmark.tables import bench_tables

__all__ = ["print_table"]


def print_table(result: dict, args: Any = None) -> None:
    """A benchmark result (of ``args``, the bench's options, if given) as its tables."""
    command = shlex.join(["antmarch", *sys.argv[1:]]) if args is not None else "antmarch bench"
    for table in bench_tables(result, args, command):
        print(table.text())
