"""Frozen parameter dataclasses built from keyword arguments, with unknown keys rejected.

The defaults of a parameter set live in its dataclass, with units in the field comments. A
user may pass an instance, a dict of overrides, or None (the defaults); a key that the
dataclass does not have is an error that names it and lists the allowed keys.

The field checks (``positive_fields``, ``int_fields``, ...) are for a dataclass's
``__post_init__``. :class:`RewardTerms` is the base of a dataclass of reward weights, and
:class:`EnvConfig` the base of an env's dataclass of all its arguments: both hold what every
walking-agent env checks the same way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar, TypeVar

import numpy as np

from antmarch.envs.common.dicts import INFO_MODES
from antmarch.planners.budget import MAX_AGENTS, check_budget
from antmarch.planners.errors import InputError

__all__ = [
    "EnvConfig",
    "RewardTerms",
    "build_params",
    "check_int",
    "check_number",
    "check_range",
    "int_fields",
    "non_negative_fields",
    "positive_fields",
    "reject_unknown",
]

T = TypeVar("T")

MAX_CYCLES = 10**9  # steps of one episode


def reject_unknown(given: Iterable[str], allowed: Iterable[str], where: str) -> None:
    """Raise ValueError if ``given`` holds a key that is not in ``allowed``."""
    allowed = sorted(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise InputError(
            f"{where}: unknown argument(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(allowed)}"
        )


def build_params(cls: type[T], value: T | Mapping[str, Any] | None, field: str) -> T:
    """An instance of the frozen dataclass ``cls`` from an instance, a dict of overrides, or None."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if not isinstance(value, Mapping):
        raise InputError(f"{field}: expected a {cls.__name__} or a dict, got {type(value).__name__}")
    reject_unknown(value.keys(), (f.name for f in dataclasses.fields(cls)), field)
    try:
        return cls(**value)
    except ValueError as exc:
        raise InputError(f"{field}.{exc}") from None


def check_number(value: Any, field: str, *, low: float | None = None, positive: bool = False) -> float:
    """A finite real number (not a bool), optionally > 0 or >= ``low``; the error names ``field``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{field}: expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:  # an int beyond the float range
        raise InputError(f"{field}: must be finite, got an integer of {len(str(value))} digits") from None
    if not np.isfinite(value):
        raise InputError(f"{field}: must be finite, got {value!r}")
    if positive and value <= 0:
        raise InputError(f"{field}: must be > 0, got {value!r}")
    if low is not None and value < low:
        raise InputError(f"{field}: must be >= {low}, got {value!r}")
    return value


def check_range(value: Any, field: str, *, low: float = 0.0) -> tuple[float, float]:
    """A ``(lo, hi)`` pair of numbers with ``low <= lo <= hi``."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InputError(f"{field}: expected a pair (lo, hi), got {value!r}") from None
    lo = check_number(lo, field, low=low)
    hi = check_number(hi, field, low=low)
    if hi < lo:
        raise InputError(f"{field}: need lo <= hi, got {value!r}")
    return (lo, hi)


# The largest integer a setting may hold: the kernels take settings as 64-bit numbers and mix them
# with floats, so a larger one would overflow there instead of being refused here.
INT_MAX = 2**31 - 1


def check_int(value: Any, field: str, low: int) -> int:
    """An integer (not a bool) >= ``low`` and at most :data:`INT_MAX`."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < low:
        raise InputError(f"{field}: expected an integer >= {low}, got {value!r}")
    if value > INT_MAX:
        raise InputError(f"{field}: expected an integer <= {INT_MAX}, got {value!r}")
    return int(value)


def positive_fields(obj: Any, *names: str) -> None:
    """In a frozen dataclass's ``__post_init__``: check that fields are numbers > 0 (stored as float)."""
    for name in names:
        object.__setattr__(obj, name, check_number(getattr(obj, name), name, positive=True))


def non_negative_fields(obj: Any, *names: str) -> None:
    """In a frozen dataclass's ``__post_init__``: check that fields are numbers >= 0 (stored as float)."""
    for name in names:
        object.__setattr__(obj, name, check_number(getattr(obj, name), name, low=0.0))


def int_fields(obj: Any, low: int, *names: str) -> None:
    """In a frozen dataclass's ``__post_init__``: check that fields are integers >= ``low`` (stored as int)."""
    for name in names:
        object.__setattr__(obj, name, check_int(getattr(obj, name), name, low))


class RewardTerms:
    """Base of a frozen dataclass of reward weights: one number field per term, in report order.

    The reward is the sum of the weighted terms; the field names are the names the terms are
    reported by in ``infos[agent]["reward_<term>"]``.
    """

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, check_number(getattr(self, f.name), f.name))

    @classmethod
    def terms(cls) -> tuple[str, ...]:
        """The term names, in order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def as_tuple(self) -> tuple[float, ...]:
        """The weights, in the order of :meth:`terms`."""
        return tuple(getattr(self, f.name) for f in dataclasses.fields(self))


class EnvConfig:
    """Base of a frozen dataclass of an env's arguments, for the walking-agent envs.

    A subclass names the env (``env_name``) and its parameter sets (``param_sets``: argument
    -> dataclass), and declares the fields every such env has: ``n_groups``, ``n_followers``,
    ``continuous_actions``, ``max_cycles``, ``render_mode``, ``render_size``, ``infos`` and, in
    ``param_sets``, ``dynamics``, ``spawn`` and ``rewards``. Its ``__post_init__`` calls
    :meth:`check_common` first.
    """

    env_name: ClassVar[str]
    param_sets: ClassVar[Mapping[str, type]]
    min_render_size: ClassVar[int] = 16  # px
    max_render_size: ClassVar[int] = 4096  # px: a frame of at most MAX_PIXELS (planners/budget.py)

    @classmethod
    def from_kwargs(cls: type[T], kwargs: Mapping[str, Any]) -> T:
        """Build from env keyword arguments; unknown keys and bad values raise InputError."""
        reject_unknown(kwargs, (f.name for f in dataclasses.fields(cls)), cls.env_name)
        values = dict(kwargs)
        for key, param_cls in cls.param_sets.items():
            values[key] = build_params(param_cls, values.get(key), key)
        return cls(**values)

    def check_common(self) -> None:
        """The parameter sets' types, the counts, the render mode and the action kind."""
        for key, param_cls in self.param_sets.items():
            if not isinstance(getattr(self, key), param_cls):
                raise InputError(f"{key}: expected a {param_cls.__name__}, got {getattr(self, key)!r}")
        int_fields(self, 1, "max_cycles")
        if self.max_cycles > MAX_CYCLES:
            raise InputError(f"max_cycles: must be <= {MAX_CYCLES}, got {self.max_cycles!r}")
        int_fields(self, 1, "n_groups")
        int_fields(self, 0, "n_followers")
        check_budget(
            self.n_groups * (self.n_followers + 1),
            MAX_AGENTS,
            f"n_groups, n_followers: {self.n_groups} x (1 + {self.n_followers})",
            "agents",
        )
        int_fields(self, self.min_render_size, "render_size")
        if self.render_size > self.max_render_size:
            raise InputError(
                f"render_size: a side of {self.render_size} px is over the limit of {self.max_render_size} px"
            )
        if self.render_mode not in (None, "human", "rgb_array"):
            raise InputError(f"render_mode: expected None, 'human' or 'rgb_array', got {self.render_mode!r}")
        if not isinstance(self.infos, str) or self.infos not in INFO_MODES:
            raise InputError(f"infos: expected 'lean' or 'full', got {self.infos!r}")
        if not isinstance(self.continuous_actions, bool):
            raise InputError(f"continuous_actions: expected True or False, got {self.continuous_actions!r}")

    def check_spawn_spacing(self, least: float, what: str) -> None:
        """Followers and lanes at least ``least`` m apart (``what`` says where that comes from)."""
        lo, _ = self.spawn.follower_spacing
        if lo < least:
            raise InputError(
                f"spawn.follower_spacing: the least spacing must be >= {what} = {least} m, "
                f"got {self.spawn.follower_spacing!r}"
            )
        if self.spawn.lane_spacing < least:
            raise InputError(
                f"spawn.lane_spacing: must be >= {what} = {least} m, got {self.spawn.lane_spacing!r}"
            )
