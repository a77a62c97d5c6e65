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
    # low frequency: the first signal and the energy travel at about the static C_p
    assert r["P"]["tof"][0] == pytest.approx(cp, rel=0.25)
    assert r["P"]["energy"][0] == pytest.approx(cp, rel=0.25)
    # transverse slower than longitudinal
    assert r["S"]["energy"][0] < r["P"]["energy"][0] and cs < cp
    # at 8 ω* no energy front reaches the far slices (NaN) or it crawls
    for pol in ("P", "S"):
        v = r[pol]["energy"][-1]
        assert not (v > 0.3 * cp), (pol, v)


def test_dispersion_long_wave_slope(packing):
    r = _example("dispersion_map").compute(packing, kmax=1.0)
    # the longitudinal peak at the lowest k the cell allows is on the static C_p k line
    assert r["phase_velocity_L"] == pytest.approx(r["Cp"], rel=0.1)
    assert r["phase_velocity_T"] < r["phase_velocity_L"]


def test_figures_drawn(packing, tmp_path):
    """Each script's main() draws its figures from the same numbers (the slow runs are those
    above; here the cheapest two)."""
    _example("fig01_force_network").main(packing, str(tmp_path / "net.png"))
    _example("fig03_08_wave_fields").main(packing, str(tmp_path))
    names = sorted(os.listdir(tmp_path))
    assert "net.png" in names and "fig03_04_P_fields.png" in names and "fig08_S_energy.png" in names


def test_cosserat_examples_import():
    """The continuum scripts still match the API they call (their runs are long)."""
    for name in ("cosserat_dispersion", "cosserat_waves", "cosserat_2d"):
        assert callable(_example(name).main)
