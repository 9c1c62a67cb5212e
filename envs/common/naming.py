"""Groups of a leader and its followers: agent names, column order and follower spacing.

Every group ``g`` has one leader ``leader_<g>`` and ``n_followers`` followers
``follower_<g>_<i>`` (``i`` from 0). The followers walk in a column behind their leader:
``follower_<g>_0`` follows the leader, ``follower_<g>_<i>`` follows ``follower_<g>_<i-1>``.
Agents are indexed group by group, the leader first, so index arrays match the names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from antmarch.planners.errors import InputError

__all__ = ["GroupLayout", "draw_follower_spacing", "follower_name", "leader_name"]


def leader_name(group: int) -> str:
    """The name of group ``group``'s leader."""
    return f"leader_{group}"


def follower_name(group: int, i: int) -> str:
    """The name of the ``i``-th follower (from 0) of group ``group``."""
    return f"follower_{group}_{i}"


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _count(value: object, field: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{field}: expected an integer, got {value!r}")
    if value < minimum:
        raise InputError(f"{field}: must be >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class GroupLayout:
    """Names and column structure of ``n_groups`` groups of a leader and ``n_followers`` followers."""

    n_groups: int
    n_followers: int
    names: tuple[str, ...]
    group: np.ndarray  # (N,) int64, the group of each agent
    rank: np.ndarray  # (N,) int64, 0 for a leader, i + 1 for follower_<g>_<i>
    column_ahead: np.ndarray  # (N,) int64, index of the agent ahead in the column, -1 for a leader
    leaders: np.ndarray  # (n_groups,) int64, indices of the leaders

    @classmethod
    def build(cls, n_groups: int, n_followers: int) -> GroupLayout:
        """Validate the counts and lay out the agents group by group, each leader first."""
        n_groups = _count(n_groups, "n_groups", 1)
        n_followers = _count(n_followers, "n_followers", 0)
        size = n_followers + 1
        names = []
        for g in range(n_groups):
            names.append(leader_name(g))
            names.extend(follower_name(g, i) for i in range(n_followers))
        n = n_groups * size
        index = np.arange(n, dtype=np.int64)
        rank = index % size
        ahead = np.where(rank == 0, -1, index - 1)
        return cls(
            n_groups=n_groups,
            n_followers=n_followers,
            names=tuple(names),
            group=_frozen(index // size),
            rank=_frozen(rank),
            column_ahead=_frozen(ahead.astype(np.int64)),
            leaders=_frozen(index[rank == 0].copy()),
        )

    @property
    def n_agents(self) -> int:
        return len(self.names)

    def index_of(self) -> dict[str, int]:
        """Name -> index."""
        return {name: i for i, name in enumerate(self.names)}


def draw_follower_spacing(
    rng: np.random.Generator, layout: GroupLayout, spacing: tuple[float, float]
) -> np.ndarray:
    """The paper's "random distance": one spacing per follower, uniform in ``spacing`` (m).

    Returns an (N,) float64 array, 0 for the leaders. The draws come from ``rng`` in agent order,
    so the same generator state gives the same spacings.
    """
    lo, hi = spacing
    out = np.zeros(layout.n_agents, dtype=np.float64)
    followers = layout.rank > 0
    out[followers] = rng.uniform(lo, hi, size=int(followers.sum()))
    return out
