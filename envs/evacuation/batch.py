"""Many copies of the evacuation stepped by one kernel call, for the batched API (:mod:`antmarch.envs.vector`).

:func:`batch_world_step` runs :func:`~antmarch.envs.evacuation.step.world_step` for every copy
in a loop over a run of copies (the batch hands each of its threads one), from each copy's own
state arrays (a numba typed list of tuples of the very arrays the envs hold, so the envs' views follow),
and scatters the results into the batch's arrays. It is what each copy's
``EvacuationEnv._advance`` does when nothing in the episode needs Python per step: no spreading
fire (it draws from the env's generator), no inflow, no measurement lines or areas, no reset
options (which may change the world), no renderer. :class:`FusedEvacuation` checks that, keeps
each env's clock and agent list as ``step_arrays`` would, and calls its step watchers
(:meth:`~antmarch.envs.common.base_env.WalkingEnv.watch_steps`), so a fused step moves each copy
exactly as its ``step_arrays`` does. (An env's ``step_reward_terms`` is then kept only on steps
where agents finish, or where it has step watchers; the batch's ``reward_terms`` has every step's.)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba.typed import List

from antmarch.envs.crowd.state import ENDS
from antmarch.envs.evacuation.step import pack_args, world_step
from antmarch.planners.jit import KeptBundle, njit

__all__ = ["FusedEvacuation", "batch_world_step"]


# nogil, and no numba parallel loop: the batch runs runs of copies on its own threads. (numba's
# OpenMP layer spins at its barriers, which on a machine busy with other processes costs more
# than the loop itself.)
@njit(cache=True, error_model="numpy", nogil=True)
def batch_world_step(lo, hi, states, world, alive, act, weights, times, obs, rewards, terms, done, finished):
    """``world_step`` of each copy ``e`` in ``lo..hi-1`` (its state arrays ``states[e]``: pos, vel,
    fs, status, ahead; its live agents ``alive[e]``, velocity fractions ``act[e]`` (N, 2), time
    ``times[e]``), results scattered into ``obs`` (E, N, D), ``rewards`` (E, N), ``terms``
    (E, N, T) and ``done`` (E, N), zero for the agents not alive (``act`` and the outputs are
    C-contiguous, so a copy whose agents are all alive is stepped on its rows in place).
    ``world`` is the :class:`~antmarch.planners.jit.KeptBundle` of the copies' kernel params, kernel
    world and ray tables. ``finished[e]`` says whether an agent of copy ``e`` finished; returns
    how many copies had one."""
    p, w, rays = world[0]
    dim = obs.shape[2]
    n_terms = terms.shape[2]
    count = 0
    for e in range(lo, hi):
        pos, vel, fs, status, ahead = states[e]
        idx = np.flatnonzero(alive[e])
        n = idx.shape[0]
        if n == alive.shape[1]:
            # every agent alive: row k is agent k, so the step reads and writes the batch's own rows
            r = world_step(
                pos,
                vel,
                fs,
                status,
                ahead,
                idx,
                act[e],
                p,
                weights,
                w,
                rays,
                times[e],
                False,
                obs[e],
                terms[e],
            )
            for k in range(n):
                rewards[e, k] = r[k]
        else:
            a = np.empty((n, 2))
            for k in range(n):
                a[k, 0] = act[e, idx[k], 0]
                a[k, 1] = act[e, idx[k], 1]
            o = np.empty((n, dim), dtype=np.float32)
            t = np.empty((n, n_terms))
            r = world_step(pos, vel, fs, status, ahead, idx, a, p, weights, w, rays, times[e], False, o, t)
            obs[e] = 0.0
            rewards[e] = 0.0
            terms[e] = 0.0
            done[e] = False
            for k in range(n):
                j = idx[k]
                obs[e, j] = o[k]
                rewards[e, j] = r[k]
                terms[e, j] = t[k]
        some = False
        for k in range(n):
            j = idx[k]
            d = ENDS[status[j]]
            done[e, j] = d
            some |= d
        finished[e] = some
        count += some
    return count


@njit(cache=True)
def _states_list(held):
    """The copies' state arrays (a Python list of tuples of arrays) as a typed List: made here, in a
    cached kernel, since made from Python a typed List compiles numba's own uncached list kernels
    in every new process (see :class:`~antmarch.planners.jit.KeptBundle`)."""
    out = List()
    for state in held:
        out.append(state)
    return out


def eligible(env: Any) -> bool:
    """Whether a step of ``env`` needs nothing but the step kernel (see the module docstring)."""
    return (
        not env._episode and not env._fire.spreading and not env._measure.active and env.render_mode is None
    )


class FusedEvacuation:
    """Steps a list of evacuation envs (one config, one scene) by one kernel call."""

    def __init__(self, envs: list) -> None:
        self.envs = envs
        self._held: list[tuple] = []
        self._world = KeptBundle(pack_args)
        self._finished = np.zeros(len(envs), dtype=np.bool_)

    def ready(self) -> bool:
        """Whether every copy can be stepped fused now (call after each reset of a copy)."""
        if not all(eligible(env) for env in self.envs):
            return False
        held = [(env._pos, env._vel, env._fs, env._status, env._ahead) for env in self.envs]
        if len(held) != len(self._held) or any(
            a is not b for h, g in zip(held, self._held) for a, b in zip(h, g)
        ):  # the list holds the arrays themselves: made again only when an env has new ones
            self._held = held
            # one list of each copy's arrays: each typed list an argument costs a type look-up per call
            self._states = _states_list(held)
        first = self.envs[0]
        self._bundle = self._world.of(first._kp, first._kw, first._rays)  # a reset may pack the world anew
        return True

    def step(
        self, act: np.ndarray, alive: np.ndarray, obs: np.ndarray, rewards: np.ndarray, terms: np.ndarray,
        done: np.ndarray, pool: Any = None, chunks: Any = None,
    ) -> tuple[np.ndarray, np.ndarray] | None:  # fmt: skip
        """Step every copy with velocity fractions ``act`` (E, N, 2), the runs of copies ``chunks``
        (ranges) on the threads of ``pool`` if given. Returns None when no copy had an agent
        finish or truncate, else (which copies truncated, the indices of those that changed)."""
        envs = self.envs
        times = np.array([env._time for env in envs])
        finished = self._finished
        rest = (
            self._states,
            self._bundle,
            alive,
            act,
            envs[0]._weights,
            times,
            obs,
            rewards,
            terms,
            done,
            finished,
        )
        if pool is None:
            count = batch_world_step(0, len(envs), *rest)
        else:
            count = sum(
                job.result()
                for job in [pool.submit(batch_world_step, c.start, c.stop, *rest) for c in chunks]
            )
        ends = []
        for env in envs:  # each env's clock, as its _step_world keeps it
            env._time += env._dt
            env._cycles += 1
            ends.append(env._cycles >= env.max_cycles)
        out = None
        if count or True in ends:
            truncated = np.array(ends)
            changed = np.flatnonzero(truncated | finished)
            for e in changed:
                env = envs[e]
                idx = env._idx
                env._terms = terms[e, idx]
                env._terms.setflags(write=False)
                env._retire(done[e, idx], bool(truncated[e]))
            out = truncated, changed
        for e, env in enumerate(envs):
            if env._step_watchers:  # a recorder reads the step's terms too
                if out is None or e not in out[1]:
                    env._terms = terms[e, env._idx]
                    env._terms.setflags(write=False)
                env._notify_step()
        return out
