"""Reduced Cosserat dispersion for DEM-like moduli: branches, cut-off, band gap, decay length.

    python examples/cosserat_dispersion.py [MODULI.json] [OUT.png]

Without a moduli file the seed's values are used (C11 = 0.46, mu = 0.16, alpha = 0.158 K_N,
rho, J of a Phi = 0.8 packing of disks with diameters uniform in [0.5, 1] d_max). Prints
omega0, the band gap, C_p, C_s, the decay length inside the gap, and the FE (P2, Bloch)
error at 20 elements per wavelength; writes the dispersion figure (default: the current folder).
"""
import sys

import numpy as np

from cosserat import dispersion as an
from cosserat.fem1d import bloch_dispersion
from cosserat.material import material_from_moduli, seed_material
from cosserat.plot import plot_dispersion


def main(moduli=None, out="cosserat_dispersion.png"):
    mat = material_from_moduli(moduli) if moduli else seed_material()
    s = an.summary(mat)
    print(f"omega0 = {s['omega0']:.4f} omega*, band gap = ({s['band_gap'][0]:.4f}, {s['band_gap'][1]:.4f}) omega*")
    print(f"Cp = {s['Cp']:.4f}, Cs = {s['Cs']:.4f}, front speed = {s['front_speed']:.4f} d_max omega*")
    lo, hi = s["band_gap"]
    for w in np.linspace(lo, hi, 6)[1:-1]:
        kap = an.decay_rate(mat, w)
        print(f"  in the gap, omega = {w:.4f}: Im k = {kap:.4f} /d_max, decay length = {1 / kap:.4f} d_max")
    k = np.linspace(0.05, 3 * mat.omega0 / mat.Cs, 200)
    fe = bloch_dispersion(mat, k, order=2, elements_per_wavelength=20)
    ref = an.branches(mat, k)
    for b in an.BRANCHES:
        print(f"  FE P2, 20 el./wavelength, {b}: max rel. error {np.max(np.abs(fe[b] / ref[b] - 1)):.2e}")
    print("wrote", plot_dispersion(mat, out, fem=True, elements=6, order=1))


if __name__ == "__main__":
    main(*(sys.argv[1:3]))
