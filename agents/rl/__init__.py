"""antmarch.agents.rl: adapters between the envs and the RL libraries (extra ``rl``).

- :mod:`antmarch.agents.rl.sb3`: Stable-Baselines3 PPO through SuperSuit (:func:`train_ppo`,
  :func:`make_vec_env`) and :class:`PPOPolicy`, which plays a saved model back.
"""

from antmarch.agents.rl.sb3 import PPOPolicy, make_vec_env, read_metadata, train_ppo

__all__ = ["PPOPolicy", "make_vec_env", "read_metadata", "train_ppo"]
