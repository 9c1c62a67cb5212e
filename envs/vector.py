"""The batched API: ``num_envs`` copies of an antmarch env stepped in one call, on arrays.

::

    from antmarch.envs import vector

    vec = vector.make("evacuation_v0", num_envs=8, n_groups=2, n_followers=4)
    obs, infos = vec.reset(seed=0)            # (8, 10, 47) float32
    obs, rewards, terminations, truncations, alive = vec.step(actions)  # actions (8, 10, 2)

``name`` is an env module of :mod:`antmarch.envs` (``"evacuation_v0"``, ``"mountain_march_v0"``) and the
keyword arguments are that env's own; every copy has the same agents, ``possible_agents``, in that
order along axis 1.

**Seeds.** ``reset(seed=s)`` resets copy ``i`` as ``env.reset(seed=s + i)`` would a separate env, and
each copy then follows that env step for step: a copy's trajectory is the separate env's, driven
by the same actions, across its own resets too (an autoreset is ``env.reset()`` with no seed, the
env's generator carrying on). ``reset()`` with no seed resets every copy without one.

**Arrays.** ``step(actions)`` takes ``(num_envs, num_agents, 2)`` numbers in [-1, 1] (continuous
actions), or ``(num_envs, num_agents)`` integers in 0..8 (``continuous_actions=False``), and
returns:

- ``obs`` ``(num_envs, num_agents, obs_dim)`` float32;
- ``rewards`` ``(num_envs, num_agents)`` float64;
- ``terminations`` and ``truncations`` ``(num_envs, num_agents)`` bool, as the dict API's flags: an
  agent that finishes this step is terminated, and every agent still in the copy on its
  ``max_cycles``-th step is truncated;
- ``alive`` ``(num_envs, num_agents)`` bool: the agents whose next action is used (those in the
  copy's ``env.agents``).

An agent that is not alive has a zero observation, zero reward and no flag set, and its action is
ignored (as the dict API ignores actions of finished agents): actions are checked only for the
agents alive. A bad action of a live agent (NaN, outside the space, a bool, a wrong dtype) raises
:class:`~antmarch.planners.errors.InputError` naming the copy and the agent; a wrong shape names the shape.

The returned arrays are buffers made once and written again by the next ``step`` or ``reset``;
copy what you keep. ``reward_terms`` ``(num_envs, num_agents, len(reward_terms))`` holds the
step's weighted reward terms (each row sums to the reward).

**Autoreset: same-step.** A copy whose episode ends on a step (no agent left in it: all
finished, or truncated) is reset within that step (Gymnasium's same-step mode, as SB3's vector
envs do). That step returns the episode's last rewards and flags, but the observation and
``alive`` mask of the new episode; the ended episode's last observation and alive mask are in
``final_obs`` and ``final_alive`` (rows of the copies that ended; ``final_alive`` marks the
agents that took part in that last step; ``final_status`` how each agent finished, the codes of
the env's ``outcomes``), and ``ended`` ``(num_envs,)`` says which copies were reset. Autoresets
pass no reset options (as Gymnasium's do). ``ended`` is all False after ``reset``.

**Fused.** Where an env has a batch kernel (the evacuation:
:mod:`antmarch.envs.evacuation.batch`) and nothing in the episodes needs Python per step (for the
evacuation: no spreading fire, inflow, measurement, reset options or renderer), every copy is
stepped by one kernel call per thread, each over a run of copies (``fused`` is then True;
``fused=False`` turns it off). It moves each copy exactly as the copy's own step does.

**Threads.** The step kernels release the GIL (``nogil``), so the copies are stepped on
``threads`` threads side by side (default: one per core available, for copies of at least
:data:`THREADS_FROM_AGENTS` agents, or batches of that many when fused, else one: below that
the Python part of a copy's step costs more than its kernel, and threads only contend for the
GIL; and a fused batch smaller than that steps faster on one thread than the hand-off to a second
costs). Results do not depend on the number of threads: each copy is stepped by one thread, from
its own arrays and generator.

``envs`` holds the raw env of each copy, for reading (its ``view()``, ``status``, ``positions``);
stepping or resetting one directly breaks the batch's bookkeeping.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from antmarch.envs.common.actions import batch_box_fractions, batch_discrete_fractions, kernel_readable
from antmarch.planners.errors import InputError

__all__ = ["THREADS_FROM_AGENTS", "VectorEnv", "make"]

#: Copies of at least this many agents are stepped on threads by default.
THREADS_FROM_AGENTS = 1000

_BOOL_TYPES = (bool, np.bool_)
# env module -> (module, class) of its batch kernel's driver, for the fused step
_FUSED = {"evacuation_v0": ("antmarch.envs.evacuation.batch", "FusedEvacuation")}


def make(name: str, num_envs: int, **kwargs: Any) -> VectorEnv:
    """``num_envs`` copies of env module ``name`` made with ``kwargs`` (see the module docstring).

    ``threads`` (an int >= 1) and ``fused`` (a bool) are the batch's own options, not passed to the env.
    """
    threads = kwargs.pop("threads", None)
    fused = kwargs.pop("fused", True)
    return VectorEnv(name, num_envs, threads=threads, fused=fused, **kwargs)


def _available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class VectorEnv:
    """``num_envs`` copies of one antmarch env stepped on arrays (see the module docstring)."""

    def __init__(
        self, name: str, num_envs: int, threads: int | None = None, fused: bool = True, **kwargs: Any
    ) -> None:
        from antmarch.envs import ENV_MODULES

        if not isinstance(name, str) or name not in ENV_MODULES:
            raise InputError(f"name: expected one of {', '.join(ENV_MODULES)}, got {name!r}")
        if isinstance(num_envs, _BOOL_TYPES) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise InputError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if threads is not None and (
            isinstance(threads, _BOOL_TYPES) or not isinstance(threads, (int, np.integer)) or threads < 1
        ):
            raise InputError(f"threads: expected an integer >= 1 or None, got {threads!r}")
        if not isinstance(fused, _BOOL_TYPES):
            raise InputError(f"fused: expected True or False, got {fused!r}")
        module = importlib.import_module(f"antmarch.envs.{name}")
        self.name = name
        self.num_envs = int(num_envs)
        self.envs = [module.raw_env(**kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.possible_agents: list[str] = list(first.possible_agents)
        self.num_agents = len(self.possible_agents)
        self.observation_space = first.observation_space(self.possible_agents[0])
        self.action_space = first.action_space(self.possible_agents[0])
        self.obs_dim = int(self.observation_space.shape[0])
        self.reward_term_names: tuple[str, ...] = tuple(first.reward_terms)
        self.continuous = first._adapter.continuous
        self._table = first._adapter._table  # velocity fraction of each discrete action
        e, n = self.num_envs, self.num_agents
        self.obs = np.zeros((e, n, self.obs_dim), dtype=np.float32)
        self.rewards = np.zeros((e, n))
        self.terminations = np.zeros((e, n), dtype=np.bool_)
        self.truncations = np.zeros((e, n), dtype=np.bool_)
        self.alive = np.zeros((e, n), dtype=np.bool_)
        self.reward_terms = np.zeros((e, n, len(self.reward_term_names)))
        self.final_obs = np.zeros((e, n, self.obs_dim), dtype=np.float32)
        self.final_alive = np.zeros((e, n), dtype=np.bool_)
        self.final_status = np.zeros((e, n), dtype=np.int64)
        self.ended = np.zeros(e, dtype=np.bool_)
        self._velocity = np.zeros((e, n, 2))
        self._fuser: Any = None
        if fused and name in _FUSED:
            where, cls = _FUSED[name]
            self._fuser = getattr(importlib.import_module(where), cls)(self.envs)
        if threads is None:
            # the fused step has no Python per copy: there threads pay from the batch's size on
            work = e * n if self._fuser is not None else n
            threads = _available_cores() if work >= THREADS_FROM_AGENTS else 1
        self._pool: ThreadPoolExecutor | None = None
        self.set_threads(int(threads))
        self._started = False
        self._truncated = False  # whether truncations may hold a True (cleared before a fused step)
        self.fused = False

    # -- reset -------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Reset every copy, copy ``i`` with ``seed + i``; returns ``(obs, infos)``.

        ``infos`` holds ``"alive"`` (the alive mask, all True) and ``"seeds"`` (each copy's seed,
        or None). ``options`` goes to every copy's reset.
        """
        if seed is not None and (
            isinstance(seed, _BOOL_TYPES) or not isinstance(seed, (int, np.integer)) or seed < 0
        ):
            raise InputError(f"seed: expected an integer >= 0 or None, got {seed!r}")
        seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        for i, s in enumerate(seeds):
            self._reset_copy(i, s, options)
        self.rewards[:] = 0.0
        self.terminations[:] = False
        self.truncations[:] = False
        self.reward_terms[:] = 0.0
        self.ended[:] = False
        self._started = True
        self._check_fused()
        return self.obs, {"alive": self.alive, "seeds": seeds}

    def _check_fused(self) -> None:
        self.fused = self._fuser is not None and self._fuser.ready()

    def reset_copy(self, i: int, seed: int | None = None, options: dict | None = None) -> None:
        """Reset copy ``i`` alone (its rows of ``obs`` and ``alive``), before its episode ends.

        For adapters that end a copy's episode on a rule of their own (no trained agent left).
        """
        if isinstance(i, _BOOL_TYPES) or not isinstance(i, (int, np.integer)) or not 0 <= i < self.num_envs:
            raise InputError(f"i: expected a copy index in 0..{self.num_envs - 1}, got {i!r}")
        self._reset_copy(int(i), seed, options)
        self._check_fused()

    def _reset_copy(self, i: int, seed: int | None, options: dict | None = None) -> None:
        env = self.envs[i]
        obs, _ = env.reset(seed=seed, options=options)
        row = self.obs[i]
        live = env.live_indices
        if len(live) == self.num_agents:
            # the dict's values are views of the rows of one (n, D) array, in order
            row[:] = np.stack(list(obs.values())) if obs else 0.0
        else:  # pragma: no cover - the envs start every agent in the episode
            row[:] = 0.0
            row[live] = np.stack([obs[self.possible_agents[j]] for j in live])
        self.alive[i] = env.active_mask

    # -- step --------------------------------------------------------------------------------------
    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step every copy; returns ``(obs, rewards, terminations, truncations, alive)``."""
        if not self._started:
            raise InputError("step: call reset() first")
        self._check_actions(actions)
        self.ended[:] = False
        if self.fused:
            self._step_fused()
        else:
            self._truncated = True
            if self._pool is None:
                self._step_copies(range(self.num_envs))
            else:
                for future in [self._pool.submit(self._step_copies, chunk) for chunk in self._chunks]:
                    future.result()
        return self.obs, self.rewards, self.terminations, self.truncations, self.alive

    def _step_copies(self, copies: Sequence[int]) -> None:
        n = self.num_agents
        for i in copies:
            env = self.envs[i]
            idx = env.live_indices.copy()
            everyone = len(idx) == n
            vel = self._velocity[i]
            obs, rewards, done, truncated = env._step_velocity(vel if everyone else vel[idx])
            terms = env.step_reward_terms
            if everyone:
                self.obs[i] = obs
                self.rewards[i] = rewards
                self.terminations[i] = done
                self.reward_terms[i] = terms
            else:
                self.obs[i] = 0.0
                self.obs[i, idx] = obs
                self.rewards[i] = 0.0
                self.rewards[i, idx] = rewards
                self.terminations[i] = False
                self.terminations[i, idx] = done
                self.reward_terms[i] = 0.0
                self.reward_terms[i, idx] = terms
            self.truncations[i] = False
            if truncated:
                self.truncations[i, idx] = True
            self._after_step(i)

    def _after_step(self, i: int) -> None:
        """Copy ``i``'s alive mask after its step, or, its episode over, its same-step autoreset."""
        env = self.envs[i]
        if env.agents:
            self.alive[i] = env.active_mask
        else:
            self.final_obs[i] = self.obs[i]
            self.final_alive[i] = self.alive[i]
            self.final_status[i] = env.status
            self.ended[i] = True
            self._reset_copy(i, None)

    def _step_fused(self) -> None:
        alive = self.alive
        if self._truncated:
            self.truncations[:] = False
            self._truncated = False
        out = self._fuser.step(
            self._velocity, alive, self.obs, self.rewards, self.reward_terms, self.terminations,
            self._pool, self._chunks,
        )  # fmt: skip
        if out is not None:
            truncated, changed = out
            if truncated.any():
                self.truncations[truncated] = alive[truncated]
                self._truncated = True
            for i in changed:
                self._after_step(int(i))
            self._check_fused()

    def _check_actions(self, actions: Any) -> None:
        """Check the actions of the live agents and write their velocity fractions."""
        if isinstance(actions, np.ndarray):
            arr = actions
        else:
            try:
                arr = np.asarray(actions)
            except (ValueError, TypeError):
                raise InputError(
                    f"actions: expected an array of shape {self._action_shape()}, got {type(actions).__name__}"
                ) from None
        want = self._action_shape()
        if arr.shape != want:
            axes = "(num_envs, num_agents, 2)" if self.continuous else "(num_envs, num_agents)"
            raise InputError(f"actions: expected shape {want} {axes}, got {arr.shape}")
        if arr is not actions and arr.dtype.kind in "fiuO":
            # numpy reads True among numbers as 1: a bool of a live agent is refused by name
            self._refuse_bools(np.asarray(actions, dtype=object))
        if self.continuous:
            if arr.dtype.kind not in "fiu":
                raise InputError(
                    f"actions: expected numbers of Box(-1, 1, (2,), float32), got dtype {arr.dtype}"
                )
            bad = batch_box_fractions(kernel_readable(arr), self.alive, self._velocity)
            if bad >= 0:
                i, a = divmod(bad, self.num_agents)
                why = (
                    "must be finite"
                    if not np.isfinite(arr[i, a]).all()
                    else "outside Box(-1, 1, (2,), float32)"
                )
                raise InputError(
                    f"action of copy {i}, agent {self.possible_agents[a]!r}: {why}, got {arr[i, a]!r}"
                )
        else:
            if arr.dtype.kind not in "iu":
                raise InputError(f"actions: expected integers of Discrete(9), got dtype {arr.dtype}")
            bad = batch_discrete_fractions(kernel_readable(arr), self.alive, self._table, self._velocity)
            if bad >= 0:
                i, a = divmod(bad, self.num_agents)
                raise InputError(
                    f"action of copy {i}, agent {self.possible_agents[a]!r}: outside Discrete(9), got {arr[i, a]!r}"
                )

    def _refuse_bools(self, obj: np.ndarray) -> None:
        is_bool = np.vectorize(lambda v: isinstance(v, _BOOL_TYPES), otypes=[bool])(obj)
        if is_bool.ndim == 3:
            is_bool = is_bool.any(axis=2)
        bad = is_bool & self.alive
        if bad.any():
            i, a = np.argwhere(bad)[0]
            raise InputError(
                f"action of copy {i}, agent {self.possible_agents[a]!r}: a bool is not an action, "
                f"got {obj[i, a]!r}"
            )

    def _action_shape(self) -> tuple[int, ...]:
        if self.continuous:
            return (self.num_envs, self.num_agents, 2)
        return (self.num_envs, self.num_agents)

    # -- the rest ----------------------------------------------------------------------------------
    def set_threads(self, threads: int) -> None:
        """Step the copies on ``threads`` threads from now on (at most one per copy). Results do
        not depend on it: each copy is stepped by one thread, from its own arrays and generator."""
        if isinstance(threads, _BOOL_TYPES) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise InputError(f"threads: expected an integer >= 1, got {threads!r}")
        if self._pool is not None:
            self._pool.shutdown()
        self.threads = max(1, min(int(threads), self.num_envs))
        # contiguous runs of copies, one per thread: one task per thread and step
        bounds = np.linspace(0, self.num_envs, self.threads + 1).round().astype(int)
        self._chunks = [range(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
            self._chunks = [range(self.num_envs)]
        for env in self.envs:
            env.close()

    def __repr__(self) -> str:
        return (
            f"VectorEnv({self.name!r}, num_envs={self.num_envs}, num_agents={self.num_agents}, "
            f"threads={self.threads})"
        )
