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

A kernel's cache entry is stamped with its own file and with :func:`kernel_sources_digest`, a
hash of every module of the package: numba inlines and links the kernels a kernel calls, and
its own stamp (the file's time and size) would keep a kernel built from another module's old
code in use after that module changed (an upgrade, an edit in an editable install). So any
change to the package compiles the kernels again.

A cache never stops a run, and nothing is ever written beside the installed modules:

- a folder that does not exist is created;
- a read-only folder (a warm cache baked into an image, say) is read, and kernels missing from
  it compile in memory for this run only;
- a folder that cannot be used at all (a file in its place, no permission) is left alone, and
  every kernel compiles in memory;
- a damaged cache file (truncated, overwritten) is ignored and its kernel compiles again; in a
  writable folder the new build replaces it, and in a read-only one the notice names the
  folder to delete.

The first time a kernel compiles into a cache folder (a cold cache), one line goes to stderr,
"antmarch: compiling kernels once for this machine, about N s", and, when stderr is a
terminal, a count of the kernels compiled so far; when the process ends, a last line says how
many kernels compiled and how long they took. The notice is shown once per cache folder: a
marker file in the folder (``compile-notice``) keeps the other processes of a parallel run, and
later runs that compile a kernel they had not needed yet, quiet. Deleting the folder brings the
notice back with the recompile. When the kernels will not be saved (an unusable or read-only
folder), every process compiles again, and says so, and why. Nothing is printed when the cache is
warm. A command that knows what its own cold start costs says so with :func:`cold_start_estimate`.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import importlib
import inspect
import operator
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
from numba.core import event as _numba_event
from numba.core.caching import (
    CompileResultCacheImpl,
    FunctionCache,
    IndexDataCacheFile,
    _CacheLocator,
    _SourceFileBackedLocatorMixin,
)

CACHE_ENV = "ANTMARCH_CACHE_DIR"
NOTICE_MARKER = "compile-notice"  # in the cache folder: the cold-start notice was shown for it
# What a cold start costs on 2 cores, measured (`antmarch rollout` compiles the most: the env,
# the observations, the planners and the steering).
COLD_START_ESTIMATE_S = 60
_estimate_s = COLD_START_ESTIMATE_S


def cache_dir() -> Path:
    """The folder that holds antmarch's compiled kernels (see the module docstring)."""
    for env in (CACHE_ENV, "NUMBA_CACHE_DIR"):
        value = os.environ.get(env, "").strip()
        if value:
            return Path(value).expanduser().absolute()
    import platformdirs

    return Path(platformdirs.user_cache_dir("antmarch", appauthor=False)) / "numba"


@contextlib.contextmanager
def cold_start_estimate(seconds: float) -> Iterator[None]:
    """Within the block, the cold-start notice quotes ``seconds`` as what compiling costs.

    The CLI wraps each command in it with that command's measured cold start.
    """
    global _estimate_s
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not seconds >= 0:
        from antmarch.planners.errors import InputError

        raise InputError(f"cold_start_estimate: seconds must be a number >= 0, got {seconds!r}")
    previous = _estimate_s
    _estimate_s = seconds
    try:
        yield
    finally:
        _estimate_s = previous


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


class KeptBundle:
    """Kernel arguments that stay the same objects from call to call, passed as one: a numba typed
    List holding their tuple, which the kernel unpacks with ``a, b, c = kept[0]``.

    numba types each argument anew at every call, and a namedtuple of arrays array by array: an
    env's state arrays, kernel params and kernel world cost about 8 µs a call on a 2-core
    machine, an eighth of a 10-agent step. A typed List carries its numba type, so its call
    costs one look-up. ``kept.of(a, b, c)`` returns the bundle made for those values, and makes
    a new one only when one of them is another object (after a reset, or when the world is
    packed anew).

    ``pack`` makes the bundle: a cached kernel of the env's own module that returns
    ``typed.List([values])`` (made from Python, a typed List compiles numba's own uncached list
    kernels in every new process, about 0.9 s and 16 MB). Each env has its own, so that the
    cache index it loads names that env's types alone: reading the index of a kernel shared by
    the envs would import every env's modules. A kept bundle pickles and copies empty (a typed
    List does not pickle), and the next call makes it again.
    """

    __slots__ = ("_bundle", "_pack", "_values")

    def __init__(self, pack: Callable[[tuple], Any]) -> None:
        self._pack = pack
        self._values: tuple = ()
        self._bundle: Any = None

    def of(self, *values: Any) -> Any:
        """The bundle of ``values``, made again if any of them is not the object it was made of."""
        kept = self._values
        if len(values) != len(kept) or not all(map(operator.is_, values, kept)):
            self._bundle = self._pack(values)
            self._values = values
        return self._bundle

    def __reduce__(self) -> tuple:
        # the kernel by reference (its module and name), as pickle takes a function
        fn = self._pack.py_func
        return (_kept_bundle, (fn.__module__, fn.__qualname__))


def _kept_bundle(module: str, name: str) -> KeptBundle:
    return KeptBundle(getattr(importlib.import_module(module), name))


def _compile_cached(fn: Callable, options: dict[str, Any]) -> Any:
    # numba's own cache=True walks a list of locations that ends in the __pycache__ beside the
    # module, and gives up with a RuntimeError where none is writable; antmarch's cache object
    # only ever touches cache_dir(), and falls back to compiling in memory.
    _listen_for_cold_start()
    options = {key: value for key, value in options.items() if key != "cache"}
    dispatcher = numba.njit(**options)(fn)
    dispatcher._cache = _KernelCache(fn, cache_dir())
    return dispatcher


@dataclass
class _Folder:
    """One cache sub-folder (one per source folder) and what this process may do with it."""

    root: Path  # the configured cache folder, as the notices name it
    path: Path  # root / numba's sub-folder for one source folder
    readable: bool
    writable: bool
    reason: str = ""  # why it is not writable
    damage_told: bool = False


_folders: dict[Path, _Folder] = {}


def _folder(root: Path, path: Path) -> _Folder:
    if path not in _folders:
        _folders[path] = _probe(root, path)
    return _folders[path]


def _probe(root: Path, path: Path) -> _Folder:
    if root.exists() and not root.is_dir():
        return _Folder(root, path, readable=False, writable=False, reason="it is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError as exc:
        readable = path.is_dir() and os.access(path, os.R_OK | os.X_OK)
        why = "it is read-only" if readable else "it cannot be created or written"
        return _Folder(root, path, readable=readable, writable=False, reason=f"{why}: {exc.strerror or exc}")
    return _Folder(root, path, readable=True, writable=True)


# The folder that holds the package's planners/, envs/ and agents/ (the repository's top in an
# editable install, site-packages/antmarch in a regular one).
_PACKAGE_ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def kernel_sources_digest(root: Path = _PACKAGE_ROOT) -> str:
    """A hash of the path and contents of every module of antmarch's packages under ``root``."""
    h = hashlib.sha256()
    for sub in ("planners", "envs", "agents"):
        for f in sorted((root / sub).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(b"\0")
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


class _Locator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """numba's user-provided-folder locator, fixed to one antmarch folder: it never falls back to
    the module's own __pycache__, and it refuses to create anything in a folder found read-only."""

    def __init__(self, py_func: Callable, py_file: str, folder: _Folder) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._folder = folder

    def get_cache_path(self) -> str:
        return str(self._folder.path)

    def get_source_stamp(self) -> tuple:
        # the kernel's own file, and every module it may have inlined (see the module docstring)
        return (*super().get_source_stamp(), kernel_sources_digest())

    def ensure_cache_path(self) -> None:
        if not self._folder.writable:
            raise PermissionError(f"antmarch kernel cache {self._folder.root}: {self._folder.reason}")
        super().ensure_cache_path()


class _Impl(CompileResultCacheImpl):
    def __init__(self, py_func: Callable, root: Path) -> None:
        # CacheImpl.__init__ without its search over locators (see _Locator).
        self._lineno = py_func.__code__.co_firstlineno
        qualname = getattr(py_func, "__qualname__", py_func.__name__)
        source_path = inspect.getfile(py_func)
        subpath = _CacheLocator.get_suitable_cache_subpath(source_path)
        self._locator = _Locator(py_func, source_path, _folder(root, root / subpath))
        modname = os.path.splitext(os.path.basename(source_path))[0]
        self._filename_base = self.get_filename_base(f"{modname}.{qualname}", getattr(sys, "abiflags", ""))


class _TolerantIndex(IndexDataCacheFile):
    """numba's index and data files, where a file that does not unpickle is a cache miss."""

    def __init__(self, folder: _Folder, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._folder = folder

    def _load_index(self) -> dict:
        try:
            return super()._load_index()
        except Exception as exc:  # a damaged file raises whatever unpickling its bytes raises
            _tell_damage(self._folder, self._index_path, exc)
            return {}

    def _load_data(self, name: str) -> Any:
        try:
            return super()._load_data(name)
        except Exception as exc:
            _tell_damage(self._folder, self._data_path(name), exc)
            return None


class _KernelCache(FunctionCache):
    """numba's per-function cache on antmarch's folder: reading and writing it never fail a run."""

    def __init__(self, py_func: Callable, root: Path) -> None:
        # Cache.__init__ with antmarch's implementation and index (see _Impl, _TolerantIndex).
        self._name = repr(py_func)
        self._py_func = py_func
        self._impl = _Impl(py_func, root)
        self.folder: _Folder = self._impl.locator._folder
        self._cache_path = self._impl.locator.get_cache_path()
        self._cache_file = _TolerantIndex(
            self.folder,
            cache_path=self._cache_path,
            filename_base=self._impl.filename_base,
            source_stamp=self._impl.locator.get_source_stamp(),
        )
        self.enable()

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        if not self.folder.readable:
            return None
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # a file that unpickles but does not rebuild is damaged too
            _tell_damage(self.folder, self._cache_path, exc)
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        if not self.folder.writable:
            return
        try:
            super().save_overload(sig, data)
        except OSError as exc:  # disk full, folder removed or made read-only while running
            self.folder.writable = False
            self.folder.reason = f"writing failed: {exc.strerror or exc}"
            print(
                f"antmarch: kernels are no longer saved to the cache {self.folder.root} "
                f"({self.folder.reason}); they compile in memory for this run",
                file=sys.stderr,
                flush=True,
            )


def _tell_damage(folder: _Folder, where: str | os.PathLike, exc: BaseException) -> None:
    if folder.damage_told:
        return
    folder.damage_told = True
    if folder.writable:
        then = "its kernels compile again and replace it"
    else:
        then = f"its kernels compile in memory; delete the folder {folder.path} to clear it"
    print(
        f"antmarch: ignored a damaged kernel cache file {where} ({type(exc).__name__}: {exc}); {then}",
        file=sys.stderr,
        flush=True,
    )


class _ColdStartNotice(_numba_event.Listener):
    """Says once per process that antmarch's kernels are compiling (numba fires ``numba:compile``
    only on a cache miss), then counts them on a terminal."""

    def __init__(self) -> None:
        self.compiled = 0
        self.depth = 0
        self.decided = False  # whether this process has looked at the marker yet
        self.shown = False  # whether this process printed the notice (and so owes the last line)
        self.kept = True  # whether the kernels compiled are saved to the cache
        self.burst_started = 0.0
        self.compiling_s = 0.0  # time spent compiling, summed over the bursts of a lazy run
        self.line_open = False

    def on_start(self, event: Any) -> None:
        if not _is_ours(event):
            return
        self.depth += 1
        if self.depth == 1:
            self.burst_started = time.perf_counter()
        if not self.decided:
            self.decided = True
            folder = _folder_of(event)
            self.kept = folder is None or folder.writable
            # a folder that keeps nothing compiles again in every process, so each one says so
            if not self.kept or _claim_notice(folder.root if folder is not None else cache_dir()):
                self.shown = True
                print(_cold_start_line(event), file=sys.stderr, flush=True)

    def on_end(self, event: Any) -> None:
        if not _is_ours(event):
            return
        self.depth -= 1
        self.compiled += 1
        if self.depth == 0:
            self.compiling_s += time.perf_counter() - self.burst_started
            if self.shown and sys.stderr.isatty():
                print(
                    f"\rantmarch: {self.compiled} kernels compiled, {self.compiling_s:.0f} s",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )
                self.line_open = True

    def close_line(self) -> None:
        if self.line_open:
            print(file=sys.stderr, flush=True)
            self.line_open = False
        if self.shown:
            self.shown = False
            then = "later runs load them from the cache" if self.kept else "they were not saved"
            print(
                f"antmarch: compiled {self.compiled} kernel{'s' * (self.compiled != 1)} in "
                f"{self.compiling_s:.1f} s; {then}",
                file=sys.stderr,
                flush=True,
            )


def _folder_of(event: Any) -> _Folder | None:
    cache = getattr((event.data or {}).get("dispatcher"), "_cache", None)
    return getattr(cache, "folder", None)


def _claim_notice(root: Path) -> bool:
    """True for the one process that creates the marker in ``root`` (exclusive create, so two
    processes that start compiling at once do not both print the notice)."""
    try:
        fd = os.open(root / NOTICE_MARKER, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    except OSError:
        return True  # no marker can be kept there: say it, rather than compile in silence
    os.close(fd)
    return True


def _cold_start_line(event: Any) -> str:
    folder = _folder_of(event)
    if folder is None or folder.writable:
        where = folder.root if folder is not None else cache_dir()
        return f"antmarch: compiling kernels once for this machine, about {_estimate_s} s (cached in {where})"
    hint = f"set {CACHE_ENV} to a writable folder to keep them"
    if folder.readable:
        return (
            f"antmarch: compiling kernels missing from the read-only cache {folder.root}, about "
            f"{_estimate_s} s, in memory for this run ({hint})"
        )
    return (
        f"antmarch: compiling kernels in memory for this run, about {_estimate_s} s: the cache "
        f"{folder.root} is not usable, {folder.reason} ({hint})"
    )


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
