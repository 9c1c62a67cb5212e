"""PPO with one policy shared by the agents of a PettingZoo ParallelEnv (extra ``rl``).

Training runs the canonical PettingZoo path: SuperSuit ``black_death_v3`` (agents that finish
early keep a zero observation and zero reward until the episode ends), then
``pettingzoo_env_to_vec_env_v1`` (every agent is one slot of a vector env), then
``concat_vec_envs_v1`` (``n_envs`` copies side by side), then Stable-Baselines3 PPO
(:func:`make_vec_env`, :func:`train_ppo`). To train only some agents, pass an ``env_fn`` whose
env drives the others itself (a scripted-agents wrapper); every agent the env exposes shares
the one policy. ``PPOPolicy(path)`` plays a saved model: ``act(agent, observation, env) ->
action`` in the env's action space, and ``act_batch(agents, observations)`` for many agents in
one forward pass.

torch runs one thread: on machines with few cores, more threads make small MLPs far slower
(the threads contend for the cores the envs need).
"""

from __future__ import annotations

import inspect
import json
import math
import os
import time
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from pettingzoo.utils.env import ParallelEnv

from antmarch.agents.output.files import atomic_output
from antmarch.planners.errors import InputError, MissingExtraError, MissingFileError

METADATA_NAME = "antmarch.json"  # training record stored inside the SB3 zip; SB3's loader ignores it
_RESERVED_PPO_KWARGS = {
    "policy": "the policy= argument",
    "env": "env_fn",
    "seed": "the seed= argument",
    "device": "nothing: training runs on the CPU",
    "_init_setup_model": "nothing",
}


def _require_rl():
    """Import SB3, SuperSuit and torch, or say which extra installs them."""
    try:
        import stable_baselines3
        import supersuit
        import torch
    except ImportError as exc:
        raise MissingExtraError(
            f"antmarch.agents.rl.sb3 needs the 'rl' extra (stable-baselines3, supersuit, CPU torch), "
            f"missing {exc.name!r}: pip install torch==2.13.0 'antmarch[rl]'"
        ) from exc
    torch.set_num_threads(1)
    return stable_baselines3, supersuit, torch


def _check_parallel_env(env: Any) -> ParallelEnv:
    if not isinstance(env, ParallelEnv):
        raise InputError(f"env_fn must return a pettingzoo ParallelEnv, got {type(env).__name__}")
    agents = list(env.possible_agents)
    if not agents:
        raise InputError("env_fn's env has no possible_agents to train")
    obs_space = env.observation_space(agents[0])
    act_space = env.action_space(agents[0])
    if not isinstance(obs_space, gymnasium.spaces.Box):
        raise InputError(f"observation_space({agents[0]!r}) must be a Box for PPO here, got {obs_space}")
    if not isinstance(act_space, gymnasium.spaces.Box | gymnasium.spaces.Discrete):
        raise InputError(f"action_space({agents[0]!r}) must be a Box or Discrete, got {act_space}")
    if isinstance(act_space, gymnasium.spaces.Discrete) and act_space.start != 0:
        # SB3 emits 0..n-1 and hands it to the env unshifted.
        raise InputError(f"action_space({agents[0]!r}) = {act_space} must start at 0 for SB3")
    for agent in agents[1:]:
        # One shared policy needs one observation and action space for all agents.
        if env.observation_space(agent) != obs_space:
            raise InputError(
                f"observation_space({agent!r}) = {env.observation_space(agent)} differs from "
                f"observation_space({agents[0]!r}) = {obs_space}; a shared policy needs one space"
            )
        if env.action_space(agent) != act_space:
            raise InputError(
                f"action_space({agent!r}) = {env.action_space(agent)} differs from "
                f"action_space({agents[0]!r}) = {act_space}; a shared policy needs one space"
            )
    return env


def make_vec_env(env_fn: Callable[[], ParallelEnv], n_envs: int = 1, num_cpus: int = 0):
    """The SB3 vector env of ``n_envs`` copies of ``env_fn()``, one slot per possible agent.

    SuperSuit's recipe as PettingZoo's SB3 tutorial writes it (``black_death_v3``,
    ``pettingzoo_env_to_vec_env_v1``, ``concat_vec_envs_v1``), for any exposure (every agent, or a
    :class:`~antmarch.agents.team.ScriptedAgents` env exposing the leaders or the followers);
    ``num_cpus`` > 0 runs the copies in that many processes. The copies are pickled from one env
    (SuperSuit's way), so the env must pickle. It adds the one thing SuperSuit's vector env lacks
    for SB3, ``seed()``, so that ``PPO(policy, vec_env, seed=...)`` works (SB3 calls
    ``env.seed(seed)``; the seeds reach the env copies at the next reset, copy ``i`` getting
    ``seed + i``).

    Notes on the libraries, as installed (stable-baselines3 2.x, SuperSuit 3.11, gymnasium 1.x):

    - SuperSuit 3.11's ``black_death_v3`` ends an episode only when every agent it is handed is
      terminated *and* truncated, which no env does; so, with every PettingZoo env, it ends an
      episode one step late, by stepping the env once more after its last agent has gone. The envs
      answer that step with five empty dicts and move nothing (a ``ScriptedAgents`` env with no
      exposed agent left does not move its scripted agents either), and the vector env reports the
      episode's end on that step, with zero reward.
    """
    _check_count("n_envs", n_envs)
    if not isinstance(num_cpus, int | np.integer) or isinstance(num_cpus, bool) or num_cpus < 0:
        raise InputError(f"num_cpus must be a non-negative integer, got {num_cpus!r}")
    return _vectorise(_check_parallel_env(env_fn()), n_envs, int(num_cpus))


def _vectorise(env: ParallelEnv, n_envs: int, num_cpus: int = 0):
    _, ss, _ = _require_rl()
    vec = ss.pettingzoo_env_to_vec_env_v1(ss.black_death_v3(env))
    vec = ss.concat_vec_envs_v1(vec, n_envs, num_cpus=num_cpus, base_class="gymnasium")
    return _seedable_sb3_vec_env()(vec)


def _seedable_sb3_vec_env():
    """SuperSuit's SB3 wrapper with the ``seed()`` that SB3's ``PPO(seed=...)`` calls."""
    global _SeedableVecEnv
    if _SeedableVecEnv is None:
        from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

        class SeedableVecEnv(SB3VecEnvWrapper):
            """SuperSuit's SB3 vector env; ``seed(s)`` seeds copy ``i`` with ``s + i`` at the next reset."""

            _pending_seed: int | None = None

            def seed(self, seed: int | None = None) -> list[int | None]:
                self._pending_seed = None if seed is None else int(seed)
                return [None if seed is None else int(seed) + i for i in range(self.num_envs)]

            def reset(self, seed: int | None = None, options: dict | None = None):
                if seed is None:
                    seed, self._pending_seed = self._pending_seed, None
                observations, self.reset_infos = self.venv.reset(seed=seed, options=options)
                return observations

        SeedableVecEnv.__module__ = __name__
        _SeedableVecEnv = SeedableVecEnv
    return _SeedableVecEnv


_SeedableVecEnv: Any = None


def _check_count(name: str, value: Any) -> None:
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")


def _check_seed(seed: Any) -> None:
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")


def default_ppo_kwargs(num_slots: int, rollout: int = 2048, minibatches: int = 8) -> dict[str, int]:
    """``n_steps`` and ``batch_size`` for ``num_slots`` agent slots (agents x env copies).

    SB3's default of 2048 steps per slot would make a 1000-agent rollout 2M samples; instead a
    rollout holds about ``rollout`` samples (at least 16 steps per slot), split into
    ``minibatches`` equal minibatches.
    """
    n_steps = max(16, math.ceil(rollout / num_slots))
    n_steps = 8 * math.ceil(n_steps / 8)  # keeps the rollout divisible into 8 equal minibatches
    return {"n_steps": n_steps, "batch_size": n_steps * num_slots // minibatches}


def _resolve_ppo_kwargs(ppo_cls, num_slots: int, ppo_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    user = dict(ppo_kwargs or {})
    allowed = set(inspect.signature(ppo_cls.__init__).parameters) - {"self"}
    for key in user:
        if key in _RESERVED_PPO_KWARGS:
            raise InputError(f"ppo_kwargs[{key!r}] is not allowed here; use {_RESERVED_PPO_KWARGS[key]}")
        if key not in allowed:
            raise InputError(f"ppo_kwargs[{key!r}] is not a PPO argument; PPO takes {sorted(allowed)}")
    kwargs = default_ppo_kwargs(num_slots)
    if "n_steps" in user and "batch_size" not in user:
        kwargs["batch_size"] = max(1, int(user["n_steps"]) * num_slots // 8)
    kwargs.update(user)
    return kwargs


def _save_atomically(model, save_path: Path, metadata: dict[str, Any]) -> Path:
    with atomic_output(save_path) as tmp:
        with open(tmp, "wb") as fh:
            model.save(fh)
        with zipfile.ZipFile(tmp, mode="a") as archive:
            archive.writestr(METADATA_NAME, json.dumps(metadata, indent=2))
    return save_path


def train_ppo(
    env_fn: Callable[[], ParallelEnv],
    *,
    total_timesteps: int,
    seed: int,
    save_path: str | os.PathLike,
    n_envs: int = 1,
    ppo_kwargs: Mapping[str, Any] | None = None,
    policy: str = "MlpPolicy",
    verbose: int = 0,
) -> Path:
    """Train one PPO policy shared by every agent that ``env_fn()``'s env exposes, and save it.

    env_fn: builds the ParallelEnv (picklable; all agents with the same Box observation space and
        the same Box or Discrete action space).
    total_timesteps: agent-steps to train for (every agent slot's step counts once); SB3 rounds
        up to whole rollouts.
    seed: seeds torch, numpy and the env copies (copy ``i`` resets with ``seed + i``).
    save_path: the model zip, written atomically (temp file in the same folder, then rename).
    n_envs: env copies run side by side; the vector env has ``n_envs x len(possible_agents)`` slots.
    ppo_kwargs: extra PPO arguments; ``n_steps`` and ``batch_size`` default to
        ``default_ppo_kwargs(slots)``.

    Returns the path written. The zip also holds ``antmarch.json``: seed, timesteps, agents,
    spaces, wall time and agent-steps/s of the training.
    """
    sb3, _, _ = _require_rl()
    _check_count("total_timesteps", total_timesteps)
    _check_seed(seed)
    _check_count("n_envs", n_envs)
    save_path = Path(save_path)
    if save_path.is_dir():
        raise InputError(f"save_path {str(save_path)!r} is a directory; give the model file's path")
    env = _check_parallel_env(env_fn())
    agents = list(env.possible_agents)
    obs_space, act_space = env.observation_space(agents[0]), env.action_space(agents[0])

    vec_env = _vectorise(env, n_envs)
    try:
        kwargs = _resolve_ppo_kwargs(sb3.PPO, vec_env.num_envs, ppo_kwargs)
        model = sb3.PPO(policy, vec_env, seed=int(seed), device="cpu", verbose=verbose, **kwargs)
        start = time.perf_counter()
        model.learn(total_timesteps=int(total_timesteps))
        elapsed = time.perf_counter() - start
    finally:
        vec_env.close()
    metadata = {
        "format": 1,
        "seed": int(seed),
        "total_timesteps": int(total_timesteps),
        "num_timesteps": int(model.num_timesteps),
        "n_envs": int(n_envs),
        "agents": agents,
        "observation_shape": list(obs_space.shape),
        "action_space": repr(act_space),
        "policy": policy,
        "ppo_kwargs": {k: v for k, v in kwargs.items() if isinstance(v, int | float | str | bool)},
        "train_seconds": elapsed,
        "agent_steps_per_s": model.num_timesteps / elapsed if elapsed > 0 else None,
    }
    return _save_atomically(model, save_path, metadata)


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The training record ``train_ppo`` stored in a model zip ({} for a plain SB3 zip)."""
    if not Path(path).is_file():
        raise MissingFileError(f"PPO model file not found: {str(path)!r}")
    with zipfile.ZipFile(path) as archive:
        if METADATA_NAME not in archive.namelist():
            return {}
        return json.loads(archive.read(METADATA_NAME))


class PPOPolicy:
    """Plays a saved PPO model for any agent whose observations match the model's.

    ``deterministic=True`` plays the distribution's mode. With ``deterministic=False`` actions are
    sampled from a torch generator owned by this policy and seeded by ``reset(seed=...)``, so
    rollouts repeat exactly. The policy pickles as (path, deterministic): a worker process reloads
    the model from the same path.
    """

    def __init__(self, path: str | os.PathLike, deterministic: bool = True) -> None:
        sb3, _, torch = _require_rl()
        self.path = Path(path)
        if not self.path.is_file():
            raise MissingFileError(f"PPO model file not found: {str(self.path)!r}")
        self.deterministic = bool(deterministic)
        try:
            self.model = sb3.PPO.load(self.path, device="cpu")
        except (zipfile.BadZipFile, KeyError, ValueError) as exc:
            raise InputError(f"{str(self.path)!r} is not a saved PPO model: {exc}") from exc
        self.model.policy.set_training_mode(False)
        self.observation_space = self.model.observation_space
        self.action_space = self.model.action_space
        if not isinstance(self.action_space, gymnasium.spaces.Box | gymnasium.spaces.Discrete):
            raise InputError(f"{str(self.path)!r}: action space {self.action_space} is not Box or Discrete")
        self.metadata = read_metadata(self.path)
        self._torch = torch
        self._generator = torch.Generator().manual_seed(0)

    def __reduce__(self):
        return (self.__class__, (self.path, self.deterministic))

    def __repr__(self) -> str:
        return f"PPOPolicy({str(self.path)!r}, deterministic={self.deterministic})"

    def reset(self, env: Any = None, seed: int | None = None) -> None:
        """Start an episode; ``seed`` reseeds the sampling generator (stochastic play only)."""
        if seed is not None:
            _check_seed(seed)
            self._generator.manual_seed(int(seed))

    def _check_obs(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray:
        obs = np.asarray(observations, dtype=np.float32)
        shape = self.observation_space.shape
        if obs.shape != (len(agents), *shape):
            raise InputError(
                f"observations for {list(agents)[:3]}{'...' if len(agents) > 3 else ''} have shape "
                f"{np.shape(observations)}, the model expects {(len(agents), *shape)}"
            )
        bad = ~np.isfinite(obs).reshape(len(agents), -1).all(axis=1)
        if bad.any():
            raise InputError(f"observation of agent {agents[int(np.argmax(bad))]!r} holds NaN or inf")
        return obs

    def act_batch(self, agents: Sequence[str], observations: np.ndarray) -> np.ndarray:
        """Actions for ``agents`` from their stacked observations ``(n, *obs_shape)``, one forward pass.

        Box actions come back as float32 ``(n, *shape)``, clipped to the space like SB3's
        ``predict``; Discrete actions as int64 ``(n,)``.
        """
        agents = list(agents)
        obs = self._check_obs(agents, observations)
        torch = self._torch
        policy = self.model.policy
        with torch.no_grad():
            obs_t, _ = policy.obs_to_tensor(obs)
            dist = policy.get_distribution(obs_t)
            if self.deterministic:
                actions = dist.get_actions(deterministic=True)
            elif isinstance(self.action_space, gymnasium.spaces.Discrete):
                probs = dist.distribution.probs
                actions = torch.multinomial(probs, 1, generator=self._generator).squeeze(-1)
            else:
                normal = dist.distribution
                noise = torch.randn(normal.loc.shape, generator=self._generator, dtype=normal.loc.dtype)
                actions = normal.loc + normal.scale * noise
        actions = actions.cpu().numpy()
        if isinstance(self.action_space, gymnasium.spaces.Discrete):
            return actions.astype(np.int64).reshape(len(agents))
        actions = actions.reshape(len(agents), *self.action_space.shape)
        # The Gaussian is unbounded; the env's Box is not (what SB3's predict does too).
        return np.clip(actions, self.action_space.low, self.action_space.high).astype(np.float32)

    def act(self, agent: str, observation: np.ndarray, env: Any = None) -> np.ndarray | int:
        """The action of one agent: a float32 array for a Box space, an int for Discrete."""
        action = self.act_batch([agent], np.asarray(observation)[None])[0]
        if isinstance(self.action_space, gymnasium.spaces.Discrete):
            return int(action)
        return action

    __call__ = act
