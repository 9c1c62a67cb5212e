"""The one way antmarch compiles its numba kernels: ``from antmarch.planners.jit import njit``.

:func:`njit` is :func:`numba.njit` with ``cache=True``, and with numba's on-disk cache kept in a
per-user folder instead of the ``__pycache__`` folders beside the installed modules. Files left
in ``site-packages/antmarch/**/__pycache__`` would survive ``pip uninstall``, and the folders
they keep alive then shadow a later editable install of the package.

The folder is, in order of precedence:

1. ``$ANTMARCH_CACHE_DIR``;
2. ``$NUMBA_CACHE_DIR``, if you set one for all your numba code;
3. the per-user cache folder of the platform (``platformdirs.user_cache_dir("antmarch")``,
   ``~/.cache/antmarch`` on Linux), sub-folder ``numba``.

numba keeps one sub-folder per source folder (named after its full path), so a regular and an
editable install never read each other's machine code. Delete the folder to force a recompile.

The first time a kernel compiles in a process (a cold cache), one line goes to stderr,
"antmarch: compiling kernels once for this machine, about N s", and, when stderr is a
terminal, a count of the kernels compiled so far. Nothing is printed when the cache is warm.
"""

from __future__ import annotations

import atexit
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core import config as _numba_config
from numba.core import event as _numba_event

CACHE_ENV = "ANTMARCH_CACHE_DIR"
# What a cold start costs on 2 cores, measured (`antmarch rollout` compiles the most: the env,
# the observations, the planners and the steering).
COLD_START_ESTIMATE_S = 60


def cache_dir() -> Path:
    """The folder that holds antmarch's compiled kernels (see the module docstring)."""
    for env in (CACHE_ENV, "NUMBA_CACHE_DIR"):
        value = os.environ.get(env, "").strip()
        if value:
            return Path(value).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("antmarch", appauthor=False)) / "numba"


def njit(*args: Any, **options: Any) -> Any:
    """:func:`numba.njit` with ``cache=True`` and the cache in :func:`cache_dir`.

    Use it as numba's: ``@njit`` or ``@njit(error_model="numpy", ...)``.
    """
    options["cache"] = True
    if len(args) == 1 and callable(args[0]) and not options.keys() - {"cache"}:
        return _compile_cached(args[0], options)
    if args:
        raise TypeError(
            "antmarch's njit takes keyword options only (kernels compile lazily, without signatures)"
        )
    return lambda fn: _compile_cached(fn, options)


def _compile_cached(fn: Callable, options: dict[str, Any]) -> Any:
    # numba fixes a function's cache folder when the decorator runs, from config.CACHE_DIR, so
    # setting it for the decoration alone leaves the user's other numba code as it was.
    _listen_for_cold_start()
    previous = _numba_config.CACHE_DIR
    _numba_config.CACHE_DIR = str(cache_dir())
    try:
        return numba.njit(**options)(fn)
    finally:
        _numba_config.CACHE_DIR = previous


class _ColdStartNotice(_numba_event.Listener):
    """Says once per process that antmarch's kernels are compiling (numba fires ``numba:compile``
    only on a cache miss), then counts them on a terminal."""

    def __init__(self) -> None:
        self.compiled = 0
        self.depth = 0
        self.started: float | None = None
        self.line_open = False

    def on_start(self, event: Any) -> None:
        if not _is_ours(event):
            return
        self.depth += 1
        if self.started is None:
            self.started = time.perf_counter()
            print(
                f"antmarch: compiling kernels once for this machine, about {COLD_START_ESTIMATE_S} s "
                f"(cached in {cache_dir()})",
                file=sys.stderr,
                flush=True,
            )

    def on_end(self, event: Any) -> None:
        if not _is_ours(event):
            return
        self.depth -= 1
        self.compiled += 1
        if self.depth == 0 and sys.stderr.isatty():
            elapsed = time.perf_counter() - (self.started or time.perf_counter())
            print(
                f"\rantmarch: {self.compiled} kernels compiled, {elapsed:.0f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )
            self.line_open = True

    def close_line(self) -> None:
        if self.line_open:
            print(file=sys.stderr, flush=True)
            self.line_open = False


def _is_ours(event: Any) -> bool:
    dispatcher = (event.data or {}).get("dispatcher")
    module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
    return module.startswith("antmarch.")


_notice: _ColdStartNotice | None = None


def _listen_for_cold_start() -> None:
    global _notice
    if _notice is None:
        _notice = _ColdStartNotice()
        _numba_event.register("numba:compile", _notice)
        atexit.register(_notice.close_line)
