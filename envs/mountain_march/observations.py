"""Observations of the march: the field layout, its bounds, and the numba kernel that fills them.

See the observation table in the env's docstring; :func:`observation_layout` is its source.
:func:`step_and_observe` is the env's one kernel call per step: the march step, then these
observations (a call of a kernel costs microseconds of dispatch, which at 10 agents is much
of a step).
"""

from __future__ import annotations

import math

import numpy as np
from numba.typed import List

from antmarch.envs.mountain_march.dynamics import bilinear_at, clamp, march_step, node_weights
from antmarch.planners.jit import njit

__all__ = [
    "observation_layout",
    "pack_args",
    "observe",
    "patch_offsets",
    "score_step",
    "step_and_observe",
    "step_and_observe_kept",
]


def observation_layout(patch_size: int) -> list[tuple[str, int, float, float]]:
    """(name, size, low, high) of each observation field, in order."""
    m = patch_size * patch_size
    return [
        ("goal_direction", 2, -1.0, 1.0),
        ("goal_distance", 1, 0.0, 1.0),
        ("slope", 1, 0.0, 1.0),
        ("gradient", 2, -2.0, 2.0),
        ("ahead_offset", 2, -1.0, 1.0),
        ("ahead_gap_error", 1, -1.0, 1.0),
        ("has_ahead", 1, 0.0, 1.0),
        ("exposure", 1, 0.0, 1.0),
        ("sniper_direction", 2, -1.0, 1.0),
        ("sniper_distance", 1, 0.0, 2.0),
        ("health", 1, 0.0, 1.0),
        ("time", 1, 0.0, 1.0),
        ("elevation_patch", m, -5.0, 5.0),
        ("cliff_patch", m, 0.0, 1.0),
    ]


def patch_offsets(patch_size: int, spacing: float) -> np.ndarray:
    """(m, 2) world offsets (m) of the patch samples, row by row from south-west to north-east:
    sample ``row * patch_size + column``, so the samples of a column share their x offset and
    those of a row their y offset (:func:`observe` works each column's and row's part out once)."""
    r = patch_size // 2
    ij = np.arange(-r, r + 1, dtype=np.float64) * spacing
    gy, gx = np.meshgrid(ij, ij, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


@njit(cache=True)
def observe(out, out_spacing, live, active, ahead_of, pos, z, health, spacing, p, w, time_frac):
    """Observation rows ``out[k]`` of agents ``live[k]`` (see the env's observation table).

    ``p`` is the :class:`~antmarch.envs.mountain_march.params.KernelParams` and ``w`` the
    :class:`~antmarch.envs.mountain_march.world.KernelWorld` (the convention is set out in
    :mod:`antmarch.envs.mountain_march.dynamics`); ``time_frac`` is steps / max_cycles.

    ``ahead_of[i]`` is the agent ahead of i in its column (-1 for a leader); agents no longer
    ``active`` are skipped, so a follower whose predecessor is gone follows the next one up.
    ``out_spacing[k]`` gets min(|gap to the agent ahead - own spacing|, p.follow_range) in m, and
    0 for an agent with nobody ahead.
    """
    n = live.shape[0]
    patch = w.patch
    snipers = w.snipers
    cliff, cell, x0, y0, xmax, ymax = w.cliff, w.cell, w.x0, w.y0, w.xmax, w.ymax
    follow_range = p.follow_range
    m = patch.shape[0]
    side = int(math.sqrt(m) + 0.5)  # the patch is side x side samples
    heights = w.heights
    nr, nc = heights.shape
    cliff_rows, cliff_cols = cliff.shape
    # per patch column: bilinear_height's cell column and fraction, and the column of the cliff
    # cell (the nearest node; off the map counts as cliff); the same per patch row
    h_col = np.empty(side, dtype=np.int64)
    h_tx = np.empty(side)
    c_col = np.empty(side, dtype=np.int64)
    h_row = np.empty(side, dtype=np.int64)
    h_ty = np.empty(side)
    c_row = np.empty(side, dtype=np.int64)
    for k in range(n):
        i = live[k]
        px = pos[i, 0]
        py = pos[i, 1]
        o = out[k]
        gx = p.goal_x - px
        gy = p.goal_y - py
        gd = math.sqrt(gx * gx + gy * gy)
        if gd > 0.0:
            o[0] = gx / gd
            o[1] = gy / gd
        else:
            o[0] = 0.0
            o[1] = 0.0
        o[2] = min(gd / p.diag, 1.0)
        r, c, tx, ty = node_weights(nr, nc, cell, x0, y0, px, py)  # one cell for every raster here
        o[3] = min(max(bilinear_at(w.slope, r, c, tx, ty) / 90.0, 0.0), 1.0)
        o[4] = clamp(bilinear_at(w.grad_x, r, c, tx, ty), -2.0, 2.0)
        o[5] = clamp(bilinear_at(w.grad_y, r, c, tx, ty), -2.0, 2.0)
        j = ahead_of[i]
        while j >= 0 and not active[j]:
            j = ahead_of[j]
        if j >= 0:
            dx = pos[j, 0] - px
            dy = pos[j, 1] - py
            gap = math.sqrt(dx * dx + dy * dy)
            o[6] = clamp(dx / follow_range, -1.0, 1.0)
            o[7] = clamp(dy / follow_range, -1.0, 1.0)
            o[8] = clamp((gap - spacing[i]) / follow_range, -1.0, 1.0)
            o[9] = 1.0
            out_spacing[k] = min(abs(gap - spacing[i]), follow_range)
        else:
            o[6] = 0.0
            o[7] = 0.0
            o[8] = 0.0
            o[9] = 0.0
            out_spacing[k] = 0.0
        rate = max(bilinear_at(w.damage_rate, r, c, tx, ty), 0.0)
        o[10] = min(rate * 60.0, 1.0)
        best = -1
        best_d = 0.0
        for s in range(snipers.shape[0]):
            d = math.sqrt((snipers[s, 0] - px) ** 2 + (snipers[s, 1] - py) ** 2)
            if best < 0 or d < best_d:
                best = s
                best_d = d
        if best >= 0:
            if best_d > 0.0:
                o[11] = (snipers[best, 0] - px) / best_d
                o[12] = (snipers[best, 1] - py) / best_d
            else:
                o[11] = 0.0
                o[12] = 0.0
            o[13] = min(best_d / snipers[best, 2], 2.0)
        else:
            o[11] = 0.0
            o[12] = 0.0
            o[13] = 2.0
        o[14] = health[i]
        o[15] = time_frac
        # The patch is a grid (patch_offsets): its samples in one column share their x, those in
        # one row their y, so each column's and row's part of the look-ups (bilinear_height's
        # and the cliff cell's, the same operations on the same numbers) is worked out once.
        for a in range(side):
            qx = clamp(px + patch[a, 0], x0, xmax)
            fx = min(max((qx - x0) / cell, 0.0), nc - 1.0)
            h_col[a] = min(int(fx), nc - 2)
            h_tx[a] = fx - h_col[a]
            c_col[a] = int(math.floor((px + patch[a, 0] - x0) / cell + 0.5))
            qy = clamp(py + patch[a * side, 1], y0, ymax)
            fy = min(max((qy - y0) / cell, 0.0), nr - 1.0)
            h_row[a] = min(int(fy), nr - 2)
            h_ty[a] = fy - h_row[a]
            c_row[a] = int(math.floor((py + patch[a * side, 1] - y0) / cell + 0.5))
        zi = z[i]
        for b in range(side):
            r = h_row[b]
            ty = h_ty[b]
            cr = c_row[b]
            for a in range(side):
                q = b * side + a
                c = h_col[a]
                tx = h_tx[a]
                h00 = heights[r, c]
                h01 = heights[r, c + 1]
                h10 = heights[r + 1, c]
                h11 = heights[r + 1, c + 1]
                h = (h00 * (1.0 - tx) + h01 * tx) * (1.0 - ty) + (h10 * (1.0 - tx) + h11 * tx) * ty
                o[16 + q] = clamp((h - zi) / p.patch_scale, -5.0, 5.0)
                cc = c_col[a]
                off_map = cr < 0 or cc < 0 or cr >= cliff_rows or cc >= cliff_cols
                o[16 + m + q] = 1.0 if off_map or cliff[cr, cc] else 0.0


# nogil: the batched API (antmarch.envs.vector) steps copies on threads side by side.
@njit(cache=True, nogil=True)
def step_and_observe(
    pos, z, health, live, act, fitness, active, ahead_of, spacing, p, w, time_frac,
    out_obs, out_spacing, out_progress, out_climb, out_damage, out_length, out_in_view, out_status,
):  # fmt: skip
    """One env step in one call: :func:`~antmarch.envs.mountain_march.dynamics.march_step` of
    agents ``live``, the agents that finished leave ``active``, then :func:`observe` of them all."""
    march_step(
        pos, z, health, live, act, fitness, p, w,
        out_progress, out_climb, out_damage, out_length, out_in_view, out_status,
    )  # fmt: skip
    for k in range(live.shape[0]):
        if out_status[k] != 0:
            active[live[k]] = False
    observe(out_obs, out_spacing, live, active, ahead_of, pos, z, health, spacing, p, w, time_frac)


# nogil, as step_and_observe: the batched API steps copies on threads side by side.
@njit(cache=True, nogil=True)
def step_and_observe_kept(
    kept, live, act, time_frac, out_obs, out_spacing, out_progress, out_climb, out_damage, out_length,
    out_in_view, out_status,
):  # fmt: skip
    """:func:`step_and_observe` with the env's state arrays, kernel params and kernel world in one
    :class:`~antmarch.planners.jit.KeptBundle` ``kept`` (pos, z, health, fitness, active,
    ahead_of, spacing, p, w): what the env calls each step, at one type look-up for them."""
    pos, z, health, fitness, active, ahead_of, spacing, p, w = kept[0]
    step_and_observe(
        pos, z, health, live, act, fitness, active, ahead_of, spacing, p, w, time_frac,
        out_obs, out_spacing, out_progress, out_climb, out_damage, out_length, out_in_view, out_status,
    )  # fmt: skip


# A kernel apart from step_and_observe: folded into it, its loop made the whole kernel slower.
@njit(cache=True, nogil=True)
def score_step(
    live, metrics, time_now, dt, weights, progress, climb, damage, length, in_view, gap, status,
    out_terms, out_reward, out_done,
):  # fmt: skip
    """The step's scoring from :func:`step_and_observe`'s per-agent outputs (row ``k``: agent ``live[k]``).

    ``out_terms[k]`` (n, 7) gets the reward terms weighted by ``weights`` (progress, climb, threat
    damage, casualty, arrival, time, spacing), ``out_reward[k]`` their sum (added in that order
    from 0.0, as ``out_terms.sum(axis=1)`` adds them) and ``out_done[k]`` whether the agent finished. The
    agent's row of ``metrics`` (N, 5 or more) gets in its first five columns the time ``time_now`` (s) and adds its path length,
    ``dt`` (s) if a sniper saw it, its climb and its damage. Returns how many finished.
    """
    finished = 0
    for k in range(live.shape[0]):
        i = live[k]
        metrics[i, 0] = time_now
        metrics[i, 1] += length[k]
        metrics[i, 2] += dt * (1.0 if in_view[k] else 0.0)
        metrics[i, 3] += climb[k]
        metrics[i, 4] += damage[k]
        st = status[k]
        t0 = progress[k] * weights[0]
        t1 = climb[k] * weights[1]
        t2 = damage[k] * weights[2]
        t3 = (1.0 if st == 2 else 0.0) * weights[3]
        t4 = (1.0 if st == 1 else 0.0) * weights[4]
        t5 = 1.0 * weights[5]
        t6 = gap[k] * weights[6]
        out_terms[k, 0] = t0
        out_terms[k, 1] = t1
        out_terms[k, 2] = t2
        out_terms[k, 3] = t3
        out_terms[k, 4] = t4
        out_terms[k, 5] = t5
        out_terms[k, 6] = t6
        # from 0.0, as numpy's sum adds: a row of -0.0 sums to 0.0
        out_reward[k] = 0.0 + t0 + t1 + t2 + t3 + t4 + t5 + t6
        out_done[k] = st != 0
        if st != 0:
            finished += 1
    return finished


# A kernel of this module, not a shared one: see KeptBundle.
@njit(cache=True)
def pack_args(values):
    """``values`` (a tuple) as the one item of a typed List: this env's
    :class:`~antmarch.planners.jit.KeptBundle` of kernel arguments."""
    out = List()
    out.append(values)
    return out
