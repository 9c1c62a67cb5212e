"""The march's world: the walking terrain, its cliffs, the sniper zones and their damage field.

The terrain comes from :func:`antmarch.envs.terrains.load_terrain_spec`; a terrain coarser
than ``walk_cell`` (the paper's 1 km grid) is resampled bilinearly so that cliffs and the
ground under a walking column are resolved at walking scale. Resampling keeps every original
node, so the walking terrain is the same surface as the source, only finer.

The damage field is the sum, over snipers, of damage rate times the sniper's viewshed; the
viewsheds are cached per terrain object in :mod:`antmarch.planners.threats`, and walking
terrains are cached per terrain name here, so envs built on the same terrain share them and a
step pays one bilinear lookup per agent.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from antmarch.envs.mountain_march.params import MarchParams, ThreatParams
from antmarch.envs.terrains import TerrainSpec, load_terrain_spec
from antmarch.planners.budget import MAX_CELLS, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.terrain import Terrain, TerrainError
from antmarch.planners.threats import Threat, ThreatError, viewshed

__all__ = ["KernelWorld", "MarchWorld", "build_world", "kernel_world", "parse_snipers", "walking_terrain"]

_SNIPER_KEYS = {"position", "range", "damage", "eye_height", "name"}
_CACHE: OrderedDict[tuple, tuple[TerrainSpec, Terrain]] = OrderedDict()
_CACHE_SIZE = 8


def walking_terrain(terrain: Terrain, walk_cell: float | None) -> Terrain:
    """``terrain`` resampled bilinearly to a cell of at most ``walk_cell`` m (every source node kept)."""
    if walk_cell is None or terrain.cell_size <= walk_cell * (1 + 1e-9):
        return terrain
    k = math.ceil(terrain.cell_size / walk_cell - 1e-9)
    nr, nc = terrain.shape
    check_budget(
        float((nr - 1) * k + 1) * float((nc - 1) * k + 1),
        MAX_CELLS,
        f"dynamics.walk_cell: {walk_cell} m on a terrain of {nr} x {nc} nodes {terrain.cell_size:.4g} m apart",
        "walking nodes",
    )
    x0, y0 = terrain.origin
    cell = terrain.cell_size / k
    xs = x0 + np.arange((nc - 1) * k + 1) * cell
    ys = y0 + np.arange((nr - 1) * k + 1) * cell
    xs[-1] = terrain.extent[2]  # exact border, so that no sample falls a rounding error off the map
    ys[-1] = terrain.extent[3]
    gx, gy = np.meshgrid(xs, ys)
    return Terrain(terrain.height_at(gx, gy), cell, terrain.origin, terrain.name)


def _load(spec: Any, walk_cell: float | None) -> tuple[TerrainSpec, Terrain]:
    # Only the built-in sources are cached: a file may change on disk between two envs.
    builtin = isinstance(spec, str) and (spec == "paper" or spec.startswith("generated:"))
    key = (spec, walk_cell) if builtin else None
    if key is not None and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    loaded = load_terrain_spec(spec)
    out = (loaded, walking_terrain(loaded.terrain, walk_cell))
    if key is not None:
        _CACHE[key] = out
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return out


def _point(value: Any, field: str, terrain: Terrain) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{field}: expected [x, y] in metres, got {value!r}") from None
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise InputError(f"{field}: expected two finite numbers [x, y] in metres, got {value!r}")
    if not bool(terrain.contains(arr[0], arr[1])):
        raise InputError(f"{field}: {arr.tolist()} lies outside the terrain extent {terrain.extent}")
    return arr


def parse_snipers(
    raw: Any, spec_threats: Sequence[Threat], terrain: Terrain, params: ThreatParams
) -> tuple[tuple[Threat, ...], np.ndarray]:
    """The sniper zones as Threats, and their damage rates in health per second.

    ``raw`` None keeps the spec's threats (damage = hinder_strength * damage_per_hinder per
    minute). Otherwise it is a list of Threats (the same rule) or of dicts with ``position``,
    ``range`` (m), ``damage`` (health/min in view), and optional ``eye_height`` (m) and ``name``;
    such a sniper's ``hinder_strength`` is ``damage / damage_per_hinder``, so planners weigh it
    as the env does.
    """
    per_hinder = params.damage_per_hinder
    if raw is None:
        items: list[Any] = list(spec_threats)
    elif isinstance(raw, (list, tuple)):
        items = list(raw)
    else:
        raise InputError(f"snipers: expected a list of sniper dicts or Threats, got {type(raw).__name__}")
    threats: list[Threat] = []
    damage = np.zeros(len(items))
    for i, item in enumerate(items):
        field = f"snipers[{i}]"
        if isinstance(item, Threat):
            threat = item
            damage[i] = threat.hinder_strength * per_hinder
        elif isinstance(item, dict):
            unknown = set(item) - _SNIPER_KEYS
            if unknown:
                raise InputError(f"{field}: unknown keys {sorted(unknown)} (allowed: {sorted(_SNIPER_KEYS)})")
            for key in ("position", "range", "damage"):
                if key not in item:
                    raise InputError(f"{field}.{key}: required")
            dmg = item["damage"]
            if isinstance(dmg, bool) or not isinstance(dmg, (int, float, np.integer, np.floating)):
                raise InputError(f"{field}.damage: expected a number (health/min), got {dmg!r}")
            if not (math.isfinite(dmg) and dmg >= 0):
                raise InputError(f"{field}.damage: must be finite and >= 0 (health/min), got {dmg!r}")
            try:
                threat = Threat(
                    position=item["position"],
                    range=item["range"],
                    hinder_strength=float(dmg) / per_hinder if per_hinder > 0 else float(dmg),
                    eye_height=item.get("eye_height", 2.0),
                    name=str(item.get("name", f"sniper {i}")),
                )
            except ThreatError as exc:
                raise InputError(f"{field}.{exc}") from None
            damage[i] = float(dmg)
        else:
            raise InputError(f"{field}: expected a dict or a Threat, got {item!r}")
        try:
            threat.check_on(terrain)
        except ThreatError as exc:
            raise InputError(f"{field}.{exc}") from None
        threats.append(threat)
    return tuple(threats), damage / 60.0


@dataclass(frozen=True, eq=False)
class MarchWorld:
    """Everything static about one march: terrain rasters, start, goal, snipers."""

    spec: TerrainSpec  # the source spec as loaded
    terrain: Terrain  # the walking terrain
    cliff: np.ndarray  # (H, W) bool, cells steeper than the cliff limit
    grad_x: np.ndarray  # (H, W) dz/dx per node
    grad_y: np.ndarray  # (H, W) dz/dy per node
    slope: np.ndarray  # (H, W) slope in degrees per node
    damage_rate: np.ndarray  # (H, W) health/s lost by a target standing at the node, all snipers
    threats: tuple[Threat, ...]
    sniper_damage: np.ndarray  # (k,) health/s of each sniper in view
    sniper_array: np.ndarray  # (k, 3) x, y, range of each sniper (m)
    start: np.ndarray  # (2,) world m
    goal: np.ndarray  # (2,) world m

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return self.terrain.extent


class KernelWorld(NamedTuple):
    """The world's arrays, and the grid they lie on, as the kernels take them (one argument), read
    by name (``w.cliff``); built by :func:`kernel_world`. Rasters are (H, W) on the terrain's nodes."""

    heights: np.ndarray  # (H, W) m
    grad_x: np.ndarray  # (H, W) dz/dx
    grad_y: np.ndarray  # (H, W) dz/dy
    slope: np.ndarray  # (H, W) degrees
    cliff: np.ndarray  # (H, W) bool, cells no agent may enter
    damage_rate: np.ndarray  # (H, W) health/s lost standing at the node
    snipers: np.ndarray  # (k, 3) x, y, range of each sniper (m)
    patch: np.ndarray  # (m, 2) m, offsets of the observed patch samples
    cell: float  # m between nodes
    x0: float  # m, world x of node column 0
    y0: float  # m, world y of node row 0
    xmax: float  # m, the map's east edge
    ymax: float  # m, the map's north edge


def kernel_world(world: MarchWorld, patch: np.ndarray) -> KernelWorld:
    """The kernels' world from the march ``world`` and the patch offsets ``patch`` (m, 2) in m."""
    t = world.terrain
    return KernelWorld(
        heights=t.heights,
        grad_x=world.grad_x,
        grad_y=world.grad_y,
        slope=world.slope,
        cliff=world.cliff,
        damage_rate=world.damage_rate,
        snipers=world.sniper_array,
        patch=patch,
        cell=float(t.cell_size),
        x0=float(t.origin[0]),
        y0=float(t.origin[1]),
        xmax=float(t.extent[2]),
        ymax=float(t.extent[3]),
    )


def build_world(
    terrain: Any, start: Any, goal: Any, snipers: Any, dynamics: MarchParams, threat: ThreatParams
) -> MarchWorld:
    """Load and validate the terrain, start, goal and snipers; errors name the field."""
    try:
        spec, walk = _load(terrain, dynamics.walk_cell)
    except TerrainError as exc:
        message = str(exc)
        # the same class (a missing file stays a FileNotFoundError too), prefixed with the argument
        raise type(exc)(message if message.startswith("terrain") else f"terrain: {message}") from None
    cliff = walk.cliff_mask(dynamics.cliff_limit_deg)
    points = {}
    for field, given, fallback in (("start", start, spec.start), ("goal", goal, spec.goal)):
        value = given if given is not None else fallback
        if value is None:
            raise InputError(f"{field}: the terrain spec gives none; pass {field}=(x, y) in metres")
        p = _point(value, field, walk)
        r, c = walk.nearest_node(p[0], p[1])
        if cliff[r, c]:
            raise InputError(
                f"{field}: {p.tolist()} lies on a cliff cell (slope {walk.slope_deg[r, c]:.1f} deg > "
                f"cliff_limit_deg {dynamics.cliff_limit_deg})"
            )
        points[field] = p
    if np.hypot(*(points["start"] - points["goal"])) <= dynamics.goal_radius:
        raise InputError(
            f"start: {points['start'].tolist()} lies inside the goal region "
            f"(within goal_radius {dynamics.goal_radius} m of {points['goal'].tolist()})"
        )
    threats, damage = parse_snipers(snipers, spec.threats, walk, threat)
    rate = np.zeros(walk.shape)
    for t, d in zip(threats, damage):
        if d > 0:
            rate += d * viewshed(walk, t, threat.target_height)
    gx, gy = walk.gradient
    sniper_array = np.array([[t.position[0], t.position[1], t.range] for t in threats]).reshape(-1, 3)
    for arr in (rate, damage, sniper_array):
        arr.setflags(write=False)
    for p in points.values():
        p.setflags(write=False)
    return MarchWorld(
        spec=spec,
        terrain=walk,
        cliff=cliff,
        grad_x=gx,
        grad_y=gy,
        slope=walk.slope_deg,
        damage_rate=rate,
        threats=threats,
        sniper_damage=damage,
        sniper_array=sniper_array,
        start=points["start"],
        goal=points["goal"],
    )
