"""Figures of a dispersion (compare.dispersion.Dispersion): the (k, ω) maps of the spectral
functions with the continuum's branches, and the density of states.

Apart from compare.dispersion so that an edit of a figure does not change the code version of
the study's dispersion stage (compare.cache): only the figures are redrawn.
Units: k [1/d_max], ω [ω*].
"""
from __future__ import annotations

import numpy as np

from powderwaves.errors import InputError

POLS = ("L", "T", "R")
NAMES = {"L": "S_L", "T": "S_T", "R": "S_R"}
# decades of the log colour scale per map: the L and T lines are sharp and their weak tails carry
# the information; the rotational band S_R is a few ω* wide, so over four decades it is dark
# everywhere and its structure shows only over two
DECADES = {"L": 4.0, "T": 4.0, "R": 2.0}


def dispersion_map(d, ax=None, material=None, log: bool = True, omega_lim: float | None = None,
                   per_k: bool = True, decades: dict | None = None):
    """(k, ω) maps of S_L, S_T, S_R (three axes; ``ax`` a sequence of three), the measured
    peaks, and, with a cosserat ``material``, its branches (L on S_L; the transverse acoustic
    and optical ones and the band gap on S_T and S_R); ``omega_lim`` [ω*] the top of the ω axis
    (default: the whole grid); ``per_k``: each column divided by its maximum over ω (the sharp
    low-k lines would otherwise set the colour scale); ``decades``: the span of each map's log
    colour scale (default :data:`DECADES`). One legend for the three panels, below them (it
    would hide the map inside an axis). Returns the axes."""
    from powderwaves import style as sty
    from powderwaves.style import pyplot

    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(1, 3, figsize=(10.5, 3.6), sharey=True, constrained_layout=True)
    ax = list(np.atleast_1d(ax))
    if len(ax) != 3:
        raise InputError("plot needs three axes (S_L, S_T, S_R)")
    dec = dict(DECADES, **(decades or {}))
    k = d.k
    dk = k[0]
    kedges = np.concatenate([k - 0.5 * dk, [k[-1] + 0.5 * dk]])
    w = d.omega_grid
    wedges = np.concatenate([[0.0], 0.5 * (w[1:] + w[:-1]), [w[-1]]])
    br = None
    if material is not None:
        from cosserat.dispersion import branches

        kk = np.linspace(0.0, float(kedges[-1]), 300)
        br = branches(material, kk)
    from matplotlib.colors import LogNorm

    for a, p in zip(ax, POLS):
        Z = d.S[p].T
        if per_k:
            Z = Z / np.maximum(Z.max(axis=0, keepdims=True), 1e-300)
        vmax = float(np.nanmax(Z)) if np.isfinite(np.nanmax(Z)) else 1.0
        norm = LogNorm(vmin=max(vmax * 10.0 ** -dec[p], 1e-12), vmax=vmax) if log else None
        m = a.pcolormesh(kedges, wedges, np.maximum(Z, 1e-300), norm=norm, cmap="magma_r", shading="flat",
                         rasterized=True)
        sty.colorbar(m, a, rf"${NAMES[p]}(k,\omega)\,/\,\max_\omega {NAMES[p]}$" if per_k
                     else sty.label(rf"{NAMES[p]}(k,\omega)", r"\omega^{*-1}"), pad=0.01)
        a.plot(k, d.omega[p], "o", ms=3, mfc="none", mec="tab:cyan", label="peak of $S$")
        if br is not None:
            kk = br["k"]
            if p == "L":
                a.plot(kk, br["L"], "-", lw=1.0, color="tab:blue", label="continuum L")
            else:
                a.plot(kk, br["T_acoustic"], "--", lw=1.0, color="tab:green", label="continuum T acoustic")
                a.plot(kk, br["T_optical"], ":", lw=1.2, color="tab:green", label="continuum T optical")
                gap = material.band_gap
                if gap[1] > gap[0]:
                    a.axhspan(gap[0], gap[1], color="tab:gray", alpha=0.3, lw=0, label="band gap")
        a.set_xlabel(sty.K)
        a.set_title(rf"${NAMES[p]}$, $\hat{{k}}={d.direction}$ ({d.method})")
        a.set_xlim(0.0, float(kedges[-1]))
        a.set_ylim(0.0, float(w[-1]))
    ax[0].set_ylabel(sty.OMEGA)
    if omega_lim is not None:
        ax[0].set_ylim(0.0, float(omega_lim))
    seen = {}
    for a in ax:
        for h, lab in zip(*a.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    fig = ax[0].figure
    loc = "outside lower center" if fig.get_layout_engine() is not None else "lower center"
    fig.legend(list(seen.values()), list(seen), loc=loc, ncol=min(len(seen), 5))
    return ax


def density_of_states(d, ax=None):
    """Modes method: the density of states g(ω), the rotational DOS g_R and the participation
    ratio of each mode against ω, with the ω0 shoulder marked. Returns the axes."""
    from powderwaves import style as sty
    from powderwaves.style import pyplot

    if d.method != "modes":
        raise InputError("the density of states needs the modes method")
    plt = pyplot()
    if ax is None:
        fig, ax = plt.subplots(1, 1, figsize=(5.2, 3.6), constrained_layout=True)
    w = d.omega_grid
    ax.plot(w, d.dos, "-", color="k", lw=1.0, label=r"$g(\omega)$")
    ax.plot(w, d.dos_rot, "-", color="tab:red", lw=1.0, label=r"$g_R(\omega)$ (rotational)")
    if np.isfinite(d.omega0_shoulder):
        ax.axvline(d.omega0_shoulder, color="tab:red", ls=":", lw=0.9,
                   label=rf"$\omega_0$ shoulder $= {d.omega0_shoulder:.3g}\,\omega^*$")
    ax.set_xlabel(sty.OMEGA)
    ax.set_ylabel(sty.label(r"g", r"\omega^{*-1}"))
    ax.set_xlim(0, float(w[-1]))
    ax2 = ax.twinx()
    ax2.plot(d.mode_omega, d.participation, ".", ms=1.5, color="tab:blue", alpha=0.4)
    ax2.set_ylabel("participation ratio $P_n$ (dots)", color="tab:blue")
    ax2.set_ylim(0, 1)
    ax2.grid(False)
    ax.plot([], [], ".", ms=4, color="tab:blue", label="$P_n$ of each mode")
    sty.legend_outside(ax, side="below")
    return ax


def dispersion_map_media(d, materials: dict, ax=None, **kw):
    """:func:`dispersion_map` with every continuum medium's branches and band gap overlaid, one
    colour per medium (compare.media.COLORS): L on S_L; the transverse acoustic (dashed) and
    optical (dotted) branches on S_T and S_R; the gap's edges as thin horizontal lines on the
    right edge of S_T and S_R (a filled band per medium would hide the map). ``materials``:
    {medium: Material}. Returns the axes."""
    from cosserat.dispersion import branches

    from .media import COLORS

    ax = dispersion_map(d, ax=ax, material=None, **kw)
    k_top = float(ax[0].get_xlim()[1])
    kk = np.linspace(0.0, k_top, 300)
    for m, mat in materials.items():
        if mat is None:
            continue
        c = COLORS.get(m, "gray")
        br = branches(mat, kk)
        ax[0].plot(kk, br["L"], "-", lw=1.1, color=c, label=m)
        gap = mat.band_gap
        for a in ax[1:]:
            a.plot(kk, br["T_acoustic"], "--", lw=1.0, color=c)
            a.plot(kk, br["T_optical"], ":", lw=1.3, color=c)
            if gap[1] > gap[0] and m != "classical":  # the classical medium's α → 0 leaves no gap
                for g in gap:
                    a.plot([0.8 * k_top, k_top], [g, g], "-", lw=2.2, color=c, solid_capstyle="butt")
    for a in ax:
        a.set_xlim(0.0, k_top)
    fig = ax[0].figure
    for leg in list(fig.legends):
        leg.remove()
    seen = {}
    for a in ax:
        for h, lab in zip(*a.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    from matplotlib.lines import Line2D

    seen["transverse acoustic (dashed), optical (dotted)"] = Line2D([], [], color="0.3", ls="--")
    seen["band gap edges (bars at the right)"] = Line2D([], [], color="0.3", lw=2.2)
    loc = "outside lower center" if fig.get_layout_engine() is not None else "lower center"
    fig.legend(list(seen.values()), list(seen), loc=loc, ncol=min(len(seen), 4), fontsize=8)
    return ax
