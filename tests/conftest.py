"""Test-wide settings.

Rendering runs headless. Under CI (``CI=true``) hypothesis is derandomised, so a submission's
CI run is reproducible; a developer's run keeps exploring new examples, which is how new
failing scenes are found (then pinned with ``@example``).

Tests that need an optional piece say so with a marker (registered in pyproject.toml):
``@pytest.mark.rl`` (the rl extra; ``@pytest.mark.rl("ray")`` names the modules when a test
needs fewer or others), ``@pytest.mark.browser`` (the system Chromium and chromedriver, and
selenium) and ``@pytest.mark.crowd("jupedsim")`` (the crowd extra; a bare ``crowd`` marks crowd
validation, which needs nothing more). Where the piece is missing such a test skips,
and the reason names what is missing and the line that installs it, so ``pytest -q`` passes on a
machine with only the ``test`` extra. CI (.ci/run) installs the rl and ray extras and the
browser: there a missing one is an error, not a skip, so those tests cannot silently stop running.
"""

from __future__ import annotations

import importlib.util
import os

import pytest
from hypothesis import settings

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

settings.register_profile("ci", derandomize=True, print_blob=True)
if IN_CI:
    settings.load_profile("ci")

TEST_INSTALL = 'pip install torch==2.13.0 -e ".[test,rl,ray]"'  # the README's test install
RL_MODULES = ("torch", "stable_baselines3", "supersuit")
CROWD_INSTALL = 'pip install -e ".[crowd]"'
CI_INSTALLS = {"rl", "browser"}  # what .ci/run installs; the crowd extra it does not


def _missing_modules(names) -> list[str]:
    return [name for name in names if importlib.util.find_spec(name) is None]


def why_missing(marker: str, args: tuple = ()) -> str | None:
    """Why the piece a ``marker`` names is not here (what to install), or None."""
    if marker == "rl":
        missing = _missing_modules(args or RL_MODULES)
        return f"needs {', '.join(missing)} (extras rl, ray): {TEST_INSTALL}" if missing else None
    if marker == "crowd":
        missing = _missing_modules(args)
        return f"needs {', '.join(missing)} (extra crowd): {CROWD_INSTALL}" if missing else None
    if marker == "browser":
        from antmarch.agents.replay.browser import browser_missing

        why = browser_missing()
        return f"needs the system browser: {why}" if why else None
    return None


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    for name in ("rl", "browser", "crowd"):
        for mark in item.iter_markers(name):
            why = why_missing(name, mark.args)
            if why is None:
                continue
            if IN_CI and name in CI_INSTALLS:
                pytest.fail(f"{why} (CI installs it, so a missing one is an error here)", pytrace=False)
            pytest.skip(why)
