"""Test-wide settings.

Rendering runs headless. Under CI (``CI=true``) hypothesis is derandomised, so a submission's
CI run is reproducible; a developer's run keeps exploring new examples, which is how new
failing scenes are found (then pinned with ``@example``).
"""

from __future__ import annotations

import os

from hypothesis import settings

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
    settings.load_profile("ci")
