"""Recording an episode for the Web3D replay: a wrapper that reads the env after reset and each step.

``ReplayRecorder(env)`` is a PettingZoo parallel wrapper. It passes every call through and, after
``reset`` and after each ``step``, copies what the page shows from ``env.unwrapped``: the time,
every agent's position (and, on the march, its ground height), its status, the outcome counts,
the planned routes (kept only when they change) and, in the evacuation, the fire outlines (kept
only when they change). It never changes the env, so whatever drives it (a :class:`~antmarch.agents.team.Team`,
:class:`~antmarch.agents.team.ScriptedAgents` around or inside it, an RL policy) the episode
is the same as without it. ``recorder.replay`` is the episode so far; ``recorder.write_html(path)``
writes the page (:func:`antmarch.agents.cli.web3d.write_replay_html`).
"""

from __future__ import annotations

import importlib
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from antmarch.planners.errors import InputError

__all__ = ["Replay", "ReplayRecorder", "env_kind"]


def env_kind(u: Any) -> str:
    """The Web3D scene kind of an unwrapped antmarch env (its registry entry's ``web3d_scene``);
    InputError naming ``env`` for an env that is not registered or has no replay scene."""
    from antmarch.envs.registry import registered

    # the envs whose module is loaded first, so that no other env is imported to tell
    for find in (sys.modules.get, importlib.import_module):
        for spec in registered():
            module = find(spec.module)
            if module is not None and isinstance(u, module.raw_env):
                if spec.web3d_scene is None:
                    raise InputError(f"env: {spec.name} declares no Web3D scene (EnvSpec.web3d_scene)")
                return spec.web3d_scene
    name = getattr(u, "metadata", {}).get("name", "")
    raise InputError(
        f"env: the Web3D replay records a registered env, got {type(u).__name__} (metadata name {name!r})"
    )


@dataclass
class Replay:
    """One recorded episode: a row per capture (after reset, then after every step)."""

    env: Any  # the unwrapped env (its static world: scene or terrain, snipers, layout)
    kind: str  # the Web3D scene kind of its env (EnvSpec.web3d_scene): "evacuation", "march", ...
    agents: list[str]
    groups: np.ndarray  # (N,) group of each agent
    leaders: np.ndarray  # (N,) bool
    outcome_names: tuple[str, ...]  # the env's outcomes in order, e.g. ("evacuated", "dead")
    outcome_codes: tuple[int, ...]
    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)  # (N, 2) float32 each
    heights: list[np.ndarray] = field(default_factory=list)  # (N,) float32 each (march only)
    status: list[np.ndarray] = field(default_factory=list)  # (N,) int8 each
    counts: list[tuple[int, ...]] = field(default_factory=list)  # the env's counts() at each capture
    # (capture index, agent, (k, 2) path) each time an agent's planned route changes; None removes it
    paths: list[tuple[int, str, np.ndarray | None]] = field(default_factory=list)
    # (capture index, [(k, 2) ring, ...]) each time the fire outlines change (evacuation)
    fires: list[tuple[int, list[np.ndarray]]] = field(default_factory=list)
    truncated: bool = False  # the episode was cut off at max_cycles with agents still inside
    safe_exits: tuple[str, ...] = ()  # evacuation: the exits not blocked by fire at reset

    @property
    def n_captures(self) -> int:
        return len(self.times)


class ReplayRecorder(BaseParallelWrapper):
    """Record an antmarch env for the Web3D replay (see the module docstring).

    ``ReplayRecorder(mountain_march_v0.parallel_env())``; ``reset``, ``step`` as usual; then
    ``write_html("march.html")``. The recording starts again at every ``reset``.
    """

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self._kind = env_kind(env.unwrapped)
        self._replay: Replay | None = None
        self._last_paths: dict[str, np.ndarray] = {}
        self._last_fire: list[np.ndarray] | None = None

    @property
    def replay(self) -> Replay:
        """The episode recorded since the last ``reset``."""
        if self._replay is None:
            raise InputError("replay: nothing recorded yet; call reset() first")
        return self._replay

    def reset(self, seed: int | None = None, options: dict | None = None):
        out = self.env.reset(seed=seed, options=options)
        u = self.env.unwrapped
        layout = u.layout
        names = list(u.possible_agents)
        self._replay = Replay(
            env=u,
            kind=self._kind,
            agents=names,
            groups=np.asarray(layout.group, dtype=np.int32).copy(),
            leaders=np.asarray(layout.rank == 0).copy(),
            outcome_names=tuple(name for name, _ in u.outcomes),
            outcome_codes=tuple(int(code) for _, code in u.outcomes),
            safe_exits=tuple(u.safe_exits) if self._kind == "evacuation" else (),
        )
        self._last_paths = {}
        self._last_fire = None
        self._capture()
        return out

    def step(self, actions):
        out = self.env.step(actions)
        if self._replay is not None:
            self._capture()
        return out

    def write_html(self, path: str | Path, **kwargs: Any) -> Path:
        """Write the page of the recorded episode (see :func:`antmarch.agents.cli.web3d.write_replay_html`)."""
        from antmarch.agents.cli.web3d import write_replay_html

        return write_replay_html(self.replay, path, **kwargs)

    def _capture(self) -> None:
        rep = self._replay
        u = self.env.unwrapped
        k = rep.n_captures
        rep.times.append(float(u.time))
        rep.positions.append(np.asarray(u.positions, dtype=np.float32).copy())
        if rep.kind == "march":
            rep.heights.append(np.asarray(u.elevations, dtype=np.float32).copy())
        status = np.asarray(u.status)
        rep.status.append(status.astype(np.int8))
        rep.counts.append(tuple(int(c) for c in u.counts()))
        inside = int((status == 0).sum())
        rep.truncated = bool(k > 0 and not u.agents and inside > 0)
        paths = u.planned_paths
        for name, arr in paths.items():
            old = self._last_paths.get(name)
            if old is None or (old is not arr and (old.shape != arr.shape or not np.array_equal(old, arr))):
                rep.paths.append((k, name, np.asarray(arr, dtype=np.float64).copy()))
        for name in self._last_paths:
            if name not in paths:
                rep.paths.append((k, name, None))
        self._last_paths = paths
        if rep.kind == "evacuation":
            rings = [np.asarray(r, dtype=np.float64) for r in u.fire_rings]
            old = self._last_fire
            if (
                old is None
                or len(old) != len(rings)
                or any(a.shape != b.shape or not np.array_equal(a, b) for a, b in zip(old, rings))
            ):
                rep.fires.append((k, [r.copy() for r in rings]))
                self._last_fire = rings
