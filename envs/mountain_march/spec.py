"""The mountain march's entry in the env registry (:mod:`antmarch.envs.registry`), and its named terrains.

``paper-snipers`` is the paper terrain with two snipers (range 3 km, 0.05 health per minute in
view) on the straight line from the start to the goal.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from antmarch.envs.registry import BenchDefaults, EnvOption, EnvSpec, register

__all__ = ["PAPER_SNIPERS", "SPEC", "TERRAINS", "kwargs_from_options"]

# Snipers on the paper terrain, on and beside the straight line from the start (1000, 10000) to
# the goal (21000, 8000): a column walking straight is in view for kilometres, a planned one less.
PAPER_SNIPERS = [
    {"name": "sniper west", "position": [8000.0, 9300.0], "range": 3000.0, "damage": 0.05},
    {"name": "sniper east", "position": [15000.0, 8600.0], "range": 3000.0, "damage": 0.05},
]
TERRAINS = ("paper", "paper-snipers", "generated:SEED")


def kwargs_from_options(given: Mapping[str, Any]) -> dict[str, Any]:
    """mountain_march_v0 keyword arguments from the options given (``terrain``, ``no_snipers``)."""
    kw: dict[str, Any] = {}
    terrain = given.get("terrain")
    if terrain == "paper-snipers":
        kw["terrain"] = "paper"
        kw["snipers"] = PAPER_SNIPERS
    elif terrain is not None:
        kw["terrain"] = terrain
    if given.get("no_snipers"):
        kw["snipers"] = []
    return kw


def columns(n_agents: int) -> dict:
    """n_groups and n_followers for about ``n_agents`` agents: groups of at most 100."""
    groups = max(1, -(-n_agents // 100))
    return {"n_groups": groups, "n_followers": max(0, n_agents // groups - 1)}


SPEC = register(
    EnvSpec(
        name="mountain-march",
        module="antmarch.envs.mountain_march_v0",
        view="antmarch.envs.mountain_march.view:MarchView",
        outcome="arrived",
        task="antmarch.envs.mountain_march.planning:MarchTask",
        options=(
            EnvOption(
                "--terrain", "mountain-march terrain: paper, paper-snipers, generated:SEED or a file", str
            ),
            EnvOption("--no-snipers", "mountain-march: remove the sniper zones"),
        ),
        kwargs_from_options=kwargs_from_options,
        web3d_scene="terrain",
        web3d_style={
            "heading": "Mountain march",
            "palette": "antmarch.envs.mountain_march.rendering:GROUP_COLOURS",  # as the pygame view's
            "walking_word": "marching",
            "dead_word": "casualties",
        },
        bench=BenchDefaults(
            layout=columns,
            views=("topdown", "perspective"),
            info={"terrain": "paper"},
            goals={
                "agent_steps_per_s_at_1000": 500_000,
                "consumers_ratio_to_magent2": 1.5,  # every consuming loop of the bench's consumers
                "step_only_ratio_to_magent2": 2.0,
            },
            env_kwargs={"terrain": "paper"},
            frames=30,
            render_size=600,
            vector_cases=((4, 1000, 1_500_000),),
            step_kernels=(
                "antmarch.envs.mountain_march.mountain_march:step_and_observe_kept",
                "antmarch.envs.mountain_march.mountain_march:score_step",
            ),
        ),
        benchmarl="MOUNTAIN_MARCH",
        bench_tasks="antmarch.envs.mountain_march.tasks",
        presets={
            "paper": {"terrain": "paper"},
            "paper-snipers": {"terrain": "paper", "snipers": PAPER_SNIPERS},
        },
    )
)
