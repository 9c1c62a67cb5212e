"""Run independent tasks in a local process pool or on Ray, with identical results.

A *task* is a picklable callable with its arguments, a deterministic function of them: in
``antmarch compare`` one task runs one policy on one seed, and the seed travels in the arguments.
So the executor changes where a task runs, never what it returns, and
``run_tasks(tasks, executor="local") == run_tasks(tasks, executor="ray")`` holds exactly.

The executors are ``"local"`` (a process pool, the default), ``"serial"`` and ``"ray"`` (extra
``ray``); :func:`run_tasks` says how each runs. Results come back in task order. A tqdm progress
bar goes to stderr when tqdm is installed.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import pickle
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any

from antmarch.planners.errors import InputError, MissingExtraError

EXECUTORS = ("local", "serial", "ray")


class TaskError(RuntimeError):
    """A task raised; the message names the task, the original exception is the cause."""


@dataclass(frozen=True)
class Task:
    """One unit of work: ``fn(*args, **kwargs)``.

    fn: a picklable callable (a module-level function or an instance of a module-level class).
    args, kwargs: its arguments, picklable; the seed of a stochastic task belongs here.
    name: how errors and logs refer to the task (default: the function's name and index).
    """

    fn: Callable[..., Any]
    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    name: str = ""

    def __call__(self) -> Any:
        return self.fn(*self.args, **dict(self.kwargs))


def _call_task(task: Task) -> Any:
    return task()


def _as_tasks(tasks: Iterable[Task | Callable[[], Any] | tuple]) -> list[Task]:
    out = []
    for i, item in enumerate(tasks):
        if isinstance(item, Task):
            task = item
        elif isinstance(item, tuple) and item and callable(item[0]):
            fn, *rest = item
            args = tuple(rest[0]) if len(rest) >= 1 else ()
            kwargs = dict(rest[1]) if len(rest) >= 2 else {}
            if len(rest) > 2:
                raise InputError(f"tasks[{i}]: a task tuple is (fn, args, kwargs), got {len(item)} items")
            task = Task(fn, args, kwargs)
        elif callable(item):
            task = Task(item)
        else:
            raise InputError(f"tasks[{i}]: expected a Task, a callable or (fn, args, kwargs), got {item!r}")
        if not task.name:
            task = Task(task.fn, task.args, task.kwargs, f"{getattr(task.fn, '__name__', 'task')}#{i}")
        out.append(task)
    return out


def _check_picklable(tasks: Sequence[Task]) -> None:
    # Fail before any worker starts, naming the task, instead of a bare PicklingError from a future.
    for i, task in enumerate(tasks):
        try:
            pickle.dumps(task)
        except Exception as exc:  # pickle raises PicklingError, AttributeError or TypeError
            raise InputError(
                f"tasks[{i}] ({task.name}) cannot be pickled for a worker process: {exc}. "
                "Use a module-level function and picklable arguments."
            ) from exc


def _progress(total: int, desc: str, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # tqdm is optional in core use: no bar then
        return None
    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False)


def _default_workers(max_workers: int | None, n_tasks: int) -> int:
    if max_workers is None:
        max_workers = os.cpu_count() or 1
    if not isinstance(max_workers, int) or isinstance(max_workers, bool) or max_workers < 1:
        raise InputError(f"max_workers must be a positive integer, got {max_workers!r}")
    return max(1, min(max_workers, n_tasks))


def _mp_context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def run_tasks(
    tasks: Iterable[Task | Callable[[], Any] | tuple],
    *,
    executor: str = "local",
    max_workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    desc: str = "tasks",
) -> list[Any]:
    """Run independent tasks and return their results in task order.

    tasks: ``Task`` objects, bare callables, or ``(fn, args[, kwargs])`` tuples.
    executor: ``"local"`` (process pool), ``"serial"`` (this process) or ``"ray"``:

        - ``"local"`` (default): a ``concurrent.futures.ProcessPoolExecutor`` with the ``forkserver``
          start method where the platform has it, else ``spawn``, so no worker inherits the parent's
          threads or locks. ``max_workers`` defaults to ``os.cpu_count()``.
        - ``"serial"``: every task in this process, one after the other (debugging, profiling).
        - ``"ray"`` (extra ``ray``): one ``ray.remote`` task per item, no more of them submitted at
          once than the session has CPUs. ``address=None`` starts a local
          Ray with ``num_cpus=max_workers`` (or joins the Ray already initialised in this process);
          ``address="auto"`` or ``"host:port"`` joins a cluster from one of its nodes (a remote
          ``"ray://host:port"`` client needs ``ray[client]`` too). Whatever Ray session ``run_tasks``
          started or joined, it shuts down before returning (a joined cluster keeps running). The
          workers import the task functions by module name, so antmarch must be installed on every node.

    max_workers: worker processes (local) or CPUs of a Ray started here; default ``os.cpu_count()``.
    address: Ray only: None starts a local Ray (or uses the one this process already runs),
        ``"auto"`` or an address joins a cluster.
    progress: show a tqdm bar on stderr (when tqdm is installed).

    When a task fails (in Ray, also when its worker dies), no task that has not started runs; the
    ones running finish first, their results dropped. Raises ``TaskError`` naming the first task
    that failed, ``ValueError`` on bad options or
    unpicklable tasks, and ``ImportError`` naming the ``ray`` extra when Ray is missing.
    """
    if executor not in EXECUTORS:
        raise InputError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if address is not None and executor != "ray":
        raise InputError(f"address={address!r} is for executor='ray' only, got executor={executor!r}")
    task_list = _as_tasks(tasks)
    workers = _default_workers(max_workers, len(task_list))
    if not task_list:
        return []
    if executor == "serial":
        return _run_serial(task_list, progress, desc)
    _check_picklable(task_list)
    if executor == "local":
        return _run_local(task_list, workers, progress, desc)
    return _run_ray(task_list, max_workers, address, progress, desc)


def _run_serial(tasks: list[Task], progress: bool, desc: str) -> list[Any]:
    bar = _progress(len(tasks), desc, progress)
    results = []
    try:
        for task in tasks:
            try:
                results.append(task())
            except Exception as exc:
                raise TaskError(f"task {task.name} failed: {type(exc).__name__}: {exc}") from exc
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return results


def _run_local(tasks: list[Task], workers: int, progress: bool, desc: str) -> list[Any]:
    results: list[Any] = [None] * len(tasks)
    bar = _progress(len(tasks), desc, progress)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context())
    try:
        index = {pool.submit(_call_task, task): i for i, task in enumerate(tasks)}
        pending = set(index)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                i = index[future]
                exc = future.exception()
                if exc is not None:
                    for other in pending:
                        other.cancel()
                    raise TaskError(f"task {tasks[i].name} failed: {type(exc).__name__}: {exc}") from exc
                results[i] = future.result()
                if bar is not None:
                    bar.update(1)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
    return results


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise MissingExtraError(
            "executor='ray' needs Ray, which the 'ray' extra installs: pip install 'antmarch[ray]'"
        ) from exc
    return ray


def _run_ray(
    tasks: list[Task], max_workers: int | None, address: str | None, progress: bool, desc: str
) -> list[Any]:
    ray = _import_ray()
    started = False
    if address is None and ray.is_initialized():
        pass  # a session this process already runs (e.g. a caller's ray.init): use it, leave it up
    else:
        init_kwargs: dict[str, Any] = {"log_to_driver": False}
        if address is None:
            init_kwargs.update(num_cpus=_default_workers(max_workers, sys.maxsize), include_dashboard=False)
        else:
            if ray.is_initialized():
                raise InputError(
                    f"address={address!r}: this process is already connected to a Ray session; "
                    "pass address=None to use it"
                )
            init_kwargs["address"] = address
        ray.init(**init_kwargs)
        started = True
    remote_call = ray.remote(num_cpus=1, max_retries=0)(_call_task)
    # No more tasks in flight than the session has CPUs, and none cancelled: Ray's cancel races
    # with a task that is just finishing (it can abort this process, or kill the worker that
    # has taken the next task). After a failure nothing more is submitted; the tasks already
    # running finish, and their results are dropped.
    slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
    bar = _progress(len(tasks), desc, progress)
    try:
        results: list[Any] = [None] * len(tasks)
        queue = iter(range(len(tasks)))
        running: dict[Any, int] = {}
        failure: tuple[int, BaseException] | None = None
        while True:
            if failure is None:
                for i in itertools.islice(queue, slots - len(running)):
                    running[remote_call.remote(tasks[i])] = i
            if not running:
                break
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                i = running.pop(ref)
                try:
                    results[i] = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the task raised, or its worker died
                    cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                    if failure is None:
                        failure = (i, cause)
                    continue
                if bar is not None:
                    bar.update(1)
        if failure is not None:
            i, cause = failure
            raise TaskError(f"task {tasks[i].name} failed: {type(cause).__name__}: {cause}") from cause
        return results
    finally:
        if bar is not None:
            bar.close()
        if started:
            ray.shutdown()
