"""JSON Schemas (draft 2020-12) of the scene JSON and of the terrain spec.

They describe the structure that :func:`antmarch.envs.load_scene` and
:func:`antmarch.envs.terrains.load_terrain_spec` take, for editors and validators; the loaders
check more (geometry, files, extents), so what a schema refuses the loader refuses too.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

__all__ = ["NAMES", "load_schema"]

NAMES = ("scene", "terrain")


def load_schema(name: str) -> dict[str, Any]:
    """The schema ``name`` ("scene" or "terrain") as a dict."""
    if name not in NAMES:
        from antmarch.planners.errors import InputError

        raise InputError(f"schema: unknown name {name!r}; known: {', '.join(NAMES)}")
    return json.loads((resources.files(__name__) / f"{name}.schema.json").read_text(encoding="utf-8"))
