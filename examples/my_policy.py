"""A policy written outside the package, evaluated on the benchmark as a user would.

    antmarch benchmark run --tasks station-static-v0 --teams examples/my_policy.py:TowardsExit --out results
    antmarch benchmark report results

``TowardsExit`` walks every agent it drives straight at the nearest open exit, reading the env's
view, as the built-in heuristics do. ``Stumbles`` does the same but raises on its fifth step:
the benchmark marks its cells failed with the error and goes on (the tests use it).
"""

from __future__ import annotations

import numpy as np

from antmarch.agents.policies import Policy
from antmarch.agents.policies.base import to_actions


class TowardsExit(Policy):
    """Every agent walks straight at its nearest open exit (or the march's goal)."""

    name = "towards_exit"
    reads_observations = False

    def act_batch(self, agents, observations):
        rows = np.array([self.world.index[a] for a in agents])
        pos = self.world.positions[rows]
        heading = self.task.greedy_targets(pos) - pos
        norm = np.linalg.norm(heading, axis=1, keepdims=True)
        return to_actions(heading / np.maximum(norm, 1e-9), self.env.action_space(agents[0]))


class Stumbles(TowardsExit):
    """As TowardsExit, but raises on the fifth step of every episode."""

    name = "stumbles"

    def reset(self, env, seed=None):
        super().reset(env, seed)
        self.steps = 0

    def act_batch(self, agents, observations):
        self.steps += 1
        if self.steps == 5:
            raise RuntimeError("Stumbles: tripped on step 5")
        return super().act_batch(agents, observations)
