"""The evacuation's entry in the env registry (:mod:`antmarch.envs.registry`), and its named scenes.

``station-spreading`` is the station with a second fire, in the corridor between A and C that
the shortest route S -> N takes (it passes between A's vertex (100, 140) and C's (120, 160)).
It starts small (radius 2 m at (110, 150)) so that the first plan goes through that corridor,
then spreads at 0.25 m/s and closes it within about a minute, while the way round A (south,
between A and B, then between C and D) stays open. The fire at M is as in the station.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from antmarch.envs.registry import BenchDefaults, EnvOption, EnvSpec, register

__all__ = ["SCENES", "SPEC", "SPREADING_FIRE", "kwargs_from_options", "scene_for"]

SPREADING_FIRE = {
    "name": "fire between A and C",
    "center": [110.0, 150.0],
    "radius": 2.0,
    "spread_rate": 0.25,
}
SCENES = ("station", "station-spreading")


def scene_for(name: str):
    """The scene argument of evacuation_v0 for ``name`` (a built-in, a variant, or a JSON path)."""
    if name == "station-spreading":
        from antmarch.envs.scene import load_scene

        data = load_scene("station").to_dict()
        data["name"] = "station-spreading"
        data["fires"] = [*data["fires"], SPREADING_FIRE]
        return data
    return name


def kwargs_from_options(given: Mapping[str, Any]) -> dict[str, Any]:
    """evacuation_v0 keyword arguments from the options given (``scene``, ``fire_spread``)."""
    kw: dict[str, Any] = {}
    if given.get("scene") is not None:
        kw["scene"] = scene_for(given["scene"])
    if given.get("fire_spread") is not None:
        kw["fire_spread_rate"] = given["fire_spread"]
    return kw


def groups_of_ten(count: int) -> dict:
    """Groups of 10 (a leader and 9 followers), as in the default evacuation env."""
    return {"n_groups": max(1, count // 10), "n_followers": min(9, count - 1)}


SPEC = register(
    EnvSpec(
        name="evacuation",
        module="antmarch.envs.evacuation_v0",
        view="antmarch.envs.evacuation.view:EvacuationView",
        outcome="evacuated",
        task="antmarch.envs.evacuation.planning:EvacuationTask",
        options=(
            EnvOption("--scene", f"evacuation scene: {', '.join(SCENES)} or a JSON path", str),
            EnvOption("--fire-spread", "evacuation: fire spread rate, m/s", float),
        ),
        kwargs_from_options=kwargs_from_options,
        features=frozenset({"distance_field", "crowd_bench"}),
        web3d_scene="floor-plan",
        web3d_style={
            "heading": "Station evacuation",
            "palette": "antmarch.envs.evacuation.rendering:GROUP_COLOURS",  # as the pygame view's
        },
        bench=BenchDefaults(
            crowd_bench="antmarch.envs.evacuation.validation.bench",
            layout=groups_of_ten,
            views=("topdown",),
            info={"scene": "station"},
            goals={
                "agent_steps_per_s_at_1000": 1_000_000,
                "steps_per_s_at_10": 30_000,
                "frames_per_s_at_1000": 300,
                "rss_mb_at_1000": 200,
                "ratio_to_magent2": 2.0,
                "consumers_ratio_to_magent2": 2.0,  # every consuming loop of the bench's consumers
            },
            frames=100,
            render_size=700,
            scripted=True,
            vector_cases=((4, 1000, 2_000_000), (64, 10, 1_000_000)),
            step_kernels=(
                "antmarch.envs.evacuation.evacuation:world_step_kept",
                "antmarch.envs.evacuation.batch:batch_world_step",  # the fused step of a batch
            ),
            vector_peers=True,
        ),
        benchmarl="EVACUATION",
        bench_tasks="antmarch.envs.evacuation.tasks",
        presets={"station": {}, "station-spreading": {"scene": "station-spreading"}},
    )
)
