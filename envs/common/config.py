"""Frozen parameter dataclasses built from keyword arguments, with unknown keys rejected.

The defaults of a parameter set live in its dataclass, with units in the field comments. A
user may pass an instance, a dict of overrides, or None (the defaults); a key that the
dataclass does not have is an error that names it and lists the allowed keys.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

import numpy as np

__all__ = [
    "build_params",
    "check_int",
    "check_number",
    "check_range",
    "non_negative_fields",
    "positive_fields",
    "reject_unknown",
]

T = TypeVar("T")


def reject_unknown(given: Iterable[str], allowed: Iterable[str], where: str) -> None:
    """Raise ValueError if ``given`` holds a key that is not in ``allowed``."""
    allowed = sorted(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ValueError(
            f"{where}: unknown argument(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(allowed)}"
        )


def build_params(cls: type[T], value: T | Mapping[str, Any] | None, field: str) -> T:
    """An instance of the frozen dataclass ``cls`` from an instance, a dict of overrides, or None."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if not isinstance(value, Mapping):
        raise ValueError(f"{field}: expected a {cls.__name__} or a dict, got {type(value).__name__}")
    reject_unknown(value.keys(), (f.name for f in dataclasses.fields(cls)), field)
    try:
        return cls(**value)
    except ValueError as exc:
        raise ValueError(f"{field}.{exc}") from None


def check_number(value: Any, field: str, *, low: float | None = None, positive: bool = False) -> float:
    """A finite real number (not a bool), optionally > 0 or >= ``low``; the error names ``field``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{field}: expected a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{field}: must be finite, got {value!r}")
    if positive and value <= 0:
        raise ValueError(f"{field}: must be > 0, got {value!r}")
    if low is not None and value < low:
        raise ValueError(f"{field}: must be >= {low}, got {value!r}")
    return value


def check_range(value: Any, field: str, *, low: float = 0.0) -> tuple[float, float]:
    """A ``(lo, hi)`` pair of numbers with ``low <= lo <= hi``."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a pair (lo, hi), got {value!r}") from None
    lo = check_number(lo, field, low=low)
    hi = check_number(hi, field, low=low)
    if hi < lo:
        raise ValueError(f"{field}: need lo <= hi, got {value!r}")
    return (lo, hi)


def check_int(value: Any, field: str, low: int) -> int:
    """An integer (not a bool) >= ``low``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{field}: expected an integer >= {low}, got {value!r}")
    return int(value)


def positive_fields(obj: Any, *names: str) -> None:
    """In a frozen dataclass's ``__post_init__``: check that fields are numbers > 0 (stored as float)."""
    for name in names:
        object.__setattr__(obj, name, check_number(getattr(obj, name), name, positive=True))


def non_negative_fields(obj: Any, *names: str) -> None:
    """In a frozen dataclass's ``__post_init__``: check that fields are numbers >= 0 (stored as float)."""
    for name in names:
        object.__setattr__(obj, name, check_number(getattr(obj, name), name, low=0.0))
