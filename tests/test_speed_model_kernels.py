"""The speed model's substep against the plain rule it is a faster form of: every body's turn
summed over the 3 x 3 cells around it in the grid's order, its spacing read from the grid again
along the direction chosen (antmarch.envs.crowd.speed_model). The kernel leaves out the cells
beyond every distance it uses and reads the spacing from the bodies its turn kept; the
positions, velocities, contacts and neighbour lists it gives must be the same, bit for bit,
in a dense periodic corridor where some bodies keep more than its buffer holds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from antmarch.envs import evacuation_v0
from antmarch.envs.common.neighbours import cell_of, row_range
from antmarch.envs.crowd import social_force, speed_model
from antmarch.envs.crowd.walls import resolve_walls
from antmarch.envs.evacuation import validation as crowd

pytestmark = pytest.mark.crowd


def _plain_turn(k, x, y, p, grid, idx, record, reach2, cand, ncand, close, nclose, close2):
    """The turn of row k as a scan of all 3 x 3 cells, in the grid's order."""
    rows, meta, start, items, spos, _ = grid
    two_r = 2.0 * p.radius
    inv_d = 1.0 / p.neighbour_repulsion_range
    cut2 = p.repulsion_cutoff * p.repulsion_cutoff
    rx = ry = touches = 0.0
    cx, cy = cell_of(meta, x, y)
    for gy in range(max(cy - 1, 0), min(cy + 2, int(meta[4]))):
        s0, s1 = row_range(meta, start, cx, gy)
        for s in range(s0, s1):
            dx = x - spos[s, 0]
            dy = y - spos[s, 1]
            d2 = dx * dx + dy * dy
            if record and d2 < reach2:
                if ncand[k] < cand.shape[1]:
                    cand[k, ncand[k]] = idx[rows[items[s]]]
                ncand[k] += 1
            if d2 < close2:
                k2 = rows[items[s]]
                if k2 > k and nclose[k] < close.shape[1]:
                    close[k, nclose[k]] = k2
                    nclose[k] += 1
            if d2 >= cut2 or d2 == 0.0:
                continue
            d = math.sqrt(d2)
            f = p.neighbour_repulsion * math.exp((two_r - d) * inv_d)
            rx += f * dx / d
            ry += f * dy / d
            if d < two_r:
                touches += 1.0
    return rx, ry, touches


def _plain_step_rows(
    rows, pos, act, p, w, grid, idx, record, reach2, contacts, cand, ncand, close, nxt, nvel
):
    """One substep of the speed model as its rule reads. Returns the latest place, in the scan's
    order among the bodies near enough to set a speed, of one that set it."""
    close_rows, nclose, close2 = close
    lane = 2.0 * p.radius - (p.max_overlap if p.max_overlap < 2.0 * p.radius else 0.0)
    latest = -1
    spos = grid[4]
    for k in rows:
        i = idx[k]
        x, y = pos[i, 0], pos[i, 1]
        rx, ry, touches = _plain_turn(
            k, x, y, p, grid, idx, record, reach2, cand, ncand, close_rows, nclose, close2
        )
        contacts[k] += touches
        wx = float(act[k, 0]) * p.max_speed
        wy = float(act[k, 1]) * p.max_speed
        v0 = math.sqrt(wx * wx + wy * wy)
        vx = vy = 0.0
        if v0 > 1e-9:
            bx, by = speed_model._wall_turn(x, y, p, w)
            ex = wx / v0 + rx + bx
            ey = wy / v0 + ry + by
            norm = math.sqrt(ex * ex + ey * ey)
            if norm > 1e-12:
                ex /= norm
                ey /= norm
                gap = speed_model._spacing(x, y, ex, ey, p, grid, lane)
                # where in the scan's order the body that sets the gap comes, among those that can
                kept = _scanned(x, y, grid, 2 * p.radius + v0 * p.time_gap)
                at = [q for q, s in enumerate(kept) if math.hypot(*(spos[s] - (x, y))) - 2 * p.radius == gap]
                if at:
                    latest = max(latest, at[0])
                speed = min(v0, max(0.0, gap / p.time_gap))
                vx = speed * ex
                vy = speed * ey
        x, y, vx, vy, touched = resolve_walls(
            x, y, vx * p.dt, vy * p.dt, vx, vy, p.radius, w.move_bounds, w.walls, w.wall_grid, w.near_start,
            w.near_items,
        )  # fmt: skip
        if touched:
            contacts[k] += 1.0
        nxt[k] = x, y
        nvel[k] = vx, vy
    return latest


def _scanned(x, y, grid, within):
    """The slots of the bodies in the 3 x 3 cells around (x, y) nearer than ``within``, in scan order."""
    _, meta, start, _, spos, _ = grid
    cx, cy = cell_of(meta, x, y)
    out = []
    for gy in range(max(cy - 1, 0), min(cy + 2, int(meta[4]))):
        s0, s1 = row_range(meta, start, cx, gy)
        out += [s for s in range(s0, s1) if 0 < math.hypot(*(spos[s] - (x, y))) < within]
    return out


def _buffers(n):
    return {
        "contacts": np.zeros(n),
        "cand": np.full((n, social_force.CANDIDATES), -1, dtype=np.int64),
        "ncand": np.zeros(n, dtype=np.int64),
        "close": np.full((n, social_force.CLOSE), -1, dtype=np.int64),
        "nclose": np.zeros(n, dtype=np.int64),
        "nxt": np.full((n, 2), np.nan),
        "nvel": np.full((n, 2), np.nan),
    }


def test_the_speed_models_substep_is_its_plain_rule_bit_for_bit():
    density = 5.0
    pts = crowd.corridor_lattice(density, body=0.4)
    env = evacuation_v0.parallel_env(
        scene=crowd.fd_corridor_scene(),
        n_groups=len(pts),
        n_followers=0,
        dynamics={"model": "speed", "time_gap": 1.0},
    )
    env.reset(seed=0, options={"positions": pts, "periodic": list(crowd.FD_PERIOD)})
    u = env.unwrapped
    rng = np.random.default_rng(1)
    for _ in range(5):  # leave the lattice, so the crowd is uneven
        u.step_arrays(rng.uniform(-1, 1, (len(u.agents), 2)).astype(np.float32))
    p, w = u._kp, u._kw
    idx = u._idx.copy()
    n = len(idx)
    # actions up to the corners of the box ask for up to sqrt(2) max_speed: the furthest a
    # spacing can matter, so some bodies keep more than the buffer holds
    act = rng.uniform(-1, 1, (n, 2))
    act[: n // 4] = np.sign(act[: n // 4])
    act[n // 4 : n // 2] = 0.0  # some stand: no spacing read
    reach = p.interaction_range + 2.0 * p.max_speed * p.dt * p.substeps
    close_r = 2.0 * p.radius - p.max_overlap + 4.0 * p.max_speed * p.dt
    grid = social_force._live_grid(
        u._pos, u._status, idx, np.empty(n, dtype=np.int64), reach, p.max_cells, w.period
    )
    rows = grid[0][: grid[5]]
    assert len(grid[0]) > len(rows)  # ghosts across the seam are in the grid
    assert grid[1][3] >= 3 and grid[1][4] >= 1  # columns of cells to leave out
    for record in (True, False):
        fast, plain = _buffers(n), _buffers(n)
        speed_model._step_rows(
            rows, u._pos, act, p, w, grid, social_force.slots_of(grid, idx), idx, record, reach * reach,
            fast["contacts"], fast["cand"],
            fast["ncand"], (fast["close"], fast["nclose"], close_r * close_r), np.empty((speed_model.NEAR, 2)),
            fast["nxt"], fast["nvel"],
        )  # fmt: skip
        latest = _plain_step_rows(
            rows, u._pos, act, p, w, grid, idx, record, reach * reach, plain["contacts"], plain["cand"],
            plain["ncand"], (plain["close"], plain["nclose"], close_r * close_r), plain["nxt"], plain["nvel"],
        )  # fmt: skip
        for name in plain:
            if name != "cand":
                np.testing.assert_array_equal(fast[name], plain[name], err_msg=f"{name}, record={record}")
        # a row's candidates are cand[k, :ncand[k]] (none past its width: it overflowed)
        for k in rows:
            c = min(plain["ncand"][k], social_force.CANDIDATES)
            assert fast["cand"][k, :c].tolist() == plain["cand"][k, :c].tolist(), (k, record)
        assert plain["ncand"][rows].max() > social_force.CANDIDATES if record else plain["ncand"].max() == 0
        assert np.isfinite(fast["nxt"][rows]).all()
        moving = np.hypot(*fast["nvel"][rows].T) > 0
        assert 0 < moving.sum() < len(rows)
    # a body that sets someone's speed lies past what the buffer holds: the grid's scan stands in
    assert latest >= speed_model.NEAR, latest
