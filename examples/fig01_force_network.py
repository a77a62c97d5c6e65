"""Seed Fig. 1: the force network of a packing in equilibrium under P* = 1.

    python examples/fig01_force_network.py [PACKING.h5] [OUT.png]

The sample is assembled (gas, ballistic aggregation under the adhesive force F0, quasistatic
compression up to P* = P d_max/F0 = 1) by ``python -m dem pack``. Each contact is a segment
between the grain centres, its width proportional to the normal force |N|, its colour the sign:
red compressive (N > 0), green tensile (N < 0, the adhesion holds the grains), blue ≈ 0.

Equilibrium means that every grain's net force and torque vanish, and the stress of the
contact forces, σ = (1/A) Σ_c f_c ⊗ ℓ_c, is the applied pressure: P = ½ tr σ = P* (here in
units of F0/d_max). ``compute`` measures both from the contacts (dem.evaluate), with the solid
fraction Φ and the coordination number z = 2 N_c / N of the seed's §2.1 (seed: Φ ≃ 0.80,
z ≃ 3.5 for N = 6300).
"""
from __future__ import annotations

import sys

import numpy as np

from sample import load


def compute(path=None, zero_frac: float = 0.05) -> dict:
    """Numbers behind the figure: Φ, z, P* (target and measured from the contact forces), the
    largest net force and torque on a grain relative to the mean |N| (equilibrium), and the
    shares of compressive, tensile and ≈ 0 contacts (the figure's colours)."""
    from dem import evaluate

    pk = load(path)
    f = evaluate(pk)
    N = np.asarray(pk.normal_force)
    nmean = float(np.mean(np.abs(N)))
    small = np.abs(N) < zero_frac * np.abs(N).max()
    # rattlers (no contact) carry no force; the torque is compared with mean |N| times a radius
    return {
        "n": int(pk.n), "n_contacts": int(pk.n_contacts), "phi": float(pk.phi), "z": float(pk.z),
        "z_from_contacts": 2.0 * pk.n_contacts / pk.n,
        "pressure_target": float(pk.pressure_target), "pressure": float(f.pressure),
        "net_force_max": float(np.abs(f.force).max()) / nmean,
        "net_torque_max": float(np.abs(f.torque).max()) / (nmean * float(pk.radius.mean())),
        "share_compressive": float(np.mean((N > 0) & ~small)),
        "share_tensile": float(np.mean((N < 0) & ~small)),
        "share_zero": float(np.mean(small)),
        "packing": pk,
    }


def main(path=None, out="fig01_force_network.png"):
    from dem.plot import force_network
    from powderwaves.style import figure_style, savefig

    r = compute(path)
    print(f"N = {r['n']}, Phi = {r['phi']:.3f}, z = {r['z']:.2f}, P* = {r['pressure']:.4f} "
          f"(target {r['pressure_target']:g}); largest net force {r['net_force_max']:.1e} mean |N|; "
          f"contacts: {r['share_compressive']:.0%} compressive, {r['share_tensile']:.0%} tensile, "
          f"{r['share_zero']:.0%} ~0")
    with figure_style() as plt:
        ax = force_network(r["packing"])
        savefig(ax.figure, out)
        plt.close(ax.figure)
    print("wrote", out)


if __name__ == "__main__":
    main(*sys.argv[1:3])
