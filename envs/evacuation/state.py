"""Layout of the evacuation world's flat state arrays and parameter vector, shared by the kernels.

- ``status`` (N,) int64: ACTIVE, EVACUATED or DEAD.
- ``fs`` (N, NF) float64: the F_* columns.
- ``prm`` (NP,) float64: the P_* entries, packed from the parameter dataclasses by
  :func:`antmarch.envs.evacuation.evacuation.pack_params`.
"""

ACTIVE = 0  # antmarch.envs.common.base_env.WALKING: the base env resets every status to it
EVACUATED = 1
DEAD = 2

F_HEALTH = 0  # 1 at reset, 0 is death
F_PATH = 1  # m walked
F_EXPOSURE = 2  # s spent in or near fire
F_SPACING = 3  # m, the follower's spacing drawn at reset (0 for a leader)
F_TIME = 4  # s, current time, or the time the agent left
F_DIST = 5  # m, geodesic distance to the nearest safe exit at the last observation
NF = 6

P_DT = 0  # s, one substep
P_SUBSTEPS = 1
P_RADIUS = 2  # m
P_MAX_SPEED = 3  # m/s
P_RELAX = 4  # s
P_REP_A = 5  # m/s²
P_REP_B = 6  # m
P_RANGE = 7  # m, interaction and neighbour range
P_ANISO = 8
P_FIRE_RATE = 9  # health/s
P_NEAR_RANGE = 10  # m
P_NEAR_RATE = 11  # health/s
P_K = 12  # neighbours observed
P_RAYS = 13
P_RAY_RANGE = 14  # m
P_FOLLOW = 15  # m
P_DIST_SCALE = 16  # m, geodesic distance d is observed as d / (d + scale)
P_MAX_CELLS = 17  # neighbour grid cells per agent at most
P_CONTACT = 18  # 1/s², push per m of overlap
P_CUTOFF = 19  # m, repulsion cut-off
NP = 20
