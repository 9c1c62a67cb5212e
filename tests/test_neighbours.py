"""The pair list of close_pairs: a crowd spread over many more cells than agents is sorted by
cell instead of listed per cell, and gets the very list the cell lists give, in their order
(the march's separation visits pairs in that order, so its steps depend on it)."""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.envs.common.neighbours import _close_pairs_dense, _grid_shape, _sort_cells, close_pairs


def _crowd(seed: int, n: int, spread: float) -> tuple[np.ndarray, np.ndarray]:
    """Clusters of agents (pairs within reach) strewn over ``spread`` m, the live agents in a
    shuffled order, with some agents on the same spot and some not live."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, spread, (max(n // 20, 1), 2))
    pos = centres[rng.integers(len(centres), size=n)] + rng.normal(0.0, 1.5, (n, 2))
    pos[5] = pos[6]  # two on one spot
    pos[7] = np.round(pos[7])  # on a cell boundary of a 1 m grid
    live = rng.permutation(n)[: n - n // 10]
    return pos, live


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [40, 1000])
def test_a_wide_crowd_gets_the_pairs_of_the_cell_lists_in_their_order(seed, n):
    pos, live = _crowd(seed, n, spread=3000.0)
    reach, max_cells = 2.0, 1 << 16
    _, _, _, nx, ny = _grid_shape(pos, live, reach, max_cells)
    assert nx * ny > 16 * len(live)  # the sorted way is the one taken
    got_i, got_j = close_pairs(pos, live, reach, max_cells)
    want_i, want_j = _close_pairs_dense(pos, live, reach, max_cells)
    assert len(want_i) > 0
    assert np.array_equal(got_i, want_i) and np.array_equal(got_j, want_j)


def test_the_pairs_are_every_pair_within_reach():
    pos, live = _crowd(1, 300, spread=400.0)
    got = set(zip(*(a.tolist() for a in close_pairs(pos, live, 2.0, 1 << 16))))
    d = np.hypot(*(pos[live, None, :] - pos[None, live, :]).transpose(2, 0, 1))
    a, b = np.nonzero(d < 2.0)
    want = {(min(live[p], live[q]), max(live[p], live[q])) for p, q in zip(a, b) if p != q}
    assert got == want


@pytest.mark.parametrize("ncell", [1, 2, 2047, 2048, 1 << 16, 1 << 22, (1 << 22) + 1, 1 << 30])
@pytest.mark.parametrize("n", [1, 2, 1000, 4097])
def test_the_radix_sort_of_cells_sorts_as_np_sort(ncell, n):
    # one radix pass per 11 bits of the cell: 1 to 3 passes over these cell counts
    rng = np.random.default_rng(ncell + n)
    bits = max(1, (n - 1).bit_length())
    cells = rng.integers(0, ncell, size=n)
    cells[: n // 3] = cells[0]  # many agents in one cell: their order is their place
    keys = (cells << bits) | np.arange(n)
    got = keys.copy()
    _sort_cells(got, bits, ncell)
    assert np.array_equal(got, np.sort(keys))
