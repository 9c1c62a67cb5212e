"""Checks that parameter records and loaders share: what counts as a number and as a count.

A bool is neither (``True`` is an ``int`` to Python, never a length or a population here);
numpy scalars are both.
"""

from __future__ import annotations

import math
import numbers

__all__ = ["is_count", "is_number"]


def is_number(value: object) -> bool:
    """A finite real number (numpy scalars included, bools not)."""
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond the float range
        return False


def is_count(value: object, minimum: int = 0) -> bool:
    """An integral number >= ``minimum`` (bools not)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool) and value >= minimum
