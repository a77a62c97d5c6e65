"""The contrast's error metrics on a constructed case with known answers.

Reference ("DEM") and model runs are synthetic pulses travelling rigidly at known speeds
(every threshold times them at exactly that speed, tests/powderwaves/test_observables.py), so
the relative error v_model/v_DEM − 1 is known with its sign: a model 25 % too fast has +0.25,
one 20 % too slow −0.20 (swapping numerator and denominator would give −0.20 and +0.25).
"""
import math

import numpy as np
import pytest

from compare.contrast import Contrast
from powderwaves import observables as obs
from powderwaves.wavefile import WaveRun

THRESHOLDS = (0.05, 0.3)


def pulse(v, pol="P", omega=0.2, n_slices=30, dt=2e-3, t_end=None, amp=1e-4, w=3.0, scale=1.0):
    """A triangle pulse of width 2w [t0] travelling at v [d_max ω*] from the wall (x = 2)."""
    d = np.arange(n_slices) + 0.5
    t_end = t_end if t_end is not None else 2 * n_slices / 0.2 + 2 * w
    time = np.arange(int(round(t_end / dt)) + 1) * dt
    s = (time[:, None] - d[None, :] / v) / w
    u = scale * amp * np.clip(np.minimum(s, 2 - s), 0, None)
    z = np.zeros_like(u)
    ux, uy = (u, z) if pol == "P" else (z, u)
    # a uniform background far below the pulse keeps every slice's fraction defined
    e = (u / amp) ** 2 + 1e-9
    return WaveRun(polarization=pol, omega=omega, amplitude=amp, x=d + 2.0, time=time, ux=ux, uy=uy, theta=z.copy(),
                   kinetic=e, elastic=0.0 * e, wall_x=2.0, length=float(n_slices))


@pytest.fixture(scope="module")
def contrast():
    ref = [pulse(0.5, "P", 0.2), pulse(0.3, "S", 0.2)]
    fast = [pulse(0.625, "P", 0.2), pulse(0.24, "S", 0.2)]  # P +25 %, S −20 %
    silent = [pulse(0.5, "P", 0.2, scale=0.0), pulse(0.3, "S", 0.2)]  # P never arrives
    c = Contrast(thresholds=THRESHOLDS, width=10.0, skip=5.0).compute(ref, models={"fast": fast, "silent": silent})
    return c, ref, fast


def test_signed_relative_errors_of_the_velocities(contrast):
    c, _, _ = contrast
    rows = {r["polarization"]: r for r in c.rows}
    for pol, expected in (("P", 0.25), ("S", -0.20)):
        e = rows[pol]["errors"]["fast"]
        for r in THRESHOLDS:
            assert e[f"arrival_{r:g}"] == pytest.approx(expected, abs=2e-3), (pol, r)
        assert e["first_signal"] == pytest.approx(expected, abs=2e-3), pol
        assert e["energy_velocity"] == pytest.approx(expected, abs=2e-3), pol
        # the measured velocities themselves
        assert rows[pol]["dem"]["arrival"]["0.3"] == pytest.approx({"P": 0.5, "S": 0.3}[pol], rel=1e-3)


def test_summary_is_the_rms_over_runs_and_counts_missing_arrivals(contrast):
    c, _, _ = contrast
    s = c.errors["fast"]
    assert s["all"]["arrival_0.3"]["rms_relative_error"] == pytest.approx(math.sqrt((0.25**2 + 0.2**2) / 2), abs=2e-3)
    assert s["P"]["arrival_0.3"]["rms_relative_error"] == pytest.approx(0.25, abs=2e-3)
    assert s["S"]["arrival_0.3"]["n"] == 1 and s["all"]["arrival_0.3"]["n"] == 2
    assert s["all"]["arrival_0.3"]["n_missing"] == 0
    m = c.errors["silent"]["all"]
    # the silent model sees no P arrival where the DEM does: one run missing, not an error of 0
    assert m["arrival_0.3"]["n"] == 1 and m["arrival_0.3"]["n_missing"] == 1
    assert m["arrival_0.3"]["rms_relative_error"] == pytest.approx(0.0, abs=1e-9)
    assert m["first_signal"]["n_missing"] == 1


def test_energy_fraction_error_is_the_rms_difference_of_the_curves(contrast):
    c, ref, fast = contrast
    for k, row in enumerate(c.rows):
        f_ref = obs.energy_fraction_near_wall(ref[k], 10.0)
        f_fast = obs.energy_fraction_near_wall(fast[k], 10.0)
        ok = np.isfinite(f_ref) & np.isfinite(f_fast)
        expected = math.sqrt(np.mean((f_fast[ok] - f_ref[ok]) ** 2))
        assert expected > 0.05  # the faster pulse leaves the near-wall strip earlier
        assert row["errors"]["fast"]["energy_fraction"] == pytest.approx(expected, rel=1e-6)
    # the P run of the silent model holds only the uniform background: its fraction is the
    # share of the slices within 10 d_max, 10/30, at every time
    f_ref = obs.energy_fraction_near_wall(ref[0], 10.0)
    assert c.rows[0]["errors"]["silent"]["energy_fraction"] == pytest.approx(
        math.sqrt(np.mean((1 / 3 - f_ref) ** 2)), rel=1e-6)
