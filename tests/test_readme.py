"""Every ```python block of README.md and of the docs site (docs/*.md, and the env docstrings that the
site renders) runs as written, so neither can drift from the API; every shell block is either a
quick-start command (.ci/run runs those) or says why no test runs it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^``` ?python\n(.*?)^```", flags=re.S | re.M)
BLOCKS = FENCE.findall((ROOT / "README.md").read_text())
PAGES = sorted((ROOT / "docs").glob("*.md"))
# module -> page: the env specs the site renders with mkdocstrings (``::: module``)
RENDERED = {
    m.group(1): page.name
    for page in PAGES
    for m in re.finditer(r"^::: ([\w.]+)", page.read_text(), flags=re.M)
}
# a shell block that no test runs carries, right before it, <!-- not run by the tests: why -->
NOT_RUN = re.compile(r"<!-- not run by the tests: ([^\n]+?) -->\Z")


def _docstring(module: str) -> str:
    import importlib

    return importlib.import_module(module).__doc__ or ""


def _site_blocks() -> list[tuple[str, str]]:
    out = []
    for page in PAGES:
        for i, code in enumerate(FENCE.findall(page.read_text())):
            out.append((f"{page.stem}-{i}", code))
    for module, page in RENDERED.items():
        for i, code in enumerate(FENCE.findall(_docstring(module))):
            out.append((f"{page[:-3]}-docstring-{i}", code))
    return out


SITE = _site_blocks()


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 4, f"README.md has {len(BLOCKS)} python blocks"


def test_the_site_has_python_examples_on_its_pages_and_renders_both_env_specs():
    assert len(SITE) >= 8, [name for name, _ in SITE]
    assert set(RENDERED) == {
        "antmarch.envs.evacuation.evacuation",
        "antmarch.envs.mountain_march.mountain_march",
    }
    assert all(FENCE.search(_docstring(m)) for m in RENDERED), "an env spec without its runnable example"


def test_every_shell_block_of_the_site_is_a_quick_start_command_or_says_why_it_is_not_run():
    from test_repo import quick_start_commands

    quick = set(quick_start_commands())
    unexplained, not_run = [], 0
    for page in [ROOT / "README.md", *PAGES]:
        text = page.read_text()
        for m in re.finditer(r"^```(?:bash|sh|console)\n(.*?)^```", text, flags=re.S | re.M):
            lines = [line for line in m.group(1).splitlines() if line.strip()]
            if set(lines) <= quick:
                continue
            why = NOT_RUN.search(text[: m.start()].rstrip())
            if why and len(why.group(1).split()) >= 3:
                not_run += 1
                continue
            unexplained.append(f"{page.name}: {lines[0]}")
    assert unexplained == []
    assert not_run <= 8, f"{not_run} shell blocks not run: few, please"


def _run(code: str, tmp_path: Path, what: str) -> None:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, f"{what} failed:\n{code}\n--- stderr ---\n{done.stderr[-3000:]}"
    # the comments that show an output hold what the block prints
    for shown in re.findall(r"print\(.*\)[ \t]+# (.+)$", code, flags=re.M):
        assert shown.strip() in done.stdout, f"{what} printed {done.stdout!r}, the page shows {shown!r}"


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_block_runs(index, tmp_path):
    _run(BLOCKS[index], tmp_path, f"README block {index}")


@pytest.mark.slow
@pytest.mark.parametrize("name, code", SITE, ids=[name for name, _ in SITE])
def test_docs_block_runs(name, code, tmp_path):
    _run(code, tmp_path, f"docs block {name}")
