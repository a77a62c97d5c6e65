"""The dispersion map of a packing beside the reduced Cosserat branches of its own moduli.

    python examples/dispersion_map.py [PACKING.h5] [OUTDIR]

The linearized contact network (seed Eq. 1, periodic cell) has eigenmodes q_n with
frequencies ω_n; projecting each on plane waves e^{ikx} of the displacement along k (L), across
k (T) and of the rotation (R) gives the spectral functions

    S_p(k, ω) = Σ_n |⟨e_p(k) | M^{1/2} q_n⟩|² δ_η(ω − ω_n),   η = 0.02 k (Lorentzian),

on the wave numbers k = 2πn/L_x the cell allows (compare.dispersion). The peak of S_L(k, ·)
is the longitudinal ω(k), whose slope at small k is C_p = √(C11/ρ) of the static moduli
(dem.moduli); the peak of S_T likewise starts at C_s k. The continuum counterpart: the
reduced Cosserat branches (cosserat.dispersion) of the moduli C11, μ, α, ρ, J measured on the
same packing, with the band gap (ω0 √(μ/(μ+α)), ω0) of its transverse branches.
"""
from __future__ import annotations

import os
import sys

from sample import load


def compute(path=None, kmax: float = 2.0, direction: str = "x") -> dict:
    """The Dispersion (k [1/d_max], peaks ω [ω*] per polarization, DOS), the continuum
    material of the packing's moduli, and the long-wave phase velocities ω/k of the lowest k
    beside the static C_p, C_s [d_max ω*]."""
    from compare.dispersion import Dispersion
    from cosserat.material import material_from_record
    from dem.moduli import compute_moduli

    pk = load(path)
    mod = compute_moduli(pk)
    mat = material_from_record(mod, "the packing's moduli")
    d = Dispersion(direction=direction, kmax=kmax).compute(pk)
    return {"dispersion": d, "material": mat, "k": d.k,
            "phase_velocity_L": float(d.omega["L"][0] / d.k[0]), "phase_velocity_T": float(d.omega["T"][0] / d.k[0]),
            "Cp": float(mat.Cp), "Cs": float(mat.Cs), "departure_5pct": d.departure(mat.Cp, mat.Cs, 0.05),
            "omega0_shoulder": float(d.omega0_shoulder), "omega0": float(mat.omega0)}


def main(path=None, outdir="."):
    from powderwaves.style import figure_style, savefig

    r = compute(path)
    d = r["dispersion"]
    print(f"lowest k = {d.k[0]:.3f} /d_max: omega/k = {r['phase_velocity_L']:.3f} (L), {r['phase_velocity_T']:.3f} (T); "
          f"static C_p = {r['Cp']:.3f}, C_s = {r['Cs']:.3f} d_max omega*")
    dep = r["departure_5pct"]
    print(f"phase velocity leaves C within 5 % at k = {dep['L']} (L), {dep['T']} (T) /d_max; "
          f"omega0 = {r['omega0']:.3f} (alpha, J), DOS shoulder {r['omega0_shoulder']:.3f} omega*")
    with figure_style() as plt:
        ax = d.plot(material=r["material"])
        savefig(ax[0].figure, os.path.join(outdir, "dispersion_map.png"))
        plt.close(ax[0].figure)
        ax = d.plot_dos()
        savefig(ax.figure, os.path.join(outdir, "dispersion_dos.png"))
        plt.close(ax.figure)
    print("wrote the figures to", os.path.abspath(outdir))
    return r


if __name__ == "__main__":
    main(*sys.argv[1:3])
