"""Reward terms of the evacuation env (numba), each already multiplied by its weight.

| term          | per step                                                        |
|---------------|-----------------------------------------------------------------|
| `progress`    | geodesic distance to the nearest safe exit before - after (m)   |
| `evacuation`  | 1 on the step the agent reaches an exit                         |
| `collision`   | contacts with other bodies (overlap before separation) and walls|
| `fire_damage` | health lost to fire                                             |
| `death`       | 1 on the step health reaches 0                                  |
| `time`        | 1                                                               |
| `spacing`     | followers: abs(distance to the agent ahead - own spacing) (m)   |

The reward is the sum of the weighted terms, added in this order.
"""

from __future__ import annotations

import math

import numpy as np

from antmarch.envs.crowd.state import DEAD, EVACUATED, F_DIST, F_HEALTH, F_SPACING
from antmarch.envs.evacuation.params import REWARD_TERMS
from antmarch.planners.jit import njit

__all__ = ["REWARD_TERMS", "reward_terms"]

T_PROGRESS = REWARD_TERMS.index("progress")
T_EVACUATION = REWARD_TERMS.index("evacuation")
T_COLLISION = REWARD_TERMS.index("collision")
T_FIRE = REWARD_TERMS.index("fire_damage")
T_DEATH = REWARD_TERMS.index("death")
T_TIME = REWARD_TERMS.index("time")
T_SPACING = REWARD_TERMS.index("spacing")
N_TERMS = len(REWARD_TERMS)


@njit(cache=True, error_model="numpy")
def reward_terms(pos, fs, status, ahead, idx, weights, dist_before, health_before, contacts, terms):
    """Fill ``terms`` (n, N_TERMS) with the weighted terms of agents ``idx``; return their sums.

    ``fs[:, F_DIST]`` already holds the distance after the move (0 for an evacuated agent).
    """
    n = idx.shape[0]
    rewards = np.empty(n)
    for k in range(n):
        i = idx[k]
        st = status[i]
        after = fs[i, F_DIST]
        progress = 0.0
        if np.isfinite(after) and np.isfinite(dist_before[k]):
            progress = dist_before[k] - after
        terms[k, T_PROGRESS] = weights[T_PROGRESS] * progress
        terms[k, T_EVACUATION] = weights[T_EVACUATION] if st == EVACUATED else 0.0
        terms[k, T_COLLISION] = weights[T_COLLISION] * contacts[k]
        terms[k, T_FIRE] = weights[T_FIRE] * (health_before[k] - fs[i, F_HEALTH])
        terms[k, T_DEATH] = weights[T_DEATH] if st == DEAD else 0.0
        terms[k, T_TIME] = weights[T_TIME]
        gap_term = 0.0
        a = ahead[i]
        if a >= 0:
            gx = pos[i, 0] - pos[a, 0]
            gy = pos[i, 1] - pos[a, 1]
            gap = math.sqrt(gx * gx + gy * gy)
            gap_term = weights[T_SPACING] * abs(gap - fs[i, F_SPACING])
        terms[k, T_SPACING] = gap_term
        total = 0.0
        for t in range(N_TERMS):
            total += terms[k, t]
        rewards[k] = total
    return rewards
