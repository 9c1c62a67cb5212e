"""The march's scoring kernel: each reward is its terms summed as numpy sums them (bit for bit,
a row of -0.0 included), and the done flags and the count of agents finished match the status."""

from __future__ import annotations

import numpy as np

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
