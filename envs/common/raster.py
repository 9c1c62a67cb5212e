"""Small numba stamps for drawing many agents into an ``(H, W, 3)`` uint8 frame at once.

pygame draws one shape per call (a few microseconds each), so a thousand agents are stamped
here instead, in one call, with a precomputed list of pixel offsets for the shape.
"""

from __future__ import annotations

import numpy as np

from antmarch.planners.jit import njit

__all__ = ["disc_offsets", "ring_offsets", "stamp"]


def disc_offsets(radius: float) -> np.ndarray:
    """Pixel offsets ``(m, 2)`` (dx, dy) of a filled disc of ``radius`` pixels."""
    r = int(np.ceil(radius))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    keep = dx * dx + dy * dy <= radius * radius + 1e-9
    return np.column_stack([dx[keep], dy[keep]]).astype(np.int64)


def ring_offsets(inner: float, outer: float) -> np.ndarray:
    """Pixel offsets of a ring between ``inner`` and ``outer`` pixels from the centre."""
    r = int(np.ceil(outer))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    d2 = dx * dx + dy * dy
    keep = (d2 <= outer * outer + 1e-9) & (d2 >= inner * inner - 1e-9)
    return np.column_stack([dx[keep], dy[keep]]).astype(np.int64)


@njit(cache=True, error_model="numpy")
def stamp(frame, pos, idx, transform, colors, color_of, offsets):
    """Stamp ``offsets`` at the pixel of each agent ``idx[k]``, in colour ``colors[color_of[k]]``.

    ``transform`` is ``(x0, y_top, scale)``: pixel x = (x - x0) * scale, pixel y = (y_top - y) * scale.
    Pixels outside the frame are skipped.
    """
    h = frame.shape[0]
    w = frame.shape[1]
    x0 = transform[0]
    y_top = transform[1]
    scale = transform[2]
    m = offsets.shape[0]
    for k in range(idx.shape[0]):
        i = idx[k]
        cx = int(np.floor((pos[i, 0] - x0) * scale))
        cy = int(np.floor((y_top - pos[i, 1]) * scale))
        c = color_of[k]
        r = colors[c, 0]
        g = colors[c, 1]
        b = colors[c, 2]
        for o in range(m):
            x = cx + offsets[o, 0]
            y = cy + offsets[o, 1]
            if 0 <= x < w and 0 <= y < h:
                frame[y, x, 0] = r
                frame[y, x, 1] = g
                frame[y, x, 2] = b
