"""Fill every results block of README.md and docs/ from the tables in docs/results/.

    python examples/render_results.py           # say which pages are out of date (exit 1 if any)
    python examples/render_results.py --write   # re-render them

The examples that measure (compare_policies, leader_idea, reproduce_paper_2d, ...) save their
tables with ``--record`` and re-render the pages themselves; this is for after a page's text was
edited by hand, or to check a checkout (``tests/test_result_tables.py`` does the same check).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from antmarch.agents.cli.parser import Parser
from antmarch.agents.output.tables import render_pages

ROOT = Path(__file__).resolve().parents[1]


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="re-render the pages that are out of date")
    args = parser.parse_args(argv)
    changed = render_pages(ROOT, write=args.write)
    for page in changed:
        print(f"{'re-rendered' if args.write else 'out of date'}: {page.relative_to(ROOT)}")
    if not changed:
        print("every results block matches its table in docs/results/")
    return 1 if changed and not args.write else 0


if __name__ == "__main__":
    sys.exit(main())
