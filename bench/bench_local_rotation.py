"""Does the local rotational term 4α/J need to set the explicit step? A measurement.

    python bench/bench_local_rotation.py [--length 30] [--omega 0.05,0.25]

The θ of an element (P0) is an oscillator of frequency ω0 = √(4α/J) forced by the curl of u.
Stepping that local part exactly (θ⁺ = 2cos(ω0Δt)θ − θ⁻ + Δt² s f/J, s = (2 − 2cos x)/x²,
x = ω0Δt, unconditionally stable on its own) is central differences with the θ mass
J x²/(2 − 2cos x); the coupled limit follows from the eigenvalues of the modified pencil,
iterated to its fixed point (the mass grows with Δt). For the seed material, 1D P1 at 1, 2, 4
elements per d_max, an S drive: the explicit step with and without the exact local part, and
the 5, 10, 30, 50 % arrival velocities against a fine P2 reference (8 elements per d_max) and
against the classical medium (α → 0) on the same mesh (the contrast test's comparison).
Prints one line per case.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def exact_local_rotation(model, safety=0.9, iters=6) -> float:
    """Replace the model's lumped θ masses by J x²/(2 − 2cos x) at the fixed point of
    Δt = CFL limit of the modified pencil; returns that limit [t0]."""
    from cosserat.timestep import cfl_limit

    A = model.A
    th = np.arange(A.off["theta"], model.N)
    md = model.m_lumped.copy()
    w0 = np.sqrt(model.K.diagonal()[th] / md[th])
    dd = model.drive_dofs["S"]
    fixed = np.concatenate([model.drive_dofs["P"], model.fixed_dofs])
    free = np.setdiff1d(np.arange(model.N), np.concatenate([dd, fixed]))
    dt = cfl_limit(model.K, model.M_lumped_inv, free)
    for _ in range(iters + 1):
        x = w0 * dt * safety
        mm = md.copy()
        mm[th] *= x ** 2 / (2 - 2 * np.cos(x))
        inv = sp.diags(1 / mm).tocsr()
        dt = cfl_limit(model.K, inv, free)
    model.M_lumped_inv, model.M_lumped, model.m_lumped = inv, sp.diags(mm).tocsr(), mm
    return dt


def main(argv=None) -> int:
    from cosserat.fem1d import Model1D
    from cosserat.material import make_material, seed_material
    from cosserat.waves import run_waves
    from powderwaves import observables as ob

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--length", type=float, default=30.0)
    ap.add_argument("--omega", default="0.05,0.25")
    args = ap.parse_args(argv)
    mat = seed_material()
    classical = make_material(mat.C11, mat.G, 1e-9 * mat.G, mat.rho, mat.J)
    L = args.length
    rels = (0.05, 0.1, 0.3, 0.5)
    print("arrival errors: against the P2 reference / against the classical medium on the same mesh")
    for w in (float(x) for x in args.omega.split(",")):
        ref, _ = run_waves(Model1D(mat, L, order=2, n_per_slice=8, height=1.0), "S", w)
        for nps in (1, 2, 4):
            rc, _ = run_waves(Model1D(classical, L, order=1, n_per_slice=nps, height=1.0), "S", w)
            for exact in (False, True):
                m = Model1D(mat, L, order=1, n_per_slice=nps, height=1.0)
                if exact:
                    exact_local_rotation(m)
                run, info = run_waves(m, "S", w)
                cells = []
                for r in rels:
                    a, b, c = (ob.tof_velocity(x, rel=r) for x in (run, ref, rc))
                    cells.append(f"{r:g}: {100 * (a / b - 1):+.2f}/{100 * (a / c - 1):+.2f}")
                print(f"omega={w:g} n/d_max={nps} exact_local={str(exact):5} dt={info['dt']:.4f} "
                      + "  ".join(cells) + " %", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
