"""Seed Figs. 14-15: displacement and energy velocities against the drive frequency.

    python examples/fig14_15_velocities.py [PACKING.h5] [OUT.png]

For each drive (P and S, ω from 0.05 to 8 ω*) a slice's **arrival** is the first time the
displacement along the drive exceeds a threshold, rel × A; the **time-of-flight velocity** is
the slope of the distance from the wall against the arrival time, over the slices at least
5 d_max from the wall (powderwaves.observables). With the seed's rel = 1 % (Fig. 14: "register
the first signal arriving") the velocity hardly depends on ω: the first signal is carried by
whatever modes arrive first. A threshold of a fifth of the amplitude times the bulk of a
low-frequency pulse instead, which travels at the static velocity C_p = √(C11/ρ) (P) or
C_s = √(μ/ρ) (S) of the moduli (dem.moduli). The **energy velocity** (Fig. 15) times the first
time a slice holds 1 % of the largest slice energy: it drops where the energy stops
travelling (seed: near ω*/4 for S, near ω* for P). A frequency whose wave never reaches the
far slices has no arrival (NaN), drawn as a hollow marker on the lower edge.
"""
from __future__ import annotations

import sys

from sample import load, waves

OMEGAS = (0.05, 0.1, 0.25, 0.5, 1.0, 2.3, 4.7, 8.0)  # ω*


def compute(path=None, omegas=OMEGAS, polarizations=("P", "S"), rel_pulse: float = 0.2) -> dict:
    """For each polarization: ω [ω*] and the velocities [d_max ω*] ``tof`` (1 % threshold),
    ``pulse`` (``rel_pulse`` threshold) and ``energy``; with the static C_p, C_s."""
    from powderwaves import observables as obs

    pk = load(path)
    out, setup = {}, None
    for pol in polarizations:
        runs, info = waves(pk, pol, omegas, setup=setup)
        setup = info.pop("setup")
        out[pol] = {"omega": [r.omega for r in runs],
                    "tof": [obs.tof_velocity(r) for r in runs],
                    "pulse": [obs.tof_velocity(r, rel=rel_pulse) for r in runs],
                    "energy": [obs.energy_velocity(r) for r in runs]}
    out["static"] = info
    return out


def main(path=None, out="fig14_15_velocities.png"):
    from compare.plot_waves import plot_velocity_panel
    from powderwaves.style import figure_style, savefig

    res = compute(path)
    st = res["static"]
    print(f"static C_p = {st['Cp']:.3f}, C_s = {st['Cs']:.3f} d_max omega*")
    for pol in ("P", "S"):
        for w, a, b, c in zip(res[pol]["omega"], res[pol]["tof"], res[pol]["pulse"], res[pol]["energy"]):
            print(f"  {pol} omega = {w:5g}: first signal {a:.3f}, pulse {b:.3f}, energy {c:.3f}")
    cfg = {"Cp_static": st["Cp"], "Cs_static": st["Cs"]}
    with figure_style() as plt:
        fig, ax = plt.subplots(1, 3, figsize=(16, 4), gridspec_kw={"wspace": 0.75})
        for a, kind, title in zip(ax, ("tof", "pulse", "energy"),
                                  ("first signal (1 %), Fig. 14", "pulse (20 %)", "energy front, Fig. 15")):
            plot_velocity_panel(a, {p: (res[p]["omega"], res[p][kind]) for p in ("P", "S")},
                                "energy" if kind == "energy" else "tof", cfg)
            a.set_title(title)
        savefig(fig, out)
        plt.close(fig)
    print("wrote", out)
    return res


if __name__ == "__main__":
    main(*sys.argv[1:3])
