"""Result tables that the docs show: written by the command that measured them, rendered from the file.

A page never carries a pasted result. An example that measures something builds a
:class:`ResultTable` (its columns, its rows as printed, the command and the circumstances of the
run), prints it, and with ``--record`` saves it as ``docs/results/<name>.json``. A page holds the
table between two marks::

    <!-- results:policies-station -->
    ...the rendered table...
    <!-- /results:policies-station -->

and :func:`render_page` fills every such block from its file (``python examples/render_results.py
--write`` does it for README.md and every page of docs/). ``tests/test_result_tables.py`` fails when a
block differs from its file, so a table on a page is always the one its command last wrote.
"""

from __future__ import annotations

import json
import os
import platform
import re
import shlex
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from antmarch.agents.output.files import atomic_write
from antmarch.planners.errors import InputError

__all__ = [
    "BLOCK",
    "ResultTable",
    "add_record_option",
    "block_names",
    "command_of",
    "load_table",
    "pages",
    "publish",
    "render_page",
    "render_pages",
    "results_dir",
    "run_facts",
    "save_table",
    "table_from",
]

NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")
# a cell that reads as a number ("1,234", "1.80x", "56.7%", "+3", "-"), right-aligned in text()
_NUMBER = re.compile(r"^([-+]?[0-9][0-9,]*(\.[0-9]+)?[x%]?|-)$")
BLOCK = re.compile(r"<!-- results:(?P<name>[a-z0-9-]+) -->\n(?P<body>.*?)<!-- /results:(?P=name) -->", re.S)


@dataclass(frozen=True)
class ResultTable:
    """One table of results: what was measured, by which command, and the rows it printed."""

    name: str  # file stem and block name: "policies-station"
    command: str  # the command that measured it, as a reader would type it
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]  # cells as printed
    caption: str = ""  # one line above the table: the setting ("station, static fire, 20 seeds")
    note: str = ""  # what the table's rows alone don't say, below it
    facts: Mapping[str, Any] = field(default_factory=dict)  # commit, version, date, load average, ...

    def __post_init__(self) -> None:
        if not NAME.match(self.name):
            raise InputError(f"ResultTable.name: {self.name!r} must be lowercase letters, digits and dashes")
        if not self.columns:
            raise InputError(f"ResultTable {self.name!r}: columns: none given")
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise InputError(
                    f"ResultTable {self.name!r}: row {i} has {len(row)} cells for {len(self.columns)} columns"
                )

    def markdown(self) -> str:
        """The table as the pages show it: the caption, the table, and the command in a note."""
        cells = [[_escape(c) for c in self.columns]] + [[_escape(c) for c in row] for row in self.rows]
        lines = ["| " + " | ".join(cells[0]) + " |", "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(row) + " |" for row in cells[1:]]
        head = f"*{self.caption}*\n\n" if self.caption else ""
        when = ", ".join(f"{k} {v}" for k, v in self.facts.items() if k in ("date", "commit", "load average"))
        note = f"\n\n{self.note}" if self.note else ""
        tail = f"\n\n<sub>`{self.command}`" + (f"; {when}" if when else "") + "</sub>\n"
        return head + "\n".join(lines) + note + tail

    def text(self) -> str:
        """The table for a terminal: the caption, the columns aligned (numbers to the right), the note."""
        widths = [max(len(str(c)) for c in col) for col in zip(self.columns, *self.rows)]
        right = [
            bool(self.rows) and all(_NUMBER.match(row[i]) for row in self.rows) for i in range(len(widths))
        ]

        def line(cells: Sequence[str]) -> str:
            return "  ".join(
                c.rjust(w) if r else c.ljust(w) for c, w, r in zip(map(str, cells), widths, right)
            ).rstrip()

        lines = [line(self.columns), "  ".join("-" * w for w in widths)] + [line(row) for row in self.rows]
        head = f"{self.caption}\n" if self.caption else ""
        note = f"\n{self.note}" if self.note else ""
        return head + "\n".join(lines) + note + "\n"

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "command": self.command,
            "caption": self.caption,
            "note": self.note,
            "columns": list(self.columns),
            "rows": [list(r) for r in self.rows],
            "facts": dict(self.facts),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any], source: str = "<data>") -> ResultTable:
        missing = [k for k in ("name", "command", "columns", "rows") if k not in data]
        if missing:
            raise InputError(f"{source}: a result table needs {', '.join(missing)}")
        return cls(
            name=data["name"],
            command=data["command"],
            columns=tuple(str(c) for c in data["columns"]),
            rows=tuple(tuple(str(c) for c in r) for r in data["rows"]),
            caption=str(data.get("caption", "")),
            note=str(data.get("note", "")),
            facts=dict(data.get("facts", {})),
        )


def _escape(cell: str) -> str:
    return str(cell).replace("|", "\\|").replace("\n", " ")


def results_dir(root: str | Path) -> Path:
    """``docs/results`` of the checkout at ``root``."""
    return Path(root) / "docs" / "results"


def pages(root: str | Path) -> list[Path]:
    """The pages that may show result tables: README.md and every page of docs/."""
    root = Path(root)
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def run_facts() -> dict[str, Any]:
    """What a reader needs to weigh a figure: date, commit, package version, machine and its load."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        pkg = version("antmarch")
    except PackageNotFoundError:
        pkg = "unknown"
    try:
        commit = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=7"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return {
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
        "commit": commit or "unknown",
        "version": pkg,
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load average": load,
    }


def save_table(table: ResultTable, directory: str | Path) -> Path:
    """Write ``<directory>/<name>.json`` whole or not at all."""
    path = Path(directory) / f"{table.name}.json"
    atomic_write(path, (json.dumps(table.to_json(), indent=1, ensure_ascii=False) + "\n").encode())
    return path


def load_table(path: str | Path) -> ResultTable:
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: no such result table (run the command that records it)") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not JSON ({exc})") from None
    table = ResultTable.from_json(data, str(path))
    if table.name != path.stem:
        raise InputError(f"{path}: holds the table {table.name!r}, not {path.stem!r}")
    return table


def render_page(text: str, directory: str | Path, only: str | None = None) -> str:
    """``text`` with every results block (or only the block ``only``) filled from its file in ``directory``."""
    directory = Path(directory)

    def fill(m: re.Match) -> str:
        name = m.group("name")
        if only is not None and name != only:
            return m.group(0)
        table = load_table(directory / f"{name}.json")
        return f"<!-- results:{name} -->\n{table.markdown()}<!-- /results:{name} -->"

    return BLOCK.sub(fill, text)


def block_names(text: str) -> list[str]:
    return [m.group("name") for m in BLOCK.finditer(text)]


def render_pages(root: str | Path, write: bool = True, only: str | None = None) -> list[Path]:
    """Fill every results block (or those of the table ``only``) of the checkout's pages from docs/results.

    Returns the pages that changed; with ``write=False`` nothing is written, and the list says
    which pages are out of date.
    """
    changed = []
    for page in pages(root):
        text = page.read_text(encoding="utf-8")
        new = render_page(text, results_dir(root), only)
        if new != text:
            changed.append(page)
            if write:
                atomic_write(page, new.encode("utf-8"))
    return changed


def add_record_option(parser: Any) -> None:
    """``--record``: what :func:`publish` needs of an example's command line."""
    parser.add_argument(
        "--record",
        action="store_true",
        help="also save the table in docs/results/ and re-render the pages that show it",
    )


def publish(table: ResultTable, root: str | Path, record: bool) -> None:
    """Print ``table``; with ``record``, save it under ``root``'s docs/results and re-render the pages."""
    print(table.markdown())
    if record:
        path = save_table(table, results_dir(root))
        changed = render_pages(root, only=table.name)
        shown = ", ".join(str(p.relative_to(root)) for p in changed) or "no page changed"
        print(f"recorded {path.relative_to(root)}; re-rendered: {shown}")


def command_of(script: str | Path, argv: Sequence[str] | None) -> str:
    """The example's command as a reader would type it from the checkout (``--record`` left out)."""
    args = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--record"]
    return shlex.join(["python", f"examples/{Path(script).name}", *args])


def table_from(
    name: str,
    command: str,
    columns: Sequence[str],
    rows: Sequence[Sequence[Any]],
    caption: str = "",
    note: str = "",
) -> ResultTable:
    """A table of this run, its facts filled in."""
    return ResultTable(
        name=name,
        command=command,
        columns=tuple(str(c) for c in columns),
        rows=tuple(tuple(str(c) for c in r) for r in rows),
        caption=caption,
        note=note,
        facts=run_facts(),
    )
