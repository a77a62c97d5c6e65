"""The figure helpers of powderwaves.style: labels with units, labelled colour bars, missing
points drawn at the edge, readable log ticks, legends outside the data."""
from __future__ import annotations

import numpy as np
import pytest

from powderwaves import style as st


def test_label_and_quantity():
    assert st.label(r"\omega", r"\omega^*") == r"$\omega\ /\ \omega^*$"
    assert st.label(r"\theta", r"A/d_{\max}") == r"$\theta\ /\ (A/d_{\max})$"
    assert st.label("f") == "$f$" and st.label("f", "1") == "$f$"
    assert st.quantity("t", 6.8, "t_0") == r"$t = 6.8\,t_0$"


def test_colorbar_needs_a_label():
    with st.figure_style() as plt:
        fig, ax = plt.subplots()
        m = ax.pcolormesh(np.arange(3), np.arange(3), np.ones((2, 2)))
        with pytest.raises(ValueError):
            st.colorbar(m, ax, "")
        cb = st.colorbar(m, ax, "$E$")
        assert cb.ax.get_ylabel() == "$E$"
        plt.close(fig)


def test_mark_missing_draws_the_nan_points_on_the_edge():
    with st.figure_style() as plt:
        fig, ax = plt.subplots()
        ax.plot([1, 2, 4], [0.5, 0.6, np.nan], "o-", label="P")
        ylim = ax.get_ylim()
        miss = st.mark_missing(ax, [1, 2, 4], [0.5, 0.6, np.nan])
        assert list(miss) == [4.0]
        line = ax.lines[-1]
        assert line.get_label() == "no arrival" and line.get_markerfacecolor() == "none"
        assert list(line.get_xdata()) == [4.0] and list(line.get_ydata()) == [0.0]  # axes coordinates
        assert ax.get_ylim() == ylim  # the marker does not stretch the data limits
        assert st.mark_missing(ax, [1, 2], [1.0, 2.0]).size == 0
        labels = ax.get_legend_handles_labels()[1]
        assert labels.count("no arrival") == 1
        plt.close(fig)


@pytest.mark.parametrize("values", [(0.25, 1.0), (0.05, 0.25, 1, 4.7), (1e-3, 1e3)])
def test_log_axis_ticks_are_few_and_plain(values):
    with st.figure_style() as plt:
        fig, ax = plt.subplots()
        ax.plot(values, np.ones(len(values)), "o")
        st.log_axis(ax, "x", values)
        fig.canvas.draw()
        lo, hi = ax.get_xlim()
        major = [t for t in ax.get_xticks() if lo <= t <= hi]
        labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
        minor_labels = [t.get_text() for t in ax.get_xticklabels(minor=True) if t.get_text()]
        assert 2 <= len(major) <= 8, major
        assert not minor_labels
        assert all("times" not in s and "^" not in s for s in labels), labels  # plain numbers
        plt.close(fig)


def test_legend_outside_keeps_the_data_clear():
    with st.figure_style() as plt:
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1], label="a")
        leg = st.legend_outside(ax)
        fig.canvas.draw()
        box = leg.get_window_extent()
        axbox = ax.get_window_extent()
        assert box.x0 >= axbox.x1  # to the right of the axes
        plt.close(fig)
