"""Checks of march paths and steps: on the ground, off cliffs, inside the visual area."""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.jit import njit
from antmarch.planners.terrain import segment_hits_mask


def assert_march_path_valid(terrain, path, model) -> None:
    """Heights on the ground, no point or step on a cliff, each step one plane on and inside the visual area."""
    xy = path[:, :2]
    np.testing.assert_allclose(path[:, 2], terrain.height_at(xy[:, 0], xy[:, 1]))
    assert not terrain.cliff_at(xy[:, 0], xy[:, 1], model.cliff_slope_deg).any()
    steps = np.diff(path, axis=0)
    horiz = np.hypot(steps[:, 0], steps[:, 1])
    assert np.all(np.abs(steps[:, 2]) <= math.tan(math.radians(model.max_grade_deg)) * horiz + 1e-9)
    # Forward one plane per step, sideways at most max_lateral positions: the visual area.
    axis = (xy[-1] - xy[0]) / np.linalg.norm(xy[-1] - xy[0])
    along = (xy - xy[0]) @ axis
    lateral = (xy - xy[0]) @ np.array([-axis[1], axis[0]])
    forward = np.diff(along)
    assert np.all(forward > 0) and np.allclose(forward, forward[0])
    assert forward[0] <= (model.plane_spacing or terrain.cell_size) + 1e-9
    spacing = model.lateral_spacing or terrain.cell_size
    assert np.abs(np.diff(lateral)).max() <= model.max_lateral * spacing + 1e-6
    # No step enters a cliff cell: sample each step densely.
    ts = np.linspace(0.0, 1.0, 64)
    for a, b in zip(xy[:-1], xy[1:]):
        seg = a + ts[:, None] * (b - a)
        assert not terrain.cliff_at(seg[:, 0], seg[:, 1], model.cliff_slope_deg).any()


@njit(cache=True)
def steps_touching(mask, cell, x0, y0, old, new):
    """How many of the steps old[k] -> new[k] touch a True cell of ``mask``."""
    hits = 0
    for k in range(old.shape[0]):
        if segment_hits_mask(mask, cell, x0, y0, old[k, 0], old[k, 1], new[k, 0], new[k, 1]):
            hits += 1
    return hits
