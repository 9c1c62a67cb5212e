"""BenchMARL tasks of the antmarch envs (BenchMARL and TorchRL, extra ``rl``).

BenchMARL runs an env it does not ship through a :class:`benchmarl.environments.TaskClass`;
:class:`AntmarchTask` is that class for every registered env (its spec's ``benchmarl`` name), built on
BenchMARL's own PettingZoo task (the same specs: ``observation``, ``info`` and ``state`` per group), with the env made through TorchRL's ``PettingZooWrapper`` with masks
(agents leave the env early)::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from antmarch.agents.rl.benchmarl_task import AntmarchTask

    task = AntmarchTask.of("evacuation", n_groups=1, n_followers=3, max_cycles=100)
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

``config`` holds the env's keyword arguments; ``max_cycles`` is the episode length BenchMARL
is told. The groups are ``leader`` (every leader) and ``follower_<g>`` (group g's followers):
TorchRL groups agents by the name before the last underscore.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from antmarch.envs.registry import EnvSpec, registered
from antmarch.envs.registry import get as get_spec
from antmarch.planners.errors import InputError

try:
    from benchmarl.environments.pettingzoo.common import PettingZooClass
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError(
        f"antmarch.agents.rl.benchmarl_task needs BenchMARL and TorchRL (extra 'rl'), missing {exc.name!r}: "
        "pip install torch==2.13.0 'antmarch[rl]'"
    ) from exc

__all__ = ["AntmarchTask"]


def _spec_of_task(name: str) -> EnvSpec:
    """The registered env whose BenchMARL task name (``EnvSpec.benchmarl``) is ``name``."""
    specs = [s for s in registered() if s.benchmarl is not None]
    for spec in specs:
        if spec.benchmarl == name:
            return spec
    raise InputError(f"name: expected one of {sorted(s.benchmarl for s in specs)}, got {name!r}")


class AntmarchTask(PettingZooClass):
    """A BenchMARL task: ``name`` is an env spec's ``benchmarl`` name (``"EVACUATION"``), ``config`` the env's kwargs."""

    def __init__(self, name: str, config: dict[str, Any] | None = None) -> None:
        self._spec = _spec_of_task(name)
        config = dict(config or {})
        config.setdefault("max_cycles", 3000)
        super().__init__(name=name, config=config)
        self._make_env(config).close()  # a bad argument fails here, naming it

    @classmethod
    def of(cls, env: str = "evacuation", **config: Any) -> AntmarchTask:
        """The task of the registered env ``env`` (a name or ``module:NAME``) with ``config``."""
        spec = get_spec(env)
        if spec.benchmarl is None:
            raise InputError(f"env {spec.name!r}: declares no BenchMARL task (EnvSpec.benchmarl)")
        return cls(spec.benchmarl, config)

    @classmethod
    def evacuation(cls, **config: Any) -> AntmarchTask:
        """``of(**config)``: the task of the default env, the evacuation (as docs/training.md shows)."""
        return cls.of(**config)

    def _make_env(self, config: dict[str, Any]):
        return self._spec.parallel_env(**config)

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device) -> Callable:
        config = copy.deepcopy(self.config)
        config["continuous_actions"] = bool(continuous_actions)
        config.setdefault("render_mode", "rgb_array")

        def make():
            return PettingZooWrapper(
                env=self._make_env(config),
                use_mask=True,
                categorical_actions=True,
                return_state=True,
                seed=seed,
                device=device,
            )

        return make

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return True

    def has_state(self) -> bool:
        return True

    def max_steps(self, env) -> int:
        return int(self.config["max_cycles"])

    @staticmethod
    def env_name() -> str:
        return "antmarch"
