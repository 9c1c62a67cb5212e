"""A TorchRL batched env on the batched API (TorchRL, extra ``rl``).

:class:`BatchedTorchEnv` is a TorchRL ``EnvBase`` with ``batch_size [num_envs]`` over
:mod:`antmarch.envs.vector`: one ``step`` steps every copy in one call. Its keys, as TorchRL's
multi-agent envs lay them out (one group, ``"agents"``, of every agent of ``possible_agents``):

- ``("agents", "observation")`` ``(num_envs, num_agents, obs_dim)`` float32;
- ``("agents", "action")`` ``(num_envs, num_agents, 2)`` in [-1, 1], or ``(num_envs, num_agents)``
  integers of Discrete(9) with ``continuous_actions=False``;
- ``("agents", "reward")``, ``("agents", "terminated")``, ``("agents", "truncated")``,
  ``("agents", "done")`` ``(num_envs, num_agents, 1)``;
- ``("agents", "mask")`` ``(num_envs, num_agents)`` bool: the agents still in the copy (whose next
  action is used); the others have zero observation and reward;
- ``"terminated"``, ``"truncated"``, ``"done"`` ``(num_envs, 1)``: the copy's episode ended (no agent
  left: all finished, or the time limit).

Resets follow TorchRL's rule: a copy whose ``done`` is set is reset by the next ``reset`` with a
``"_reset"`` mask (which ``rollout`` and the collectors send). The batch itself resets such a copy
on the step that ended it (its same-step autoreset), so that ``reset`` hands out the observation
already made, and a copy's episodes are those of a separate env reset with ``seed + i`` and then
``reset()``. ``set_seed(s)`` seeds the next full reset (copy ``i`` with ``s + i``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    import torch
    from tensordict import TensorDict, TensorDictBase
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError(
        f"antmarch.agents.rl.torchrl_env needs TorchRL (extra 'rl'), missing {exc.name!r}: "
        "pip install torch==2.13.0 'antmarch[rl]'"
    ) from exc

from antmarch.envs.vector import VectorEnv

__all__ = ["BatchedTorchEnv"]


class BatchedTorchEnv(EnvBase):
    """TorchRL ``EnvBase`` of ``num_envs`` copies of env ``name`` (see the module docstring)."""

    def __init__(self, name: str, num_envs: int, threads: int | None = None, **env_kwargs: Any) -> None:
        self.vector = VectorEnv(name, num_envs, threads=threads, **env_kwargs)
        vec = self.vector
        e, n, d = vec.num_envs, vec.num_agents, vec.obs_dim
        super().__init__(batch_size=torch.Size([e]), device="cpu")
        self.possible_agents = list(vec.possible_agents)
        low = torch.as_tensor(vec.observation_space.low).expand(e, n, d)
        high = torch.as_tensor(vec.observation_space.high).expand(e, n, d)
        flag = Categorical(2, (e, n, 1), dtype=torch.bool)
        self.observation_spec = Composite(
            agents=Composite(
                observation=Bounded(low, high, (e, n, d), dtype=torch.float32),
                mask=Categorical(2, (e, n), dtype=torch.bool),
                shape=(e, n),
            ),
            shape=(e,),
        )
        if vec.continuous:
            action = Bounded(-1.0, 1.0, (e, n, 2), dtype=torch.float32)
        else:
            action = Categorical(9, (e, n), dtype=torch.int64)
        self.action_spec = Composite(agents=Composite(action=action, shape=(e, n)), shape=(e,))
        self.reward_spec = Composite(
            agents=Composite(reward=Unbounded((e, n, 1), dtype=torch.float32), shape=(e, n)), shape=(e,)
        )
        copy_flag = Categorical(2, (e, 1), dtype=torch.bool)
        self.done_spec = Composite(
            done=copy_flag.clone(),
            terminated=copy_flag.clone(),
            truncated=copy_flag.clone(),
            agents=Composite(
                done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(e, n)
            ),
            shape=(e,),
        )
        self._seed: int | None = None
        self._started = False
        self._pending = np.zeros(e, dtype=np.bool_)  # copies the batch reset on the step that ended them

    def _set_seed(self, seed: int | None) -> None:
        self._seed = None if seed is None else int(seed)

    def _out(self, obs: np.ndarray, alive: np.ndarray) -> TensorDict:
        e, n = self.vector.num_envs, self.vector.num_agents
        none = torch.zeros((e, n, 1), dtype=torch.bool)
        return TensorDict(
            {
                "agents": TensorDict(
                    {
                        "observation": torch.from_numpy(obs.copy()),
                        "mask": torch.from_numpy(alive.copy()),
                        "done": none,
                        "terminated": none.clone(),
                        "truncated": none.clone(),
                    },
                    batch_size=(e, n),
                ),
                "done": torch.zeros((e, 1), dtype=torch.bool),
                "terminated": torch.zeros((e, 1), dtype=torch.bool),
                "truncated": torch.zeros((e, 1), dtype=torch.bool),
            },
            batch_size=(e,),
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDict:
        vec = self.vector
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or not self._started:
            vec.reset(seed=self._seed)
            self._seed = None
            self._started = True
            self._pending[:] = False
        else:
            for i in np.flatnonzero(mask.reshape(vec.num_envs, -1).any(dim=1).numpy()):
                if not self._pending[i]:  # a copy still in its episode: reset it now
                    vec.reset_copy(int(i))
                self._pending[i] = False
        return self._out(vec.obs, vec.alive)

    def _step(self, tensordict: TensorDictBase) -> TensorDict:
        vec = self.vector
        action = tensordict.get(("agents", "action")).numpy()
        obs, rewards, terms, truncs, alive = vec.step(action)
        ended = vec.ended
        # only the reset right after this step hands out the new episodes the batch already began
        self._pending[:] = ended
        next_obs = obs.copy()
        next_alive = alive.copy()
        if ended.any():  # the episode's last observation; the new episode waits for reset
            next_obs[ended] = vec.final_obs[ended]
            next_alive[ended] = False
        e, n = vec.num_envs, vec.num_agents
        term = torch.from_numpy(terms.copy()).unsqueeze(-1)
        trunc = torch.from_numpy(truncs.copy()).unsqueeze(-1)
        copy_trunc = torch.from_numpy(ended & truncs.any(axis=1)).unsqueeze(-1)
        copy_done = torch.from_numpy(ended.copy()).unsqueeze(-1)
        return TensorDict(
            {
                "agents": TensorDict(
                    {
                        "observation": torch.from_numpy(next_obs),
                        "mask": torch.from_numpy(next_alive),
                        "reward": torch.from_numpy(rewards.astype(np.float32)).unsqueeze(-1),
                        "terminated": term,
                        "truncated": trunc,
                        "done": term | trunc,
                    },
                    batch_size=(e, n),
                ),
                "done": copy_done,
                "terminated": copy_done & ~copy_trunc,
                "truncated": copy_trunc,
            },
            batch_size=(e,),
        )

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.vector.close()
        super().close(raise_if_closed=raise_if_closed)
