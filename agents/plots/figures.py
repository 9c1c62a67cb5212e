"""What the planners' figures share: the output path check, matplotlib's object API, atomic saving.

matplotlib (the ``plot`` extra) is imported only when a figure is drawn, through its object
API on an Agg canvas, so the caller's pyplot state and backend are left alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from antmarch.agents.output.files import atomic_output
from antmarch.planners.errors import InputError

__all__ = ["FORMATS", "check_plot_path", "new_figure", "save_figure"]

# file suffix -> matplotlib format
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def check_plot_path(out: str | Path) -> Path:
    """Validate ``--plot OUT`` before any work is done: a known suffix, in a folder that exists."""
    path = Path(out)
    if path.suffix.lower() not in FORMATS:
        raise InputError(f"--plot: {str(path)!r} must end in one of {', '.join(FORMATS)}")
    if not path.parent.is_dir():
        raise InputError(f"--plot: folder {str(path.parent)!r} of {str(path)!r} does not exist")
    return path


def new_figure(**kwargs: Any):
    """A matplotlib Figure on an Agg canvas; ValueError naming the extra when matplotlib is missing."""
    try:
        import matplotlib  # noqa: F401  (first, so a missing package is told apart from a broken one)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise InputError(
            "--plot: matplotlib is not installed; install the plot extra: pip install 'antmarch[plot]'"
        ) from None
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, out: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``out`` through a temporary file in the same folder, then rename it.

    On any error the temporary file is removed and ``out`` is left as it was.
    """
    path = check_plot_path(out)
    with atomic_output(path, suffix=path.suffix) as tmp:
        fig.savefig(tmp, dpi=dpi, format=FORMATS[path.suffix.lower()])
    return path
