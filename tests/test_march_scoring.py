"""The march's scoring kernel: each reward is its terms summed as numpy sums them (bit for bit,
a row of -0.0 included), and the done flags and the count of agents finished match the status."""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.envs import mountain_march_v0
from antmarch.envs.mountain_march.observations import score_step


def test_score_step_sums_the_terms_as_numpy_and_flags_the_finished():
    rng = np.random.default_rng(7)
    n, big = 500, 20
    live = rng.permutation(big * n)[:n].astype(np.int64)
    metrics = np.zeros((big * n, 5))
    progress, climb, damage, length, gap = rng.normal(size=(5, n)) * 10.0 ** rng.integers(-9, 9, (5, n))
    climb, damage, gap = np.abs(climb), np.abs(damage), np.abs(gap)
    progress[:50] = np.abs(progress[:50])  # with weights of -0.0, rows of -0.0 terms alone
    in_view = rng.random(n) < 0.5
    status = rng.choice([0, 0, 0, 1, 2], size=n).astype(np.int64)
    for weights in (np.array([0.01, -0.01, -10.0, -10.0, 10.0, -0.01, -0.01]), np.full(7, -0.0)):
        terms, rewards, done = np.empty((n, 7)), np.empty(n), np.empty(n, dtype=np.bool_)
        finished = score_step(
            live, metrics, 10.0, 10.0, weights, progress, climb, damage, length, in_view, gap, status,
            terms, rewards, done,
        )  # fmt: skip
        want = terms.sum(axis=1)
        assert rewards.tobytes() == want.tobytes()  # bit for bit, the sign of a zero included
        assert np.array_equal(done, status != 0) and finished == int((status != 0).sum())
    assert (want == 0.0).all() and not np.signbit(want).any()  # rows of -0.0 terms sum to +0.0
    assert np.signbit(terms[:50]).all()


def test_the_march_rewards_are_its_terms_summed():
    env = mountain_march_v0.parallel_env(n_groups=2, n_followers=3, rewards={"time": 0.0, "progress": 0.0})
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(5):
        agents = list(env.agents)
        _, rewards, terms, _, _ = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in agents})
        got = np.array([rewards[a] for a in agents])
        want = env.unwrapped.step_reward_terms.sum(axis=1)
        assert got.tobytes() == want.tobytes()
        assert [terms[a] for a in agents] == [False] * len(agents)


def _hold_back_by_full_lists(pos, start, live, min_sep):
    """hold_back as first written: every round visits the whole list of close_pairs."""
    from antmarch.envs.common.neighbours import close_pairs

    back = np.zeros(len(pos), dtype=bool)
    stayed = 0
    reach = min_sep * (1.0 - 1e-4)
    for _ in range(len(live)):
        changed = False
        for i, j in zip(*close_pairs(pos, live, reach, 1 << 16)):
            dx, dy = pos[j] - pos[i]
            if dx * dx + dy * dy >= reach * reach:
                continue
            for a in (j, i):
                if not back[a]:
                    back[a], pos[a] = True, start[a]
                    stayed += 1
                    changed = True
                    break
        if not changed:
            break
    return stayed


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("n,jump", [(60, 1.2), (400, 1.0), (1000, 0.6), (1000, 3.0)])
def test_hold_back_sends_back_the_agents_that_full_lists_would(seed, n, jump):
    # Starts 1.5 m apart on a jittered lattice, then moves of up to `jump` m: pairs too close,
    # and agents sent back that land too close to others, round after round (few or many a round).
    from antmarch.envs.mountain_march.dynamics import hold_back

    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    lattice = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:n] * 1.5
    start = 1000.0 + lattice + rng.uniform(-0.2, 0.2, (n, 2))
    pos = start + rng.uniform(-jump, jump, (n, 2))
    live = rng.permutation(n)[: n - n // 10].astype(np.int64)
    want_pos = pos.copy()
    want = _hold_back_by_full_lists(want_pos, start, live, 1.0)
    got = hold_back(pos, start, live, 1.0)
    assert want > 0
    assert got == want and pos.tobytes() == want_pos.tobytes()


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("spread", [30.0, 3000.0])  # the cell lists, and agents sorted by cell
def test_the_pairs_of_agents_sent_back_come_in_the_order_of_close_pairs(seed, spread):
    from antmarch.envs.common.neighbours import close_pairs
    from antmarch.envs.mountain_march.dynamics import _pairs_of

    rng = np.random.default_rng(seed)
    n = 1000
    centres = rng.uniform(0.0, spread, (40, 2))
    pos = centres[rng.integers(40, size=n)] + rng.normal(0.0, 1.0, (n, 2))
    live = rng.permutation(n)[:900].astype(np.int64)
    place = np.full(n, -1, dtype=np.int64)
    place[live] = np.arange(len(live))
    reach = 0.9999
    all_i, all_j = close_pairs(pos, live, reach, 1 << 16)
    sent = rng.choice(np.unique(np.concatenate([all_i, all_j])), size=20, replace=False)
    back = np.zeros(n, dtype=bool)
    back[sent] = True
    back[rng.choice(live, size=30)] = True  # others went back in earlier rounds
    got_i, got_j = _pairs_of(pos, live, place, sent, back, reach)
    keep = np.isin(all_i, sent) | np.isin(all_j, sent)
    assert keep.sum() >= 20
    assert np.array_equal(got_i, all_i[keep]) and np.array_equal(got_j, all_j[keep])
