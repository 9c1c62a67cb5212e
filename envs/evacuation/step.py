"""The evacuation's step kernel (numba): the crowd engine's move, then the scenario's scoring.

:func:`world_step` advances the live agents ``idx`` by one env step with the crowd engine's
operational model (``dynamics.model``: :func:`antmarch.envs.crowd.social_force.move` or
:func:`antmarch.envs.crowd.speed_model.move`: walking, walls, exits, fire), then measures
the geodesic distance to the safe exits, scores the reward terms, relinks the columns and
writes the observations, so a step costs one kernel dispatch at any agent count.
"""

from __future__ import annotations

import numpy as np
from numba.typed import List

from antmarch.envs.crowd.field import field_query
from antmarch.envs.crowd.social_force import CANDIDATES, move
from antmarch.envs.crowd.speed_model import move as speed_move
from antmarch.envs.crowd.state import ACTIVE, EVACUATED, F_DIST, F_HEALTH
from antmarch.envs.evacuation.observations import observe
from antmarch.envs.evacuation.rewards import reward_terms
from antmarch.planners.jit import njit

__all__ = ["pack_args", "world_step", "world_step_kept"]


@njit(cache=True, error_model="numpy")
def _exit_distances(pos, fs, status, idx, w, dirs):
    """Geodesic distance (into ``fs[:, F_DIST]``) and direction (``dirs``) to the nearest safe exit."""
    # The arrays taken from ``w`` once: taken in the loop, each costs atomic reference counting
    # per agent.
    field_t, field_d, field_meta = w.field_t, w.field_d, w.field_meta
    for k in range(idx.shape[0]):
        i = idx[k]
        if status[i] == EVACUATED:
            fs[i, F_DIST] = 0.0
            dirs[k, 0] = 0.0
            dirs[k, 1] = 0.0
        else:
            fs[i, F_DIST], dirs[k, 0], dirs[k, 1] = field_query(
                field_t, field_d, field_meta, pos[i, 0], pos[i, 1]
            )


@njit(cache=True, error_model="numpy")
def _moved_within(pos, idx, start, limit):
    """Whether no agent ``idx[k]`` moved further than ``limit`` (m) from ``start[k]``."""
    for k in range(idx.shape[0]):
        dx = pos[idx[k], 0] - start[k, 0]
        dy = pos[idx[k], 1] - start[k, 1]
        if dx * dx + dy * dy > limit * limit:
            return False
    return True


# nogil: the batched API (antmarch.envs.vector) steps copies on threads side by side.
@njit(cache=True, error_model="numpy", nogil=True)
def world_step(pos, vel, fs, status, ahead, idx, act, p, weights, w, rays, time_now, refresh, obs, terms):
    """One env step of agents ``idx``: move, score, relink columns, observe.

    ``p`` is the :class:`KernelParams`, ``w`` the :class:`KernelWorld` and ``rays`` its
    :class:`~antmarch.envs.evacuation.observations.RayTables`. ``fs[:, F_DIST]``
    holds each agent's geodesic distance from the last observation; with ``refresh`` (the field
    has changed since) it is measured again first. Writes ``obs`` (n, D) and ``terms`` (n, T)
    for the rows of ``idx`` and returns the reward of each row (the sum of its weighted terms).
    """
    n = idx.shape[0]
    dist_before = np.empty(n)
    health_before = np.empty(n)
    start = np.empty((n, 2))
    field_t, field_d, field_meta = w.field_t, w.field_d, w.field_meta
    for k in range(n):
        i = idx[k]
        if refresh:
            fs[i, F_DIST], _, _ = field_query(field_t, field_d, field_meta, pos[i, 0], pos[i, 1])
        dist_before[k] = fs[i, F_DIST]
        health_before[k] = fs[i, F_HEALTH]
        start[k, 0] = pos[i, 0]
        start[k, 1] = pos[i, 1]
    contacts = np.zeros(n)
    cand = np.empty((n, CANDIDATES), dtype=np.int64)
    ncand = np.zeros(n, dtype=np.int64)
    if p.model == 1:  # the speed model (crowd.params.MODELS)
        speed_move(pos, vel, fs, status, idx, act, p, w, time_now, contacts, cand, ncand)
    else:
        move(pos, vel, fs, status, idx, act, p, w, time_now, contacts, cand, ncand)
    # The lists hold every possible neighbour only if no body moved further than it can walk.
    use_cand = _moved_within(pos, idx, start, p.max_speed * p.dt * p.substeps + 1e-9)
    dirs = np.empty((n, 2))
    _exit_distances(pos, fs, status, idx, w, dirs)
    rewards = reward_terms(pos, fs, status, ahead, idx, weights, dist_before, health_before, contacts, terms)
    # Followers whose agent ahead has left now follow the next one still walking.
    for k in range(n):
        i = idx[k]
        a = ahead[i]
        while a >= 0 and status[a] != ACTIVE:
            a = ahead[a]
        ahead[i] = a
    observe(pos, vel, fs, status, ahead, idx, p, w, rays, dirs, cand, ncand, use_cand, obs)
    return rewards


# nogil, as world_step: the batched API steps copies on threads side by side.
@njit(cache=True, error_model="numpy", nogil=True)
def world_step_kept(kept, idx, act, time_now, refresh, obs, terms):
    """:func:`world_step` with the env's state arrays, kernel params, weights, kernel world and ray
    tables in one :class:`~antmarch.planners.jit.KeptBundle` ``kept`` (pos, vel, fs, status,
    ahead, p, weights, w, rays): what the env calls each step, at one type look-up for them."""
    pos, vel, fs, status, ahead, p, weights, w, rays = kept[0]
    return world_step(
        pos, vel, fs, status, ahead, idx, act, p, weights, w, rays, time_now, refresh, obs, terms
    )


# A kernel of this module, not a shared one: see KeptBundle.
@njit(cache=True)
def pack_args(values):
    """``values`` (a tuple) as the one item of a typed List: this env's
    :class:`~antmarch.planners.jit.KeptBundle` of kernel arguments."""
    out = List()
    out.append(values)
    return out
