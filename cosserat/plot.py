"""Dispersion figure: branches ω(k), band gap shaded, decay rate Im k inside the gap.

Left panel: ω(k) [ω*] of the L, T-acoustic and T-optical branches (optionally the FE
Bloch branches as markers), C_p k and C_s k dashed, the cut-off ω0 and the band gap
(ω0 √(μ/(μ+α)), ω0) shaded. Right panel: Im k [1/d_max] of the evanescent transverse
wave against ω (plotted sideways so ω shares the axis), non-zero only in the gap.
"""
from __future__ import annotations

import numpy as np


def plot_dispersion(mat, out: str, kmax: float | None = None, fem: bool = False, elements: float = 6.0,
                    order: int = 1) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from powderwaves.cli import atomic_path

    from . import dispersion as an

    kmax = kmax if kmax is not None else 3 * mat.omega0 / mat.Cs
    k = np.linspace(kmax / 400, kmax, 400)
    br = an.branches(mat, k)
    gap = an.band_gap(mat)
    wmax = float(max(br["T_optical"].max(), br["L"].max()) * 1.02)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(9, 4.5), gridspec_kw={"width_ratios": [3, 1]}, sharey=True)
    for name, st in (("L", "C0"), ("T_acoustic", "C1"), ("T_optical", "C2")):
        ax.plot(k, br[name], color=st, label=name.replace("_", " "))
    ax.plot(k, mat.Cp * k, "C0--", lw=0.8, label=r"$C_p k$")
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
            a.axhspan(gap[0], gap[1], color="0.85", zorder=0)
        a.axhline(mat.omega0, color="k", lw=0.6)
    ax.set_xlabel(r"$k$ [1/$d_{max}$]")
    ax.set_ylabel(r"$\omega$ [$\omega^*$]")
    ax.set_xlim(0, kmax)
    ax.set_ylim(0, min(wmax, 3 * mat.omega0))
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"reduced Cosserat: $\\omega_0$ = {mat.omega0:.3g}, gap = "
                 + (f"({gap[0]:.3g}, {gap[1]:.3g})" if gap else "none"), fontsize=9)
    w = np.linspace(1e-3, min(wmax, 3 * mat.omega0), 800)
    kap = np.array([an.decay_rate(mat, x) for x in w])
    ax2.plot(kap, w, "C3")
    ax2.set_xlabel(r"Im $k$ [1/$d_{max}$]")
    ax2.set_xlim(0, min(max(np.nanmax(kap), 1e-3) * 1.05, 3 * kmax))
    fig.tight_layout()
    with atomic_path(out, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return out
