"""The timing of ``antmarch bench --vector``: each side of a SuperSuit comparison run repeats its
episode until it has stepped long enough for a wait on a busy scheduler not to swing it."""

from __future__ import annotations

import pytest

from antmarch.agents.benchmark import vector


def test_an_episode_is_timed_again_until_the_run_is_long_enough(monkeypatch):
    monkeypatch.setattr(vector, "MIN_RUN_SECONDS", 0.5)
    timed = iter([0.2, 0.2, 0.05, 0.3, 9.0])
    calls = []

    def episode() -> float:
        calls.append(1)
        return next(timed)

    assert vector._repeated(episode) == (pytest.approx(0.75), 4)
    assert len(calls) == 4


def test_a_long_episode_is_timed_once(monkeypatch):
    monkeypatch.setattr(vector, "MIN_RUN_SECONDS", 0.5)
    assert vector._repeated(lambda: 2.0) == (2.0, 1)
