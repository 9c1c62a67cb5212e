"""A digest of the whole state of an env, for tests that a refused call changed nothing.

Every attribute of ``env.unwrapped`` is walked: arrays by dtype, shape and bytes, generators
by their bit generator's state, numbers and strings by repr, containers and plain objects
(the world, fire, field and measurement records) by their own attributes, read without
triggering anything lazy, and shapely geometries by WKB.
Only the caches of derived, immutable set-ups are left out (the world variants and spawners
kept for reuse, the renderers, the step kernel's kept bundle of arguments), since building one
more of those is no change of state.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import shapely

# memoised set-ups, not state: a refused reset may add an entry without changing the episode
# (the kept bundle holds the very arrays and world digested under their own names)
CACHES = frozenset({"_worlds", "_viewers", "_kept"})


def state_digest(env: Any) -> str:
    """sha256 over every part of the state of ``env`` (see the module docstring)."""
    u = getattr(env, "unwrapped", env)
    h = hashlib.sha256()
    seen: set[int] = set()
    for key in sorted(vars(u)):
        if key in CACHES:
            continue
        h.update(key.encode())
        _feed(h, getattr(u, key), seen, 0)
    return h.hexdigest()


def _feed(h: Any, value: Any, seen: set[int], depth: int) -> None:
    if value is None or isinstance(value, (bool, int, float, complex, str, bytes, np.generic)):
        h.update(repr(value).encode())
        return
    if isinstance(value, np.ndarray):
        h.update(f"{value.dtype}{value.shape}".encode())
        if value.dtype.kind == "O":
            for item in value.ravel():
                _feed(h, item, seen, depth + 1)
        else:
            h.update(np.ascontiguousarray(value).tobytes())
        return
    if isinstance(value, np.random.Generator):
        h.update(repr(value.bit_generator.state).encode())
        return
    if isinstance(value, shapely.Geometry):
        h.update(value.wkb)
        return
    if id(value) in seen or depth > 6 or callable(value) and not hasattr(value, "__dict__"):
        h.update(type(value).__name__.encode())
        return
    seen.add(id(value))
    if isinstance(value, dict):
        # dict's own storage, and a subclass's attributes and slots
        for k in sorted(dict.keys(value), key=repr):
            if k in CACHES:
                continue
            h.update(repr(k).encode())
            _feed(h, dict.__getitem__(value, k), seen, depth + 1)
        if type(value) is not dict:
            _feed_attributes(h, value, seen, depth)
    elif isinstance(value, (list, tuple, set, frozenset)):
        h.update(f"{type(value).__name__}{len(value)}".encode())
        items = sorted(value, key=repr) if isinstance(value, (set, frozenset)) else value
        for item in items:
            _feed(h, item, seen, depth + 1)
    elif hasattr(type(value), "__dict__"):
        _feed_attributes(h, value, seen, depth)
    else:
        h.update(repr(value).encode())


def _feed_attributes(h: Any, value: Any, seen: set[int], depth: int) -> None:
    """The instance's own attributes and slots, read without getattr: a lazy record must not
    change by being digested."""
    h.update(type(value).__name__.encode())
    own = dict(vars(value)) if hasattr(value, "__dict__") else {}
    for cls in type(value).__mro__:
        for slot in getattr(cls, "__slots__", ()):
            if slot not in own and slot != "__dict__":
                descriptor = cls.__dict__.get(slot)
                try:
                    own[slot] = descriptor.__get__(value, cls) if descriptor is not None else None
                except AttributeError:  # a slot not set
                    own[slot] = None
    for k in sorted(own):
        if k in CACHES:
            continue
        h.update(k.encode())
        _feed(h, own[k], seen, depth + 1)
