"""Dispersion figure: branches ω(k), band gap shaded, decay rate Im k inside the gap.

Left panel: ω(k) [ω*] of the L, T-acoustic and T-optical branches (optionally the FE
Bloch branches as markers), C_s k dashed (and C_p k, drawn only where the L branch departs from
it: with β = 0 the L branch is C_p k itself, said in its legend entry), the cut-off ω0 and the
band gap (ω0 √(μ/(μ+α)), ω0) shaded. Right panel: Im k [1/d_max] of the evanescent transverse
wave against ω (plotted sideways so ω shares the axis), drawn inside the gap only (outside it
the transverse wave propagates). Legends outside the axes (powderwaves.style).
"""
from __future__ import annotations

import numpy as np


def plot_dispersion(mat, out: str, kmax: float | None = None, fem: bool = False, elements: float = 6.0,
                    order: int = 1) -> str:
    from powderwaves.style import figure_style, savefig

    with figure_style() as plt:
        fig = draw_dispersion(mat, kmax=kmax, fem=fem, elements=elements, order=order, plt=plt)
        savefig(fig, out)
        plt.close(fig)
    return out


def decay_in_gap(mat, w) -> np.ndarray:
    """Im k [1/d_max] at the frequencies ``w`` [ω*], NaN outside the band gap (where the
    transverse wave propagates, so there is no decay to draw)."""
    from . import dispersion as an

    gap = an.band_gap(mat)
    kap = np.array([an.decay_rate(mat, x) for x in np.atleast_1d(w)])
    if gap:
        kap = np.where((w > gap[0]) & (w < gap[1]), kap, np.nan)
    return np.where(kap > 0, kap, np.nan)


def draw_dispersion(mat, kmax: float | None = None, fem: bool = False, elements: float = 6.0, order: int = 1,
                    plt=None):
    """The dispersion figure (module doc) drawn on a new figure; returns it."""
    from powderwaves import style as sty

    from . import dispersion as an

    plt = plt or sty.pyplot()
    kmax = kmax if kmax is not None else 3 * mat.omega0 / mat.Cs
    k = np.linspace(kmax / 400, kmax, 400)
    br = an.branches(mat, k)
    gap = an.band_gap(mat)
    wmax = float(max(br["T_optical"].max(), br["L"].max()) * 1.02)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(9, 4.5), gridspec_kw={"width_ratios": [3, 1], "wspace": 0.06},
                                  sharey=True)
    l_is_cp = bool(np.allclose(br["L"], mat.Cp * k, rtol=1e-9, atol=0))
    names = {"L": r"L ($\omega = C_p k$)" if l_is_cp else "L", "T_acoustic": "T acoustic", "T_optical": "T optical"}
    for name, st in (("L", "C0"), ("T_acoustic", "C1"), ("T_optical", "C2")):
        ax.plot(k, br[name], color=st, label=names[name])
    if not l_is_cp:
        ax.plot(k, mat.Cp * k, "k--", lw=0.8, label=r"$C_p k$")
    ax.plot(k, mat.Cs * k, "C1--", lw=0.8, label=r"$C_s k$")
    if fem:
        from .fem1d import bloch_dispersion

        kf = k[::20]
        fb = bloch_dispersion(mat, kf, order=order, elements_per_wavelength=elements)
        for name, st in (("L", "C0"), ("T_acoustic", "C1"), ("T_optical", "C2")):
            ax.plot(kf, fb[name], "o", color=st, ms=3, mfc="none")
        ax.plot([], [], "ko", mfc="none", ms=3, label=f"FE P{order}, {elements:g} el./wavelength")
    for a in (ax, ax2):
        if gap:
            a.axhspan(gap[0], gap[1], color="0.85", zorder=0, lw=0, label="band gap" if a is ax else None)
        a.axhline(mat.omega0, color="k", lw=0.6, label=r"cut-off $\omega_0$" if a is ax else None)
    ax.set_xlabel(sty.K)
    ax.set_ylabel(sty.OMEGA)
    ax.set_xlim(0, kmax)
    ax.set_ylim(0, min(wmax, 3 * mat.omega0))
    ax.set_title(rf"reduced Cosserat: $\omega_0 = {mat.omega0:.3g}\,\omega^*$, gap "
                 + (rf"$({gap[0]:.3g}, {gap[1]:.3g})\,\omega^*$" if gap else "none"), fontsize=9)
    w = np.linspace(1e-3, min(wmax, 3 * mat.omega0), 800)
    kap = decay_in_gap(mat, w)
    ax2.plot(kap, w, "C3", label=r"Im $k$ in the gap")
    ax2.set_xlabel(sty.label(r"\mathrm{Im}\,k", rf"{sty.D}^{{-1}}"))
    fin = kap[np.isfinite(kap)]
    ax2.set_xlim(0, min(max(fin.max() if fin.size else 1e-3, 1e-3) * 1.05, 3 * kmax))
    h, lab = ax.get_legend_handles_labels()
    h2, lab2 = ax2.get_legend_handles_labels()
    ax2.legend(h + h2, lab + lab2, loc="upper left", bbox_to_anchor=(1.05, 1.0), borderaxespad=0.0)
    return fig
