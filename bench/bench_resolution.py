"""Element size against error: the 30 % arrival of a P and an S drive on the 1D continuum.

    python bench/bench_resolution.py [--omega 0.1,0.25] [--length 60]

Seed material (cosserat.material.seed_material), 1D sample of length L, explicit stepping at
0.9 of the CFL limit. For P1 and P2 at 1, 2, 4 elements per d_max and the default
(cosserat.waves.default_resolution) it prints the P arrival error against C_p, the S arrival
velocity, the step, the steps and the dofs, and the FE dispersion error at the shortest
wavelength of the drive's band (cosserat.waves.dispersion_error). The P error at a fixed
element size hardly depends on ω: the 30 % arrival sees the drive's front (its velocity jump),
whose sharpness the mesh sets, not the dispersion of the band.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--omega", default="0.1,0.25")
    ap.add_argument("--length", type=float, default=60.0)
    args = ap.parse_args(argv)
    from cosserat.fem1d import Model1D
    from cosserat.material import seed_material
    from cosserat.waves import default_resolution, dispersion_error, drive_band, run_waves, shortest_wavelength
    from powderwaves.observables import tof_velocity

    mat = seed_material()
    print(f"C_p = {mat.Cp:.4f}, C_s = {mat.Cs:.4f} d_max omega*; L = {args.length:g} d_max")
    print(f"{'omega':>5} {'order':>5} {'el/d':>5} {'P err':>7} {'v_S':>7} {'dt':>6} {'steps':>6} {'dofs':>6} "
          f"{'disp.err':>9}")
    for w in (float(x) for x in args.omega.split(",")):
        k = 2 * math.pi / shortest_wavelength(mat, drive_band(w))
        for order in (1, 2):
            d = default_resolution(mat, w, order)
            for nps in sorted({1, 2, 4, d}):
                mod = Model1D(mat, args.length, order=order, n_per_slice=nps, height=1.0)
                rp, ip = run_waves(mod, "P", w)
                rs, _ = run_waves(mod, "S", w)
                e = dispersion_error(mat, k, 1.0 / nps, order)[0]
                tag = "*" if nps == d else " "
                print(f"{w:5.3g} {order:5d} {nps:4d}{tag} {tof_velocity(rp) / mat.Cp - 1:7.4f} {tof_velocity(rs):7.4f} "
                      f"{ip['dt']:6.3f} {ip['steps']:6d} {mod.N:6d} {e:9.2e}")
    print("* the default resolution (accuracy 1 % at the band edge of 90 % of the drive's energy)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
