"""Layout of a crowd's flat state arrays, shared by the engine's and the envs' kernels.

- ``status`` (N,) int64: ACTIVE, EVACUATED, DEAD or WAITING.
- ``fs`` (N, NF) float64: the F_* columns.

The kernels' parameters are an env's ``KernelParams`` (the evacuation's, say) and the
world's arrays a :class:`~antmarch.envs.crowd.world.KernelWorld`, both read by name.
"""

import numpy as np

ACTIVE = 0  # antmarch.envs.common.base_env.WALKING: the base env resets every status to it
EVACUATED = 1
DEAD = 2
WAITING = 3  # not yet let in by an inflow source: it does not move, and no one feels it

# Whether each status code ends its agent's episode (evacuated or dead), indexed by the code:
# ENDS[status] in numpy is one call where comparing with the codes that do not end it takes three.
ENDS = np.isin(np.arange(max(ACTIVE, EVACUATED, DEAD, WAITING) + 1), [EVACUATED, DEAD])
ENDS.setflags(write=False)

F_HEALTH = 0  # 1 at reset, 0 is death
F_PATH = 1  # m walked
F_EXPOSURE = 2  # s spent in or near fire
F_SPACING = 3  # m, the follower's spacing drawn at reset (0 for a leader)
F_TIME = 4  # s, current time, or the time the agent left
F_DIST = 5  # m, geodesic distance to the nearest safe exit at the last observation
NF = 6
