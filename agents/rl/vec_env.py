"""A native SB3 vector env over ``step_arrays``: no per-agent dicts (extra ``rl``).

:class:`ArrayVecEnv` is a Stable-Baselines3 ``VecEnv`` of copies of an antmarch env, one slot
per agent, that masks finished agents as SuperSuit's black death does; its docstring gives
the slots, the infos and the seeding.

:class:`BatchedVecEnv` is the same vector env (the same slots, masking, episode ends and infos) on
the batched API (:mod:`antmarch.envs.vector`): every copy is stepped in one call.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError(
        f"antmarch.agents.rl.vec_env needs stable-baselines3 (extra 'rl'), missing {exc.name!r}: "
        "pip install torch==2.13.0 'antmarch[rl]'"
    ) from exc

__all__ = ["ArrayVecEnv", "BatchedVecEnv"]


@njit(cache=True, error_model="numpy")
def _slot_results(obs, rewards, alive, ended, cols, returns, lengths):
    """A batched step as the slots see it, in one pass and in fresh arrays (as SB3's vector envs
    return theirs): the observations (E * k, D) float32 and rewards (E * k,) float32 of the agents
    ``cols`` of each copy, the slots' dones (E * k,), whether each copy's episode ended for its
    slots (E,) (it ``ended``, or none of its slots' agents is ``alive``), and how many did.
    Adds the rewards to ``returns`` (E, k) and one step to ``lengths`` (E,)."""
    n_envs = obs.shape[0]
    k = cols.shape[0]
    dim = obs.shape[2]
    slot_obs = np.empty((n_envs * k, dim), dtype=np.float32)
    slot_rewards = np.empty(n_envs * k, dtype=np.float32)
    dones = np.empty(n_envs * k, dtype=np.bool_)
    over = np.empty(n_envs, dtype=np.bool_)
    count = 0
    for e in range(n_envs):
        walking = False
        for s in range(k):
            j = cols[s]
            r = np.float32(rewards[e, j])
            slot_rewards[e * k + s] = r
            returns[e, s] += r
            for d in range(dim):
                slot_obs[e * k + s, d] = obs[e, j, d]
            walking |= alive[e, j]
        lengths[e] += 1
        o = ended[e] or not walking
        over[e] = o
        count += o
        for s in range(k):
            dones[e * k + s] = o
    return slot_obs, slot_rewards, dones, over, count


class _SlotMethods:
    """What both vector envs answer alike about their slots (``k`` slots per env copy)."""

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        copies = self._copies()
        return [
            getattr(copies[i // self.k], method_name)(*method_args, **method_kwargs)
            for i in self._indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)


class ArrayVecEnv(_SlotMethods, VecEnv):
    """SB3 ``VecEnv`` of ``n_envs`` copies of ``env_fn()`` stepped through ``step_arrays``.

    :class:`ArrayVecEnv` is a Stable-Baselines3 ``VecEnv`` of ``n_envs`` copies of an antmarch env,
    one slot per agent of ``possible_agents`` (its fixed agent set), stepped through
    ``env.unwrapped.step_arrays``. Agents that finish early are masked as SuperSuit's black death
    does (a zero observation and zero reward until the episode ends), and a copy's episode ends on
    its last real step: every slot of that copy is done, and the copy is reset. ``infos[slot]`` is
    empty on other steps; on that step it holds the ``terminal_observation``,
    ``TimeLimit.truncated`` (whether the time limit ended it), ``episode`` (``{"r": return, "l":
    steps}`` of the slot's agent, as SB3's ``Monitor`` writes it, so PPO logs ``ep_rew_mean``),
    ``is_success`` (the agent finished the first way of the env's ``outcomes``: evacuated,
    arrived; SB3 logs its rate) and ``copy_success_pct`` (the share of all the copy's agents,
    scripted ones too, that finished that way). ``seed(s)`` seeds copy ``i`` with ``s + i`` at the next reset, so
    ``PPO(..., seed=...)`` works.

    ``env_fn`` may return a raw env or a :class:`~antmarch.agents.team.ScriptedAgents` over one: its
    scripted agents are then driven by its team each step, and only its exposed agents are slots.
    """

    def __init__(self, env_fn: Callable[[], Any], n_envs: int = 1) -> None:
        from antmarch.agents.team import ScriptedAgents

        if not isinstance(n_envs, int | np.integer) or isinstance(n_envs, bool) or n_envs < 1:
            raise InputError(f"n_envs must be a positive integer, got {n_envs!r}")
        self.envs = [env_fn() for _ in range(int(n_envs))]
        first = self.envs[0]
        raw = first.unwrapped
        if not hasattr(raw, "step_arrays"):
            raise InputError(f"env_fn: {type(raw).__name__} has no step_arrays(); an antmarch env is needed")
        self.exposed = list(first.possible_agents)
        self.k = len(self.exposed)
        self._wrapped = isinstance(first, ScriptedAgents)
        names = list(raw.possible_agents)
        row = {a: i for i, a in enumerate(names)}
        self._exposed_rows = np.array([row[a] for a in self.exposed], dtype=np.int64)
        self._is_exposed = np.zeros(len(names), dtype=bool)
        self._is_exposed[self._exposed_rows] = True
        self._slot_of = np.full(len(names), -1, dtype=np.int64)
        self._slot_of[self._exposed_rows] = np.arange(self.k)
        obs_space = first.observation_space(self.exposed[0])
        act_space = first.action_space(self.exposed[0])
        super().__init__(int(n_envs) * self.k, obs_space, act_space)
        self._continuous = act_space.shape == (2,)
        self._seeds: list[int | None] = [None] * int(n_envs)
        self._live_obs: list[np.ndarray] = [np.zeros((0,))] * int(n_envs)
        self._actions: np.ndarray | None = None
        self._zero_obs = np.zeros(obs_space.shape, dtype=np.float32)
        self._returns = np.zeros((int(n_envs), self.k))
        self._lengths = np.zeros(int(n_envs), dtype=np.int64)
        self._success_code = raw.outcomes[0][1]

    # -- one copy ---------------------------------------------------------------------------------
    def _reset_copy(self, i: int, seed: int | None) -> np.ndarray:
        env = self.envs[i]
        obs, _ = env.reset(seed=seed)
        raw = env.unwrapped
        if self._wrapped:
            self._live_obs[i] = np.stack([env._obs[a] for a in raw.agents])
        else:
            self._live_obs[i] = np.stack([obs[a] for a in raw.agents])
        return self._slots(i)

    def _slots(self, i: int) -> np.ndarray:
        """(k, D) observations of copy ``i``'s exposed slots; zeros for those that left."""
        raw = self.envs[i].unwrapped
        out = np.zeros((self.k, *self.observation_space.shape), dtype=np.float32)
        live = raw.live_indices
        mine = self._is_exposed[live]
        out[self._slot_of[live[mine]]] = self._live_obs[i][mine]
        return out

    def _step_copy(self, i: int, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool]:
        env = self.envs[i]
        raw = env.unwrapped
        live = raw.live_indices.copy()
        mine = self._is_exposed[live]
        n = len(live)
        full = np.zeros((n, 2), dtype=np.float32) if self._continuous else np.zeros(n, dtype=np.int64)
        full[mine] = actions[self._slot_of[live[mine]]]
        if self._wrapped and not mine.all():
            names = raw.agents
            scripted = [names[j] for j in np.flatnonzero(~mine)]
            obs_of = dict(zip(names, self._live_obs[i]))
            acts = env.team.actions(obs_of, scripted)
            full[~mine] = np.asarray([acts[a] for a in scripted], dtype=full.dtype).reshape(full[~mine].shape)
        obs, rewards, terms, truncated = raw.step_arrays(full)
        slot_rewards = np.zeros(self.k, dtype=np.float32)
        slot_rewards[self._slot_of[live[mine]]] = rewards[mine]
        slot_obs = np.zeros((self.k, *self.observation_space.shape), dtype=np.float32)
        slot_obs[self._slot_of[live[mine]]] = obs[mine]
        self._live_obs[i] = obs[~terms] if not truncated else obs[:0]
        if self._wrapped:
            env._set_agents()  # keep the wrapper's view of its agents in step
        over = truncated or not self._is_exposed[raw.live_indices].any()
        return slot_obs, slot_rewards, over, bool(truncated)

    # -- the VecEnv API ---------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        out = [self._reset_copy(i, self._seeds[i]) for i in range(len(self.envs))]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._seeds = [None] * len(self.envs)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return np.concatenate(out)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        actions = self._actions
        k = self.k
        obs_out, rew_out, done_out, infos = [], [], [], []
        for i in range(len(self.envs)):
            slot_obs, rewards, over, truncated = self._step_copy(i, actions[i * k : (i + 1) * k])
            self._returns[i] += rewards
            self._lengths[i] += 1
            info = [{} for _ in range(k)]
            if over:
                self._episode_end(i, info, slot_obs, truncated)
                slot_obs = self._reset_copy(i, None)
            obs_out.append(slot_obs)
            rew_out.append(rewards)
            done_out.append(np.full(k, over))
            infos.extend(info)
        return np.concatenate(obs_out), np.concatenate(rew_out), np.concatenate(done_out), infos

    def _episode_end(self, i: int, info: list[dict], slot_obs: np.ndarray, truncated: bool) -> None:
        status = self.envs[i].unwrapped.status
        success = status[self._exposed_rows] == self._success_code
        copy_pct = 100.0 * float(np.mean(status == self._success_code))
        length = int(self._lengths[i])
        for slot in range(self.k):
            info[slot].update(
                terminal_observation=slot_obs[slot],
                **{"TimeLimit.truncated": truncated},
                episode={"r": float(self._returns[i, slot]), "l": length},
                is_success=bool(success[slot]),
                copy_success_pct=copy_pct,
            )
        self._returns[i] = 0.0
        self._lengths[i] = 0

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seeds = [None if seed is None else int(seed) + i for i in range(len(self.envs))]
        return [s for s in self._seeds for _ in range(self.k)]

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.envs[i // self.k], attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for i in {i // self.k for i in self._indices(indices)}:
            setattr(self.envs[i], attr_name, value)

    def _copies(self) -> list[Any]:
        return self.envs


class BatchedVecEnv(_SlotMethods, VecEnv):
    """SB3 ``VecEnv`` of ``n_envs`` copies of env ``name`` on the batched API (see the module).

    name: an env's versioned module, as :mod:`antmarch.envs.vector` takes it (``EnvSpec.module_name``);
        env_kwargs: the env's own.
    scripted: None (every agent is a slot), or a function returning a fresh ``{pattern: policy}``
        for one copy; those agents are driven by the policies, the rest are slots.
    policy_seed: the policies' seed when a reset gets none (as ``ScriptedAgents(seed=...)``).
    threads: the batch's threads (see :mod:`antmarch.envs.vector`); fused: let the batch step copies in one
        kernel call where it can (False for episodes that reset with options, which it does not take).
    """

    def __init__(
        self,
        name: str,
        n_envs: int = 1,
        scripted: Callable[[], Any] | None = None,
        policy_seed: int | None = 0,
        threads: int | None = None,
        fused: bool = True,
        **env_kwargs: Any,
    ) -> None:
        from antmarch.agents.team import Team
        from antmarch.envs.vector import VectorEnv

        if scripted is not None and not callable(scripted):
            raise InputError(f"scripted: expected a function returning {{pattern: policy}}, got {scripted!r}")
        self.vector = VectorEnv(name, n_envs, threads=threads, fused=fused, **env_kwargs)
        vec = self.vector
        self.teams = [Team(scripted()) for _ in range(vec.num_envs)] if scripted is not None else []
        names = vec.possible_agents
        covered = np.array([bool(self.teams) and self.teams[0].covers(a) for a in names], dtype=bool)
        self.exposed = [a for a, c in zip(names, covered) if not c]
        if not self.exposed:
            raise InputError(
                f"scripted: the patterns {self.teams[0].patterns} cover every agent; none is left"
            )
        self.k = len(self.exposed)
        self._exposed_rows = np.flatnonzero(~covered)
        self._scripted_rows = np.flatnonzero(covered)
        # the slots' columns of the batch's arrays: all of them (a view, not a copy) without scripted agents
        self._slot_cols = slice(None) if self.k == vec.num_agents else self._exposed_rows
        super().__init__(vec.num_envs * self.k, vec.observation_space, vec.action_space)
        self._policy_seed = policy_seed
        self._episodes = np.zeros(vec.num_envs, dtype=np.int64)
        self._seed: int | None = None
        shape = (vec.num_envs, vec.num_agents, 2) if vec.continuous else (vec.num_envs, vec.num_agents)
        self._full = np.zeros(shape, dtype=np.float32 if vec.continuous else np.int64)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros((vec.num_envs, self.k))
        self._lengths = np.zeros(vec.num_envs, dtype=np.int64)
        self._success_code = vec.envs[0].outcomes[0][1]

    def _reset_team(self, i: int, seed: int | None) -> None:
        if not self.teams:
            return
        if seed is not None:
            policy_seed = seed
        else:
            policy_seed = None if self._policy_seed is None else self._policy_seed + int(self._episodes[i])
        self._episodes[i] += 1
        self.teams[i].reset(self.vector.envs[i], seed=policy_seed)

    # -- the VecEnv API ---------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        obs, infos = self.vector.reset(seed=self._seed)
        for i, s in enumerate(infos["seeds"]):
            self._reset_team(i, s)
        self._seed = None
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs[:, self._exposed_rows].reshape(self.num_envs, *self.observation_space.shape)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def _scripted_actions(self) -> None:
        """The scripted agents' actions of every copy into ``_full`` (their policies, per copy)."""
        vec = self.vector
        rows = self._scripted_rows
        names = vec.possible_agents
        for i, team in enumerate(self.teams):
            live = rows[vec.alive[i, rows]]
            if not len(live):
                continue
            agents = [names[j] for j in live]
            acts = team.actions(dict(zip(agents, vec.obs[i, live])), agents)
            self._full[i, live] = np.asarray([acts[a] for a in agents]).reshape(self._full[i, live].shape)

    def step_wait(self):
        vec = self.vector
        e, k = vec.num_envs, self.k
        full = self._full
        actions = self._actions
        if self.teams or k != vec.num_agents or actions.dtype != full.dtype:
            full[:, self._slot_cols] = actions.reshape(e, k, *full.shape[2:])
            if self.teams:
                self._scripted_actions()
            actions = full
        else:  # every agent a slot, in order, already in the dtype of the actions' space
            actions = actions.reshape(full.shape)
        obs, rewards, _, truncs, alive = vec.step(actions)
        slot_obs, slot_rewards, dones, over, n_over = _slot_results(
            obs, rewards, alive, vec.ended, self._exposed_rows, self._returns, self._lengths
        )
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        if n_over:
            # a copy's episode ends for the slots when its last exposed agent has gone
            by_copy = slot_obs.reshape(e, k, -1)
            for i in np.flatnonzero(over):
                if vec.ended[i]:
                    last_obs = vec.final_obs[i, self._exposed_rows]
                    status = vec.final_status[i]
                else:  # scripted agents still walking: the copy is reset for the slots' sake
                    last_obs = by_copy[i].copy()
                    status = vec.envs[i].status.copy()
                    vec.reset_copy(i, None)
                    by_copy[i] = vec.obs[i, self._exposed_rows]
                self._reset_team(i, None)
                self._episode_end(i, infos[i * k : (i + 1) * k], last_obs, bool(truncs[i].any()), status)
        return slot_obs, slot_rewards, dones, infos

    def _episode_end(self, i: int, info: list[dict], last_obs, truncated: bool, status: np.ndarray) -> None:
        success = status[self._exposed_rows] == self._success_code
        copy_pct = 100.0 * float(np.mean(status == self._success_code))
        length = int(self._lengths[i])
        for slot in range(self.k):
            info[slot].update(
                terminal_observation=np.array(last_obs[slot]),
                **{"TimeLimit.truncated": truncated},
                episode={"r": float(self._returns[i, slot]), "l": length},
                is_success=bool(success[slot]),
                copy_success_pct=copy_pct,
            )
        self._returns[i] = 0.0
        self._lengths[i] = 0

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = None if seed is None else int(seed)
        seeds = [None if seed is None else int(seed) + i for i in range(self.vector.num_envs)]
        return [s for s in seeds for _ in range(self.k)]

    def close(self) -> None:
        self.vector.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.vector.envs[i // self.k], attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for i in {i // self.k for i in self._indices(indices)}:
            setattr(self.vector.envs[i], attr_name, value)

    def _copies(self) -> list[Any]:
        return self.vector.envs
