"""The shared matplotlib style: ``with figure_style(): ...`` or ``use()``.

All figures of the project (dem, cosserat, compare) are drawn with the non-interactive Agg
backend and the style file ``powderwaves.mplstyle`` shipped with this package.
"""
from __future__ import annotations

import contextlib
import os

STYLE = os.path.join(os.path.dirname(__file__), "powderwaves.mplstyle")


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def use() -> None:
    """Apply the project style globally."""
    pyplot().style.use(STYLE)


@contextlib.contextmanager
def figure_style():
    """Context manager applying the project style to the figures made inside it."""
    plt = pyplot()
    with plt.style.context(STYLE):
        yield plt


def savefig(fig, path) -> None:
    """Save a figure atomically (PNG or PDF by extension)."""
    from .cli import atomic_path

    ext = os.path.splitext(str(path))[1] or ".png"
    with atomic_path(path, suffix=ext) as tmp:
        fig.savefig(tmp, format=ext.lstrip("."))
