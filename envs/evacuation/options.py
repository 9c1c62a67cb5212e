"""``reset(options=...)`` of the evacuation: each key checked, with an error that names it.

:func:`parse_options` turns the options of one reset into the episode's set-up (the world
variant with its closed exits and fires, and the placement of the people); the env's docstring
documents the keys ("Reset options").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from antmarch.envs.common.config import check_number, check_range
from antmarch.envs.crowd.seams import check_seams
from antmarch.envs.evacuation.spawn import check_positions, free_space
from antmarch.planners.errors import InputError

__all__ = ["OPTION_KEYS", "parse_options"]

OPTION_KEYS = (
    "positions",
    "spawn_regions",
    "min_separation",
    "closed_exits",
    "fires",
    "follower_spacing",
    "periodic",
    "inflow",
)
# m added to 2 * radius for the default least separation of randomly placed people
SEPARATION_MARGIN = 0.05


def parse_options(env: Any, options: Any) -> dict:
    """The episode set-up of ``env`` (an ``EvacuationEnv``) from ``reset(options=...)``, validated.

    Keys of the result: ``world`` (the scene variant, always), and as given ``positions``
    ((N, 2) m), ``regions`` (the shapely area and the least separation in m),
    ``follower_spacing`` ((lo, hi) m) and ``periodic`` ((x0, x1) m).
    """
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise InputError(f"options: expected a dict or None, got {type(options).__name__}")
    for key in options:
        if not isinstance(key, str):
            raise InputError(f"options: keys are option names (strings), got {key!r} ({type(key).__name__})")
    # the placeholder key of PettingZoo's API test is let through; any other unknown key is refused
    unknown = sorted(set(options) - set(OPTION_KEYS) - {env.API_TEST_OPTION})
    if unknown:
        raise InputError(
            f"options: unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(OPTION_KEYS)}"
        )
    if "positions" in options and "spawn_regions" in options:
        raise InputError("options: give either 'positions' or 'spawn_regions', not both")
    if "min_separation" in options and "spawn_regions" not in options:
        raise InputError("min_separation: applies to 'spawn_regions' only; give those too")
    if "inflow" in options and ("positions" in options or "spawn_regions" in options):
        raise InputError("inflow: the source places every person; give no 'positions' or 'spawn_regions'")
    base = env.base_scene
    closed = _closed_exits(base, options.get("closed_exits", ()))
    fires = _fires(base, options.get("fires"))
    world = env.world_variant(closed, fires)  # validates the fires (fires[i]...)
    out: dict[str, Any] = {"world": world}
    if "positions" in options:
        out["positions"] = _positions(env, world, options["positions"])
    if "spawn_regions" in options:
        sep = options.get("min_separation", 2 * env.config.dynamics.radius + SEPARATION_MARGIN)
        out["regions"] = _regions(env, world, options["spawn_regions"], sep)
    if "follower_spacing" in options:
        out["follower_spacing"] = _follower_spacing(options["follower_spacing"], env.config.dynamics.radius)
    if "inflow" in options:
        out["inflow"] = _inflow(env, world, options["inflow"])
    if options.get("periodic") is not None:
        out["periodic"] = _periodic(env, world, options["periodic"])
    return out


def _periodic(env: Any, world: dict, value: Any) -> tuple[float, float]:
    """(x0, x1) m of a periodic corridor: inside the bounds, no obstacle across either seam or
    outside the strip near one (:func:`~antmarch.envs.crowd.seams.check_seams`), and longer
    than twice the reach of a body's interactions in a step (so a ghost is never doubled)."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError(f"periodic: expected [x0, x1] (m), got {value!r}")
    x0, x1 = (check_number(v, f"periodic[{i}]") for i, v in enumerate(value))
    xmin, _, xmax, _ = world["scene"].bounds
    if not (xmin <= x0 < x1 <= xmax):
        raise InputError(f"periodic: need xmin <= x0 < x1 <= xmax = {xmin} .. {xmax}, got {list(value)!r}")
    dyn = env.config.dynamics
    reach = dyn.interaction_range + 2.0 * dyn.max_speed * dyn.dt
    if x1 - x0 <= 2.0 * reach:
        raise InputError(
            f"periodic: the corridor must be longer than 2 * (interaction_range + 2 * max_speed * dt) = "
            f"{2 * reach:.3g} m, got x1 - x0 = {x1 - x0:.3g} m"
        )
    check_seams(world["scene"], (x0, x1), dyn.radius + dyn.max_speed * dyn.dt)
    return x0, x1


def _closed_exits(base: Any, closed: Any) -> tuple[str, ...]:
    """The names of the exits closed for the episode, sorted and unique."""
    if isinstance(closed, str) or not isinstance(closed, (list, tuple)):
        raise InputError(f"closed_exits: expected a list of exit names, got {closed!r}")
    exit_names = [e.name for e in base.exits]
    for name in closed:
        if not isinstance(name, str) or name not in exit_names:
            raise InputError(f"closed_exits: no exit {name!r}; exits: {', '.join(map(str, exit_names))}")
    if set(exit_names) <= set(closed):
        raise InputError(f"closed_exits: {list(closed)!r} closes every exit; at least one must stay open")
    return tuple(sorted(set(closed)))


def _fires(base: Any, fires: Any) -> list | None:
    """The episode's fire zones (as in the scene JSON), or None for the scene's."""
    if fires is None:
        return None
    if not isinstance(fires, list):
        raise InputError(f"fires: expected a list of fire zones as in the scene JSON, got {fires!r}")
    if len(fires) != len(base.fires):
        raise InputError(
            f"fires: expected {len(base.fires)} fire zone(s), as many as the scene has (state() has a "
            f"slot per fire), got {len(fires)}"
        )
    return fires


def _positions(env: Any, world: dict, pos: Any) -> np.ndarray:
    """(N, 2) start positions, from an array or a dict naming every agent."""
    names = env.possible_agents
    if isinstance(pos, dict):
        missing = [a for a in names if a not in pos]
        known = set(names)
        extra = sorted(repr(a) for a in pos if a not in known)
        if extra:
            raise InputError(f"positions: {extra[0]} is no agent of the env")
        if missing:
            raise InputError(f"positions: no position for {missing[0]!r}; a dict must name every agent")
        pos = [pos[a] for a in names]
    return check_positions(world["scene"], pos, len(names), env.config.dynamics.radius, names)


def _regions(env: Any, world: dict, regions: Any, min_separation: Any) -> tuple[Any, float]:
    """The union of the spawn regions less the unsafe space (shapely), and the least separation (m)."""
    if not isinstance(regions, (list, tuple)) or not regions:
        raise InputError(f"spawn_regions: expected a non-empty list of polygons, got {regions!r}")
    radius = env.config.dynamics.radius
    spawn = [{"name": f"spawn_regions[{i}]", "polygon": r} for i, r in enumerate(regions)]
    try:
        parsed = env.base_scene.with_changes(spawn=spawn).spawn
    except ValueError as exc:
        raise InputError(str(exc).replace("spawn[", "spawn_regions[", 1)) from None
    sep = check_number(min_separation, "min_separation", low=0.0)
    if sep < 2 * radius:
        raise InputError(f"min_separation: must be >= 2 * radius = {2 * radius} m, got {sep!r}")
    import shapely
    from shapely.geometry import Polygon

    area = shapely.union_all([Polygon(r.polygon) for r in parsed]).intersection(
        free_space(world["scene"], radius + env.config.spawn.wall_margin, env.config.fire.near_range)
    )
    return area, float(sep)


def _follower_spacing(fsp: Any, radius: float) -> tuple[float, float]:
    """The followers' spacing range (m) for the episode, from a number or a range."""
    given = fsp
    if isinstance(fsp, (int, float, np.integer, np.floating)) and not isinstance(fsp, bool):
        fsp = (fsp, fsp)
    lo, hi = check_range(fsp, "follower_spacing")
    if lo < 2 * radius:
        raise InputError(f"follower_spacing: must be >= 2 * radius = {2 * radius} m, got {given!r}")
    return lo, hi


def _inflow(env: Any, world: dict, value: Any) -> tuple[Any, float, float]:
    """An inflow source: (the free part of its region (shapely), rate P/s, least separation m)."""
    if (
        not isinstance(value, dict)
        or set(value) - {"region", "rate", "min_separation"}
        or "region" not in value
    ):
        raise InputError(
            f"inflow: expected {{'region': polygon, 'rate': P/s, 'min_separation': m}}, got {value!r}"
        )
    rate = check_number(value.get("rate"), "inflow.rate", positive=True)
    radius = env.config.dynamics.radius
    sep = check_number(value.get("min_separation", 2 * radius + SEPARATION_MARGIN), "inflow.min_separation")
    if sep < 2 * radius:
        raise InputError(f"inflow.min_separation: must be >= 2 * radius = {2 * radius} m, got {sep!r}")
    area, _ = _regions(env, world, [value["region"]], sep)
    if area.is_empty:
        raise InputError("inflow.region: no free floor in it (less the obstacles, exits and fires)")
    return area, float(rate), float(sep)
