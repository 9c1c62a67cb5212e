"""The Web3D replay's frame rule and quantisation (see :mod:`antmarch.agents.replay.page`)."""

from __future__ import annotations

import math

import numpy as np

from antmarch.planners.errors import InputError

MAX_FRAMES = 2000  # frames a page holds at most (default)
MAX_BYTES = 9_000_000  # bytes of quantised positions a page holds at most (default), before base64
_Q = 65535  # the largest 16-bit step


# -- frames and quantisation ---------------------------------------------------------------------
def frame_stride(n_captures: int, n_agents: int, dims: int, max_frames: int, max_bytes: int) -> int:
    """The k of the frame rule (see the module docstring): every k-th capture and the last are kept."""
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 2:
        raise InputError(f"max_frames: expected an integer >= 2, got {max_frames!r}")
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes < 1:
        raise InputError(f"max_bytes: expected an integer >= 1, got {max_bytes!r}")
    if n_captures < 1:
        raise InputError("replay: nothing recorded; call reset() first")
    per_frame = n_agents * dims * 2
    if 2 * per_frame > max_bytes and n_captures > 1:
        raise InputError(
            f"max_bytes: {max_bytes} bytes cannot hold two frames of {n_agents} agents ({per_frame} bytes each)"
        )
    k = max(1, math.ceil((n_captures - 1) / (max_frames - 1)))
    while len(kept_frames(n_captures, k)) * per_frame > max_bytes:
        k += 1
    return k


def kept_frames(n_captures: int, stride: int) -> np.ndarray:
    """Indices of the captures kept with ``stride``: 0, k, 2k, ... and always the last."""
    kept = list(range(0, n_captures, stride))
    if kept[-1] != n_captures - 1:
        kept.append(n_captures - 1)
    return np.asarray(kept, dtype=np.int64)


def quantise(values: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, float]:
    """``values`` as uint16 steps over [lo, hi], and the step (m); the error is at most step / 2."""
    step = (hi - lo) / _Q if hi > lo else 1.0
    q = np.rint((np.asarray(values, dtype=np.float64) - lo) / step)
    return np.clip(q, 0, _Q).astype("<u2"), float(step)
