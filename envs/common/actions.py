"""Action spaces of the walking agents, and the check and conversion of an action dict.

Continuous actions are ``Box(-1, 1, (2,), float32)``: a desired velocity as a fraction of the
maximum speed. Discrete actions are ``Discrete(9)``: 0 stands still, 1-8 walk toward E, NE, N,
NW, W, SW, S, SE at a fixed fraction of the maximum speed.

An action dict becomes one ``(n, 2)`` float64 array in the order of ``env.agents``. The fast
path joins the bytes of the values when all are float32 pairs (what the Box space samples), and
otherwise reads them with one ``np.array``, which also finds whether they all have one shape.
Actions for agents that have already finished are dropped, as PettingZoo's own envs do; any
problem (a name that is no agent of the env, a missing action, a wrong shape, a NaN, a value
outside the space, a bool where a number belongs) falls to a slow path that raises an
InputError naming the agent.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from operator import attrgetter

import numpy as np
from gymnasium import spaces

from antmarch.planners.errors import InputError
from antmarch.planners.jit import njit

__all__ = [
    "DISCRETE_DIRECTIONS",
    "ActionAdapter",
    "batch_box_fractions",
    "batch_discrete_fractions",
    "kernel_readable",
]

_S = float(np.sqrt(0.5))
# A bool is not an action, alone or among integers (numpy would read True as 1).
_BOOL_TYPES = frozenset({bool, np.bool_})
_BOOL_DTYPE = np.dtype(np.bool_)
_dtype_of = attrgetter("dtype")
_ndim_of = attrgetter("ndim")
_F32_DTYPE = np.dtype(np.float32)
# agents from which a vectorised look at the stacked actions comes before a look at each value
_MANY = 100


def _holds_bool(values: list) -> bool:
    """Whether a bool hides among continuous action values: numpy stacks ``[True, False]`` or a
    bool array among float arrays as numbers. Arrays (and numpy scalars) are judged by their
    dtypes in one pass, with no look at their numbers; only lists and tuples are looked into."""
    try:
        return _BOOL_DTYPE in set(map(_dtype_of, values))
    except AttributeError:  # a list, a tuple or a Python number among them
        pass
    for v in values:
        if isinstance(v, (list, tuple)):
            if _BOOL_TYPES & set(map(type, v)):
                return True
        elif type(v) in _BOOL_TYPES or getattr(v, "dtype", None) == _BOOL_DTYPE:
            return True
    return False


def _packed_float32(values: list, n: int) -> np.ndarray | None:
    """The continuous actions as ``(n, 2)`` float64 when every value is a 1-D float32 array of
    two numbers within [-1, 1] (what the Box space samples); None otherwise, for the general
    path to decide.

    Stacking makes numpy work out each value's shape and dtype as it goes; here three passes over
    the values' dtypes, dimensions and lengths make sure that each holds exactly its own two
    numbers, and their bytes are then joined in one pass (a value that is not contiguous
    refuses its buffer). Same values as the general path, bit for bit."""
    try:
        dtypes = list(map(_dtype_of, values))
    except AttributeError:  # a list, a tuple or a Python number among them
        return None
    if (
        dtypes.count(_F32_DTYPE) != n
        or list(map(_ndim_of, values)).count(1) != n
        or list(map(len, values)).count(2) != n
    ):
        return None
    try:
        raw = b"".join(values)
    except (TypeError, ValueError, BufferError):
        return None
    arr = np.frombuffer(raw, dtype=np.float32).reshape(n, 2)
    if not (np.abs(arr) <= 1.0).all():  # also false for NaN
        return None
    return arr.astype(np.float64)


# the dtypes of actions that the batch's action kernels read as they are
_KERNEL_DTYPES = frozenset(
    np.dtype(t)
    for t in (
        np.float32,
        np.float64,
        np.int8,
        np.int16,
        np.int32,
        np.int64,
        np.uint8,
        np.uint16,
        np.uint32,
        np.uint64,
    )
)


def kernel_readable(arr: np.ndarray) -> np.ndarray:
    """``arr`` as the action kernels read it: in the machine's byte order, and float16 or
    longdouble as float64 (as numpy casts them); the same values."""
    if arr.dtype in _KERNEL_DTYPES:
        return arr
    native = arr.dtype.newbyteorder("=")
    return arr.astype(native if native in _KERNEL_DTYPES else np.float64)


@njit(cache=True, error_model="numpy")
def batch_box_fractions(actions, alive, out):
    """A batch's continuous actions ``actions`` (E, N, 2), any real dtype, into ``out`` (E, N, 2)
    float64, in one pass; returns ``e * N + a`` of the first agent ``alive[e, a]`` whose action
    is NaN or outside [-1, 1], else -1. Such an action of an agent not alive is ignored: its
    row of ``out`` is set to 0."""
    n = alive.shape[1]
    for e in range(alive.shape[0]):
        for a in range(n):
            x = np.float64(actions[e, a, 0])
            y = np.float64(actions[e, a, 1])
            if abs(x) <= 1.0 and abs(y) <= 1.0:  # also false for NaN
                out[e, a, 0] = x
                out[e, a, 1] = y
            elif alive[e, a]:
                return e * n + a
            else:
                out[e, a, 0] = 0.0
                out[e, a, 1] = 0.0
    return -1


@njit(cache=True, error_model="numpy")
def batch_discrete_fractions(actions, alive, table, out):
    """A batch's discrete actions ``actions`` (E, N), any integer dtype, as the rows of ``table``
    (9, 2) into ``out`` (E, N, 2); returns ``e * N + a`` of the first agent ``alive[e, a]`` whose
    action is outside 0..8, else -1 (such an action of an agent not alive stands still)."""
    n = alive.shape[1]
    for e in range(alive.shape[0]):
        for a in range(n):
            v = actions[e, a]
            row = 0
            if v >= 0 and v <= 8:
                row = np.int64(v)
            elif alive[e, a]:
                return e * n + a
            out[e, a, 0] = table[row, 0]
            out[e, a, 1] = table[row, 1]
    return -1


# Unit vectors of the 9 discrete actions: stand, then E, NE, N, NW, W, SW, S, SE.
DISCRETE_DIRECTIONS = np.array(
    [[0, 0], [1, 0], [_S, _S], [0, 1], [-_S, _S], [-1, 0], [-_S, -_S], [0, -1], [_S, -_S]],
    dtype=np.float64,
)
DISCRETE_DIRECTIONS.setflags(write=False)


class ActionAdapter:
    """Builds the action spaces and turns action dicts into ``(n, 2)`` velocity fractions."""

    def __init__(self, continuous: bool, discrete_fraction: float = 1.0) -> None:
        """``discrete_fraction``: the speed of a discrete move, as a fraction of the maximum speed."""
        if not isinstance(continuous, (bool, np.bool_)):
            raise InputError(f"continuous_actions: expected True or False, got {continuous!r}")
        if not 0.0 < discrete_fraction <= 1.0:
            raise InputError(f"discrete_fraction: must be in (0, 1], got {discrete_fraction!r}")
        self.continuous = bool(continuous)
        self._table = DISCRETE_DIRECTIONS * float(discrete_fraction)

    def new_space(self) -> spaces.Space:
        """A fresh space object (each agent keeps its own, so each can be seeded alone)."""
        if self.continuous:
            return spaces.Box(-1.0, 1.0, (2,), np.float32)
        return spaces.Discrete(9)

    def describe(self) -> str:
        return "Box(-1, 1, (2,), float32)" if self.continuous else "Discrete(9)"

    @staticmethod
    def check_names(actions: Mapping, known: Mapping[str, int]) -> None:
        """Raise ValueError unless ``actions`` is a mapping whose every key is in ``known``."""
        if not isinstance(actions, Mapping):
            raise InputError(f"actions: expected a dict agent -> action, got {type(actions).__name__}")
        for name in actions:
            if name not in known:
                raise InputError(
                    f"actions: unknown agent {name!r}; agents are leader_<g> and follower_<g>_<i>"
                )

    def to_array(
        self,
        actions: Mapping,
        agents: Sequence[str],
        index_in_agents: Mapping[str, int],
        known: Mapping[str, int] | None = None,
    ) -> np.ndarray:
        """The actions as an ``(len(agents), 2)`` float64 array in the order of ``agents``.

        ``index_in_agents`` maps each name in ``agents`` to its row; an action for a name in
        ``known`` (every agent of the env) that is not in ``agents`` (it has finished) is
        ignored. Raises ValueError naming the agent for a name not in ``known``, a missing
        action, a wrong shape, a NaN or a value outside the action space.
        """
        if not isinstance(actions, Mapping):
            raise InputError(f"actions: expected a dict agent -> action, got {type(actions).__name__}")
        n = len(agents)
        if len(actions) == n and list(actions) == agents:
            values = list(actions.values())
            fast = self._fast(values, n)
            if fast is not None:
                return fast
            return self._slow(values, agents)
        rows: list = [None] * n
        for name, value in actions.items():
            row = index_in_agents.get(name)
            if row is None:
                if known is not None and name in known:
                    continue  # an agent that has finished: ignored
                raise InputError(
                    f"actions: unknown agent {name!r}; agents are leader_<g> and follower_<g>_<i>"
                )
            rows[row] = value
        for row, value in enumerate(rows):
            if value is None:
                raise InputError(f"actions: no action for agent {agents[row]!r}")
        fast = self._fast(rows, n)
        return fast if fast is not None else self._slow(rows, agents)

    def array_to_velocity(self, actions: np.ndarray, agents: Sequence[str]) -> np.ndarray:
        """An action array (one row per agent of ``agents``, in order) as ``(n, 2)`` float64.

        Continuous: ``(n, 2)`` numbers in [-1, 1]; discrete: ``(n,)`` integers in 0..8. Raises
        ValueError naming the first bad agent, or the shape.
        """
        arr = np.asarray(actions)
        n = len(agents)
        if arr.dtype == _BOOL_DTYPE:
            raise InputError(f"actions: expected numbers, got an array of bools of shape {arr.shape}")
        want = (n, 2) if self.continuous else (n,)
        if arr.shape != want:
            raise InputError(f"actions: expected shape {want} for {n} agents, got {arr.shape}")
        if self.continuous:
            if arr.dtype.kind in "fiu":
                out = arr.astype(np.float64)
                if (np.abs(out) <= 1.0).all():  # also false for NaN
                    return out
        elif arr.dtype.kind in "iu" and (n == 0 or (arr.min() >= 0 and arr.max() <= 8)):
            return self._table[arr]
        return self._slow(list(arr), agents)

    def _fast(self, values: list, n: int) -> np.ndarray | None:
        if n == 0:
            return np.zeros((0, 2), dtype=np.float64)
        if self.continuous:
            packed = _packed_float32(values, n)
            if packed is not None:
                return packed
            # One (n, 2) array only if every value has shape (2,): a concatenation would also take
            # lengths that merely add up to 2n, and so hand one agent's numbers to the next.
            try:
                arr = np.array(values)
            except (ValueError, TypeError):
                return None
            if arr.shape != (n, 2) or arr.dtype.kind not in "fiu":
                return None
            # A bool can only have become a row of 0s and 1s: in a large crowd the values are
            # looked at only when the stacked array has such a row (one pass over the array costs
            # less than one over the values); a few values are looked at directly.
            if (n < _MANY or (np.abs(arr - 0.5) == 0.5).all(axis=1).any()) and _holds_bool(values):
                return None
            arr = arr.astype(np.float64, copy=False)
            if not (np.abs(arr) <= 1.0).all():  # also false for NaN
                return None
            return arr
        if _BOOL_TYPES & set(map(type, values)):
            return None  # numpy would read True among ints as 1: the slow path refuses it by name
        try:
            arr = np.array(values)
        except (ValueError, TypeError):
            return None
        if arr.shape != (n,) or arr.dtype.kind not in "iu":
            return None
        if arr.min() < 0 or arr.max() > 8:
            return None
        return self._table[arr]

    def _slow(self, values: list, agents: Sequence[str]) -> np.ndarray:
        """Check every action alone, so the error names the first bad one."""
        out = np.empty((len(agents), 2), dtype=np.float64)
        for row, (name, value) in enumerate(zip(agents, values)):
            out[row] = self._one(name, value)
        return out

    def _one(self, name: str, value: object) -> np.ndarray:
        where = f"action of agent {name!r}"
        try:
            arr = np.asarray(value)
        except (ValueError, TypeError):
            raise InputError(f"{where}: expected {self.describe()}, got {value!r}") from None
        if self.continuous:
            if arr.shape != (2,) or arr.dtype.kind not in "fiu" or _holds_bool([value]):
                raise InputError(f"{where}: expected {self.describe()}, got {value!r}")
            arr = arr.astype(np.float64)
            if not np.isfinite(arr).all():
                raise InputError(f"{where}: must be finite, got {value!r}")
            if not (np.abs(arr) <= 1.0).all():
                raise InputError(f"{where}: outside {self.describe()}, got {value!r}")
            return arr
        if arr.shape != () or arr.dtype.kind not in "iu" or type(value) in _BOOL_TYPES:
            raise InputError(f"{where}: expected an integer of {self.describe()}, got {value!r}")
        k = int(arr)
        if not 0 <= k <= 8:
            raise InputError(f"{where}: outside {self.describe()}, got {value!r}")
        return self._table[k]
