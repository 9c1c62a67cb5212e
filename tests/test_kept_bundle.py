"""The step kernels' kept bundle: one argument for what stays the same objects, never stale."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from antmarch.envs import evacuation_v0, mountain_march_v0
from antmarch.envs.evacuation.spec import groups_of_ten, scene_for
from antmarch.planners.jit import KeptBundle


def test_a_kept_bundle_is_made_again_only_for_other_objects_and_pickles_empty():
    a, b = np.zeros(3), np.ones(2)
    kept = KeptBundle()
    first = kept.of(a, b)
    assert kept.of(a, b) is first
    a[0] = 5.0  # the same object, changed in place: the bundle holds the array itself
    assert kept.of(a, b) is first and first[0][0][0] == 5.0
    assert kept.of(a.copy(), b) is not first  # an equal array, but another object
    assert kept.of(a, b) is not first and len(kept.of(a, b, b)[0]) == 3
    for clone in (pickle.loads(pickle.dumps(kept)), copy.deepcopy(kept)):
        assert type(clone) is KeptBundle and clone.of(a, b)[0][1] is not None


def _trajectory(env, steps, fresh_bundle):
    """Observations, rewards and flags of ``steps`` seeded steps; with ``fresh_bundle`` the env's
    kept bundle is thrown away before every step, so each step makes its own."""
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    out, worlds = [], set()
    for _ in range(steps):
        if not env.agents:
            break
        if fresh_bundle:
            env.unwrapped._kept = KeptBundle()
        actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        obs, rewards, terms, truncs, _ = env.step(actions)
        out.append((np.stack(list(obs.values())), list(rewards.values()), list(terms.values())))
        worlds.add(id(env.unwrapped._kw))
    return out, worlds


@pytest.mark.parametrize(
    "make, steps, repacks",
    [
        # a spreading fire packs the kernel world anew as it grows: the bundle must follow
        (
            lambda: evacuation_v0.parallel_env(scene=scene_for("station-spreading"), **groups_of_ten(40)),
            120,
            True,
        ),
        (lambda: mountain_march_v0.parallel_env(n_groups=2, n_followers=4), 60, False),
    ],
    ids=["evacuation-spreading", "march"],
)
def test_a_step_through_the_kept_bundle_is_the_step_with_a_new_one(make, steps, repacks):
    env = make()
    kept_run, worlds = _trajectory(env, steps, fresh_bundle=False)
    fresh_run, _ = _trajectory(make(), steps, fresh_bundle=True)
    assert len(kept_run) == len(fresh_run) > 10
    for (o1, r1, t1), (o2, r2, t2) in zip(kept_run, fresh_run):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2 and t1 == t2
    # the spreading fire packed the kernel world again during the run, so the bundle was made again
    assert (len(worlds) > 1) is repacks
    # and it holds the env's current objects, not those it was first made of
    u = env.unwrapped
    assert any(v is u._kw for v in u._kept._values) and any(v is u._pos for v in u._kept._values)
