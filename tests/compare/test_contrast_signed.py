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


def test_relative_error_is_defined_only_against_a_finite_nonzero_reference():
    from compare.contrast import _rel

    assert _rel(0.6, 0.5) == pytest.approx(0.2) and _rel(0.4, 0.5) == pytest.approx(-0.2)
    for a, b in ((1.0, 0.0), (math.nan, 0.5), (0.5, math.nan), (math.inf, 0.5), (0.5, -math.inf)):
        assert math.isnan(_rel(a, b)), (a, b)


def test_energy_fraction_error_needs_two_finite_points_and_interpolates_between_them():
    from compare.contrast import _l2

    t = np.array([0.0, 1.0, 2.0])
    f_ref = np.array([0.2, np.nan, 0.6])
    # the model is known at two times only: linear interpolation, exact for a straight line
    f = np.array([0.0, np.nan, 1.0])
    assert _l2(t, f_ref, t, f) == pytest.approx(math.sqrt((0.2**2 + 0.4**2) / 2))
    assert math.isnan(_l2(t, f_ref, t, np.array([0.0, np.nan, np.nan])))
    assert math.isnan(_l2(t, np.array([0.2, np.nan, np.nan]), t, f))


def test_static_velocities_come_from_the_moduli_unless_given():
    ref = [pulse(0.5, "P", 0.2), pulse(0.3, "S", 0.2)]
    mod = {"C11": 0.5, "G": 0.18, "rho": 2.0, "J": 0.1, "alpha": 0.1}
    c = Contrast(thresholds=THRESHOLDS).compute(ref, moduli=mod, models={"same": ref})
    assert c.Cp == pytest.approx(0.5) and c.Cs == pytest.approx(0.3)  # √(C11/ρ), √(G/ρ)
    rows = {r["polarization"]: r for r in c.rows}
    assert rows["P"]["C"] == pytest.approx(0.5) and rows["S"]["C"] == pytest.approx(0.3)
    # a record's own C_p, C_s (e.g. Christoffel velocities) are used as given
    c = Contrast(thresholds=THRESHOLDS).compute(ref, moduli={**mod, "Cp": 0.55, "Cs": 0.31}, models={"same": ref})
    assert (c.Cp, c.Cs) == (0.55, 0.31)
    # a model identical to the reference has no error
    assert c.errors["same"]["all"]["arrival_0.3"]["rms_relative_error"] == pytest.approx(0.0, abs=1e-12)


def test_energy_fraction_summary_is_the_rms_over_runs(contrast):
    c, _, _ = contrast
    per = [r["errors"]["fast"]["energy_fraction"] for r in c.rows]
    s = c.errors["fast"]
    assert s["all"]["energy_fraction"]["rms_l2"] == pytest.approx(math.sqrt(np.mean(np.square(per))), rel=1e-12)
    assert s["all"]["energy_fraction"]["n"] == 2 and s["P"]["energy_fraction"]["rms_l2"] == pytest.approx(per[0])


def test_each_velocity_is_timed_at_its_documented_level_of_a_spreading_pulse():
    """A triangle pulse widening with distance, w(d) = w0 (1 + d/D), crosses the level r of its
    peak at t = d/v + r w(d) (tests/powderwaves/test_observables.py): timed at r its velocity is
    exactly 1/(1/v + r w0/D). The contrast's arrivals are timed at their thresholds of the drive
    amplitude (the peak here), the first signal at 1 % of each slice's own peak (the same level
    for this pulse, so it equals the 1 % arrival), the energy (u/A)² at 1 % of its largest value,
    i.e. the pulse at r = 0.1. With w0 = 4, D = 5 the levels 0.01 and 0.02 differ by 0.4 %; the
    record's step (1e-3 t0) moves the slopes by < 1e-5."""
    from compare.contrast import measure

    v, w0, D, amp, dt = 0.5, 4.0, 5.0, 1e-4, 1e-3
    d = np.arange(30) + 0.5
    w = w0 * (1 + d / D)
    time = np.arange(int(round((d[-1] / v + 2 * w[-1] + 1) / dt)) + 1) * dt
    s = (time[:, None] - d[None, :] / v) / w[None, :]
    u = amp * np.clip(np.minimum(s, 2 - s), 0, None)
    z = np.zeros_like(u)
    e = (u / amp) ** 2
    run = WaveRun(polarization="P", omega=0.2, amplitude=amp, x=d + 2.0, time=time, ux=u, uy=z, theta=z.copy(),
                  kinetic=e, elastic=0.0 * e, wall_x=2.0, length=30.0)
    m = measure(run, thresholds=(0.05, 0.3))

    def timed(r):
        return 1 / (1 / v + r * w0 / D)

    for r in (0.05, 0.3):
        assert m["arrival"][f"{r:g}"] == pytest.approx(timed(r), rel=1e-4), r
    assert m["first_signal"] == pytest.approx(timed(0.01), rel=1e-4)
    assert m["energy_velocity"] == pytest.approx(timed(0.1), rel=1e-4)


def test_a_models_run_is_found_at_its_frequency_despite_round_off():
    """A given model's run is matched to the reference run of the same polarization and
    frequency; the two frequencies come from different computations and may differ in the last
    bits (1/3 against 1/3·(1 + 1e-15)), so both sides are keyed by the same rounding."""
    w = 1.0 / 3.0
    w2 = w * (1 + 1e-15)
    assert w2 != w
    ref = [pulse(0.5, "P", w)]
    c = Contrast(thresholds=THRESHOLDS).compute(ref, models={"fast": [pulse(0.625, "P", w2)]})
    assert c.rows[0]["errors"]["fast"]["arrival_0.3"] == pytest.approx(0.25, abs=2e-3)
