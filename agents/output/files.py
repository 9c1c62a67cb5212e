"""Output files of the command line: written whole or not at all."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from antmarch.agents.output.interrupts import raise_if_interrupted
from antmarch.planners.errors import InputError


@contextmanager
def atomic_output(path: str | Path, suffix: str = ".tmp") -> Iterator[str]:
    """A temporary file beside ``path`` to write; renamed onto ``path`` when the block ends well.

    The temporary name ends in ``suffix`` (writers that choose a format by it need the real one).
    On any error, and when the command was stopped while the file was being written, the temporary
    file is removed and ``path`` is left as it was. The file is made readable by all, as an
    ordinary output file is (the temporary file is private).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        raise_if_interrupted()
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all (see :func:`atomic_output`)."""
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def check_output(path: str | Path, flag: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """Refuse an output path before any work is done, in one line that names ``flag``.

    The suffix must be one of ``suffixes``; the target must not be a folder; no part of the folder
    may be a file; missing folders are created; and a probe file must be writable there.
    """
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"{flag}: {str(path)!r} must end in one of {', '.join(suffixes)}")
    if path.is_dir():
        raise InputError(f"{flag}: {str(path)!r} is a folder; give a file name")
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(f"{flag}: {str(ancestor)!r} in {str(path)!r} is a file, not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=path.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{flag}: cannot write in {str(path.parent)!r}: {exc.strerror or exc}") from None
    return path
