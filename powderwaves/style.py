"""The shared figure style and the helpers every plotting code of the project uses.

All figures (dem, cosserat, compare) are drawn with the non-interactive Agg backend, the style
file ``powderwaves.mplstyle`` shipped with this package (``with figure_style(): ...`` or
``use()``) and these helpers, so that they read alike:

- axis labels are mathtext symbols with their unit after a slash, built by :func:`label`
  (``label(r"\\omega", r"\\omega^*")`` → ``$\\omega\\ /\\ \\omega^*$``); the reduced units of the
  project have ready-made names (:data:`X`, :data:`T`, :data:`OMEGA`, :data:`VELOCITY`, ...);
- every colour bar has a label (:func:`colorbar` refuses none);
- legends are put where they hide no data: outside the axes (:func:`legend_outside`);
- a point without a value (NaN, e.g. a frequency with no measured arrival) is drawn, not
  dropped: a hollow marker at the lower edge of the axes with a legend entry (:func:`mark_missing`);
- a log axis spanning few points gets a handful of plainly written ticks (:func:`log_axis`).
"""
from __future__ import annotations

import contextlib
import os

import numpy as np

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
    from .files import atomic_path

    ext = os.path.splitext(str(path))[1] or ".png"
    with atomic_path(path, suffix=ext) as tmp:
        fig.savefig(tmp, format=ext.lstrip("."))


def save_formats(fig, folder, stem: str, formats=("png", "pdf")) -> list:
    """Save ``fig`` as ``folder/stem.<fmt>`` for each format, atomically; the paths written."""
    paths = [os.path.join(os.fspath(folder), f"{stem}.{ext}") for ext in formats]
    for p in paths:
        savefig(fig, p)
    return paths


# --------------------------------------------------------------------------- labels

def label(symbol: str, unit: str | None = None) -> str:
    """An axis label ``$symbol\\ /\\ unit$`` (mathtext, the symbol divided by its unit, ISO 80000
    style); ``unit`` None or "1" for a dimensionless quantity. Both are mathtext without the
    dollars, e.g. ``label(r"\\theta", r"A/d_{\\max}")``; text inside them goes in ``\\mathrm{}``."""
    if unit is None or unit == "1":
        return f"${symbol}$"
    if any(c in unit for c in "/ ") and not unit.startswith("("):
        unit = f"({unit})"
    return rf"${symbol}\ /\ {unit}$"


def quantity(symbol: str, value: float, unit: str | None = None, fmt: str = "g") -> str:
    """A value with its symbol and unit for legends and titles, ``$\\omega = 0.25\\,\\omega^*$``."""
    u = "" if unit is None or unit == "1" else rf"\,{unit}"
    return f"${symbol} = {value:{fmt}}{u}$"


# The reduced units of the project (powderwaves.units): lengths d_max, time t0 = 1/ω*.
D = r"d_{\max}"
X = label("x", D)
T = label("t", "t_0")
K = label("k", rf"{D}^{{-1}}")
OMEGA = label(r"\omega", r"\omega^*")
VELOCITY = label("v", rf"{D}\,\omega^*")
ENERGY = label("E", rf"K_N {D}^2")


# --------------------------------------------------------------------------- colour bars, legends

def colorbar(mappable, ax, label: str, **kw):
    """A colour bar for ``mappable`` beside ``ax``, always labelled (``label`` is required and
    must not be empty)."""
    if not label:
        raise ValueError("a colour bar needs a label")
    cb = ax.figure.colorbar(mappable, ax=ax, **kw)
    cb.set_label(label)
    return cb


def legend_outside(ax, title: str | None = None, side: str = "right", **kw):
    """The legend of ``ax`` outside the axes, where it hides no data: to the right (``side``
    "right", one column, top aligned) or below (``side`` "below", in columns). The figure is
    saved with a tight bounding box (style file), so the legend stays on the page."""
    if side == "right":
        kw = {"loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0, **kw}
    elif side == "below":
        n = len(ax.get_legend_handles_labels()[0])
        kw = {"loc": "upper center", "bbox_to_anchor": (0.5, -0.18), "ncol": max(1, min(n, 4)), **kw}
    else:
        raise ValueError(f"legend side must be 'right' or 'below', got {side!r}")
    return ax.legend(title=title, **kw)


# --------------------------------------------------------------------------- missing points, log axes

def mark_missing(ax, x, y, label: str = "no arrival", color=None, marker: str = "o", edge: float = 0.0, **kw):
    """Draw the points of (x, y) whose y is not finite as hollow markers on the lower edge of
    ``ax`` (x in data, y at ``edge`` in axes coordinates, so they do not move the y limits; give
    each series its own ``edge``, e.g. 0 and 0.04, when several may miss the same x), with a
    legend entry ``label``. Returns the x values marked (an empty array when none is missing)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    miss = x[~np.isfinite(y)]
    if miss.size == 0:
        return miss
    kw = {"ms": 7, "mew": 1.2, "clip_on": False, "zorder": 5, "ls": "none", **kw}
    ax.plot(miss, np.full_like(miss, edge), marker, mfc="none", mec=color or "0.3",
            transform=ax.get_xaxis_transform(), label=label, **kw)
    return miss


def log_axis(ax, axis: str = "x", values=None) -> None:
    """A log scale on ``axis`` whose ticks stay readable when it spans few points or less than a
    few decades: majors at 1, 2, 5 × 10^n (only 10^n beyond four decades), written as plain
    numbers (``%g``: 0.05, 0.1, 1, 5), no labelled minor ticks. ``values`` (the data plotted) set the
    limits to their range padded by a fifth of a decade."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    a = ax.xaxis if axis == "x" else ax.yaxis
    (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
    lo, hi = (ax.get_xlim() if axis == "x" else ax.get_ylim())
    if values is not None:
        v = np.asarray(values, float)
        v = v[np.isfinite(v) & (v > 0)]
        if v.size:
            lo, hi = v.min() / 10 ** 0.2, v.max() * 10 ** 0.2
            (ax.set_xlim if axis == "x" else ax.set_ylim)(lo, hi)
    decades = np.log10(hi / lo) if lo > 0 and hi > lo else 1.0
    subs = (1.0,) if decades > 4 else (1.0, 2.0, 5.0)
    a.set_major_locator(LogLocator(base=10, subs=subs))
    a.set_minor_locator(LogLocator(base=10, subs=np.arange(2, 10) * 1.0, numticks=100))
    a.set_major_formatter(FormatStrFormatter("%g"))
    a.set_minor_formatter(NullFormatter())
