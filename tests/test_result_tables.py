"""The result tables of the pages: each block is its recorded table, and no page pastes one."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from antmarch.agents.output.tables import (
    ResultTable,
    block_names,
    load_table,
    pages,
    render_page,
    render_pages,
    results_dir,
    save_table,
)
from antmarch.planners.errors import InputError

ROOT = Path(__file__).resolve().parents[1]


def test_every_block_on_the_pages_is_its_recorded_table():
    stale = [str(p.relative_to(ROOT)) for p in render_pages(ROOT, write=False)]
    assert stale == [], f"out of date (python examples/render_results.py --write): {stale}"


def test_every_recorded_table_is_shown_and_every_block_has_a_table():
    shown = {name for page in pages(ROOT) for name in block_names(page.read_text(encoding="utf-8"))}
    recorded = {p.stem for p in results_dir(ROOT).glob("*.json")}
    assert shown <= recorded, f"blocks with no table in docs/results: {sorted(shown - recorded)}"
    assert recorded <= shown, f"tables no page shows: {sorted(recorded - shown)}"
    for name in recorded:
        table = load_table(results_dir(ROOT) / f"{name}.json")
        assert table.rows, name
        assert table.command.startswith("python examples/"), (name, table.command)
        script = ROOT / table.command.split()[1]
        assert script.is_file(), (name, table.command)
        text = script.read_text(encoding="utf-8")
        records = ("add_record_option", "publish_result")  # publish_result's parser has --record
        assert any(r in text for r in records), f"{script.name} cannot record {name}"


# A results table on a page: a markdown table with a cell that is a measured number (a decimal,
# a percentage, a "± " interval). The pages' reference tables (options, formats, the paper's
# own figures) hold no such cell; the leaderboard has its own marks and renderer.
_MEASURED = re.compile(r"\|\s*[^|]*(\d+\.\d+|\d+(\.\d+)?%|±)[^|]*\|")
_OWN_BLOCKS = (("<!-- leaderboard:start -->", "<!-- leaderboard:end -->"),)


def _outside_blocks(text: str) -> str:
    from antmarch.agents.output.tables import BLOCK

    text = BLOCK.sub("", text)
    for start, end in _OWN_BLOCKS:
        text = re.sub(re.escape(start) + ".*?" + re.escape(end), "", text, flags=re.S)
    return re.sub(r"```.*?```", "", text, flags=re.S)


@pytest.mark.parametrize("page", pages(ROOT), ids=lambda p: p.name)
def test_no_page_pastes_a_table_of_measured_numbers(page):
    body = _outside_blocks(page.read_text(encoding="utf-8"))
    rows = [line for line in body.splitlines() if line.startswith("|") and "---" not in line]
    pasted = [line for line in rows[1:] if _MEASURED.search(line)] if rows else []
    assert pasted == [], f"{page.name}: record these with the example that measures them: {pasted[:3]}"


def test_a_table_round_trips_and_renders_into_its_block(tmp_path):
    table = ResultTable(
        name="demo-table",
        command="python examples/demo.py --seeds 2",
        columns=("team", "time s"),
        rows=(("aco", "12.5 ± 0.3"), ("a|b", "1")),
        caption="two seeds",
        note="a note",
        facts={"date": "2026-12-23", "commit": "abc1234", "load average": "0.50"},
    )
    path = save_table(table, tmp_path)
    assert json.loads(path.read_text())["rows"][1] == ["a|b", "1"]
    assert load_table(path) == table
    page = "before\n<!-- results:demo-table -->\nstale\n<!-- /results:demo-table -->\nafter\n"
    out = render_page(page, tmp_path)
    assert out.startswith("before\n<!-- results:demo-table -->\n*two seeds*")
    assert "| aco | 12.5 ± 0.3 |" in out and "| a\\|b | 1 |" in out
    assert (
        "a note" in out and "commit abc1234" in out and out.endswith("<!-- /results:demo-table -->\nafter\n")
    )
    assert render_page(out, tmp_path) == out


def test_bad_tables_are_refused_naming_what_is_wrong(tmp_path):
    with pytest.raises(InputError, match="Bad Name"):
        ResultTable(name="Bad Name", command="x", columns=("a",), rows=())
    with pytest.raises(InputError, match="row 0 has 2 cells for 1 columns"):
        ResultTable(name="t", command="x", columns=("a",), rows=(("1", "2"),))
    with pytest.raises(InputError, match="no such result table"):
        render_page("<!-- results:missing -->\n<!-- /results:missing -->", tmp_path)
    (tmp_path / "other.json").write_text(
        json.dumps({"name": "t", "command": "x", "columns": ["a"], "rows": []})
    )
    with pytest.raises(InputError, match="holds the table 't', not 'other'"):
        load_table(tmp_path / "other.json")
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(InputError, match="not JSON"):
        load_table(tmp_path / "broken.json")


def test_a_table_prints_for_a_terminal_with_its_columns_aligned_and_numbers_to_the_right():
    table = ResultTable(
        name="speed-x",
        command="antmarch bench",
        columns=("consumer", "agent-steps/s", "ratio"),
        rows=(("step", "1,181,919", "1.80x"), ("a longer name", "716,303", "-")),
        caption="evacuation_v0 at 1000 agents",
        note="ratio: of the medians.",
        facts={"commit": "abc1234"},
    )
    lines = table.text().splitlines()
    assert lines[0] == "evacuation_v0 at 1000 agents" and lines[-1] == "ratio: of the medians."
    assert lines[1:5] == [
        "consumer       agent-steps/s  ratio",
        "-------------  -------------  -----",
        "step               1,181,919  1.80x",
        "a longer name        716,303      -",
    ]
    assert "<sub>" not in table.text() and "abc1234" not in table.text()
