"""The evacuation's worlds: the scene and its variants, and what is built once on each.

A reset may close exits or change the fires (``reset(options=...)``, see the env's
docstring). Each such variant is a world: a dict of its ``scene``, wall ``geo``\\ metry
(:class:`~antmarch.envs.crowd.world.Geometry`), ``fire`` (:class:`~antmarch.envs.crowd.fire.FireState`),
exit ``field`` (:class:`~antmarch.envs.crowd.fire.ExitField`) and that field's snapshot at reset,
under its ``key``. :class:`Worlds` builds each on first use and keeps the ones used lately,
with what is built on them: the lanes where the columns start
(:class:`~antmarch.envs.evacuation.spawn.Spawner`), and the geometry of a periodic corridor,
with the obstacles' images across its seams. Nothing of the episode under way changes when a
world is built, so a reset that is refused afterwards leaves the env as it was.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from antmarch.envs.common.naming import GroupLayout
from antmarch.envs.crowd.fire import ExitField, FireState
from antmarch.envs.crowd.seams import seam_clear_area
from antmarch.envs.crowd.world import Geometry
from antmarch.envs.evacuation.params import EvacuationConfig
from antmarch.envs.evacuation.spawn import Spawner
from antmarch.envs.scene import Scene
from antmarch.planners.errors import InputError

__all__ = ["Worlds"]

# Worlds and spawners kept: those used lately (a bounded cache).
_KEPT = 16
# Periodic corridors' geometries kept, counted across the worlds.
_KEPT_PERIODS = 8


def _remember(cache: dict, key: Any, value: Any, bound: int) -> Any:
    """Keep ``value`` under ``key`` in ``cache``, dropping the oldest entry past ``bound``."""
    if len(cache) >= bound:
        cache.pop(next(iter(cache)))
    cache[key] = value
    return value


class Worlds:
    """The worlds of one env: ``base_scene`` (as loaded) and its variants, built on first use
    for the env's ``config`` and group ``layout``, and kept (see the module docstring)."""

    def __init__(self, base_scene: Scene, config: EvacuationConfig, layout: GroupLayout) -> None:
        self.base_scene = base_scene
        self._config = config
        self._layout = layout
        self._worlds: dict[tuple, dict] = {}
        self._spawners: dict[tuple, Spawner] = {}
        self._periodic: dict[tuple, Geometry] = {}

    def variant(self, closed: tuple[str, ...], fires: list | None) -> dict:
        """The world of the scene with the exits ``closed`` (names) closed and the fire zones
        ``fires`` (as in the scene JSON; None keeps the scene's). A bad fire zone is an
        InputError naming it (``fires[i]...``)."""
        key = (closed, None if fires is None else repr(fires))
        world = self._worlds.get(key)
        if world is not None:
            return world
        base = self.base_scene
        if closed or fires is not None:
            exits = [
                {"name": e.name, "polygon": e.polygon.tolist()} for e in base.exits if e.name not in closed
            ]
            changes: dict[str, Any] = {"exits": exits}
            if fires is not None:
                changes["fires"] = fires if fires else None
            scene = base.with_changes(**changes)
        else:
            scene = base
        config, dyn = self._config, self._config.dynamics
        step = dyn.max_speed * dyn.dt / dyn.substeps
        reaches = {"near_reach": 1.5 * dyn.radius + step + 0.05, "far_reach": config.sensors.ray_range}
        geo = Geometry.build(scene, **reaches)
        fire = FireState(scene, config.fire, config.fire_spread_rate)
        field = ExitField(scene, geo, dyn.radius, config.sensors.field_cell, config.fire.field_cost)
        field.compute(fire)
        world = {"key": key, "scene": scene, "geo": geo, "fire": fire, "field": field}
        world["reaches"] = reaches
        world["field_at_reset"] = field.snapshot()
        return _remember(self._worlds, key, world, _KEPT)

    def spawner(self, world: dict, spacing_range: tuple[float, float] | None = None) -> Spawner:
        """The lanes of ``world`` for columns at the followers' ``spacing_range`` (m; None: the
        ``spawn`` argument's)."""
        params = self._config.spawn
        if spacing_range is not None:
            params = dataclasses.replace(params, follower_spacing=spacing_range)
        key = (world["key"], params.follower_spacing)
        spawner = self._spawners.get(key)
        if spawner is not None:
            return spawner
        spawner = Spawner(
            world["scene"],
            self._layout,
            params,
            self._config.dynamics.radius,
            self._config.fire.near_range,
            spacing_field="spawn.follower_spacing" if spacing_range is None else "follower_spacing",
        )
        return _remember(self._spawners, key, spawner, _KEPT)

    def geometry(self, world: dict, period: tuple[float, float] | None) -> Geometry:
        """The wall geometry of ``world``; in the periodic corridor ``period`` (x0, x1), with the
        obstacles' images across its seams."""
        if period is None:
            return world["geo"]
        key = (world["key"], period)
        geo = self._periodic.get(key)
        if geo is None:
            geo = Geometry.build(world["scene"], **world["reaches"], period=period)
            _remember(self._periodic, key, geo, _KEPT_PERIODS)
        return geo

    def seam_clear(self, world: dict, area: Any, sep: float, what: str, period: tuple[float, float]) -> Any:
        """``area`` (the free floor of option ``what``, a spawn or inflow region of ``world``) less
        what is too near an obstacle or a body across the seams of the periodic corridor
        ``period`` (see :func:`~antmarch.envs.crowd.seams.seam_clear_area`); InputError if it
        reaches outside the corridor, where no one may start."""
        x0, x1 = period
        if not area.is_empty and (area.bounds[0] < x0 or area.bounds[2] > x1):
            raise InputError(
                f"{what}: its free floor spans x = {area.bounds[0]:.6g} .. {area.bounds[2]:.6g}, outside the "
                f"periodic corridor [{x0}, {x1}); keep it within the corridor"
            )
        keep = self._config.dynamics.radius + self._config.spawn.wall_margin
        return seam_clear_area(area, world["scene"].polygons, (x0, x1), keep, sep)
