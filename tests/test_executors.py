"""The executors change where tasks run, never what they return: local, serial and Ray agree exactly."""

from __future__ import annotations

import os
import sys
import time

import numpy as np
import pytest

try:
    import ray
except ImportError:  # the tests marked rl("ray") skip, naming the extra (and fail under CI)
    ray = None

from antmarch.agents.evaluation.executors import Task, TaskError, run_tasks

# Ray workers do not have tests/ on their path: ship this module's task functions by value.
if ray is not None:
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
NEEDS_RAY = pytest.mark.rl("ray")


def noisy_walk(seed: int, n: int) -> dict:
    """A deterministic function of its arguments, heavy enough to spread over workers."""
    rng = np.random.default_rng(seed)
    steps = rng.standard_normal((n, 2))
    path = np.cumsum(steps, axis=0)
    return {"seed": seed, "end": path[-1], "length": float(np.linalg.norm(steps, axis=1).sum())}


def evacuation_rollout(seed: int, steps: int) -> dict:
    """A short station episode with seeded random actions: what a compare task computes."""
    from antmarch.envs import evacuation_v0

    env = evacuation_v0.parallel_env(n_followers=4, max_cycles=steps)
    observations, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    total = 0.0
    while env.agents:
        actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        observations, rewards, _, _, infos = env.step(actions)
        total += sum(rewards.values())
    last = np.stack([observations[a] for a in sorted(observations)])
    return {"seed": seed, "end": last, "length": float(total)}


def sleepy_identity(i: int, delay: float) -> int:
    time.sleep(delay)
    return i


def fails_on(i: int, bad: int) -> int:
    if i == bad:
        raise ArithmeticError(f"task input {i} is bad")
    return i


@pytest.fixture(scope="module")
def ray_session():
    """One local Ray for the module; run_tasks uses it and leaves it up."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def _same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        assert x["seed"] == y["seed"] and x["length"] == y["length"]
        assert x["end"].dtype == y["end"].dtype
        np.testing.assert_array_equal(x["end"], y["end"])


TASKS = [Task(noisy_walk, (seed, 20_000)) for seed in range(8)]


@pytest.mark.slow
@NEEDS_RAY
def test_ray_started_here_is_shut_down_and_matches_serial():
    assert not ray.is_initialized()
    got = run_tasks(TASKS[:3], executor="ray", max_workers=2, progress=False)
    assert not ray.is_initialized(), "run_tasks shuts down the Ray it started"
    _same(got, run_tasks(TASKS[:3], executor="serial", progress=False))


def test_local_matches_serial_in_task_order():
    serial = run_tasks(TASKS, executor="serial", progress=False)
    assert [r["seed"] for r in serial] == list(range(8))
    _same(run_tasks(TASKS, executor="local", max_workers=2), serial)


@pytest.mark.slow
@NEEDS_RAY
def test_ray_matches_local(ray_session):
    local = run_tasks(TASKS, executor="local", max_workers=2, progress=False)
    _same(run_tasks(TASKS, executor="ray"), local)
    assert ray_session.is_initialized(), "a session run_tasks did not start stays up"


@pytest.mark.slow
@NEEDS_RAY
def test_env_rollouts_agree_across_executors(ray_session):
    tasks = [Task(evacuation_rollout, (seed, 30)) for seed in range(4)]
    serial = run_tasks(tasks, executor="serial", progress=False)
    assert serial[0]["end"].shape[0] == 5 and serial[0]["length"] != serial[1]["length"]
    local = run_tasks(tasks, executor="local", max_workers=2, progress=False)
    _same(local, serial)
    _same(run_tasks(tasks, executor="ray", progress=False), local)


@pytest.mark.parametrize("executor", ["local", pytest.param("ray", marks=[NEEDS_RAY, pytest.mark.slow])])
def test_results_keep_task_order_when_tasks_finish_out_of_order(executor, request):
    if executor == "ray":
        request.getfixturevalue("ray_session")
    tasks = [(sleepy_identity, (i, 0.3 if i == 0 else 0.0)) for i in range(5)]
    assert run_tasks(tasks, executor=executor, max_workers=2, progress=False) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize(
    "executor", ["serial", "local", pytest.param("ray", marks=[NEEDS_RAY, pytest.mark.slow])]
)
def test_a_failing_task_is_named(executor, request):
    if executor == "ray":
        request.getfixturevalue("ray_session")
    tasks = [Task(fails_on, (i, 2), name=f"walk seed={i}") for i in range(4)]
    with pytest.raises(TaskError, match=r"walk seed=2 failed: ArithmeticError: task input 2 is bad"):
        run_tasks(tasks, executor=executor, max_workers=2, progress=False)


def test_bad_options_and_tasks_are_named():
    with pytest.raises(ValueError, match="executor must be one of"):
        run_tasks(TASKS, executor="dask")
    with pytest.raises(ValueError, match="address"):
        run_tasks(TASKS, executor="local", address="auto")
    with pytest.raises(ValueError, match="max_workers"):
        run_tasks(TASKS, executor="local", max_workers=0)
    with pytest.raises(ValueError, match=r"tasks\[1\].*cannot be pickled"):
        run_tasks([TASKS[0], Task(lambda: 1)], executor="local")
    with pytest.raises(ValueError, match=r"tasks\[0\]"):
        run_tasks([42], executor="serial")
    assert run_tasks([], executor="local") == []


def test_missing_ray_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(ImportError, match=r"'ray' extra"):
        run_tasks(TASKS[:1], executor="ray")


def marks_done(i: int, delay: float, folder: str) -> int:
    """Sleeps ``delay`` s, then leaves a file named ``i`` in ``folder``: a task seen to finish."""
    time.sleep(delay)
    with open(os.path.join(folder, str(i)), "w"):
        pass
    return i


@pytest.mark.slow
@NEEDS_RAY
def test_a_ray_failure_lets_the_running_task_finish_starts_no_more_and_cancels_none(
    ray_session, tmp_path, monkeypatch
):
    # Ray's cancel races with a task that is just finishing: it has aborted this process, and
    # killed workers that had taken the next call's tasks. run_tasks must not call it.
    def refuse(*args, **kwargs):
        raise AssertionError("run_tasks called ray.cancel")

    monkeypatch.setattr(ray_session, "cancel", refuse)
    folder = str(tmp_path)
    tasks = [Task(marks_done, (0, 1.0, folder), name="slow")]
    tasks += [Task(fails_on, (1, 1), name="bad")]
    tasks += [Task(marks_done, (i, 0.0, folder), name=f"later {i}") for i in range(2, 6)]
    with pytest.raises(TaskError, match=r"task bad failed: ArithmeticError: task input 1 is bad"):
        run_tasks(tasks, executor="ray", progress=False)
    # the session has 2 CPUs: "slow" and "bad" ran; "slow" finished before the error came
    assert sorted(os.listdir(folder)) == ["0"]
    # and the session serves the next call whole
    assert run_tasks(TASKS[:4], executor="ray", progress=False)[3]["seed"] == 3
