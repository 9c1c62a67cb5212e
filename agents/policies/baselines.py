"""Baselines the leader idea is measured against.

- :class:`RandomPolicy`: uniform random actions from the policy's own seeded generator.
- :class:`GreedyPolicy`: straight at the nearest open exit (evacuation) or the goal (march),
  at the desired speed; walls and cliffs stop it where they stop it.
- :class:`DistanceFieldPolicy`: down the env's geodesic distance field to the nearest safe exit
  (a strong heuristic: the field knows the walls and the fire as it is now, not as it spreads).
- :class:`IndependentPlanners`: every agent plans its own ant-colony route and steers along it,
  with no leader; the paper's contrast, which pays the planning once per agent.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from antmarch.agents.policies.base import Policy, to_actions
from antmarch.agents.policies.leaders import RoutePlanner
from antmarch.planners.errors import InputError

__all__ = ["DistanceFieldPolicy", "GreedyPolicy", "IndependentPlanners", "RandomPolicy"]


class RandomPolicy(Policy):
    """Uniform random actions, drawn from a generator seeded by ``reset(seed=...)``."""

    name = "random"
    reads_observations = False

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> list:
        if not agents:
            return []
        space = self.world.action_space(agents[0])
        n = len(agents)
        if isinstance(space, spaces.Discrete):
            return self.rng.integers(space.start, space.start + space.n, size=n).tolist()
        low, high = (
            np.broadcast_to(space.low, (n, *space.shape)),
            np.broadcast_to(space.high, (n, *space.shape)),
        )
        return list(self.rng.uniform(low, high).astype(space.dtype))


class GreedyPolicy(Policy):
    """Straight at the nearest open exit's centroid (evacuation) or at the goal (march)."""

    name = "greedy"
    reads_observations = False

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray | list:
        w = self.world
        if not agents:
            return []
        rows = np.fromiter((w.index[a] for a in agents), dtype=np.int64, count=len(agents))
        pos = w.positions[rows]
        d = self.task.greedy_targets(pos) - pos
        n = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
        return to_actions(d / n[:, None] * self.task.pace, w.action_space(agents[0]))


class DistanceFieldPolicy(Policy):
    """Steepest descent of the env's geodesic distance field, at the desired speed.

    The field is the env's own (the view's ``distance_field_direction``; evacuation only):
    the fast-marching distance to the nearest exit that fire does not block. The env recomputes
    it as a spreading fire grows, so it follows the fire as it is now, but it knows nothing of
    how the fire will spread, and it treats fire cells as ground ``field_cost`` times slower
    to cross, not as walls (the damage near a fire's edge is not in it at all). So when a fire
    closes the way ahead, the field leads the agents on into the narrowing gap, and then
    through the fire once crossing it is shorter than going round: on ``station-spreading``
    this group dies where the leader that replans gets out.
    """

    name = "distance_field"
    reads_observations = False

    def reset(self, env: Any, seed: int | None = None) -> None:
        super().reset(env, seed)
        if self.task.distance_field is None:
            raise InputError(
                f"env: {type(env.unwrapped).__name__} has no distance field "
                "(distance_field_direction(positions)); DistanceFieldPolicy needs one"
            )

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray | list:
        w = self.world
        if not agents:
            return []
        rows = np.fromiter((w.index[a] for a in agents), dtype=np.int64, count=len(agents))
        direction, _ = self.task.distance_field(w.positions[rows])
        direction = np.asarray(direction, dtype=np.float64).reshape(len(rows), 2)
        return to_actions(direction * self.task.pace, w.action_space(agents[0]))


class IndependentPlanners(RoutePlanner):
    """Every driven agent plans its own route (``method``, default the improved ACO); no leader."""

    name = "independent"
    leads_column = False
