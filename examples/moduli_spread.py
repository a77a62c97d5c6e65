"""Report section "Moduli": the static moduli of each sample and their spread over the samples.

    python examples/moduli_spread.py [PACKING.h5 ...]

The periodic packing's linearized contact network (seed Eq. 1) is loaded by a homogeneous
strain ε with the grains relaxed to equilibrium: the stress increment gives the stiffness
tensor C (C11 = C_xxxx, C22, C12, and the shear modulus G = μ of the isotropic fit), and a
uniform rotation of every grain against the frame gives the couple modulus α (seed §2.2:
the moment per unit area m = 2α θ). With the grains held in place instead (the affine
response) the same loads give upper bounds: a relaxed modulus cannot exceed its affine one
(the relaxation lowers the energy of the same imposed deformation), so α ≤ α_affine. From
C11, G and the density ρ the long-wave velocities C_p = √(C11/ρ), C_s = √(G/ρ); from α and
the inertia density J the rotational frequency ω0 = √(4α/J) of the reduced Cosserat medium,
beside the ω0 of a free-rotation run of the network (dem.moduli). Units: moduli K_N, ρ m/d_max²,
J m, ω ω*, velocities d_max ω*. The spread is the sample standard deviation over the packings.
"""
from __future__ import annotations

import sys

import numpy as np

from sample import load

KEYS = ("C11", "C22", "C12", "G", "alpha", "alpha_affine", "omega0", "omega0_from_alpha", "rho", "J", "Cp", "Cs")


def compute(paths=(None,), with_omega0: bool = True) -> dict:
    """{"samples": [moduli per packing], "mean": {...}, "std": {...}} over ``paths`` (None: the
    small default sample); keys :data:`KEYS` plus the minor-symmetry defect of C."""
    from dem.moduli import compute_moduli

    samples = []
    for p in paths:
        m = compute_moduli(load(p), with_omega0=with_omega0)
        samples.append({k: float(m[k]) for k in KEYS + ("minor_symmetry_defect",) if k in m})
    keys = [k for k in KEYS if all(k in s for s in samples)]
    arr = {k: np.array([s[k] for s in samples]) for k in keys}
    return {"samples": samples, "mean": {k: float(v.mean()) for k, v in arr.items()},
            "std": {k: float(v.std(ddof=1)) if len(v) > 1 else 0.0 for k, v in arr.items()}}


def main(*paths):
    r = compute(paths or (None,))
    print(f"{'':>18}" + "".join(f"{k:>10}" for k in r["mean"]))
    for i, s in enumerate(r["samples"]):
        print(f"{'sample ' + str(i + 1):>18}" + "".join(f"{s[k]:10.4g}" for k in r["mean"]))
    print(f"{'mean':>18}" + "".join(f"{v:10.4g}" for v in r["mean"].values()))
    print(f"{'sd':>18}" + "".join(f"{v:10.2g}" for v in r["std"].values()))
    return r


if __name__ == "__main__":
    main(*sys.argv[1:])
