"""The step kernels' kept bundle: one argument for what stays the same objects, never stale."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from antmarch.envs import evacuation_v0, mountain_march_v0
from antmarch.envs.evacuation.spec import groups_of_ten, scene_for
from antmarch.envs.evacuation.step import pack_args
from antmarch.planners.jit import KeptBundle


def test_a_kept_bundle_is_made_again_only_for_other_objects_and_pickles_empty():
    a, b = np.zeros(3), np.ones(2)
    kept = KeptBundle(pack_args)
    first = kept.of(a, b)
    assert kept.of(a, b) is first
    a[0] = 5.0  # the same object, changed in place: the bundle holds the array itself
    assert kept.of(a, b) is first and first[0][0][0] == 5.0
    assert kept.of(a.copy(), b) is not first  # an equal array, but another object
    assert kept.of(a, b) is not first and len(kept.of(a, b, b)[0]) == 3
    for clone in (pickle.loads(pickle.dumps(kept)), copy.deepcopy(kept)):
        # empty, with the same packing kernel (pickled by reference)
        assert type(clone) is KeptBundle and clone._pack is pack_args and clone._values == ()
        assert clone.of(a, b)[0][1] is b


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
            env.unwrapped._kept = KeptBundle(env.unwrapped._kept._pack)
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


# Steps both envs through the dict API and the evacuation through the batched API, and prints the
# functions numba compiled meanwhile (ours or numba's own), one per line.
_WARM_START = """
import numpy as np
from numba.core import event

compiled = []


class Listener(event.Listener):
    def on_start(self, ev):
        dispatcher = (ev.data or {}).get("dispatcher")
        compiled.append(getattr(getattr(dispatcher, "py_func", None), "__qualname__", repr(dispatcher)))

    def on_end(self, ev):
        pass


event.register("numba:compile", Listener())
import numba


def probe():  # compiled on purpose: the listener hears it
    return 0


numba.njit(probe)()
from antmarch.envs import evacuation_v0, mountain_march_v0, vector

for make in (evacuation_v0.parallel_env, mountain_march_v0.parallel_env):
    env = make(n_groups=1, n_followers=4)
    env.reset(seed=0)
    for _ in range(3):
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
batch = vector.make("evacuation_v0", 2, n_groups=1, n_followers=4)
batch.reset(seed=0)
for _ in range(3):
    batch.step(np.zeros((2, batch.num_agents, 2), np.float32))
print("\\n".join(compiled))
"""


def test_a_process_with_a_warm_cache_compiles_nothing_to_step():
    """The kept bundles (and the batch's list of copies) are typed Lists made in cached kernels:
    made from Python, a typed List compiles numba's own list kernels in every new process (0.5 to
    0.9 s, and 16 MB). The first run fills the session's kernel cache with what it lacks."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    runs = [
        subprocess.run(
            [sys.executable, "-c", _WARM_START], env=env, capture_output=True, text=True, timeout=900
        )
        for _ in range(2)
    ]
    for done in runs:
        assert done.returncode == 0, done.stderr
    assert runs[1].stdout.split() == ["probe"], runs[1].stdout
