"""Observables of a packing: Φ, z, rattlers, stress, force and torque imbalance.

Units: forces F0, torques F0 d_max, stresses and pressures F0/d_max (= P*), energies F0 d_max.
"""
from __future__ import annotations

import numpy as np


def rattlers(n: int, ci, cj) -> np.ndarray:
    """Boolean mask of rattlers: grains left with fewer than 2 contacts after iteratively
    removing grains with fewer than 2 contacts (in a cohesive packing a grain with a single
    contact is in equilibrium only with N = T = 0: it carries no load)."""
    return ~peel(n, ci, cj)[0]


def peel(n: int, ci, cj) -> tuple[np.ndarray, np.ndarray, int]:
    """Iteratively remove grains with fewer than 2 contacts.

    Returns (grain mask of the backbone, contact mask of the contacts between backbone
    grains, number of peeling rounds). Shared by :func:`rattlers` and dem.linear.backbone.
    """
    ci = np.asarray(ci, np.int64)
    cj = np.asarray(cj, np.int64)
    alive = np.ones(n, bool)
    keep = np.ones(len(ci), bool)
    rounds = 0
    while True:
        deg = np.bincount(ci[keep], minlength=n) + np.bincount(cj[keep], minlength=n)
        bad = alive & (deg < 2)
        if not bad.any():
            break
        alive &= ~bad
        keep &= alive[ci] & alive[cj]
        rounds += 1
    return alive, keep, rounds


def coordination(n: int, ci, cj) -> dict:
    """z = 2 N_c / N (all contacts), z_nonrattler on the non-rattler backbone, rattler fraction."""
    r = rattlers(n, ci, cj)
    alive = ~r
    keep = alive[np.asarray(ci, np.int64)] & alive[np.asarray(cj, np.int64)] if len(ci) else np.zeros(0, bool)
    nn = int(alive.sum())
    return {
        "z": 2.0 * len(ci) / max(n, 1),
        "z_nonrattler": 2.0 * int(keep.sum()) / nn if nn else 0.0,
        "rattler_fraction": float(r.mean()) if n else 0.0,
    }


def contact_counts(n: int, ci, cj) -> dict:
    """Fractions of grains with no contact at all and with exactly one (before any peeling).
    In a cohesive packing under pressure a contactless grain is one the protocol left in a
    pore: nothing holds it, and any motion would carry it to a wall where it sticks."""
    deg = (np.bincount(np.asarray(ci, np.int64), minlength=n)
           + np.bincount(np.asarray(cj, np.int64), minlength=n)) if n else np.zeros(0, np.int64)
    return {"contactless_fraction": float(np.mean(deg == 0)) if n else 0.0,
            "single_contact_fraction": float(np.mean(deg == 1)) if n else 0.0}


def equilibrium(pk) -> dict:
    """Force/torque imbalance [F0, F0 d_max] and stress [F0/d_max] of the state, history frozen."""
    from dem.simulate import evaluate

    ev = evaluate(pk)
    f = np.sqrt((ev.force**2).sum(1))
    return {
        "max_force_imbalance": float(f.max()) if len(f) else 0.0,
        "mean_force_imbalance": float(f.mean()) if len(f) else 0.0,
        "max_torque_imbalance": float(np.abs(ev.torque).max()) if len(f) else 0.0,
        "stress": ev.stress,
        "pressure": float(ev.pressure),
    }


def summary(pk, eq: dict | None = None) -> dict:
    """The JSON summary of a packing state (see docs/dem-packing.md)."""
    eq = eq or equilibrium(pk)
    co = coordination(pk.n, pk.ci, pk.cj)
    s = eq["stress"]
    target = float(pk.pressure_target)
    out = {
        "n": int(pk.n),
        "phi": pk.phi,
        "z": co["z"],
        "z_nonrattler": co["z_nonrattler"],
        "rattler_fraction": co["rattler_fraction"],
        **contact_counts(pk.n, pk.ci, pk.cj),
        "pressure": eq["pressure"],
        "pressure_target": target,
        "pressure_error": abs(eq["pressure"] - target) / target if np.isfinite(target) and target > 0 else None,
        "stress_xx": float(s[0, 0]),
        "stress_yy": float(s[1, 1]),
        "stress_xy": float(0.5 * (s[0, 1] + s[1, 0])),
        "shear_stress_ratio": (abs(float(0.5 * (s[0, 1] + s[1, 0]))) / eq["pressure"]
                               if eq["pressure"] > 0 else None),
        "max_force_imbalance": eq["max_force_imbalance"],
        "max_torque_imbalance": eq["max_torque_imbalance"],
        "n_contacts": int(pk.n_contacts),
        "lengths": [float(x) for x in pk.lengths],
        "tilt": float(pk.tilt),
        "shear_strain": float(pk.tilt / pk.lengths[1]),
        "aspect": float(pk.lengths[0] / pk.lengths[1]),
        "steps": int(pk.steps),
        "time_t0": float(pk.time),
    }
    return out


def live_metrics(sim, target=None, mean_only=False, shear=False):
    """Equilibrium figures of the live state; with ``target`` the relative stress error (the
    larger of the two normal stresses, or of their mean with ``mean_only``, for the
    aspect-holding cell; with ``shear``, the larger of that and |σ_xy|/P, for the cell with a
    shear degree of freedom), the deviator (σ_xx − σ_yy)/(2 P), the shear stress σ_xy/P and
    the cell's shear strain xy/L_y."""
    Kn = sim.params.Kn
    f = np.sqrt((sim.force**2).sum(1)) * Kn
    tq = np.abs(sim.torque) / sim.radius * Kn
    ke = sim.kinetic_energy() / len(sim.radius)
    out = {"max_force": float(f.max()), "max_torque_R": float(tq.max()), "ke": ke,
           "P": sim.pressure(), "phi": float(np.pi * np.sum(sim.radius**2) / (sim.L[0] * sim.L[1]))}
    if target is not None:
        s = sim.stress * Kn
        if mean_only:
            out["stress_err"] = float(abs(0.5 * (s[0] + s[1]) - target) / target)
        else:
            out["stress_err"] = float(max(abs(s[0] - target), abs(s[1] - target)) / target)
        sxy = 0.5 * (s[2] + s[3]) / target
        if shear:
            out["stress_err"] = max(out["stress_err"], float(abs(sxy)))
        out["deviator"] = float(0.5 * (s[0] - s[1]) / target)
        out["shear"] = float(sxy)
        out["shear_strain"] = sim.shear_strain
    out["z"] = 2.0 * int(np.count_nonzero(sim.act)) / len(sim.radius)
    return out
