"""antmarch.agents.rl: adapters between the envs and the RL libraries (extra ``rl``).

- :mod:`antmarch.agents.rl.sb3`: Stable-Baselines3 PPO through SuperSuit (:func:`train_ppo`,
  :func:`make_vec_env`) and :class:`PPOPolicy`, which plays a saved model back.
- :mod:`antmarch.agents.rl.vec_env`: :class:`ArrayVecEnv`, the native SB3 vector env over ``step_arrays``,
  and :class:`BatchedVecEnv`, the same on the batched API (:mod:`antmarch.envs.vector`).
- :mod:`antmarch.agents.rl.torchrl_env`: :class:`BatchedTorchEnv`, a TorchRL ``EnvBase`` with
  ``batch_size [num_envs]`` on the batched API (imported on its own: it needs TorchRL).
- :mod:`antmarch.agents.rl.train`: :func:`train_leaders`, PPO for the station's leaders (followers
  scripted) through the batched SB3 vector env, with a learning curve, checkpoints and resume.
- :mod:`antmarch.agents.rl.bench_paths`: :func:`time_paths`, SB3 through SuperSuit and natively, timed.
- :mod:`antmarch.agents.rl.benchmarl_task`: :class:`AntmarchTask`, the BenchMARL task of both envs
  (imported on its own: it needs BenchMARL).

RLlib (``ParallelPettingZooEnv``) and TorchRL (``PettingZooWrapper(env, use_mask=True)``) take
the envs as they are; see examples/rllib_ppo.py and examples/torchrl_benchmarl.py.
"""

from antmarch.agents.rl.sb3 import PPOPolicy, make_vec_env, read_metadata, train_ppo

__all__ = ["PPOPolicy", "make_vec_env", "read_metadata", "train_ppo"]
