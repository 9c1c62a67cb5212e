"""Stopping a command: SIGTERM and Ctrl-C end it at once, or at the next safe point.

Python runs a signal handler between bytecodes, so its exception surfaces wherever the
interpreter happens to be. When that is a finalizer (a ``__del__``, such as llvmlite's while numba
compiles), Python prints "Exception ignored in ..." with a traceback and goes on as if nothing had
happened, or with its state broken (numba then fails later with an unrelated error, such as
"no compiled object yet"). :func:`install` catches exactly that case: a :class:`SystemExit` or
:class:`KeyboardInterrupt` that a finalizer swallowed is kept, silently, and
:func:`raise_if_interrupted` raises it again. The rollout loop calls it after every step, and every
output file calls it before its rename, so a stopped command never finishes its output; and
:func:`stops_first` puts a swallowed stop before any error or result that came after it.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["install", "is_ctrl_c", "on_sigterm", "raise_if_interrupted", "stops_first"]

_STOPS = (SystemExit, KeyboardInterrupt)
_swallowed: list[BaseException] = []
_previous_hook = sys.unraisablehook


def on_sigterm(signum, frame) -> None:
    """SIGTERM unwinds like Ctrl-C, so that every half-written output file is removed on the way out."""
    raise SystemExit(128 + signum)


def _keep_swallowed_stops(unraisable) -> None:
    if unraisable.exc_type is not None and issubclass(unraisable.exc_type, _STOPS):
        _swallowed.append(unraisable.exc_value)
        return
    _previous_hook(unraisable)


def install() -> None:
    """Make SIGTERM stop the command (unless the caller set its own handler) and keep swallowed stops."""
    global _previous_hook
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, on_sigterm)
    if sys.unraisablehook is not _keep_swallowed_stops:
        _previous_hook = sys.unraisablehook  # every other unraisable error is still reported by it
        sys.unraisablehook = _keep_swallowed_stops


def raise_if_interrupted() -> None:
    """Raise again the first stop that a finalizer swallowed; do nothing when there was none."""
    if _swallowed:
        stop = _swallowed[0]
        _swallowed.clear()
        raise type(stop)(*stop.args)


@contextmanager
def stops_first() -> Iterator[None]:
    """Run a command's body; a stop swallowed during it wins over the error or result it ended with."""
    try:
        yield
    except BaseException:
        raise_if_interrupted()
        raise
    raise_if_interrupted()


def is_ctrl_c(exc: BaseException | None) -> bool:
    """A Ctrl-C, also when it arrived inside a compiled kernel (numba then raises SystemError)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False
