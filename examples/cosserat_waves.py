"""The seed's wall-driven experiment on the reduced Cosserat continuum (1D), several omega.

    python examples/cosserat_waves.py [MODULI.json] [OUTDIR]

Runs P and S drives (one-period sine at the wall x = 0, fixed wall at x = L = 85 d_max,
the seed's sample length from cosserat.material.seed_sample_size) at omega = 0.05 ... 4,
writes cosserat_waves_{P,S}.h5 in the shared waves layout and prints, for each
frequency, the shared observables (powderwaves.observables.summarize): time-of-flight and
energy velocity, the energy fraction within 10 d_max of the wall at the end, the energy
drift after the drive — the continuum counterpart of the seed's Figs. 13-15. Compare
with ``python -m compare observables`` on the DEM's waves file.
"""
import os
import sys

from powderwaves.observables import summarize
from powderwaves.wavefile import write_waves
from cosserat.fem1d import Model1D
from cosserat.material import material_from_moduli, seed_material, seed_sample_size
from cosserat.waves import default_resolution, run_waves


def main(moduli=None, outdir="."):
    mat = material_from_moduli(moduli) if moduli else seed_material()
    Lx, Ly = seed_sample_size()
    L = float(round(Lx))
    print(f"omega0 = {mat.omega0:.3f}, gap = ({mat.band_gap[0]:.3f}, {mat.band_gap[1]:.3f}), "
          f"Cp = {mat.Cp:.3f}, Cs = {mat.Cs:.3f}, L = {L:g}")
    for pol in ("P", "S"):
        runs = []
        print(f"{pol}: {'omega':>6} {'tof':>7} {'E-vel':>7} {'frac<10':>8} {'drift':>9}")
        for w in (0.05, 0.25, 1.0, 2.3, 4.0):
            mod = Model1D(mat, L, order=1, n_per_slice=default_resolution(mat, w, 1), height=Ly)
            run, info = run_waves(mod, pol, w, amplitude=1e-6)
            s = summarize(run)
            frac = s["energy_fraction_near_wall"]["fraction"][-1]
            print(f"   {w:6.3g} {s['tof_velocity']:7.4f} {s['energy_velocity']:7.4f} {frac:8.3f} "
                  f"{s['energy_drift']:9.2e}")
            runs.append(run)
        path = os.path.join(outdir, f"cosserat_waves_{pol}.h5")
        write_waves(path, runs, model="cosserat-1d", config={"example": __file__, "material": mat.to_dict()})
        print("   wrote", path)


if __name__ == "__main__":
    main(*(sys.argv[1:3]))
