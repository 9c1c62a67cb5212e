"""The evacuation env's parameters: one typed place for every default, with units.

The kernels take them as one :class:`KernelParams`, built once by :func:`kernel_params` (the
kernel convention is set out in :mod:`antmarch.envs.crowd.world`).

Each set is a frozen dataclass; the env takes an instance or a dict of overrides for each
(``dynamics=``, ``fire=``, ``sensors=``, ``spawn=``, ``rewards=``), and an unknown key is an
error naming it (see :func:`antmarch.envs.common.config.build_params`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from antmarch.envs.common.config import (
    EnvConfig,
    RewardTerms,
    check_number,
    check_range,
    int_fields,
    non_negative_fields,
    positive_fields,
)
from antmarch.envs.crowd.params import MODELS, FireParams, PedestrianParams
from antmarch.envs.scene import MAX_SPREAD_RATE, Scene
from antmarch.planners.budget import MAX_SUBSTEPS, check_budget
from antmarch.planners.errors import InputError

__all__ = [
    "EvacuationConfig",
    "FireParams",
    "KernelParams",
    "PedestrianParams",
    "RewardWeights",
    "SensorParams",
    "SpawnParams",
    "kernel_params",
]


@dataclass(frozen=True)
class SensorParams:
    """What an agent senses (see the observation table)."""

    n_neighbours: int = 4  # nearest agents observed (within the interaction range), at most 64
    n_rays: int = 8  # ray directions, evenly spread from east, counter-clockwise, at most 360
    ray_range: float = 10.0  # m, a ray that hits nothing reads 1
    follow_range: float = 10.0  # m, the offset to the agent ahead saturates beyond this
    field_cell: float = 0.5  # m, cell of the grid the exit distance field is computed on

    def __post_init__(self) -> None:
        int_fields(self, 0, "n_neighbours", "n_rays")
        # each adds to every agent's observation (5 values per neighbour, 2 per ray)
        for name, most in (("n_neighbours", 64), ("n_rays", 360)):
            if getattr(self, name) > most:
                raise InputError(f"{name}: must be <= {most}, got {getattr(self, name)!r}")
        positive_fields(self, "ray_range", "follow_range", "field_cell")


@dataclass(frozen=True)
class SpawnParams:
    """How the groups are laid out at reset."""

    follower_spacing: tuple[float, float] = (1.0, 2.0)  # m, range of each follower's random spacing
    lane_spacing: float = 1.0  # m, between the lanes of the serpentine the columns are laid on
    group_gap: float = 2.0  # m, least gap between one group's last follower and the next leader
    wall_margin: float = 0.1  # m, kept between a spawned body and any wall, fire or exit
    region_side: float = 20.0  # m, side of the square around S used when the scene has no spawn regions
    grow_step: float = 5.0  # m, how far a spawn region grows each time it is too small for the columns

    def __post_init__(self) -> None:
        object.__setattr__(self, "follower_spacing", check_range(self.follower_spacing, "follower_spacing"))
        positive_fields(self, "lane_spacing", "group_gap", "region_side", "grow_step")
        non_negative_fields(self, "wall_margin")


@dataclass(frozen=True)
class RewardWeights(RewardTerms):
    """Weight of each reward term; the reward is the sum of the weighted terms."""

    progress: float = 1.0  # per m of geodesic distance to the nearest safe exit gained
    evacuation: float = 10.0  # once, on reaching an exit
    collision: float = -0.1  # per contact with another agent or a wall, per step
    fire_damage: float = -10.0  # per unit of health lost to fire
    death: float = -10.0  # once, when health reaches 0
    time: float = -0.01  # per step
    spacing: float = -0.05  # per m of |gap to the agent ahead - own spacing|, per step (followers)


REWARD_TERMS = RewardWeights.terms()

_PARAM_SETS = {
    "dynamics": PedestrianParams,
    "fire": FireParams,
    "sensors": SensorParams,
    "spawn": SpawnParams,
    "rewards": RewardWeights,
}


@dataclass(frozen=True)
class EvacuationConfig(EnvConfig):
    """All arguments of the evacuation env, with their defaults."""

    env_name = "evacuation_v0"
    param_sets = _PARAM_SETS

    scene: str | Path | dict | Scene = "station"  # built-in name, JSON path, dict or Scene
    n_groups: int = 1  # groups of one leader and its followers
    n_followers: int = 9  # followers per group
    continuous_actions: bool = True  # Box(-1, 1, (2,)); False gives Discrete(9)
    max_cycles: int = 3000  # steps before every agent left is truncated
    render_mode: str | None = None  # None, "human" or "rgb_array"
    render_size: int = 700  # px, the longer side of a frame
    infos: str = "lean"  # infos[agent]: "lean", the outcome flags; "full", every info key
    fire_spread_rate: float | None = None  # m/s; None keeps each fire's spread_rate from the scene
    dynamics: PedestrianParams = field(default_factory=PedestrianParams)
    fire: FireParams = field(default_factory=FireParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    spawn: SpawnParams = field(default_factory=SpawnParams)
    rewards: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        self.check_common()
        if self.fire_spread_rate is not None:
            rate = check_number(self.fire_spread_rate, "fire_spread_rate", low=0.0)
            if rate > MAX_SPREAD_RATE:
                raise InputError(f"fire_spread_rate: must be <= {MAX_SPREAD_RATE:g} m/s, got {rate!r}")
            object.__setattr__(self, "fire_spread_rate", rate)
        self.check_spawn_spacing(2 * self.dynamics.radius, "2 * radius")
        # Each growth of a spreading fire redraws it: a bound on how many fall within one step.
        check_budget(
            self.dynamics.dt / self.fire.update_interval,
            MAX_SUBSTEPS,
            f"fire.update_interval: {self.fire.update_interval} s within a step of dynamics.dt = {self.dynamics.dt} s",
            "fire growths per step",
        )


# Neighbour grid cells per agent at most: a sparse crowd still gets a small grid.
_CELLS_PER_AGENT = 4.0


class KernelParams(NamedTuple):
    """The scalars the kernels read, by name (``p.dt``); built by :func:`kernel_params`."""

    dt: float  # s, one substep (dynamics.dt / dynamics.substeps)
    substeps: int  # substeps per env step
    radius: float  # m, body radius
    max_speed: float  # m/s
    relaxation_time: float  # s
    repulsion_strength: float  # m/s², A
    repulsion_range: float  # m, B
    contact_stiffness: float  # 1/s², push per m of overlap
    repulsion_cutoff: float  # m
    interaction_range: float  # m, interaction and neighbour range
    anisotropy: float  # lambda, weight of the push from behind
    max_overlap: float  # m, the most two bodies overlap after a substep (inf: no bound)
    model: int  # the operational model, numbered as crowd.params.MODELS (0 social force, 1 speed)
    time_gap: float  # s, the speed model's T
    neighbour_repulsion: float  # the speed model's a
    neighbour_repulsion_range: float  # m, D
    wall_repulsion: float  # a_w
    wall_repulsion_range: float  # m, D_w
    fire_damage_rate: float  # health/s inside fire
    near_range: float  # m, fire still hurts within this
    near_damage_rate: float  # health/s at the fire's edge
    n_neighbours: int  # neighbours observed
    n_rays: int  # ray directions
    ray_range: float  # m
    follow_range: float  # m, the offset to the agent ahead saturates beyond this
    dist_scale: float  # m, a geodesic distance d is observed as d / (d + dist_scale)
    max_cells: float  # neighbour grid cells per agent at most


def kernel_params(config: EvacuationConfig, diagonal: float) -> KernelParams:
    """The kernels' parameters from ``config``; ``diagonal`` (m, the scene's) scales distances."""
    dyn, fire, sen = config.dynamics, config.fire, config.sensors
    return KernelParams(
        dt=dyn.dt / dyn.substeps,
        substeps=int(dyn.substeps),
        radius=float(dyn.radius),
        max_speed=float(dyn.max_speed),
        relaxation_time=float(dyn.relaxation_time),
        repulsion_strength=float(dyn.repulsion_strength),
        repulsion_range=float(dyn.repulsion_range),
        contact_stiffness=float(dyn.contact_stiffness),
        repulsion_cutoff=float(dyn.repulsion_cutoff),
        interaction_range=float(dyn.interaction_range),
        anisotropy=float(dyn.anisotropy),
        max_overlap=float("inf") if dyn.max_overlap is None else float(dyn.max_overlap),
        model=MODELS[dyn.model],
        time_gap=float(dyn.time_gap),
        neighbour_repulsion=float(dyn.neighbour_repulsion),
        neighbour_repulsion_range=float(dyn.neighbour_repulsion_range),
        wall_repulsion=float(dyn.wall_repulsion),
        wall_repulsion_range=float(dyn.wall_repulsion_range),
        fire_damage_rate=float(fire.damage_rate),
        near_range=float(fire.near_range),
        near_damage_rate=float(fire.near_damage_rate),
        n_neighbours=int(sen.n_neighbours),
        n_rays=int(sen.n_rays),
        ray_range=float(sen.ray_range),
        follow_range=float(sen.follow_range),
        dist_scale=float(diagonal),
        max_cells=_CELLS_PER_AGENT,
    )
