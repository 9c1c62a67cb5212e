"""Recording an episode for the Web3D replay: a wrapper that reads the env after reset and each step.

``ReplayRecorder(env)`` is a PettingZoo parallel wrapper. It passes every call through and, after
``reset`` and after each step, however it is taken (``step`` or ``step_arrays``, on the recorder,
on a wrapper around or inside it, or on ``env.unwrapped``: it watches the env's steps through
``watch_steps``), copies what the page shows from ``env.unwrapped``: the time,
every agent's position (and, over a terrain, its ground height), its status (walking, each
outcome, or waiting to enter, as at an evacuation's inflow source), the outcome counts,
the planned routes (kept only when they change) and, on a floor plan, the fire outlines (kept
only when they change). What it keeps is what the env's kind of scene draws
(:mod:`antmarch.agents.replay.scenes`, named by the env's registry entry). It never changes the env, so whatever drives it (a :class:`~antmarch.agents.team.Team`,
:class:`~antmarch.agents.team.ScriptedAgents` around or inside it, an RL policy) the episode
is the same as without it. ``recorder.replay`` is the episode so far; ``recorder.write_html(path)``
writes the page (:func:`antmarch.agents.replay.page.write_replay_html`).
"""

from __future__ import annotations

import importlib
import sys
import weakref
from pathlib import Path
from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from antmarch.agents.replay.episode import Replay
from antmarch.agents.replay.scenes import scene_class
from antmarch.envs.registry import EnvSpec
from antmarch.planners.errors import InputError

__all__ = ["Replay", "ReplayRecorder", "env_kind"]


def env_kind(u: Any) -> str:
    """The Web3D scene kind of an unwrapped antmarch env (its registry entry's ``web3d_scene``);
    InputError naming ``env`` for an env that is not registered or has no replay scene."""
    return _replayed_spec(u).web3d_scene


def _replayed_spec(u: Any) -> EnvSpec:
    """The registry entry of an unwrapped antmarch env that declares a Web3D scene (see :func:`env_kind`)."""
    from antmarch.envs.registry import registered

    # the envs whose module is loaded first, so that no other env is imported to tell
    for find in (sys.modules.get, importlib.import_module):
        for spec in registered():
            module = find(spec.module)
            if module is not None and isinstance(u, module.raw_env):
                if spec.web3d_scene is None:
                    raise InputError(f"env: {spec.name} declares no Web3D scene (EnvSpec.web3d_scene)")
                return spec
    name = getattr(u, "metadata", {}).get("name", "")
    raise InputError(
        f"env: the Web3D replay records a registered env, got {type(u).__name__} (metadata name {name!r})"
    )


class ReplayRecorder(BaseParallelWrapper):
    """Record an antmarch env for the Web3D replay (see the module docstring).

    ``ReplayRecorder(get_spec("mountain-march").parallel_env())``; ``reset``, ``step`` as usual; then
    ``write_html("march.html")``. The recording starts again at every ``reset``.
    """

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        spec = _replayed_spec(env.unwrapped)
        self._kind = spec.web3d_scene
        self._style = dict(spec.web3d_style)
        self._scene = scene_class(self._kind)
        self._replay: Replay | None = None
        self._last_paths: dict[str, np.ndarray] = {}
        self._last_fire: list[np.ndarray] | None = None
        self._unwatch: Any = None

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
            style=self._style,
            agents=names,
            groups=np.asarray(layout.group, dtype=np.int32).copy(),
            leaders=np.asarray(layout.rank == 0).copy(),
            outcome_names=tuple(name for name, _ in u.outcomes),
            outcome_codes=tuple(int(code) for _, code in u.outcomes),
            safe_exits=tuple(u.safe_exits) if self._scene.marks_safe_exits else (),
            waiting_code=u.waiting_status,
        )
        self._last_paths = {}
        self._last_fire = None
        self._capture()
        if self._unwatch is None:
            # a weak reference: the env does not keep a recorder alive that nobody holds
            ref = weakref.ref(self)

            def watch() -> None:
                recorder = ref()
                if recorder is not None and recorder._replay is not None:
                    recorder._capture()

            self._unwatch = u.watch_steps(watch)
        return out

    def step(self, actions):
        return self.env.step(actions)

    def step_arrays(self, actions):
        """The env's ``step_arrays`` (recorded like every step)."""
        return self.env.step_arrays(actions)

    def __del__(self) -> None:
        if getattr(self, "_unwatch", None) is not None:
            self._unwatch()

    def write_html(self, path: str | Path, **kwargs: Any) -> Path:
        """Write the page of the recorded episode (see :func:`antmarch.agents.replay.page.write_replay_html`)."""
        from antmarch.agents.replay.page import write_replay_html

        return write_replay_html(self.replay, path, **kwargs)

    def _capture(self) -> None:
        rep = self._replay
        u = self.env.unwrapped
        k = rep.n_captures
        rep.times.append(float(u.time))
        rep.positions.append(np.asarray(u.positions, dtype=np.float32).copy())
        if self._scene.dims == 3:
            rep.heights.append(np.asarray(u.elevations, dtype=np.float32).copy())
        status = np.asarray(u.status)
        rep.status.append(status.astype(np.int8))
        rep.counts.append(tuple(int(c) for c in u.counts()))
        inside = int((~np.isin(status, rep.outcome_codes)).sum())  # walking or waiting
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
        if self._scene.draws_fire:
            rings = [np.asarray(r, dtype=np.float64) for r in u.fire_rings]
            old = self._last_fire
            if (
                old is None
                or len(old) != len(rings)
                or any(a.shape != b.shape or not np.array_equal(a, b) for a, b in zip(old, rings))
            ):
                rep.fires.append((k, [r.copy() for r in rings]))
                self._last_fire = rings
