"""Laying the column out at reset: a serpentine of lanes behind the start, across the march.

The column is one line of agents, group after group, each leader first. Consecutive agents
stand their drawn spacing apart along a serpentine path: lane 0 runs from the start to one
side, across the direction of the goal; each next lane lies ``lane_spacing`` further back and
runs the other way. Points off the map, on a cliff cell or in the goal region are left out, so
the column bends around them. When the ground behind the start runs out (a start on the map's
edge, facing in), the lanes are laid ahead of the start instead, the leader in the front lane.
"""

from __future__ import annotations

import numpy as np

from antmarch.envs.common.naming import GroupLayout
from antmarch.envs.mountain_march.params import LANE_STEP, SpawnParams
from antmarch.envs.mountain_march.world import MarchWorld
from antmarch.planners.errors import InputError

__all__ = ["column_offsets", "lay_column"]

_STEP = LANE_STEP  # m between candidate points along a lane
_MAX_EMPTY = 25  # lanes in a row with no free point before a direction is given up
_MAX_LANES = 20000


def column_offsets(layout: GroupLayout, spacing: np.ndarray, group_gap: float) -> np.ndarray:
    """Arc length (m) of each agent along the column from the first leader."""
    gaps = np.where(layout.rank == 0, group_gap, spacing)
    gaps[0] = 0.0
    return np.cumsum(gaps)


def _free(world: MarchWorld, pts: np.ndarray, goal_radius: float) -> np.ndarray:
    t = world.terrain
    xmin, ymin, xmax, ymax = t.extent
    m = 0.5  # m kept from the map's border
    ok = (pts[:, 0] >= xmin + m) & (pts[:, 0] <= xmax - m) & (pts[:, 1] >= ymin + m) & (pts[:, 1] <= ymax - m)
    rows, cols = t.nearest_node(np.clip(pts[:, 0], xmin, xmax), np.clip(pts[:, 1], ymin, ymax))
    ok &= ~world.cliff[rows, cols]
    ok &= np.hypot(pts[:, 0] - world.goal[0], pts[:, 1] - world.goal[1]) > goal_radius
    return ok


def _lanes(world: MarchWorld, params: SpawnParams, sign: float, need: float, goal_radius: float):
    """Free points of lanes k = 0, 1, ... at ``sign * k * lane_spacing`` along the march direction.

    Returns the list of per-lane (m, 2) arrays up to the first lane at which the free arc length
    reaches ``need``, or None if the ground runs out first.
    """
    d = world.goal - world.start
    u = d / np.hypot(*d)
    v = np.array([-u[1], u[0]])
    half = 0.5 * params.lane_width
    s_full = np.arange(-half, half + 1e-9, _STEP)
    lanes, total, empty = [], 0.0, 0
    for k in range(_MAX_LANES):
        s = s_full[s_full >= 0] if k == 0 else s_full
        pts = world.start + sign * k * params.lane_spacing * u + s[:, None] * v
        pts = pts[_free(world, pts, goal_radius)]
        lanes.append(pts)
        if len(pts):
            empty = 0
            total += len(pts) * _STEP
            if total >= need + 2 * params.lane_width:
                return lanes
        else:
            empty += 1
            if empty > _MAX_EMPTY:
                return None
    return None


def lay_column(
    world: MarchWorld, layout: GroupLayout, spacing: np.ndarray, params: SpawnParams, goal_radius: float
) -> np.ndarray:
    """(N, 2) start positions of the column; raises ValueError when the free ground is too small."""
    offsets = column_offsets(layout, spacing, params.group_gap)
    need = float(offsets[-1])
    lanes = _lanes(world, params, -1.0, need, goal_radius)
    if lanes is None:
        lanes = _lanes(world, params, 1.0, need, goal_radius)
        if lanes is None:
            raise InputError(
                f"spawn: the free ground around start {world.start.tolist()} cannot hold a column of "
                f"{need:.0f} m ({layout.n_agents} agents)"
            )
        lanes = lanes[::-1]  # the leader takes the front lane, the tail ends at the start
        lanes = [lane[::-1] if k % 2 else lane for k, lane in enumerate(lanes)]
    else:
        lanes = [lane[::-1] if k % 2 else lane for k, lane in enumerate(lanes)]
    path = np.concatenate([lane for lane in lanes if len(lane)])
    seg = np.hypot(*np.diff(path, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    idx = np.searchsorted(arc, offsets - 1e-9)
    if idx[-1] >= len(path):
        raise InputError(f"spawn: the free ground around start {world.start.tolist()} is too small")
    return path[idx].copy()
