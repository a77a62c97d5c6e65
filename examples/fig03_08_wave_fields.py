"""Seed Figs. 3-8: displacements, rotations and energy against x after a one-period drive.

    python examples/fig03_08_wave_fields.py [PACKING.h5] [OUTDIR]

The left wall (the grains within 2 d_max of x = 0) moves rigidly by u(t) = A sin ωt for one
period 2π/ω, along x (P, longitudinal: Figs. 3-5) or y (S, transverse: Figs. 6-8); the right
wall is fixed, y is periodic. The contact network is linearized about the equilibrium state
(seed Eq. 1) and integrated without damping by leapfrog (dem.waves). Displacements, rotations
and energies are averaged over slices of width d_max parallel to y.

At ω = 0.05 ω* the wave travels (Figs. 3, 6); at 8 ω* — above every band edge of the network
— it stays near the wall (Figs. 4, 7; seed: "moves at a very slow velocity, or stays localized
near the left wall"), and the energy shows the same (Figs. 5, 8). The transverse wave carries
coherent rotations θ (the reduced Cosserat coupling); disordered, incoherent rotations (θ_rms,
the spread about the slice mean) grow with ω.

Once the drive has stopped no work is done on the sample, so its energy is constant: the
leapfrog conserves the shadow energy ½ v_{n−½}ᵀ M v_{n+½} + ½ qᵀ K q to round-off (extra
``shadow_energy_drift``); the physical energy oscillates about it by O((ω_max dt)²).
"""
from __future__ import annotations

import os
import sys

from sample import load, waves

OMEGAS = (0.05, 8.0)  # ω* (seed: low frequency, and 8 ω* above the band edges)


def compute(path=None, polarizations=("P", "S"), omegas=OMEGAS, width: float | None = None) -> dict:
    """The runs and their numbers: for each (polarization, ω) the energy drift after the drive
    (physical and shadow energy), the largest coherent and incoherent rotation per drive
    amplitude [1/d_max], and the energy fraction within ``width`` [d_max] of the wall at the end
    (default a quarter of the free length, at most the seed's 10 d_max)."""
    from powderwaves import observables as obs

    pk = load(path)
    out = {"runs": {}, "numbers": {}}
    setup = None
    for pol in polarizations:
        runs, info = waves(pk, pol, omegas, setup=setup)
        setup = info["setup"]
        w_near = width if width is not None else min(10.0, info["L_free"] / 4)
        for r in runs:
            coh, inc = obs.rotation_parts(r)
            out["runs"][pol, r.omega] = r
            out["numbers"][pol, r.omega] = {
                "energy_drift": obs.energy_drift(r),
                "shadow_energy_drift": r.extra["shadow_energy_drift"],
                "rotation_coherent": float(coh.max()) / r.amplitude,
                "rotation_incoherent": float(inc.max()) / r.amplitude,
                "fraction_near_wall": float(obs.energy_fraction_near_wall(r, w_near)[-1]),
                "width": w_near,
            }
    out["info"] = {k: v for k, v in info.items() if k != "setup"}
    return out


def main(path=None, outdir="."):
    from compare.plot_waves import plot_energy_profile, plot_fields
    from powderwaves.style import figure_style, savefig

    res = compute(path)
    for (pol, w), n in res["numbers"].items():
        print(f"{pol} omega={w:g}: drift {n['energy_drift']:.1e} (shadow {n['shadow_energy_drift']:.1e}), "
              f"max theta {n['rotation_coherent']:.2f} coherent / {n['rotation_incoherent']:.2f} incoherent A/d_max, "
              f"{n['fraction_near_wall']:.0%} of the energy within {n['width']:.3g} d_max of the wall at the end")
    with figure_style() as plt:
        for pol, figs in (("P", "03_04"), ("S", "06_07")):
            rs = [res["runs"][k] for k in res["runs"] if k[0] == pol]
            fig, ax = plt.subplots(len(rs), 2, figsize=(11, 3.6 * len(rs)), squeeze=False,
                                   gridspec_kw={"wspace": 0.55, "hspace": 0.45})
            for row, r in zip(ax, rs):
                plot_fields(r, row)
            savefig(fig, os.path.join(outdir, f"fig{figs}_{pol}_fields.png"))
            plt.close(fig)
            fig, ax = plt.subplots(1, len(rs), figsize=(6 * len(rs), 3.8), squeeze=False,
                                   gridspec_kw={"wspace": 0.6})
            for a, r in zip(ax[0], rs):
                plot_energy_profile(r, a)
            f = os.path.join(outdir, f"fig{'05' if pol == 'P' else '08'}_{pol}_energy.png")
            savefig(fig, f)
            plt.close(fig)
    print("wrote the figures to", os.path.abspath(outdir))
    return res


if __name__ == "__main__":
    main(*sys.argv[1:3])
