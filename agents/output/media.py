"""Animations of episodes: frames written as a GIF or an MP4, whole or not at all."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from antmarch.agents.output.files import atomic_output
from antmarch.planners.errors import InputError

__all__ = ["SUFFIXES", "write_animation"]

SUFFIXES = (".gif", ".mp4")  # the animation formats write_animation takes


def write_animation(frames: Sequence[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write ``frames`` (H x W x 3 uint8) to a ``.gif`` or ``.mp4`` at ``fps`` frames per second.

    The file is written beside its place and then renamed, so a failed write leaves nothing
    behind. MP4 needs the ``mp4`` extra (imageio-ffmpeg).
    """
    import imageio.v2 as imageio

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(f"animation path: expected a .gif or .mp4 file, got {str(path)!r}")
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise InputError(f"fps: expected a number > 0, got {fps!r}")
    if len(frames) == 0:
        raise InputError("frames: no frames to write")
    with atomic_output(path, suffix=suffix) as tmp:
        if suffix == ".gif":
            imageio.mimsave(tmp, list(frames), format="GIF", duration=1000.0 / fps, loop=0)
        else:
            try:
                imageio.mimsave(tmp, list(frames), fps=fps)
            except (ImportError, ValueError, RuntimeError) as exc:
                raise InputError(
                    f"{path}: writing MP4 needs the mp4 extra (pip install 'antmarch[mp4]'): {exc}"
                ) from None
    return path
