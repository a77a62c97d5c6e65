"""Report section "Model choices": the cheapest model that answers each question of a scene.

    python examples/model_choice.py [PACKING.h5] [TOLERANCE]

A question is one observable (arrival velocity at a threshold, energy velocity, near-wall
energy fraction) of one drive (P or S at ω). The model levels, cheapest first: classical
elasticity (C_p, C_s), the analytic reduced Cosserat plane wave, the 1D and 2D FE runs, and
the DEM. compare.select estimates each level's error from the physics — a one-period drive
spreads its energy over a band around ω, so the classical velocity is compared with the
reduced Cosserat group velocity over that band; a band that reaches the band gap
(ω0 √(μ/(μ+α)) … ω0) has no propagating plane wave, so no analytic level answers — and from a
chart of each level's error against the DEM measured on a 6300-grain packing. The first level
within the tolerance is chosen, with the reason. Far below the band gap classical elasticity
suffices; near and inside the gap only the FE runs or the DEM do.
"""
from __future__ import annotations

import sys

from sample import load

OMEGAS = (0.05, 0.25, 1.0, 4.7)  # ω*


def compute(path=None, tolerance: float = 0.1, omegas=OMEGAS, observables=("velocity", "energy_velocity"),
            threshold: float = 0.3) -> dict:
    """The reduced Cosserat medium of the packing's static moduli, its band gap [ω*] and one
    compare.select choice per (polarization, ω, observable)."""
    from compare.select import Question, choices_for, default_chart
    from cosserat.dispersion import band_gap
    from cosserat.material import material_from_record
    from dem.moduli import compute_moduli

    mat = material_from_record(compute_moduli(load(path)), "the packing's moduli")
    qs = [Question(p, w, o, threshold=threshold) for p in ("P", "S") for w in omegas for o in observables]
    return {"material": mat, "band_gap": band_gap(mat),
            "choices": choices_for(qs, mat, tolerance, chart=default_chart())}


def main(path=None, tolerance="0.1"):
    r = compute(path, float(tolerance))
    print("band gap of the reduced Cosserat medium:", r["band_gap"], "omega*")
    for c in r["choices"]:
        print(f"{c['label']:<60} -> {c['model']:<9} ({c['reason']})")
    return r


if __name__ == "__main__":
    main(*sys.argv[1:3])
