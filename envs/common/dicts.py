"""Fast building of the PettingZoo per-agent dicts.

At 1000 agents the dicts are a large part of a step, so each is built in one C-level pass:
observations as ``dict(zip(names, rows))``, rewards from one ``tolist()``, and the flags
copied from a shared all-False template unless some agent is done.

Per-agent infos are the exception: a nested dict per agent costs more than the whole
simulation step. :class:`LazyInfos` is a real ``dict`` keyed by agent whose values are built
on the first read, from arrays of that step that nothing changes afterwards; a loop that never
reads the infos does not pay for them, and one that does sees plain dicts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["AgentDicts", "LazyInfos"]


class AgentDicts:
    """Builds the per-agent dicts for one list of live agents."""

    def __init__(self, agents: Sequence[str] = ()) -> None:
        self.set_agents(agents)

    def set_agents(self, agents: Sequence[str]) -> None:
        """Take a new list of live agents (after a reset or once agents are done)."""
        self.agents = list(agents)
        self.index = {name: i for i, name in enumerate(self.agents)}
        self._false = dict.fromkeys(self.agents, False)
        self._pending = dict.fromkeys(self.agents, _PENDING)

    def observations(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """``rows[i]`` (a view of a fresh per-step array) is the observation of ``agents[i]``."""
        return dict(zip(self.agents, rows))

    def rewards(self, values: np.ndarray) -> dict[str, float]:
        return dict(zip(self.agents, values.tolist()))

    def flags(self, mask: np.ndarray | None) -> dict[str, bool]:
        """A bool per agent; the shared all-False template when nothing is set."""
        if mask is None or not mask.any():
            return self._false.copy()
        return dict(zip(self.agents, mask.tolist()))

    def all_true(self) -> dict[str, bool]:
        return dict.fromkeys(self.agents, True)

    def infos(self, build: Callable[[], dict[str, Any]]) -> LazyInfos:
        """:class:`LazyInfos` over the live agents (copied from a template: no per-agent work)."""
        return LazyInfos._from_pending(self._pending, build)


_PENDING = object()


class LazyInfos(dict):
    """A dict agent -> info dict whose values are built on the first read.

    ``build()`` returns the complete ``{agent: info}`` dict; until something reads a value the
    keys map to a placeholder. Every way of reading values (``[]``, ``get``, ``values``,
    ``items``, iteration into another dict, ``copy``, ``==``, ``repr``, pickling) builds them
    first, so it behaves as the plain dict ``build()`` returns.
    """

    __slots__ = ("_build",)

    def __init__(self, agents: Sequence[str], build: Callable[[], dict[str, Any]]) -> None:
        super().__init__(dict.fromkeys(agents, _PENDING))
        self._build: Callable[[], dict[str, Any]] | None = build

    @classmethod
    def _from_pending(cls, pending: dict, build: Callable[[], dict[str, Any]]) -> LazyInfos:
        # ``pending`` maps every agent to the placeholder already: one C-level copy.
        self = dict.__new__(cls)
        dict.update(self, pending)
        self._build = build
        return self

    def _ready(self) -> None:
        build = self._build
        if build is not None:
            self._build = None
            built = build()
            for key in dict.keys(self):
                dict.__setitem__(self, key, built[key])

    def materialize(self) -> LazyInfos:
        """Build the values now; returns self."""
        self._ready()
        return self

    # Overriding __iter__ makes CPython's dict merge (dict(x), {**x}, update) take the
    # keys()/__getitem__ path, which builds the values, instead of copying the placeholders.
    def __iter__(self):
        return dict.__iter__(self)

    def __getitem__(self, key):
        self._ready()
        return dict.__getitem__(self, key)

    def get(self, key, default=None):
        self._ready()
        return dict.get(self, key, default)

    def values(self):
        self._ready()
        return dict.values(self)

    def items(self):
        self._ready()
        return dict.items(self)

    def pop(self, *args):
        self._ready()
        return dict.pop(self, *args)

    def popitem(self):
        self._ready()
        return dict.popitem(self)

    def setdefault(self, key, default=None):
        self._ready()
        return dict.setdefault(self, key, default)

    def update(self, *args, **kwargs):
        self._ready()
        return dict.update(self, *args, **kwargs)

    def __setitem__(self, key, value):
        self._ready()
        dict.__setitem__(self, key, value)

    def copy(self) -> dict:
        self._ready()
        return dict(dict.items(self))

    __copy__ = copy

    def __deepcopy__(self, memo):
        import copy

        return copy.deepcopy(self.copy(), memo)

    def __reduce__(self):
        return (dict, (self.copy(),))

    def __eq__(self, other):
        self._ready()
        if isinstance(other, LazyInfos):
            other._ready()
        return dict.__eq__(self, other)

    def __ne__(self, other):
        result = self.__eq__(other)
        return result if result is NotImplemented else not result

    __hash__ = None  # type: ignore[assignment]

    def __or__(self, other):
        return self.copy() | other

    def __ror__(self, other):
        return dict(other) | self.copy()

    def __ior__(self, other):
        self.update(other)
        return self

    def __repr__(self) -> str:
        self._ready()
        return dict.__repr__(self)
