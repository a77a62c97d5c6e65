"""Report sections "Fitted parameters" and "Contrast": the reduced Cosserat medium fitted to
the DEM's dispersion, and the DEM's waves against the classical, static and fitted continua.

    python examples/fit_contrast.py [PACKING.h5] [OUTDIR]

The fit (compare.fit.CosseratFit): the peaks ω_L(k), ω_T(k), ω_R(k) of the DEM's spectral
functions (dem.dispersion) are matched by the branches of the reduced Cosserat medium
(C11, G held at the static moduli; α, J, β free) in weighted least squares, each point
weighted by its peak width. The contrast (compare.contrast.Contrast): one-period wall drives
of the DEM network (dem.waves) and of three 1D continua on the same length and duration —
classical (α → 0), static (the static α) and fitted — compared by the arrival velocity at
1 % … 50 % of the drive amplitude, the first signal, the energy front and the near-wall
energy fraction against time. Units: α, β K_N; J m; ω ω*; velocities d_max ω*.
"""
from __future__ import annotations

import os
import sys
import tempfile

from sample import load, waves

OMEGAS = (0.05, 0.5)  # ω*


def compute(path=None, omegas=OMEGAS, kmax: float = 1.5, free=("alpha", "J", "beta")) -> dict:
    """The fit (as compare.fit's dict: params, stderr, chi2_red, omega0) and the contrast
    (compare.contrast's errors per model and polarization, and its runs)."""
    from compare.contrast import Contrast
    from dem.dispersion import Dispersion
    from compare.fit import CosseratFit
    from dem.moduli import compute_moduli
    from powderwaves.files import dumps
    from powderwaves.moduli import ModuliRecord
    from powderwaves.wavefile import write_waves

    pk = load(path)
    mod = compute_moduli(pk)
    with tempfile.TemporaryDirectory() as tmp:
        mfile = os.path.join(tmp, "moduli.json")
        ModuliRecord.from_moduli(mod, pk.lengths, source=str(path)).write(mfile)
        disp = Dispersion(direction="x", kmax=kmax).compute(pk)
        fit = CosseratFit(free=free, n_boot=0).compute([disp.as_dict(maps=False)], mfile)
        ffile = os.path.join(tmp, "fit.json")
        with open(ffile, "w") as f:
            f.write(dumps(fit.as_dict()))
        runs = []
        for pol in ("P", "S"):
            rs, info = waves(pk, pol, omegas)
            runs += rs
        wfile = os.path.join(tmp, "waves.h5")
        write_waves(wfile, runs, model="dem-linear", config={}, source=str(path))
        con = Contrast().compute(wfile, mfile, fit=ffile)
    return {"moduli": mod, "fit": fit.as_dict(), "contrast": con.as_dict(), "contrast_object": con}


def main(path=None, outdir="."):
    r = compute(path)
    f = r["fit"]
    print("fit:", {k: round(v, 4) for k, v in f["params"].items()}, "chi2_red", round(f["chi2_red"], 3))
    print("static alpha", round(r["moduli"]["alpha"], 4), "K_N; fitted omega0", round(f["omega0"], 3), "omega*")
    for m, per in r["contrast"]["errors"].items():
        for pol, e in per.items():
            print(f"{m:>10} {pol}: arrival at 1 % rms error {e['arrival_0.01']['rms_relative_error']:.3f}")
    r["contrast_object"].save_figures(outdir)
    print("wrote the contrast figures to", os.path.abspath(outdir))
    return r


if __name__ == "__main__":
    main(*sys.argv[1:3])
