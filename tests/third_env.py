"""plane_v0: groups walk across an open plane to a goal disc. An env in one file, for the registry.

Everything the tools need is here: the env on the project's base class (:class:`WalkingEnv`),
its view, its task (what the greedy baseline and the metrics ask of an env), and its registry
entry, registered on import, and a benchmark task (suite "plane"). Nothing else in the project
names it:
``antmarch rollout --env third_env:plane`` (with this folder on ``PYTHONPATH``) runs it.

| | |
|---|---|
| Agents | ``leader_<g>``, ``follower_<g>_<i>``: ``n_groups`` x (1 + ``n_followers``) |
| Actions | ``Box(-1, 1, (2,))``, a velocity as a fraction of ``max_speed`` (or ``Discrete(9)``) |
| Observations | own position (m) and the offset to the goal (m): ``Box(4,)`` |
| Reward | ``progress``: per m of distance to the goal gained |
| Outcomes | ``reached`` (inside the goal disc); ``lost`` (health 0: never on the plane) |

Version History: v0, the first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from antmarch.envs.common.base_env import WALKING, WalkingEnv, entry_points
from antmarch.envs.common.config import EnvConfig, RewardTerms, check_range, positive_fields
from antmarch.envs.common.view import AgentsView, agents_fields
from antmarch.envs.common.viewer import LegendItem, PygameViewer
from antmarch.envs.registry import BenchDefaults, EnvSpec, register

REACHED, LOST = 1, 2
BOUNDS = (0.0, 0.0, 100.0, 100.0)  # m, the plane (xmin, ymin, xmax, ymax)


@dataclass(frozen=True)
class PlaneDynamics:
    dt: float = 0.5  # s per step
    max_speed: float = 1.5  # m/s

    def __post_init__(self) -> None:
        positive_fields(self, "dt", "max_speed")


@dataclass(frozen=True)
class PlaneSpawn:
    follower_spacing: tuple[float, float] = (1.0, 2.0)  # m

    def __post_init__(self) -> None:
        object.__setattr__(self, "follower_spacing", check_range(self.follower_spacing, "follower_spacing"))


@dataclass(frozen=True)
class PlaneRewards(RewardTerms):
    progress: float = 0.1  # per m of distance to the goal gained


@dataclass(frozen=True)
class PlaneConfig(EnvConfig):
    env_name = "plane_v0"
    param_sets = {"dynamics": PlaneDynamics, "spawn": PlaneSpawn, "rewards": PlaneRewards}

    goal: tuple[float, float] = (80.0, 70.0)  # m
    goal_radius: float = 6.0  # m
    n_groups: int = 1
    n_followers: int = 3
    continuous_actions: bool = True
    max_cycles: int = 400
    render_mode: str | None = None
    render_size: int = 300
    infos: str = "lean"  # infos[agent]: "lean", the outcome flags; "full", every info key
    dynamics: PlaneDynamics = field(default_factory=PlaneDynamics)
    spawn: PlaneSpawn = field(default_factory=PlaneSpawn)
    rewards: PlaneRewards = field(default_factory=PlaneRewards)

    def __post_init__(self) -> None:
        self.check_common()
        positive_fields(self, "goal_radius")


@dataclass(frozen=True, eq=False)
class PlaneView(AgentsView):
    goal: np.ndarray  # (2,) m
    goal_radius: float  # m


class PlaneEnv(WalkingEnv):
    metadata = {**WalkingEnv.metadata, "name": "plane_v0"}
    reward_terms = PlaneRewards.terms()
    outcomes = (("reached", REACHED), ("lost", LOST))
    # what the metrics read: seconds exposed (none here), time walked (s), path walked (m)
    info_metrics = (("exposure_s", 0), ("time", 1), ("path_length", 2))

    def __init__(self, **kwargs: Any) -> None:
        config = PlaneConfig.from_kwargs(kwargs)
        self._init_agents(config, 1.0)
        self.bounds = BOUNDS
        self.goal = np.asarray(config.goal, dtype=np.float64)
        n = self.layout.n_agents
        self._health = np.ones(n)
        self._spacing = np.zeros(n)
        self._metrics = np.zeros((n, 3))

    @property
    def goal_radius(self) -> float:
        """m, the goal disc's radius."""
        return float(self.config.goal_radius)

    def _observation_layout(self):
        return [("position", 2, 0.0, 100.0), ("to_goal", 2, -100.0, 100.0)]

    def _prepare_reset(self, rng: np.random.Generator, spacing: np.ndarray, options) -> dict:
        spacing = super()._prepare_reset(rng, spacing, options)  # no reset options
        layout = self.layout
        ahead = np.zeros(len(spacing))
        for i in range(len(spacing)):  # distance behind the group's leader, along the column
            j = layout.column_ahead[i]
            ahead[i] = 0.0 if j < 0 else ahead[j] + spacing[i]
        pos = np.empty((len(spacing), 2))
        pos[:, 0] = 5.0 + ahead.max() - ahead
        pos[:, 1] = 10.0 + 4.0 * layout.group + rng.uniform(-0.5, 0.5, len(spacing))
        return {"spacing": spacing, "positions": pos}

    def _reset_world(self, start: dict) -> None:
        self._spacing = start["spacing"]
        self._pos[:] = start["positions"]
        self._health[:] = 1.0
        self._metrics[:] = 0.0

    def _observe(self) -> np.ndarray:
        p = self._pos[self._idx]
        return np.hstack([p, self.goal - p]).astype(np.float32)

    def _observe_reset(self) -> np.ndarray:
        return self._observe()

    def _advance(self, act: np.ndarray, t: float):
        idx = self._idx
        start = self._pos[idx]
        before = np.hypot(*(self.goal - start).T)
        moved = start + act * self.config.dynamics.max_speed * self.config.dynamics.dt
        x0, y0, x1, y1 = self.bounds  # the plane's edge stops a walker
        self._pos[idx] = np.column_stack([np.clip(moved[:, 0], x0, x1), np.clip(moved[:, 1], y0, y1)])
        after = np.hypot(*(self.goal - self._pos[idx]).T)
        self._metrics[idx, 1] = t + self.config.dynamics.dt
        self._metrics[idx, 2] += np.hypot(*(self._pos[idx] - start).T)
        done = after <= self.config.goal_radius
        self._status[idx[done]] = REACHED
        terms = (self._weights[0] * (before - after))[:, None]
        return self._observe(), terms.sum(axis=1), terms, done

    def _info_metric_source(self) -> np.ndarray:
        return self._metrics

    def _agent_state(self) -> np.ndarray:
        return np.column_stack([self._pos, self._status == WALKING])

    def _state_tail(self) -> list[float]:
        return [float(self.goal[0]), float(self.goal[1])]

    def _make_viewer(self, view: str, mode: str) -> Any:
        return PlaneViewer(self, mode)

    def _build_view(self) -> PlaneView:
        fields = agents_fields(self, "exposure_s", None)
        return PlaneView(**fields, goal=self.goal, goal_radius=float(self.config.goal_radius))


class PlaneViewer(PygameViewer):
    def __init__(self, env: PlaneEnv, mode: str) -> None:
        self.env = env
        super().__init__(env.bounds, env.config.render_size, mode, env.metadata["render_fps"], "plane_v0")

    def legend_items(self) -> list[LegendItem]:
        return [LegendItem("leader", "leader", (31, 119, 180)), LegendItem("goal", "circle", (40, 160, 40))]

    def header_text(self) -> str:
        return f"t = {self.env.time:.1f} s   reached {self.env.counts()[0]}"

    def draw_background(self, surface: Any, pygame: Any) -> None:
        surface.fill((236, 236, 226))
        centre = tuple(self.to_px(self.env.goal[None])[0])
        pygame.draw.circle(surface, (40, 160, 40), centre, self.env.config.goal_radius * self.scale, width=2)

    def draw_frame(self, frame: np.ndarray, surface: Any, pygame: Any) -> None:
        env = self.env
        self.draw_paths(surface, pygame, env.planned_paths.values(), (30, 30, 30))
        for i in env.live_indices:
            colour = (220, 20, 20) if env.layout.rank[i] == 0 else (31, 119, 180)
            pygame.draw.circle(surface, colour, tuple(self.to_px(env.positions[i][None])[0]), 3)


class PlaneTask:
    """What the greedy baseline and the metrics ask of the plane: straight at the goal."""

    counters: tuple[str, ...] = ()
    distance_field = None

    def __init__(self, view: PlaneView) -> None:
        self.view = view
        self.desired_speed = view.max_speed
        self.pace = 1.0

    def greedy_targets(self, pos: np.ndarray) -> np.ndarray:
        return np.broadcast_to(self.view.goal, pos.shape)

    def count(self, positions: np.ndarray) -> tuple[int, ...]:
        return ()

    def optimal_length(self, position: np.ndarray, margin: float) -> float:
        """m from ``position`` to the edge of the goal disc, in a straight line."""
        return max(0.0, float(np.hypot(*(self.view.goal - position))) - self.view.goal_radius)

    def warm_up(self) -> None:
        """Nothing to compile."""


raw_env = PlaneEnv
env, parallel_env = entry_points(raw_env, __name__)

SPEC = register(
    EnvSpec(
        name="plane",
        module=__name__,
        view=f"{__name__}:PlaneView",
        outcome="reached",
        task=f"{__name__}:PlaneTask",
        web3d_scene="plane",
        bench=BenchDefaults(
            layout=lambda n: {"n_groups": max(1, n // 10), "n_followers": min(9, n - 1)}, render_size=200
        ),
        presets={"default": {}},
    )
)

# Its task in a benchmark suite of its own: the env's starts are its own seeded draw, greedy is
# the reference (there is no planner to take the exact shortest route).
from antmarch.agents.benchmark.suite import BenchTask, register_task  # noqa: E402

TASK = register_task(
    BenchTask(
        "plane-reach",
        0,
        "plane",
        "two groups walk across an open plane to the goal disc",
        env_kwargs={"n_groups": 2, "n_followers": 2},
        exposed="*",
        eval_seeds=tuple(range(500, 504)),
        max_cycles=200,
        reference="greedy",
    ),
    suite="plane",
)
