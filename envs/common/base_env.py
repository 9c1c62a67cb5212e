"""The PettingZoo parallel API of the walking-agent envs: one base class, each world apart.

:class:`WalkingEnv` does what evacuation_v0 and mountain_march_v0 do the same way: groups of a
leader and its followers (:class:`~antmarch.envs.common.naming.GroupLayout`) and their random
spacing, the cached spaces, the action dict turned into one array, the per-agent dicts built
once a step, the infos (lean or full plain dicts over one table per step), retiring the agents that are done,
truncation at ``max_cycles``, ``state()``, rendering through viewers made on first use, the read-only
arrays and planned paths that viewers use, and :meth:`WalkingEnv.view`, the one typed view that
policies read (:mod:`antmarch.envs.common.view`; each env package's ``view.py`` builds it). The kernels know nothing of this
class, and this class knows nothing of numba.

A subclass calls :meth:`WalkingEnv._init_agents` first in its ``__init__``, builds its world,
and supplies:

- its ``metadata`` name, ``reward_terms``, ``outcomes`` (each info flag with the status code it marks:
  the way out first, the casualty second, as the view names them),
  ``info_metrics`` (each info number with its column in :meth:`_info_metric_rows`), and, where
  they differ from the defaults, ``views`` and ``path_dims``;
- :meth:`_observation_layout`: (name, size, low, high) of each observation field;
- :meth:`_prepare_reset` (where it takes reset options), :meth:`_reset_world`, :meth:`_observe_reset`
  and :meth:`_advance`: the world at reset and per step; a reset checks and draws everything in
  :meth:`_prepare_reset` before :meth:`_reset_world` changes anything, so a refused one changes nothing;
- :meth:`_info_metric_rows`, :meth:`_agent_state` and :meth:`_state_tail`;
- :meth:`_make_viewer`;
- a ``view.py`` module in its package with ``build_view(env)``: the view its policies read (an
  env in one file overrides :meth:`WalkingEnv._build_view` instead);
- ``_health`` and ``_spacing``, (N,) float arrays (views bound in :meth:`_bind_views` when they
  are columns of a packed array).

The state arrays are indexed like ``possible_agents``: ``_pos`` (N, 2) in m, ``_status`` (N,)
int64 (``WALKING`` until the agent is done, then the code of how it finished); ``_idx`` holds
the indices of ``agents``.

The conventions that RL libraries rely on (each env's docstring states them too):

- On the step that reaches ``max_cycles`` every agent returned is truncated, and one that
  finishes on that very step is terminated as well. So ``all(truncations.values())`` holds on
  the last step of a truncated episode, and ``all(terminations.values())`` on the last step of
  one where the last agents finished: no episode ends with neither flag set for all.
- ``step`` after the episode's end (no agents left) returns five empty dicts, as PettingZoo's
  own envs do; ``step_arrays`` raises instead.
- Actions for agents that have already finished are ignored; a name that is not an agent of
  the env, or a missing action of a live agent, raises a ValueError naming it.
- ``render()`` accepts (and ignores) a mode argument: the mode is fixed at construction.
- ``infos[agent]`` is a plain dict of flat values, new each step. By default (``infos="lean"``)
  it holds the outcome flags alone, as bools; with ``infos="full"`` also ``reward_<term>`` for
  each reward term and the metrics, as floats, in the order of ``info_keys``. Either way the
  full table is on the env: ``step_info_values`` ``(n, len(info_keys))`` (flags as 1.0/0.0) for
  the agents ``step_info_indices``, and ``step_reward_terms`` its reward terms. A kept info holds
  its step's values; a caller may write to it.
- ``obs[agent]`` is a view of its row of the step's array; one kept (or any view of it) keeps its
  values, since a step writes only into a pooled array that nothing refers to
  (:meth:`~antmarch.envs.common.dicts.AgentDicts.new_observations`).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from antmarch.envs.common.actions import ActionAdapter
from antmarch.envs.common.dicts import AgentDicts, InfoSchema, info_rows
from antmarch.envs.common.naming import GroupLayout, draw_follower_spacing
from antmarch.envs.values import number_array
from antmarch.planners.errors import InputError

__all__ = ["WALKING", "WalkingEnv", "entry_points", "field_bounds", "read_only"]

WALKING = 0  # status of an agent still in the env

Layout = Sequence[tuple[str, int, float, float]]


def read_only(arr: np.ndarray) -> np.ndarray:
    """A read-only view of ``arr``."""
    view = arr.view()
    view.setflags(write=False)
    return view


def field_bounds(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 vectors of an observation Box laid out as ``layout``."""
    low: list[float] = []
    high: list[float] = []
    for _, size, lo, hi in layout:
        low += [lo] * size
        high += [hi] * size
    return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)


def entry_points(raw_env: type, module: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """``(env, parallel_env)`` of a versioned shim ``module`` over the env class ``raw_env``.

    The functions are named as members of ``module``, so they pickle by reference (as a
    subprocess vector env needs for its env factory).
    """

    def parallel_env(**kwargs: Any) -> Any:
        """The env (parallel API); see the module docstring for the arguments."""
        return raw_env(**kwargs)

    def env(**kwargs: Any) -> Any:
        """The env behind the AEC API; see the module docstring for the arguments."""
        return parallel_to_aec(raw_env(**kwargs))

    for fn in (env, parallel_env):
        fn.__module__ = module
        fn.__qualname__ = fn.__name__
    return env, parallel_env


class WalkingEnv(ParallelEnv):
    """Base of the envs of groups of walking agents (see the module docstring)."""

    # A subclass adds its "name": ``metadata = {**WalkingEnv.metadata, "name": ...}``.
    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }
    reward_terms: ClassVar[tuple[str, ...]]
    outcomes: ClassVar[tuple[tuple[str, int], ...]]  # (info flag, status code) of each way to finish
    info_metrics: ClassVar[tuple[tuple[str, int], ...]]  # (info key, column of _info_metric_rows)
    views: ClassVar[tuple[str, ...]] = ("topdown",)  # the render views; the first is the default
    path_dims: ClassVar[tuple[int, ...]] = (2,)  # columns a planned path may have (the first 2 are kept)
    # status code of an agent in ``agents`` that is not yet in the world (waiting to enter), if any
    waiting_status: ClassVar[int | None] = None

    _health: np.ndarray
    _spacing: np.ndarray

    def _init_agents(self, config: Any, discrete_fraction: float) -> None:
        """The agents, spaces and bookkeeping from ``config`` (an :class:`~antmarch.envs.common.config.EnvConfig`).

        ``discrete_fraction`` is the speed of a discrete move as a fraction of the speed that
        the continuous action (1, 0) asks for.
        """
        self.config = config
        self.layout = GroupLayout.build(config.n_groups, config.n_followers)
        self.possible_agents = list(self.layout.names)
        self.agents: list[str] = []
        self.render_mode = config.render_mode
        self.render_view = self.views[0]
        self.max_cycles = config.max_cycles
        self._dt = config.dynamics.dt
        self._adapter = ActionAdapter(config.continuous_actions, discrete_fraction)
        self._weights = np.array(config.rewards.as_tuple(), dtype=np.float64)
        self._obs_low, self._obs_high = field_bounds(self._observation_layout())
        self._obs_dim = len(self._obs_low)
        self._action_spaces: dict[str, spaces.Space] = {}
        self._observation_spaces: dict[str, spaces.Space] = {}
        self._index = self.layout.index_of()
        n = self.layout.n_agents
        self._pos = np.zeros((n, 2))
        self._status = np.full(n, WALKING, dtype=np.int64)
        self._live = np.zeros(n, dtype=np.bool_)  # True for the agents in ``agents``
        self._idx = np.zeros(0, dtype=np.int64)
        self._view: Any = None
        self._time = 0.0
        self._cycles = 0
        self._dicts = AgentDicts()
        self._paths: dict[str, np.ndarray] = {}
        self._viewers: dict[str, Any] = {}
        self._step_watchers: list[Callable[[], None]] = []
        outcome_keys = [name for name, _ in self.outcomes]
        self._info_schema = InfoSchema(
            [*(f"reward_{t}" for t in self.reward_terms), *outcome_keys, *(k for k, _ in self.info_metrics)],
            flags=outcome_keys,
        )
        self._info_codes = np.array([code for _, code in self.outcomes], dtype=np.int64)
        self._info_columns = np.array([c for _, c in self.info_metrics], dtype=np.int64)
        self._full_infos = config.infos == "full"
        self._outcome_keys = tuple(outcome_keys)
        self._terms = read_only(np.zeros((0, len(self.reward_terms))))
        self._info_values = read_only(np.zeros((0, len(self._info_schema.keys))))
        self._info_idx = read_only(np.zeros(0, dtype=np.int64))
        self.np_random, self._np_random_seed = seeding.np_random(None)

    # -- to be supplied by a subclass ------------------------------------------------------------
    def _observation_layout(self) -> Layout:
        """(name, size, low, high) of each observation field, in order."""
        raise NotImplementedError

    # PettingZoo's parallel_api_test resets with options={"options": 1} to check that the argument
    # is taken: that one placeholder key is let through by every env.
    API_TEST_OPTION = "options"

    def _prepare_reset(self, rng: np.random.Generator, spacing: np.ndarray, options: Any) -> Any:
        """Everything a reset may refuse, done without changing the env: check ``options``, draw
        the episode's start from ``rng`` (``spacing`` is each follower's, drawn from it first) and
        return it for :meth:`_reset_world`. The default takes no options (None or an empty dict)."""
        if options is not None:
            if not isinstance(options, dict):
                raise InputError(f"options: expected a dict or None, got {type(options).__name__}")
            unknown = [k for k in options if k != self.API_TEST_OPTION]
            if unknown:
                raise InputError(
                    f"options: unknown key(s) {', '.join(map(repr, unknown))}; "
                    f"{self.metadata['name']} takes no reset options"
                )
        return spacing

    def _reset_world(self, start: Any) -> None:
        """Lay out the agents and reset the world from ``start`` (:meth:`_prepare_reset`'s result).
        It draws nothing and refuses nothing: a reset that got this far goes through."""
        raise NotImplementedError

    def _observe_reset(self) -> np.ndarray:
        """The observations (n, D) float32 of the live agents after a reset."""
        raise NotImplementedError

    def _advance(self, act: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Move the live agents one step from time ``t`` with velocity fractions ``act`` (n, 2).

        ``time`` and the step count are already advanced. Returns the observations (n, D), the
        rewards (n,), the weighted reward terms (n, len(reward_terms)) and the done mask (n,).
        """
        raise NotImplementedError

    def _info_metric_source(self) -> np.ndarray:
        """(N, m) float array over every possible agent holding the ``info_metrics`` columns."""
        raise NotImplementedError

    def _agent_state(self) -> np.ndarray:
        """(N, k) float array: each possible agent's part of ``state()``."""
        raise NotImplementedError

    def _state_tail(self) -> list[float]:
        """The global part of ``state()``, after the agents'."""
        raise NotImplementedError

    def _make_viewer(self, view: str, mode: str) -> Any:
        """A new viewer (a :class:`~antmarch.envs.common.viewer.PygameViewer`) of ``view``."""
        raise NotImplementedError

    def _bind_views(self) -> None:
        """Bind named views of packed state arrays (again after unpickling, which copies views apart)."""

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_view"] = None  # holds views and bound methods of this env; made again on demand
        state["_step_watchers"] = []  # the watchers' (recorders'), not the env's
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind_views()
        self._view = None

    # -- spaces --------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Box:
        space = self._observation_spaces.get(agent)
        if space is None:
            self._check_agent(agent)
            space = spaces.Box(self._obs_low, self._obs_high, dtype=np.float32)
            self._observation_spaces[agent] = space
        return space

    def action_space(self, agent: str) -> spaces.Space:
        space = self._action_spaces.get(agent)
        if space is None:
            self._check_agent(agent)
            space = self._adapter.new_space()
            self._action_spaces[agent] = space
        return space

    def _check_agent(self, agent: str) -> None:
        if agent not in self._index:
            raise InputError(f"agent: unknown agent {agent!r}; agents are leader_<g> and follower_<g>_<i>")

    @property
    def observation_fields(self) -> dict[str, slice]:
        """Name -> slice of each observation field."""
        out = {}
        at = 0
        for name, size, _, _ in self._observation_layout():
            out[name] = slice(at, at + size)
            at += size
        return out

    # -- the PettingZoo API ------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options`` sets it up where the env takes any (see its docstring).

        All or nothing: a refused reset (an InputError) leaves the env as it was, its
        generator's state included, and the episode under way goes on.
        """
        rng, rng_seed = self.np_random, self._np_random_seed
        if seed is not None:
            # numbers are numbers: numpy integers are seeds, bools are not
            if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise InputError(f"seed: expected an integer >= 0 or None, got {seed!r}")
            rng, rng_seed = seeding.np_random(int(seed))
        drawn_from = rng.bit_generator.state
        try:
            spacing = draw_follower_spacing(rng, self.layout, self.config.spawn.follower_spacing)
            start = self._prepare_reset(rng, spacing, options)
        except BaseException:
            rng.bit_generator.state = drawn_from
            raise
        self.np_random, self._np_random_seed = rng, rng_seed
        self._status[:] = WALKING
        self._reset_world(start)
        self._time = 0.0
        self._cycles = 0
        self.agents = list(self.possible_agents)
        self._idx = np.arange(len(self.agents), dtype=np.int64)
        self._live[:] = True
        self._view = None
        self._dicts.set_agents(self.agents)
        self._paths = {}
        obs = self._observe_reset()
        infos = self._infos(np.zeros((len(self._idx), len(self.reward_terms))))
        self._invalidate_viewers()
        if self.render_mode == "human":
            self.render()
        return self._dicts.observations(obs), infos

    def step(self, actions: dict):
        """Advance all agents by one step; see the module docstring for what comes back.

        After ``max_cycles`` steps every agent returned is truncated; one that finishes on that
        step is terminated too. Actions for agents that have finished are ignored; with no
        agents left (the episode is over) the step does nothing and returns five empty dicts.
        """
        agents = self.agents
        if not agents:
            self._adapter.check_names(actions, self._index)
            return tuple({} for _ in range(5))
        act = self._adapter.to_array(actions, agents, self._dicts.index, self._index)
        obs, rewards, terms, done, truncate = self._step_world(act)
        dicts = self._dicts
        result = (
            dicts.observations(obs),
            dicts.rewards(rewards),
            dicts.flags(done),
            dicts.all_true() if truncate else dicts.flags(None),
            self._infos(terms),
        )
        self._retire(done, truncate)
        self._notify_step()
        if self.render_mode == "human":
            self.render()
        return result

    def step_arrays(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """``step`` without the dicts, for vectorised callers.

        ``actions`` holds one action per agent of ``env.agents``, in that order: ``(n, 2)`` for
        continuous actions, ``(n,)`` integers for discrete ones. Returns the observations
        ``(n, D)``, rewards ``(n,)``, terminations ``(n,)`` in the same order, and whether the
        episode was truncated; ``env.agents`` then drops the agents that are done, as ``step``
        does. Bad actions raise the same errors as in ``step``.
        """
        agents = self.agents
        if not agents:
            raise InputError("step_arrays: no agents left; call reset() first")
        return self._step_velocity(self._adapter.array_to_velocity(actions, agents))

    def _step_velocity(self, act: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """``step_arrays`` from checked velocity fractions ``act`` (n, 2) float64 of ``agents``
        (the batched API, :mod:`antmarch.envs.vector`, checks a whole batch at once)."""
        obs, rewards, terms, done, truncate = self._step_world(act)
        self._terms = read_only(terms)
        self._retire(done, truncate)
        self._notify_step()
        if self.render_mode == "human":
            self.render()
        return obs, rewards, done, truncate

    def watch_steps(self, callback: Callable[[], None]) -> Callable[[], None]:
        """Call ``callback()`` after every step, however it is taken (``step``, ``step_arrays``,
        through any wrapper), once the step is done; returns the function that stops it.

        For observers that read the env after each step, such as a replay recorder; a callback
        must not change the env. Watchers are not pickled."""
        self._step_watchers.append(callback)

        def unwatch() -> None:
            if callback in self._step_watchers:
                self._step_watchers.remove(callback)

        return unwatch

    def _notify_step(self) -> None:
        if self._step_watchers:
            for callback in tuple(self._step_watchers):
                callback()

    def _step_world(self, act: np.ndarray):
        t = self._time
        self._time += self._dt
        self._cycles += 1
        obs, rewards, terms, done = self._advance(act, t)
        return obs, rewards, terms, done, self._cycles >= self.max_cycles

    def _retire(self, done: np.ndarray, truncate: bool) -> None:
        """Drop the agents that are done (all of them when truncated) from ``agents``."""
        if truncate:
            self._live[:] = False
            self.agents = []
            self._idx = self._idx[:0]
            self._dicts.set_agents(self.agents)
        elif done.any():
            self._live[self._idx[done]] = False
            self.agents = [a for a, d in zip(self.agents, done.tolist()) if not d]
            self._idx = self._idx[~done]
            self._dicts.set_agents(self.agents)

    def _infos(self, terms: np.ndarray) -> dict[str, dict]:
        """Infos of the live agents from one table of this step's ``terms``, flags and metrics."""
        self._terms = read_only(terms)
        values = np.empty((len(self._idx), len(self._info_schema.keys)))
        info_rows(
            terms,
            self._status,
            self._idx,
            self._info_codes,
            self._info_metric_source(),
            self._info_columns,
            values,
        )
        self._info_values = read_only(values)
        self._info_idx = read_only(self._idx)
        if self._full_infos:
            return self._dicts.full_infos(self._info_schema, values)
        t = len(self.reward_terms)
        flags = values[:, t : t + len(self._outcome_keys)]
        return self._dicts.lean_infos(self._outcome_keys, flags != 0.0 if flags.any() else None)

    @property
    def step_reward_terms(self) -> np.ndarray:
        """(n, len(reward_terms)) weighted reward terms of the last step (or zeros after reset).

        Row ``i`` belongs to the ``i``-th agent that step returned (``env.agents`` before the
        step); column ``j`` is ``reward_terms[j]``, and each row sums to that agent's reward.
        Read-only; ``step_arrays`` sets it too.
        """
        return self._terms

    @property
    def info_keys(self) -> tuple[str, ...]:
        """The keys of a full ``infos[agent]`` (``infos="full"``), in order: the columns of
        ``step_info_values``. Lean infos hold the outcome flags among them alone."""
        return self._info_schema.keys

    @property
    def info_mode(self) -> str:
        """What ``infos[agent]`` holds: "lean" (the outcome flags) or "full" (every info key)."""
        return "full" if self._full_infos else "lean"

    @property
    def step_info_values(self) -> np.ndarray:
        """(n, len(info_keys)) float64 values of the last step's (or reset's) infos, whatever
        ``infos`` is set to: row ``i`` of agent ``step_info_indices[i]``, column ``j`` key
        ``info_keys[j]``, the outcome flags as 1.0 or 0.0. Read-only; a new array each step, so
        one kept holds its step. ``step_arrays`` leaves it as it was."""
        return self._info_values

    @property
    def step_info_indices(self) -> np.ndarray:
        """Indices (into ``possible_agents``) of the rows of ``step_info_values``."""
        return self._info_idx

    def state(self) -> np.ndarray:
        """The global state (see the module docstring)."""
        return np.concatenate([self._agent_state().ravel(), self._state_tail()]).astype(np.float32)

    # -- rendering -------------------------------------------------------------------------------
    def _viewer(self, view: str, mode: str) -> Any:
        key = f"{view}:{mode}"
        viewer = self._viewers.get(key)
        if viewer is None:
            if view not in self.views:
                raise InputError(f"view: expected {' or '.join(map(repr, self.views))}, got {view!r}")
            viewer = self._make_viewer(view, mode)
            self._viewers[key] = viewer
        return viewer

    def _invalidate_viewers(self) -> None:
        """Have every viewer redraw its background on its next frame."""
        for viewer in self._viewers.values():
            viewer.invalidate()

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """``rgb_array``: an (H, W, 3) uint8 frame of ``render_view``; ``human``: draw in a window.

        ``mode`` is accepted for callers that pass one (RLlib does) and ignored: the render
        mode is the one the env was made with.
        """
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human'"
            )
            return None
        return self._viewer(self.render_view, self.render_mode).render()

    def frame(self, view: str = "topdown") -> np.ndarray:
        """An (H, W, 3) uint8 frame of ``view`` (one of ``views``), whatever the render mode."""
        return self._viewer(view, "rgb_array").frame()

    def close(self) -> None:
        for viewer in self._viewers.values():
            viewer.close()
        self._viewers = {}

    # -- for policies and the renderer ---------------------------------------------------------------
    def view(self) -> Any:
        """The read-only view policies and metrics read (see :mod:`antmarch.envs.common.view`).

        Built on the first call after each reset by ``build_view(env)`` of the ``view`` module
        of the env's package; its arrays follow the env as it steps.
        """
        if self._view is None:
            if self._cycles == 0 and not self._live.any():
                raise InputError(f"view: {type(self).__name__} has no episode yet; call reset() first")
            self._view = self._build_view()
        return self._view

    def _build_view(self) -> Any:
        """A new view of this env: ``build_view(env)`` of the ``view`` module of its package. An
        env that lives in one file overrides this instead."""
        package = type(self).__module__.rpartition(".")[0]
        return importlib.import_module(f"{package}.view").build_view(self)

    @property
    def active_mask(self) -> np.ndarray:
        """(N,) bool, True for the agents in ``agents``; read-only."""
        return read_only(self._live)

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) positions (m), indexed like ``possible_agents``; read-only."""
        return read_only(self._pos)

    @property
    def health(self) -> np.ndarray:
        """(N,) health in [0, 1]; read-only."""
        return read_only(self._health)

    @property
    def follower_spacing(self) -> np.ndarray:
        """(N,) spacing (m) each follower keeps to the agent ahead, drawn at reset (0 for leaders)."""
        return read_only(self._spacing)

    @property
    def status(self) -> np.ndarray:
        """(N,) 0 while walking, else the status code of how the agent finished (see ``outcomes``); read-only."""
        return read_only(self._status)

    @property
    def live_indices(self) -> np.ndarray:
        """Indices (into ``possible_agents``) of ``agents``."""
        return read_only(self._idx)

    def agent_index(self, agent: str) -> int:
        """The row of ``agent`` in the state arrays."""
        self._check_agent(agent)
        return self._index[agent]

    @property
    def time(self) -> float:
        """Seconds (of simulated time) since reset."""
        return self._time

    def counts(self) -> tuple[int, ...]:
        """How many agents finished each way so far, in the order of ``outcomes``."""
        return tuple(int((self._status == code).sum()) for _, code in self.outcomes)

    @property
    def planned_paths(self) -> dict[str, np.ndarray]:
        """Agent -> the planned path (k, 2) in world m handed over by :meth:`set_planned_path`."""
        return dict(self._paths)

    def set_planned_path(self, agent: str, path: np.ndarray | None) -> None:
        """Hand the renderer a planned path in world m for ``agent`` (see ``path_dims``); None removes it."""
        self._check_agent(agent)
        if path is None:
            self._paths.pop(agent, None)
            return
        arr = number_array(path, f"path of agent {agent!r}", depth=2, finite=False).copy()  # numbers only
        if arr.ndim != 2 or arr.shape[1] not in self.path_dims or len(arr) < 1 or not np.isfinite(arr).all():
            shapes = " or ".join(f"(k, {d})" for d in self.path_dims)
            raise InputError(
                f"path of agent {agent!r}: expected a finite {shapes} array, got shape {arr.shape}"
            )
        if arr.shape[1] != 2:
            arr = np.ascontiguousarray(arr[:, :2])
        arr.setflags(write=False)
        self._paths[agent] = arr
