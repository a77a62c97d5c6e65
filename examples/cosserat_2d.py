"""2D continuum with space-varying moduli (e.g. coarse-grained from a DEM sample).

    python examples/cosserat_2d.py [OUTDIR]

Builds a smooth random field of the shear modulus and of alpha (+-30 %, correlation
length ~ 8 d_max, numpy Generator with a fixed seed) on a 2 d_max grid over a
40 x 20 d_max sample, writes it as a moduli grid (NPZ: x, y, C11, G, alpha, rho, J),
runs an S drive at omega = 0.3 on the homogeneous and on the heterogeneous sample with
``python -m cosserat waves --dim 2`` and prints both observables; fields go to XDMF
for ParaView.
"""
import json
import os
import subprocess
import sys

import numpy as np

from cosserat.material import seed_material


def smooth_field(rng, shape, corr_cells):
    from numpy.fft import fft2, ifft2, fftfreq

    w = rng.standard_normal(shape)
    kx = fftfreq(shape[0])[:, None]
    ky = fftfreq(shape[1])[None, :]
    f = np.real(ifft2(fft2(w) * np.exp(-0.5 * (kx**2 + ky**2) * (2 * np.pi * corr_cells) ** 2)))
    return f / np.max(np.abs(f))


def main(outdir="."):
    mat = seed_material()
    L, H = 40.0, 20.0
    x = np.arange(0, L + 1e-9, 2.0)
    y = np.arange(0, H + 1e-9, 2.0)
    rng = np.random.default_rng(7)
    g = {k: np.full((x.size, y.size), getattr(mat, k)) for k in ("C11", "G", "alpha", "rho", "J")}
    g["G"] = mat.G * (1 + 0.3 * smooth_field(rng, g["G"].shape, 4))
    g["alpha"] = mat.alpha * (1 + 0.3 * smooth_field(rng, g["G"].shape, 4))
    grid = os.path.join(outdir, "cosserat_moduli_grid.npz")
    np.savez(grid, x=x, y=y, **g)
    args = ["--C11", str(mat.C11), "--G", str(mat.G), "--alpha", str(mat.alpha), "--rho", str(mat.rho),
            "--J", str(mat.J), "--polarization", "S", "--omega", "0.3", "--length", str(L), "--height", str(H),
            "--dim", "2", "--elements-per-slice", "4", "--json"]
    for name, extra in (("homogeneous", []), ("heterogeneous", ["--moduli-grid", grid])):
        out = os.path.join(outdir, f"cosserat_2d_{name}.h5")
        xdmf = os.path.join(outdir, f"cosserat_2d_{name}.xdmf")
        r = subprocess.run([sys.executable, "-m", "cosserat", "waves", *args, *extra, "--out", out, "--xdmf", xdmf],
                           capture_output=True, text=True, check=True)
        d = json.loads(r.stdout.splitlines()[-1])["results"][0]
        print(f"{name:>13}: tof = {d['tof_velocity']:.4f}, energy velocity = {d['energy_velocity']:.4f}, "
              f"drift = {d['energy_drift']:.2e}, {d['mesh']['elements']} elements, "
              f"{d['solver']['integrate_s']:.1f} s -> {out}, {xdmf}")


if __name__ == "__main__":
    main(*(sys.argv[1:2]))
