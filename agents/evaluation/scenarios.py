"""Named scenarios and the env options ``compare`` and ``rollout`` share.

``station-spreading`` is the station with a second fire, in the corridor between A and C that
the shortest route S -> N takes (it passes between A's vertex (100, 140) and C's (120, 160)).
It starts small (radius 2 m at (110, 150)) so that the first plan goes through that corridor,
then spreads at 0.25 m/s and closes it within about a minute, while the way round A (south,
between A and B, then between C and D) stays open. The fire at M is as in the station.

``paper-snipers`` is the paper terrain with two snipers (range 3 km, 0.05 health per minute in
view) on the straight line from the start to the goal.
"""

from __future__ import annotations

import argparse
import re
from typing import Any

from antmarch.planners.errors import InputError

__all__ = ["KWARG_FLAGS", "SCENES", "add_env_options", "env_kwargs_from_args", "in_flags", "scene_for"]

SPREADING_FIRE = {
    "name": "fire between A and C",
    "center": [110.0, 150.0],
    "radius": 2.0,
    "spread_rate": 0.25,
}
SCENES = ("station", "station-spreading")
# Snipers on the paper terrain, on and beside the straight line from the start (1000, 10000) to
# the goal (21000, 8000): a column walking straight is in view for kilometres, a planned one less.
PAPER_SNIPERS = [
    {"name": "sniper west", "position": [8000.0, 9300.0], "range": 3000.0, "damage": 0.05},
    {"name": "sniper east", "position": [15000.0, 8600.0], "range": 3000.0, "damage": 0.05},
]
TERRAINS = ("paper", "paper-snipers", "generated:SEED")


def scene_for(name: str):
    """The scene argument of evacuation_v0 for ``name`` (a built-in, a variant, or a JSON path)."""
    if name == "station-spreading":
        from antmarch.envs.scene import load_scene

        data = load_scene("station").to_dict()
        data["name"] = "station-spreading"
        data["fires"] = [*data["fires"], SPREADING_FIRE]
        return data
    return name


def add_env_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--groups", type=int, default=None, help="groups of a leader and its followers")
    p.add_argument("--agents", type=int, default=None, help="agents per group (leader included)")
    p.add_argument("--scene", default=None, help=f"evacuation scene: {', '.join(SCENES)} or a JSON path")
    p.add_argument("--fire-spread", type=float, default=None, help="evacuation: fire spread rate, m/s")
    p.add_argument(
        "--terrain",
        default=None,
        help="mountain-march terrain: paper, paper-snipers, generated:SEED or a file",
    )
    p.add_argument("--no-snipers", action="store_true", help="mountain-march: remove the sniper zones")
    p.add_argument("--max-cycles", type=int, default=None, help="steps before truncation")
    p.add_argument("--discrete", action="store_true", help="Discrete(9) actions")


# env keyword -> the command-line flag that sets it, so errors name what the user typed.
KWARG_FLAGS = {
    "n_groups": "--groups",
    "n_followers": "--agents",
    "max_cycles": "--max-cycles",
    "continuous_actions": "--discrete",
    "render_size": "--size",
}
_KWARG = re.compile(r"\b(" + "|".join(KWARG_FLAGS) + r")\b")


def in_flags(message: str) -> str:
    """``message`` with the env's keyword names replaced by the flags that set them."""
    return _KWARG.sub(lambda m: KWARG_FLAGS[m.group(1)], message)


def env_kwargs_from_args(args: Any) -> dict[str, Any]:
    """The env keyword arguments the shared options ask for (only those given)."""
    kw: dict[str, Any] = {}
    if args.groups is not None:
        kw["n_groups"] = args.groups
    if args.agents is not None:
        if args.agents < 1:
            raise InputError(f"--agents: must be >= 1 (the leader), got {args.agents}")
        kw["n_followers"] = args.agents - 1
    if args.max_cycles is not None:
        kw["max_cycles"] = args.max_cycles
    if args.discrete:
        kw["continuous_actions"] = False
    if args.env == "evacuation":
        if args.terrain is not None or args.no_snipers:
            raise InputError("--terrain/--no-snipers: only for --env mountain-march")
        if args.scene is not None:
            kw["scene"] = scene_for(args.scene)
        if args.fire_spread is not None:
            kw["fire_spread_rate"] = args.fire_spread
    else:
        if args.scene is not None or args.fire_spread is not None:
            raise InputError("--scene/--fire-spread: only for --env evacuation")
        if args.terrain == "paper-snipers":
            kw["terrain"] = "paper"
            kw["snipers"] = PAPER_SNIPERS
        elif args.terrain is not None:
            kw["terrain"] = args.terrain
        if args.no_snipers:
            kw["snipers"] = []
    return kw
