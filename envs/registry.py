"""The env registry: each env declares itself once, in an :class:`EnvSpec`, and the tools read that.

Tools around the envs (the CLI's ``rollout``, ``compare`` and ``bench``, the Web3D replay, the
evaluation, the BenchMARL task) never branch on an env's name: they look its spec up here.
An env's package holds its spec (``antmarch.envs.evacuation.spec``), which registers it on
import; the versioned module imports it. The built-in envs are found by name without loading
any env: ``get("evacuation")`` imports ``antmarch.envs.evacuation.spec`` alone, and nothing of
the march.

An env that lives outside the package registers itself the same way, with :func:`register`
when its module is imported, and is named ``module:NAME`` wherever a name is taken (as
Gymnasium's ``gymnasium.make("module:Env-v0")`` does): ``get("my_envs.plane:plane")`` imports
``my_envs.plane`` and returns the spec it registered as ``plane``. So ``antmarch rollout --env
my_envs.plane:plane`` works, and so do the worker processes of ``compare``, which import the
module again from the name.

Strings of the form ``"module:attribute"`` (``task``, ``kwargs_from_options``, ``web3d_scene``) are
imported only when used, so that reading a spec loads nothing of its env.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from antmarch.planners.errors import InputError

__all__ = [
    "BenchDefaults",
    "EnvOption",
    "EnvSpec",
    "get",
    "load_attr",
    "loaded",
    "names",
    "register",
    "registered",
]


@dataclass(frozen=True)
class EnvOption:
    """One command-line option of an env (``rollout`` and ``compare`` add every env's)."""

    flag: str  # "--scene"
    help: str
    type: Callable[[str], Any] | None = None  # str, float, ...; None: a switch (store_true)

    @property
    def dest(self) -> str:
        """The argparse attribute the option is stored in (``--fire-spread`` -> ``fire_spread``)."""
        return self.flag.lstrip("-").replace("-", "_")


@dataclass(frozen=True)
class BenchDefaults:
    """What ``antmarch bench`` measures an env on (see :mod:`antmarch.agents.benchmark.envs`)."""

    layout: Callable[[int], dict]  # about n agents -> {"n_groups", "n_followers"}
    views: tuple[str, ...] = ("topdown",)  # the render views timed
    info: Mapping[str, Any] = field(default_factory=dict)  # copied into the result (the scene, ...)
    goals: Mapping[str, float] = field(default_factory=dict)  # the figures aimed for
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)  # passed to every env built
    frames: int = 100  # rgb_array frames per run
    render_size: int = 700  # px
    scripted: bool = False  # whether the ScriptedAgents figure is measured (with the peers)
    # antmarch bench --vector (antmarch.agents.benchmark.vector): the batched cases measured, as
    # (copies, agents per copy, the goal in agent-steps/s); the "module:attribute" of each step
    # kernel whose share of a step it reports; and whether this env is the one compared with
    # SuperSuit's vector env and whose batch's memory is measured
    vector_cases: tuple[tuple[int, int, float], ...] = ()
    step_kernels: tuple[str, ...] = ()
    vector_peers: bool = False
    # antmarch bench --crowd: the module of the env's crowd bench (RiMEA 9 beside JuPedSim), with
    # run(args) and print_bench(result); "" for an env with none
    crowd_bench: str = ""


@dataclass(frozen=True)
class EnvSpec:
    """Everything the tools need of one env.

    ``module`` is the versioned module (``env``, ``parallel_env``, ``raw_env``); ``view`` the
    import path of its view class (``env.unwrapped.view()``). ``task`` names the
    class (in the env's package) that a planning leader, the greedy baseline and the metrics use on this env (see
    :mod:`antmarch.envs.common.planning`); None: no team of ``compare`` or ``rollout`` runs on
    it (the env itself, ``bench`` and the BenchMARL task still do). ``outcome`` is the word for the agents that got out ("evacuated",
    "arrived"), as the metrics' ``<outcome>_pct`` and the plots name it.

    ``options`` are the env's own command-line options, and ``kwargs_from_options(given)`` turns
    the ones given (``{dest: value}``) into env keyword arguments. ``features`` names what the
    env offers beyond the common view (``"distance_field"``: the DistanceFieldPolicy team can
    run; ``"crowd_bench"``: ``antmarch bench --crowd``, RiMEA 9 beside JuPedSim, runs on it, from the
    module ``BenchDefaults.crowd_bench`` names). ``web3d_scene`` is the Web3D page's kind of world, of
    :mod:`antmarch.agents.replay.scenes` (``"floor-plan"``: a scene's polygons, exits and fire;
    ``"terrain"``: a heightmap with snipers; ``"plane"``: an open floor of the env's ``bounds``
    and ``goal``) or a ``"module:Class"`` of one (None: no page); ``web3d_style`` what the page
    says and colours differently for this env (its heading, the followers' palette, the words of
    the header: see ``STYLE_KEYS`` there).
    ``benchmarl`` is the name of its BenchMARL task. ``bench_tasks`` names the module of its
    benchmark tasks (``TASKS``, ``MAP_GENERATORS``, ``draw_start``: see
    :mod:`antmarch.envs.evacuation.tasks`), which the benchmark suite registers. ``presets``
    holds named keyword-argument sets of the env (a benchmark suite's tasks read them).
    """

    name: str  # the CLI name: "evacuation", "mountain-march"
    module: str
    view: str
    outcome: str
    task: str | None = None
    options: tuple[EnvOption, ...] = ()
    kwargs_from_options: str | Callable[[Mapping[str, Any]], dict] | None = None
    features: frozenset[str] = frozenset()
    web3d_scene: str | None = None
    web3d_style: Mapping[str, Any] = field(default_factory=dict)
    bench: BenchDefaults | None = None
    benchmarl: str | None = None
    bench_tasks: str | None = None
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("name", "module", "view", "outcome"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise InputError(f"EnvSpec.{name}: expected a non-empty string, got {value!r}")
        if not re.fullmatch(r"[a-z][a-z0-9_-]*", self.name):
            raise InputError(f"EnvSpec.name: lowercase letters, digits, '-' and '_', got {self.name!r}")
        object.__setattr__(self, "features", frozenset(self.features))

    @property
    def module_name(self) -> str:
        """The versioned module's own name (``evacuation_v0``), as :mod:`antmarch.envs.vector` takes it."""
        return self.module.rpartition(".")[2]

    def parallel_env(self, **kwargs: Any) -> Any:
        """The env (parallel API) with ``kwargs``."""
        return importlib.import_module(self.module).parallel_env(**kwargs)

    def env_kwargs(self, given: Mapping[str, Any]) -> dict:
        """Env keyword arguments from the env's options given (``{dest: value}``)."""
        if not given:
            return {}
        if self.kwargs_from_options is None:
            raise InputError(f"env {self.name!r} takes no options, got {', '.join(sorted(given))}")
        convert = self.kwargs_from_options
        if isinstance(convert, str):
            convert = load_attr(convert)
        return dict(convert(given))


# The built-in envs: CLI name -> the spec module of its package, which registers the spec when
# imported (and which the versioned module imports). A spec module loads nothing of its env.
_BUILTIN = {
    "evacuation": "antmarch.envs.evacuation.spec",
    "mountain-march": "antmarch.envs.mountain_march.spec",
}
_SPECS: dict[str, EnvSpec] = {}


def load_attr(path: str) -> Any:
    """The attribute ``attr`` of the module ``module`` named by ``"module:attr"``."""
    module, sep, attr = path.partition(":")
    if not sep or not module or not attr:
        raise InputError(f"import path: expected 'module:attribute', got {path!r}")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise InputError(f"import path {path!r}: {exc}") from None


def register(spec: EnvSpec) -> EnvSpec:
    """Add ``spec`` under ``spec.name``. Registering an equal spec again (a module imported
    twice) is allowed; another spec under a taken name is refused."""
    if not isinstance(spec, EnvSpec):
        raise InputError(f"spec: expected an EnvSpec, got {type(spec).__name__}")
    if spec.name in _BUILTIN and not spec.module.startswith("antmarch.envs."):
        raise InputError(f"env {spec.name!r}: the name of a built-in env")
    old = _SPECS.get(spec.name)
    if old is not None and old != spec:
        raise InputError(f"env {spec.name!r}: already registered by {old.module}")
    _SPECS[spec.name] = spec
    return spec


def names() -> tuple[str, ...]:
    """The built-in envs' names and every name registered so far (importing no env)."""
    return tuple(dict.fromkeys([*_BUILTIN, *_SPECS]))


def registered() -> tuple[EnvSpec, ...]:
    """The spec of every built-in env (each spec module imported) and of every other registered env."""
    return tuple(get(name) for name in names())


def loaded() -> tuple[EnvSpec, ...]:
    """The specs registered so far, importing nothing."""
    return tuple(_SPECS.values())


def get(name: str) -> EnvSpec:
    """The spec of ``name``: a registered or built-in name, or ``module:NAME`` (``module`` is
    imported first, and registers ``NAME``)."""
    if isinstance(name, EnvSpec):
        return name
    if not isinstance(name, str):
        raise InputError(f"env: expected a name, got {type(name).__name__}")
    module, sep, short = name.rpartition(":")
    if sep:
        if not module or not short:
            raise InputError(f"env: expected NAME or module:NAME, got {name!r}")
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise InputError(f"env {name!r}: cannot import {module!r}: {exc}") from None
        spec = _SPECS.get(short)
        if spec is None:
            raise InputError(f"env {name!r}: importing {module!r} registered no env named {short!r}")
        return spec
    spec = _SPECS.get(name)
    if spec is None and name in _BUILTIN:
        importlib.import_module(_BUILTIN[name])
        spec = _SPECS.get(name)
    if spec is None:
        raise InputError(f"env: unknown env {name!r}; expected one of {', '.join(names())} or module:NAME")
    return spec
