"""The paired scripts of examples/: imported as modules, their compute() run on the small
default sample (made once for this module), their numbers checked against physics that could
fail — equilibrium of the force network, energy conservation after the drive, causality of
the energy front, localization at high ω, arrival velocities beside C_p, the long-wave slope
of the dispersion — and their figures drawn."""
from __future__ import annotations

import importlib
import os
import sys

import numpy as np
import pytest

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples")


def _example(name):
    if EXAMPLES not in sys.path:
        sys.path.insert(0, EXAMPLES)
    return importlib.import_module(name)


@pytest.fixture(scope="module")
def packing(tmp_path_factory):
    """The examples' default sample (200 grains, aspect 4, P* = 1), made here, not taken from
    the cache in the temporary folder."""
    sample = _example("sample")
    path = str(tmp_path_factory.mktemp("examples") / "sample.h5")
    sample.make(path)
    return path


def test_fig01_network_in_equilibrium(packing):
    r = _example("fig01_force_network").compute(packing)
    # every grain balanced (dem pack's tolerance: 1e-4 F0; mean |N| is about F0)
    assert r["net_force_max"] < 1e-3 and r["net_torque_max"] < 1e-3
    # the stress of the contact forces is the applied pressure (relative stress tolerance 1e-3)
    assert r["pressure"] == pytest.approx(r["pressure_target"], rel=2e-3)
    assert r["z"] == pytest.approx(r["z_from_contacts"])
    assert 0.7 < r["phi"] < 0.86
    # under compression most contacts push; the adhesion lets a few pull
    assert r["share_compressive"] > 0.5
    assert r["share_compressive"] + r["share_tensile"] + r["share_zero"] == pytest.approx(1.0)


@pytest.fixture(scope="module")
def fields(packing):
    return _example("fig03_08_wave_fields").compute(packing)


def test_fig03_08_energy_conserved_after_the_drive(fields):
    for (pol, w), n in fields["numbers"].items():
        assert n["shadow_energy_drift"] < 1e-10, (pol, w)  # leapfrog: exact to round-off
        if w < 1:
            # the physical energy oscillates about it by O((ω_max dt)²), small at low ω
            assert n["energy_drift"] < 1e-3, (pol, w)


def test_fig03_08_high_frequency_stays_at_the_wall(fields):
    num = fields["numbers"]
    for pol in ("P", "S"):
        lo, hi = num[pol, 0.05]["fraction_near_wall"], num[pol, 8.0]["fraction_near_wall"]
        assert hi > 0.8 and hi > lo + 0.4, (pol, lo, hi)
    # a transverse drive rotates the grains (Cosserat coupling): θ of the order of A/d_max
    assert num["S", 0.05]["rotation_coherent"] > 0.01


def test_fig09_13_energy_fraction(packing):
    ex = _example("fig09_13_energy")
    r = ex.compute(packing, omegas=(0.05, 4.7))
    at = r["fraction_at"]
    assert at[4.7] > at[0.05] + 0.4, at
    # causality: before a C_p front can have crossed the near-wall strip, all energy is in it
    cp = r["info"]["Cp"]
    for om, (t, f) in r["fraction"].items():
        early = (t > 0) & (t < 0.5 * r["width"] / cp) & np.isfinite(f)
        assert early.any() and np.all(f[early] > 0.99), om


def test_fig14_15_velocities(packing):
    r = _example("fig14_15_velocities").compute(packing, omegas=(0.05, 8.0))
    cp, cs = r["static"]["Cp"], r["static"]["Cs"]
    # low frequency: the first signal and the energy travel at about the static C_p. Measured
    # on the examples' 200-grain sample: 1 % arrival +20 % (it rides the network's precursor,
    # as on the N = 1600 packings, tests/dem/test_waves_physics.py), energy front +17 %; the
    # continuum's own 1 % front leads C_p by ~1 %. Asserted: not slower than C_p, at most 30 %
    # faster (a modulus off by 1.5× moves them by 0.82 or 1.22).
    assert 0.97 * cp < r["P"]["tof"][0] < 1.3 * cp, (r["P"]["tof"][0], cp)
    assert 0.97 * cp < r["P"]["energy"][0] < 1.3 * cp, (r["P"]["energy"][0], cp)
    # the transverse energy front at about C_s (measured +2 %)
    assert r["S"]["energy"][0] == pytest.approx(cs, rel=0.06)
    # transverse slower than longitudinal
    assert r["S"]["energy"][0] < r["P"]["energy"][0] and cs < cp
    # at 8 ω* no energy front reaches the far slices (NaN) or it crawls
    for pol in ("P", "S"):
        v = r[pol]["energy"][-1]
        assert not (v > 0.3 * cp), (pol, v)


def test_dispersion_long_wave_slope(packing):
    r = _example("dispersion_map").compute(packing, kmax=1.0)
    # the longitudinal peak at the lowest k the cell allows (2π/L_x) lies just below the static
    # C_p k line: measured −8.2 % on the 200-grain sample (the branch bends down with k, a
    # wrong C11 by 1.5× would move it by ±22 %); asserted within (0.85, 1.0] of C_p. The
    # transverse one lies below C_s k (measured −15 %).
    assert 0.85 * r["Cp"] < r["phase_velocity_L"] <= r["Cp"], (r["phase_velocity_L"], r["Cp"])
    assert 0.7 * r["Cs"] < r["phase_velocity_T"] < r["Cs"], (r["phase_velocity_T"], r["Cs"])
    assert r["phase_velocity_T"] < r["phase_velocity_L"]


def test_figures_drawn(packing, tmp_path):
    """Each script's main() draws its figures from the same numbers (the slow runs are those
    above; here the cheapest two)."""
    _example("fig01_force_network").main(packing, str(tmp_path / "net.png"))
    _example("fig03_08_wave_fields").main(packing, str(tmp_path))
    names = sorted(os.listdir(tmp_path))
    assert "net.png" in names and "fig03_04_P_fields.png" in names and "fig08_S_energy.png" in names


def test_moduli_spread_bounds(packing):
    """The relaxed couple modulus cannot exceed the affine one (the same imposed rotation with
    the grains free to relax stores less energy); C is minor-symmetric; the periodic sample is
    near isotropic (C11 against C22); one sample has no spread."""
    r = _example("moduli_spread").compute([packing], with_omega0=False)
    s = r["samples"][0]
    assert 0 < s["alpha"] <= s["alpha_affine"]
    assert s["minor_symmetry_defect"] < 1e-5
    assert abs(s["C11"] - s["C22"]) / (s["C11"] + s["C22"]) < 0.2
    assert all(v == 0.0 for v in r["std"].values())


def test_model_choice_levels(packing):
    """Far below the band gap a P arrival needs no more than classical elasticity; a drive
    whose band reaches the gap is answered by no analytic level; a tighter tolerance never
    picks a cheaper level (in the chart's measured cost order)."""
    ex = _example("model_choice")
    lo = ex.compute(packing, omegas=(0.05,))["band_gap"][0]
    omegas = (0.05, lo)  # a drive at the lower gap edge: its band [ω/2, 3ω/2] reaches into the gap
    r = ex.compute(packing, tolerance=0.1, omegas=omegas)
    by = {(c["question"]["polarization"], c["question"]["omega"], c["question"]["observable"]): c for c in r["choices"]}
    assert by["P", 0.05, "velocity"]["model"] == "classical"
    assert by["S", lo, "velocity"]["model"] not in ("classical", "cosserat")
    tight = ex.compute(packing, tolerance=0.01, omegas=omegas)
    for a, b in zip(r["choices"], tight["choices"]):
        order = a["estimate"].get("order") or list(("classical", "cosserat", "fem1d", "fem2d", "dem"))
        assert order.index(b["model"]) >= order.index(a["model"]), (a["label"], a["model"], b["model"])


def test_seed_table(packing):
    """Every one of the seed's quantities has our number beside it; the energy-velocity drop is
    the first swept ω whose energy front is below half its lowest-ω speed (or reaches no far
    slice); the note names these packings' z, far from the seed's, as provisional."""
    r = _example("seed_table").compute([packing], omegas=(0.05, 1.0, 8.0))
    names = [row[0] for row in r["rows"]]
    assert names == ["phi", "z", "C11", "G", "alpha", "omega0", "Cp", "Cs", "energy_drop_S", "energy_drop_P"]
    for pol in ("S", "P"):
        v = r["energy_velocity"][pol][0]
        drop = dict((row[0], row[2]) for row in r["rows"])[f"energy_drop_{pol}"]
        first = next((w for w, x in zip(r["omegas"][1:], v[1:]) if not (np.isfinite(x) and x >= 0.5 * v[0])), None)
        assert drop == first, (pol, drop, v)
    assert "provisional" in r["note"]


def test_fit_contrast_p_waves_ignore_rotations(packing):
    """A P wave along x does not couple to the rotations in the reduced Cosserat medium, so the
    classical and the static continuum give the same P arrivals (their S arrivals may differ);
    the fit ends with a finite reduced χ²."""
    r = _example("fit_contrast").compute(packing, omegas=(0.05,))
    e = r["contrast"]["errors"]
    for q in ("arrival_0.01", "arrival_0.05", "energy_velocity"):
        a, b = e["classical"]["P"][q]["rms_relative_error"], e["cosserat-static"]["P"][q]["rms_relative_error"]
        assert abs(a - b) < 0.01, (q, a, b)
    assert e["classical"]["P"]["arrival_0.05"]["rms_relative_error"] < 0.2
    assert np.isfinite(r["fit"]["chi2_red"])


def test_cosserat_examples_import():
    """The continuum scripts still match the API they call (their runs are long)."""
    for name in ("cosserat_dispersion", "cosserat_waves", "cosserat_2d"):
        assert callable(_example(name).main)
