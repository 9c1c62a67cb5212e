"""Animations are written whole or not at all, and bad requests name what is wrong."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from antmarch.agents.output.media import write_animation


def _frames(n: int = 3) -> list[np.ndarray]:
    return [np.full((8, 10, 3), 40 * i, dtype=np.uint8) for i in range(n)]


def test_gif_holds_every_frame_and_no_temporary_file_is_left(tmp_path):
    out = write_animation(_frames(4), tmp_path / "sub" / "a.gif", fps=5)
    assert out.exists()
    assert iio.imread(out, index=None).shape[:3] == (4, 8, 10)
    assert sorted(p.name for p in out.parent.iterdir()) == ["a.gif"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"path": "a.png", "fps": 5}, "a.png"),
        ({"path": "a.gif", "fps": 0}, "fps"),
        ({"path": "a.gif", "fps": float("nan")}, "fps"),
    ],
)
def test_bad_requests_raise_and_write_nothing(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        write_animation(_frames(), tmp_path / kwargs["path"], fps=kwargs["fps"])
    assert list(tmp_path.iterdir()) == []


def test_no_frames_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="frames"):
        write_animation([], tmp_path / "a.gif", fps=5)
    assert list(tmp_path.iterdir()) == []
