"""Seed Figs. 9-13: where the energy of a transverse drive goes, at several frequencies.

    python examples/fig09_13_energy.py [PACKING.h5] [OUTDIR]

The same wall-driven experiment as fig03_08_wave_fields.py (S polarization by default). Figs.
9-11: energy per slice against x at several times, for low (0.05, 0.25 ω*), intermediate (1 ω*)
and high (2.3, 4.7 ω*) frequencies; Fig. 12: the energy profiles of all frequencies at one
common time. Fig. 13: the fraction of the energy within a distance w of the driven wall,

    f(t) = Σ_{slices with x − x_wall < w} E_slice(t) / Σ_slices E_slice(t),

against time: at low ω the energy travels (f drops once the front has passed w), at high ω
it stays localized near the wall (f stays near 1). The seed's w = 10 d_max is an eighth of its
85 d_max sample; the default here is a quarter of the free length, at most 10 d_max, so that
the small default sample (23 d_max between the walls) still has a "far" part. The runs last
until the front of the driven polarization (C_s for S) reaches the far wall (dem.waves
default t_end).
"""
from __future__ import annotations

import os
import sys

import numpy as np

from sample import load, waves

OMEGAS = (0.05, 0.25, 1.0, 2.3, 4.7)  # ω*


def compute(path=None, polarization: str = "S", omegas=OMEGAS, width: float | None = None) -> dict:
    """Runs at each ω and the Fig. 13 numbers: ``fraction`` (time [t0], f) per ω, and
    ``fraction_at`` f at the common time ``t_common`` [t0] (the end of the shortest run)."""
    from powderwaves import observables as obs

    pk = load(path)
    runs, info = waves(pk, polarization, omegas)
    w = width if width is not None else min(10.0, info["L_free"] / 4)
    t_common = min(float(r.time[-1]) for r in runs)
    frac = {r.omega: (r.time, obs.energy_fraction_near_wall(r, w)) for r in runs}
    at = {om: float(np.interp(t_common, t, f)) for om, (t, f) in frac.items()}
    return {"runs": runs, "width": w, "t_common": t_common, "fraction": frac, "fraction_at": at,
            "info": {k: v for k, v in info.items() if k != "setup"}}


def main(path=None, outdir="."):
    from compare.plot_waves import plot_energy_fraction, plot_energy_profile
    from powderwaves import style as st
    from powderwaves.style import figure_style, savefig

    res = compute(path)
    print(f"energy fraction within {res['width']:.3g} d_max of the wall at t = {res['t_common']:.3g} t0:")
    for om, f in res["fraction_at"].items():
        print(f"  omega = {om:g} omega*: {f:.3f}")
    runs = res["runs"]
    groups = {"09": runs[:2], "10": runs[2:3], "11": runs[3:]}
    with figure_style() as plt:
        for fig_no, rs in groups.items():
            if not rs:
                continue
            fig, ax = plt.subplots(1, len(rs), figsize=(6 * len(rs), 3.8), squeeze=False, gridspec_kw={"wspace": 0.6})
            for a, r in zip(ax[0], rs):
                plot_energy_profile(r, a)
            savefig(fig, os.path.join(outdir, f"fig{fig_no}_energy.png"))
            plt.close(fig)
        fig, ax = plt.subplots(figsize=(6, 3.8))
        t = res["t_common"]
        for r in runs:
            i = int(np.searchsorted(r.time, t))
            i = min(i, len(r.time) - 1)
            ax.semilogy(r.x, np.maximum(r.energy[i], 1e-300) / max(r.total_energy.max(), 1e-300),
                        label=f"{r.omega:g}")
        ax.set(xlabel=st.X, ylabel=r"$E_\mathrm{slice}\ /\ \max_t E_\mathrm{total}$",
               title=st.quantity("t", t, "t_0", ".3g"), ylim=(1e-8, 1))
        st.legend_outside(ax, title=st.OMEGA)
        savefig(fig, os.path.join(outdir, "fig12_energy_common_time.png"))
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(6, 4))
        plot_energy_fraction(runs, ax, res["width"], velocity=res["info"]["Cs" if runs[0].polarization == "S" else "Cp"])
        savefig(fig, os.path.join(outdir, "fig13_energy_fraction.png"))
        plt.close(fig)
    print("wrote the figures to", os.path.abspath(outdir))
    return res


if __name__ == "__main__":
    main(*sys.argv[1:3])
