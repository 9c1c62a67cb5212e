"""The mountain march env's parameters: one typed place for every default, with units.

Each set is a frozen dataclass; the env takes an instance or a dict of overrides for each
(``dynamics=``, ``threat=``, ``sensors=``, ``spawn=``, ``rewards=``), and an unknown key is an
error naming it (see :func:`antmarch.envs.common.config.build_params`).

The kernels take them as one :class:`KernelParams`, built once by :func:`kernel_params` (the
kernel convention is set out in :mod:`antmarch.envs.mountain_march.dynamics`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from antmarch.envs.common.config import (
    EnvConfig,
    RewardTerms,
    check_number,
    check_range,
    int_fields,
    non_negative_fields,
    positive_fields,
)
from antmarch.planners.budget import MAX_POINTS, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.terrain import DEFAULT_CLIFF_SLOPE_DEG, Terrain

__all__ = [
    "REWARD_TERMS",
    "KernelParams",
    "MarchConfig",
    "MarchParams",
    "RewardWeights",
    "SensorParams",
    "SpawnParams",
    "ThreatParams",
    "kernel_params",
]


@dataclass(frozen=True)
class MarchParams:
    """Walking on the ground: Tobler's hiking function, cliffs, separation, and the step."""

    dt: float = 10.0  # s of march time per env step; seconds to a minute (at most 120)
    tobler_peak_kmh: float = 6.0  # km/h, Tobler's top speed, reached on a 5 % downhill
    tobler_decay: float = 3.5  # Tobler's exponent per unit of |slope + 0.05|
    fitness: tuple[float, float] = (0.85, 1.15)  # per-agent speed factor, uniform in this range at reset
    cliff_limit_deg: float = DEFAULT_CLIFF_SLOPE_DEG  # degrees; steeper cells cannot be entered
    min_separation: float = 1.0  # m, least distance kept between two agents' centres
    goal_radius: float = 150.0  # m, an agent this close to the goal has arrived
    walk_cell: float | None = (
        100.0  # m; a coarser terrain is resampled (bilinear) to this cell; None keeps it
    )

    def __post_init__(self) -> None:
        positive_fields(self, "dt", "tobler_peak_kmh", "tobler_decay", "min_separation", "goal_radius")
        if self.dt > 120.0:
            raise InputError(f"dt: a step is seconds to a minute of march time (<= 120 s), got {self.dt!r}")
        lo, hi = check_range(self.fitness, "fitness")
        if lo <= 0:
            raise InputError(f"fitness: the least factor must be > 0, got {self.fitness!r}")
        object.__setattr__(self, "fitness", (lo, hi))
        limit = check_number(self.cliff_limit_deg, "cliff_limit_deg", positive=True)
        if limit > 90:
            raise InputError(f"cliff_limit_deg: must be in (0, 90] degrees, got {self.cliff_limit_deg!r}")
        object.__setattr__(self, "cliff_limit_deg", limit)
        if self.walk_cell is not None:
            object.__setattr__(self, "walk_cell", check_number(self.walk_cell, "walk_cell", positive=True))

    @property
    def max_speed(self) -> float:
        """m/s: the fastest any agent walks (Tobler's peak times the top fitness)."""
        return self.tobler_peak_kmh / 3.6 * self.fitness[1]


@dataclass(frozen=True)
class ThreatParams:
    """How sniper fire hurts; the zones themselves come from the terrain spec or ``snipers=``."""

    damage_per_hinder: float = 0.2  # health/min in view per unit of a spec threat's hinder_strength
    target_height: float = 1.7  # m above the ground that a sniper must see (a standing soldier)

    def __post_init__(self) -> None:
        non_negative_fields(self, "damage_per_hinder", "target_height")


@dataclass(frozen=True)
class SensorParams:
    """What an agent senses (see the observation table)."""

    patch_size: int = 5  # nodes per side of the elevation and cliff patches (odd, at most 51)
    patch_spacing: float | None = None  # m between patch samples; None = the walking cell
    patch_height_scale: float = 100.0  # m; patch heights are (h - own h) / this, saturating at +-5
    follow_range: float = 50.0  # m; the offset to the agent ahead saturates beyond this

    def __post_init__(self) -> None:
        int_fields(self, 1, "patch_size")
        if self.patch_size > 51:  # two patches of patch_size ** 2 values in every observation
            raise InputError(f"patch_size: must be <= 51, got {self.patch_size!r}")
        if self.patch_size % 2 == 0:
            raise InputError(f"patch_size: must be odd, got {self.patch_size!r}")
        positive_fields(self, "patch_height_scale", "follow_range")
        if self.patch_spacing is not None:
            object.__setattr__(
                self, "patch_spacing", check_number(self.patch_spacing, "patch_spacing", positive=True)
            )


LANE_STEP = 0.25  # m between the candidate points along a spawn lane


@dataclass(frozen=True)
class SpawnParams:
    """How the column is laid out at reset, behind the start."""

    follower_spacing: tuple[float, float] = (2.0, 5.0)  # m, range of each follower's random spacing
    group_gap: float = 10.0  # m, between one group's last follower and the next group's leader
    lane_spacing: float = 2.0  # m, between the lanes of the serpentine the column is laid on
    lane_width: float = 60.0  # m, the width of each lane, across the march direction (<= 250 km)

    def __post_init__(self) -> None:
        object.__setattr__(self, "follower_spacing", check_range(self.follower_spacing, "follower_spacing"))
        positive_fields(self, "group_gap", "lane_spacing", "lane_width")
        check_budget(
            self.lane_width / LANE_STEP,
            MAX_POINTS,
            f"lane_width: {self.lane_width} m at a point every {LANE_STEP} m",
            "candidate points per lane",
        )


@dataclass(frozen=True)
class RewardWeights(RewardTerms):
    """Weight of each reward term; the reward is the sum of the weighted terms."""

    progress: float = 0.01  # per m of straight-line distance to the goal gained
    climb: float = -0.01  # per m climbed (the energy of going up)
    threat_damage: float = -10.0  # per unit of health lost to sniper fire
    casualty: float = -10.0  # once, when health reaches 0
    arrival: float = 10.0  # once, on reaching the goal region
    time: float = -0.01  # per step
    spacing: float = -0.01  # per m of |gap to the agent ahead - own spacing| (<= follow_range), followers


REWARD_TERMS = RewardWeights.terms()

_PARAM_SETS = {
    "dynamics": MarchParams,
    "threat": ThreatParams,
    "sensors": SensorParams,
    "spawn": SpawnParams,
    "rewards": RewardWeights,
}

VIEWS = ("topdown", "perspective")  # the render views


@dataclass(frozen=True)
class MarchConfig(EnvConfig):
    """All arguments of the mountain march env, with their defaults."""

    env_name = "mountain_march_v0"
    param_sets = _PARAM_SETS
    min_render_size = 32

    terrain: str | Path | dict | Terrain | Any = (
        "paper"  # "paper", "generated:SEED[:SIZE[:CELL]]", a file, a spec
    )
    start: tuple[float, float] | None = None  # world (x, y) in m; None takes the terrain spec's
    goal: tuple[float, float] | None = None  # world (x, y) in m; None takes the terrain spec's
    snipers: Any = None  # None keeps the spec's threats; else a list of dicts or Threats ([] for none)
    n_groups: int = 1  # groups of one leader and its followers
    n_followers: int = 9  # followers per group
    continuous_actions: bool = True  # Box(-1, 1, (2,)); False gives Discrete(9)
    max_cycles: int = 3000  # steps before every agent left is truncated
    render_mode: str | None = None  # None, "human" or "rgb_array"
    render_view: str = "topdown"  # "topdown" or "perspective"
    render_size: int = 600  # px, the longer side of a frame
    infos: str = "lean"  # infos[agent]: "lean", the outcome flags; "full", every info key
    dynamics: MarchParams = field(default_factory=MarchParams)
    threat: ThreatParams = field(default_factory=ThreatParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    spawn: SpawnParams = field(default_factory=SpawnParams)
    rewards: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        self.check_common()
        if self.render_view not in VIEWS:
            raise InputError(f"render_view: expected one of {VIEWS}, got {self.render_view!r}")
        self.check_spawn_spacing(self.dynamics.min_separation, "dynamics.min_separation")


# Separation passes (Gauss-Seidel) at most; a marching column needs one, a crush a few more.
SEPARATION_PASSES = 50


class KernelParams(NamedTuple):
    """The scalars the kernels read, by name (``p.dt``); built by :func:`kernel_params`."""

    dt: float  # s of march time per step
    peak_kmh: float  # km/h, Tobler's top speed
    decay: float  # Tobler's exponent per unit of |slope + 0.05|
    min_sep: float  # m, least distance between two agents' centres
    sep_iters: int  # separation passes at most
    goal_x: float  # m
    goal_y: float  # m
    goal_radius: float  # m, an agent this close to the goal has arrived
    diag: float  # m, the map's diagonal (the goal distance is observed as a share of it)
    follow_range: float  # m, the offset to the agent ahead saturates beyond this
    patch_scale: float  # m, patch heights are (h - own h) / this


def kernel_params(config: MarchConfig, goal: Any, diagonal: float) -> KernelParams:
    """The kernels' parameters from ``config``, the ``goal`` (x, y) in m and the map's ``diagonal`` (m)."""
    dyn, sen = config.dynamics, config.sensors
    return KernelParams(
        dt=float(dyn.dt),
        peak_kmh=float(dyn.tobler_peak_kmh),
        decay=float(dyn.tobler_decay),
        min_sep=float(dyn.min_separation),
        sep_iters=SEPARATION_PASSES,
        goal_x=float(goal[0]),
        goal_y=float(goal[1]),
        goal_radius=float(dyn.goal_radius),
        diag=float(diagonal),
        follow_range=float(sen.follow_range),
        patch_scale=float(sen.patch_height_scale),
    )
