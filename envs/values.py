"""Reading the values users write (scene and terrain JSON, reset options): JSON text, numbers,
points, polygons, objects and lists, each refusal a :class:`SceneError` whose message starts
with the field it is about (``obstacles[2].polygon: ...``)."""

from __future__ import annotations

import json
import math
import numbers
import reprlib
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from antmarch.planners.budget import MAX_VERTICES, check_budget
from antmarch.planners.errors import InputError

__all__ = ["SceneError", "as_list", "check_keys", "floats", "frozen", "name_of", "number_array", "parse_json"]
__all__ += ["point", "polygon", "show"]


class SceneError(InputError):
    """A scene that is not valid; the message starts with the offending field."""


def _parse_int(digits: str) -> int | float:
    # A JSON integer too long for a float is kept as inf (reported as not finite, with its field),
    # not handed to Python's int(), which refuses more than 4300 digits without saying where.
    return int(digits) if len(digits) <= 300 else float("inf")


def parse_json(text: str, source: str, error: type[InputError]) -> Any:
    """JSON text as Python data; bad JSON, runaway nesting and huge integers raise ``error``."""
    try:
        return json.loads(text, parse_int=_parse_int)
    except RecursionError:
        raise error(f"{source}: the JSON is nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError is a ValueError
        raise error(f"{source}: not valid JSON: {exc}") from None


_SHOW = reprlib.Repr()
_SHOW.maxlevel = 3
_SHOW.maxlist = 6
_SHOW.maxstring = 40
_SHOW.maxother = 40


def show(value: Any) -> str:
    """A short repr for error messages (long or deeply nested values are cut)."""
    return _SHOW.repr(value)


def point(value: Any, field_name: str) -> np.ndarray:
    arr = floats(value, field_name, depth=1)
    if arr.shape != (2,):
        raise SceneError(f"{field_name}: expected [x, y], got {show(value)}")
    return arr


def number_array(value: Any, field_name: str, depth: int, finite: bool = True) -> np.ndarray:
    """Nested lists (or arrays) of real numbers, ``depth`` levels deep, as a float64 array.

    For values other than scenes that must be numbers too (reset options): strings, bools,
    complex numbers and integers beyond the float range are a SceneError naming ``field_name``.
    """
    return floats(value, field_name, depth, finite)


def floats(value: Any, field_name: str, depth: int, finite: bool = True) -> np.ndarray:
    """Nested lists of numbers, ``depth`` levels deep, as a float64 array.

    Numbers are numbers: strings and bools are refused (numpy would convert ``"200"`` and
    ``true``), and so is a number too large for a float.
    """
    check_numbers(value, field_name, depth, finite)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise SceneError(
            f"{field_name}: expected numbers in lists of equal length, got {show(value)}"
        ) from None
    if finite and not np.all(np.isfinite(arr)):
        raise SceneError(f"{field_name}: values must be finite, got {show(value)}")
    return arr


def check_numbers(value: Any, field_name: str, depth: int, finite: bool = True) -> None:
    """Every leaf of ``value`` is a number at exactly ``depth`` levels of lists (tuples, arrays too)."""
    stack = [(value, 0)]
    while stack:
        item, level = stack.pop()
        if level < depth:
            if isinstance(item, np.ndarray):
                if item.ndim != depth - level or item.dtype.kind not in "iuf":
                    raise SceneError(
                        f"{field_name}: expected numbers {depth} list(s) deep, got {show(value)}"
                    )
                continue
            if not isinstance(item, (list, tuple)):
                raise SceneError(f"{field_name}: expected numbers {depth} list(s) deep, got {show(value)}")
            stack.extend((v, level + 1) for v in reversed(item))  # the first bad leaf is reported
            continue
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, numbers.Real):
            raise SceneError(f"{field_name}: expected numbers, got {show(item)} in {show(value)}")
        try:
            ok = math.isfinite(item) or not finite
        except OverflowError:  # an int beyond the float range
            ok = False
        if not ok:
            raise SceneError(f"{field_name}: values must be finite, got {show(value)}")


def polygon(value: Any, field_name: str) -> np.ndarray:
    """A validated simple polygon as a (k, 2) CCW array without the closing vertex."""
    if isinstance(value, (list, tuple)):
        check_budget(len(value), MAX_VERTICES, f"{field_name}:", "vertices", verb="has")
    arr = floats(value, field_name, depth=2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise SceneError(f"{field_name}: expected a list of [x, y] vertices, got {show(value)}")
    if len(arr) >= 2 and np.array_equal(arr[0], arr[-1]):
        arr = arr[:-1]
    if len(arr) < 3:
        raise SceneError(f"{field_name}: a polygon needs at least 3 vertices, got {len(arr)}")
    poly = Polygon(arr)
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        raise SceneError(f"{field_name}: polygon is not simple ({reason})")
    if poly.area <= 1e-12:
        raise SceneError(f"{field_name}: polygon is degenerate (zero area)")
    # Repeated vertices would make zero-length edges; shapely accepts them.
    edges = np.roll(arr, -1, axis=0) - arr
    if np.any(np.hypot(edges[:, 0], edges[:, 1]) <= 1e-12):
        raise SceneError(f"{field_name}: polygon has a repeated vertex")
    if not poly.exterior.is_ccw:
        arr = arr[::-1].copy()
    return frozen(arr)


def frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    arr.setflags(write=False)
    return arr


def check_keys(obj: Any, allowed: set[str], field_name: str) -> dict:
    if not isinstance(obj, dict):
        raise SceneError(f"{field_name}: expected an object, got {type(obj).__name__}")
    unknown = sorted(set(obj) - allowed)
    if unknown:
        raise SceneError(
            f"{field_name}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(sorted(allowed))}"
        )
    return obj


def as_list(obj: Any, field_name: str) -> list:
    if not isinstance(obj, list):
        raise SceneError(f"{field_name}: expected a list, got {type(obj).__name__}")
    return obj


def name_of(obj: dict, field_name: str, default: str) -> str:
    name = obj.get("name", default)
    if not isinstance(name, str):
        raise SceneError(f"{field_name}.name: expected a string, got {show(name)}")
    return name
