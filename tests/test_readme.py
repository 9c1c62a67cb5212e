"""Every ```python block of README.md runs as written, so the README cannot drift from the API."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"^```python\n(.*?)^```", (ROOT / "README.md").read_text(), flags=re.S | re.M)


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 4, f"README.md has {len(BLOCKS)} python blocks"


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_block_runs(index, tmp_path):
    code = BLOCKS[index]
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, (
        f"README block {index} failed:\n{code}\n--- stderr ---\n{done.stderr[-3000:]}"
    )
    # the comments that show an output hold what the block prints
    for shown in re.findall(r"print\(.*\)[ \t]+# (.+)$", code, flags=re.M):
        assert shown.strip() in done.stdout, f"block {index} printed {done.stdout!r}, README shows {shown!r}"
