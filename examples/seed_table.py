"""Report section "The seed's numbers and ours": the seed's published state, moduli and wave
velocities beside those of the packings given.

    python examples/seed_table.py [PACKING.h5 ...]

Φ and z are the calibration targets of the seed preset (scenes/seed.toml); C11, μ = G, α,
ω0, C_p, C_s and the frequency at which the energy velocity drops are then predictions. The
energy velocity (compare.report: the first ω at which the energy front is below half its
speed at the lowest ω, or reaches no far slice) is measured on one-period S and P drives at
the sweep's frequencies. compare.report.seed_note says how far the packings' Φ and z are from
the seed's, which bounds how far the rest compares. Units: moduli K_N, ω ω*, velocities d_max ω*.
"""
from __future__ import annotations

import sys

import numpy as np

from sample import load, waves

OMEGAS = (0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 4.7, 8.0)  # ω*


def compute(paths=(None,), omegas=OMEGAS) -> dict:
    """{"rows": [(quantity, seed, ours mean, ours sd)], "note": text, "energy_velocity": {pol: [v per ω]}}."""
    from compare.report import SEED, energy_drop, seed_note
    from dem.moduli import compute_moduli
    from powderwaves import observables as obs

    per = {k: [] for k in ("phi", "z", "C11", "G", "alpha", "omega0", "Cp", "Cs", "energy_drop_S", "energy_drop_P")}
    ev = {}
    for p in paths:
        pk = load(p)
        m = compute_moduli(pk)
        for k in ("C11", "G", "alpha", "omega0", "Cp", "Cs"):
            per[k].append(m[k])
        per["phi"].append(pk.phi)
        per["z"].append(pk.z)
        setup = None
        for pol in ("S", "P"):
            runs, info = waves(pk, pol, omegas, setup=setup)
            setup = info["setup"]
            v = [obs.energy_velocity(r) for r in runs]
            ev.setdefault(pol, []).append(v)
            per[f"energy_drop_{pol}"].append(energy_drop(list(omegas), v))

    def stat(v):
        a = np.array([x for x in v if x is not None and np.isfinite(x)], float)
        return (float(a.mean()) if len(a) else None, float(a.std(ddof=1)) if len(a) > 1 else 0.0)

    rows = [(k, SEED[k], *stat(v)) for k, v in per.items()]
    packing = {k: {"mean": stat(per[k])[0]} for k in ("phi", "z")}
    return {"rows": rows, "note": seed_note(packing), "energy_velocity": ev, "omegas": list(omegas)}


def main(*paths):
    r = compute(paths or (None,))
    print(r["note"])
    print(f"{'quantity':>15} {'seed':>8} {'ours':>10} {'sd':>8}")
    for k, s, m, sd in r["rows"]:
        print(f"{k:>15} {s:8.3g} {m if m is not None else float('nan'):10.4g} {sd:8.2g}")
    return r


if __name__ == "__main__":
    main(*sys.argv[1:])
