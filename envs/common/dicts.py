"""Fast building of the PettingZoo per-agent dicts.

At 1000 agents the dicts are a large part of a step, so each is built in C-level passes: a
copy of a template dict of the live agents' names (sized once, so never resized), then one
``update`` with the values (the rewards from one ``tolist()``; the flags only when some agent
is done).

The observations and the infos are pooled views of one array or table per step;
:class:`AgentDicts` says how, and why one kept from an earlier step still holds its values.
"""

from __future__ import annotations

import gc
import sys
from collections.abc import Sequence
from itertools import repeat

import numpy as np

from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit

__all__ = ["OBS_POOL", "AgentDicts", "AgentInfo", "InfoSchema", "InfoTable", "info_rows"]


class AgentDicts:
    """Builds the per-agent dicts for one list of live agents.

    The observations are rows of one array per step, and ``obs[agent]`` a view of its row. Making a
    thousand views costs more than the rest of the dict, so the arrays are pooled with views of
    all their rows made once (:meth:`AgentDicts.new_observations`): a step reuses an array only when
    nothing but the pool refers to it or to any of its rows (the CPython reference counts say so),
    so an observation kept from an earlier step, or any view of it, still holds that step's values.

    Per-agent infos are the exception: a dict of a dozen Python floats per agent costs more than
    the whole simulation step. Each step instead fills one ``(n, k)`` float64 table of every live
    agent's info values (:class:`InfoTable`, one vectorised pass) and ``infos[agent]`` is an
    :class:`AgentInfo` over its row. The table is fresh each step and nothing
    writes it afterwards, so an info kept from an earlier step still holds that step's values; an
    :class:`AgentInfo` is a real ``dict`` that reads one key from its row, and fills itself from it
    on any other read. The objects themselves are pooled: one that nobody but the env refers to any
    more is pointed at a later step's table instead of being made again (:meth:`AgentDicts.infos`).
    """

    def __init__(self, agents: Sequence[str] = ()) -> None:
        self._pools: tuple[list[AgentInfo], list[AgentInfo]] = ([], [])
        self._tables: list[InfoTable | None] = [None, None]  # the table each pool's objects read
        self._turn = 0
        # Each entry: [array, a view of each of its rows, the dict agent -> view of the live
        # agents or None]; the dicts handed out are copies of that dict.
        self._obs_pool: list[list] = []
        self._info_dicts: list[dict | None] = [None, None]  # each pool's dict agent -> object
        self.set_agents(agents)

    def set_agents(self, agents: Sequence[str]) -> None:
        """Take a new list of live agents (after a reset or once agents are done)."""
        self.agents = list(agents)
        self.index = {name: i for i, name in enumerate(self.agents)}
        self._false = dict.fromkeys(self.agents, False)
        # The dicts of the pooled objects hold the old agents' names: made again when needed.
        self._info_dicts = [None, None]
        for entry in self._obs_pool:
            entry[2] = None

    def new_observations(self, dim: int, dtype: type = np.float32) -> np.ndarray:
        """An ``(len(agents), dim)`` array for a step's observations, to fill and pass to
        :meth:`observations`, which then hands out views of its rows made once.

        It is the first of the :data:`OBS_POOL` arrays kept here that nothing but the pool refers
        to any more, neither to it nor to a view of one of its rows; or a new one. So nothing a
        caller still holds is written to. Its contents are undefined until filled.
        """
        n = len(self.agents)
        pool = self._obs_pool
        for entry in pool:
            if entry[0].shape[0] >= n and entry[0].shape[1] == dim and entry[0].dtype == dtype:
                if _unheld(entry):
                    return entry[0][:n]
        array = np.empty((n, dim), dtype=dtype)
        entry = [array, list(array), None]
        if len(pool) < OBS_POOL:
            pool.append(entry)
        else:  # every kept one is held: the pool lets the last go (its holder keeps it)
            pool[-1] = entry
        return array[:n]

    def observations(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """``rows[i]`` is the observation of ``agents[i]``; ``rows`` is a fresh array of this
        step, best from :meth:`new_observations` (any other is handed out as views made now)."""
        base = rows.base
        for entry in self._obs_pool:
            if entry[0] is base and rows.shape[0] == len(self.agents):
                if entry[2] is None:
                    entry[2] = self._by_agent(entry[1])
                return entry[2].copy()
        return dict(zip(self.agents, rows))

    def rewards(self, values: np.ndarray) -> dict[str, float]:
        return self._by_agent(values.tolist())

    def flags(self, mask: np.ndarray | None) -> dict[str, bool]:
        """A bool per agent; the shared all-False template when nothing is set."""
        if mask is None or not mask.any():
            return self._false.copy()
        return self._by_agent(mask.tolist())

    def _by_agent(self, values) -> dict:
        """``agents[i] -> values[i]``: a copy of the names' template (sized once, so the dict is
        never resized as it fills), updated in one pass."""
        out = self._false.copy()
        out.update(zip(self.agents, values))
        return out

    def all_true(self) -> dict[str, bool]:
        return dict.fromkeys(self.agents, True)

    def infos(self, table: InfoTable) -> dict[str, AgentInfo]:
        """``infos[agents[i]]`` is an :class:`AgentInfo` of row ``i`` of ``table``'s values.

        The objects are kept in two pools, used by turns, each with its own table that its
        objects read: a step hands out the pool of two steps before, whose objects a training
        loop has dropped by then, and points that pool's table at the step's values. So a loop
        that drops its infos makes no object for them, and points a thousand of them at a new
        step with one assignment. An object is reused only if nothing but its pool refers to it
        (its CPython reference count says so); one that a caller still holds is given a table
        of its own with its step's values and is replaced in the pool by a new object. So an
        info kept from an earlier step still holds that step's values.
        """
        n = len(self.agents)
        self._turn ^= 1
        pool, shared = self._pools[self._turn], self._tables[self._turn]
        if shared is None or shared.schema is not table.schema:
            pool.clear()
            self._info_dicts[self._turn] = None
            shared = self._tables[self._turn] = InfoTable(table.schema, table.values)
        # The pool's dict (agent -> object), when it is there, holds every object of the pool.
        named = self._info_dicts[self._turn]
        if named is not None and len(named) != len(pool):
            named = self._info_dicts[self._turn] = None
        # Only the pool, its dict and getrefcount's own argument refer to a free object. Every
        # held one, also one past the rows this step needs (agents have finished), is cut loose.
        free = 2 if named is None else 3
        busy: list[int] = []
        if sum(map(sys.getrefcount, pool)) != free * len(pool):  # some is held: find which
            counts = np.fromiter(map(sys.getrefcount, pool), dtype=np.int64, count=len(pool))
            busy = (counts != free).nonzero()[0].tolist()
        for i in busy:
            held = pool[i]
            if held._table is shared:  # unread: it keeps its step's values
                held._table = InfoTable(shared.schema, shared.values)
            pool[i] = AgentInfo(shared, i)
            if named is not None:
                named[self.agents[i]] = pool[i]
        if len(pool) > n:
            del pool[n:]
        for i in shared.filled:  # filled objects nobody holds: emptied, reading the table again
            if i < len(pool) and pool[i]._table is None:
                dict.clear(pool[i])
                pool[i]._table = shared
        shared.filled = []
        shared.values = table.values
        if len(pool) < n:
            paused = n - len(pool) > 256 and gc.isenabled()
            if paused:
                gc.disable()  # a thousand new objects would set off collections in the middle
            try:
                pool.extend(map(AgentInfo, repeat(shared, n - len(pool)), range(len(pool), n)))
            finally:
                if paused:
                    gc.enable()
        if named is None or len(named) != n:
            named = self._info_dicts[self._turn] = self._by_agent(pool)
        return named.copy()

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_pools"] = ([], [])  # made again as the steps need them
        state["_tables"] = [None, None]
        state["_obs_pool"] = []
        state["_info_dicts"] = [None, None]
        return state


# How many observation arrays the pool keeps: a loop holds the last step's while it steps,
# a wrapper may hold one more.
OBS_POOL = 3


def _unheld(entry: list) -> bool:
    """Whether nothing but the pool refers to ``entry``'s array or to any view of its rows.

    The array is referred to by the entry, by getrefcount's argument and by each row view (its
    base); each view by the list, by getrefcount's argument and, for the live agents' rows, by
    the entry's dict. A view of a view, or a slice of the array, has the array as its base, so it
    counts on the array."""
    views, named = entry[1], entry[2]
    if sys.getrefcount(entry[0]) != 2 + len(views):
        return False
    # The entry's dict refers to the first len(named) views once more.
    in_dict = 0 if named is None else len(named)
    if views and sys.getrefcount(views[0]) != 2 + (in_dict > 0):  # a held dict holds every row
        return False
    return sum(map(sys.getrefcount, views)) == 2 * len(views) + in_dict


class InfoSchema:
    """The keys of an env's infos, in order, and which of them are flags (reported as bools)."""

    __slots__ = ("keys", "column", "flags")

    def __init__(self, keys: Sequence[str], flags: Sequence[str] = ()) -> None:
        self.keys = tuple(keys)
        if len(set(self.keys)) != len(self.keys):
            raise InputError(f"info keys: duplicates in {self.keys}")
        unknown = set(flags) - set(self.keys)
        if unknown:
            raise InputError(f"info flags: {sorted(unknown)} are not info keys {self.keys}")
        self.column = {k: i for i, k in enumerate(self.keys)}
        self.flags = frozenset(self.column[k] for k in flags)

    def table(self, values: np.ndarray) -> InfoTable:
        return InfoTable(self, values)


class InfoTable:
    """One step's info values: ``values[i, j]`` is key ``schema.keys[j]`` of row ``i``'s agent.

    ``filled`` lists the rows whose :class:`AgentInfo` has filled itself (the pool that reuses
    them empties those).
    """

    __slots__ = ("schema", "values", "filled")

    def __init__(self, schema: InfoSchema, values: np.ndarray) -> None:
        if values.ndim != 2 or values.shape[1] != len(schema.keys):
            raise InputError(f"info values: expected shape (n, {len(schema.keys)}), got {values.shape}")
        values.setflags(write=False)
        self.schema = schema
        self.values = values
        self.filled: list[int] = []


def _cell(table: InfoTable, row: int, col: int) -> float | bool:
    """One value of ``table`` as an info holds it: a float, or a bool for a flag column."""
    value = table.values.item(row, col)
    return value != 0.0 if col in table.schema.flags else value


class AgentInfo(dict):
    """One agent's info: a real ``dict``, filled from its row of the step's table on first read.

    Until something reads it, it holds only a reference to the :class:`InfoTable` and the row,
    so handing out every agent's info costs one small object each. Reading one key (``[]``,
    ``get``, ``in``) reads that key's cell of the table; every other way of reading it (``len``,
    iteration, ``keys``/``values``/``items``, ``dict(info)``, ``{**info}``, ``copy``, ``==``,
    ``repr``, JSON, pickling) and every write fill it first, and from then on it is a plain dict
    of floats (flags as bools), which a caller may also write to.
    """

    __slots__ = ("_table", "_row")

    def __init__(self, table: InfoTable, row: int) -> None:  # noqa: D107 (dict.__init__ not called)
        self._table: InfoTable | None = table
        self._row = row

    def _ready(self) -> None:
        table = self._table
        if table is not None:
            self._table = None
            table.filled.append(self._row)
            schema = table.schema
            values = table.values[self._row].tolist()
            for col in schema.flags:
                values[col] = values[col] != 0.0
            for key, value in zip(schema.keys, values):
                if not dict.__contains__(self, key):
                    dict.__setitem__(self, key, value)

    # Overriding __iter__ makes CPython's dict merge (dict(x), {**x}, update) take the
    # keys()/__getitem__ path, which fills the values, instead of copying the empty storage.
    def __iter__(self):
        self._ready()
        return dict.__iter__(self)

    def __reversed__(self):
        self._ready()
        return dict.__reversed__(self)

    def __len__(self) -> int:
        self._ready()
        return dict.__len__(self)

    # Reading one key before the rest are filled looks it up in the table alone: a training loop
    # that asks every info for a key or two each step (SB3 asks for "episode" and "is_success")
    # pays a lookup per key, not the filling of every info. A key not in the schema is in no
    # info until a caller writes it, and writing fills first.
    def __contains__(self, key: object) -> bool:
        table = self._table
        if table is not None:
            return key in table.schema.column
        return dict.__contains__(self, key)

    def __getitem__(self, key):
        table = self._table
        if table is not None:
            col = table.schema.column.get(key)
            if col is None:
                raise KeyError(key)
            return _cell(table, self._row, col)
        return dict.__getitem__(self, key)

    def get(self, key, default=None):
        table = self._table
        if table is not None:
            col = table.schema.column.get(key)
            return default if col is None else _cell(table, self._row, col)
        return dict.get(self, key, default)

    def keys(self):
        self._ready()
        return dict.keys(self)

    def values(self):
        self._ready()
        return dict.values(self)

    def items(self):
        self._ready()
        return dict.items(self)

    def __setitem__(self, key, value) -> None:
        self._ready()
        dict.__setitem__(self, key, value)

    def __delitem__(self, key) -> None:
        self._ready()
        dict.__delitem__(self, key)

    def pop(self, *args):
        self._ready()
        return dict.pop(self, *args)

    def popitem(self):
        self._ready()
        return dict.popitem(self)

    def setdefault(self, key, default=None):
        self._ready()
        return dict.setdefault(self, key, default)

    def update(self, *args, **kwargs) -> None:
        self._ready()
        dict.update(self, *args, **kwargs)

    def clear(self) -> None:
        if self._table is not None:
            self._table.filled.append(self._row)
            self._table = None
        dict.clear(self)

    def copy(self) -> dict:
        """A plain dict of the same keys and values."""
        self._ready()
        return dict(dict.items(self))

    __copy__ = copy

    def __deepcopy__(self, memo: dict) -> dict:
        import copy

        return copy.deepcopy(self.copy(), memo)

    def __reduce__(self):
        return (dict, (self.copy(),))

    def __eq__(self, other: object):
        self._ready()
        if isinstance(other, AgentInfo):
            other._ready()
        return dict.__eq__(self, other)

    def __ne__(self, other: object):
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


@njit(cache=True)
def info_rows(terms, status, idx, codes, source, columns, out):
    """One step's info values into ``out`` (n, T + F + M), row ``k`` for agent ``idx[k]``.

    ``terms`` (n, T) are its reward terms, then one flag (1.0 or 0.0) per code of ``codes``
    (F) for whether ``status[idx[k]]`` is that code, then the ``columns`` (M) of ``source``
    (N, m), the env's per-agent metrics.
    """
    t = terms.shape[1]
    f = codes.shape[0]
    for k in range(idx.shape[0]):
        i = idx[k]
        for j in range(t):
            out[k, j] = terms[k, j]
        for j in range(f):
            out[k, t + j] = 1.0 if status[i] == codes[j] else 0.0
        for j in range(columns.shape[0]):
            out[k, t + f + j] = source[i, columns[j]]
