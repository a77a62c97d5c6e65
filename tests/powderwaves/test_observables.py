"""powderwaves.observables on synthetic fields whose answers are known in closed form.

The fields are built on an integer time grid so that the arrival at a slice is an exact grid
index: a pulse g((t − d/v)/w(d)) of the triangle shape g(s) = s on [0, 1], 2 − s on [1, 2]
(peak 1 at s = 1), delayed by d/v and widened by w(d) = w0 (1 + d/D) with the distance d from
the wall, crosses the level r of its own peak at t = d/v + r w(d): the arrival time is affine
in d, and the timed velocity is exactly 1/(1/v + r w0/D). A threshold changed by any factor
changes that slope, so the tests also pin the threshold convention.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from powderwaves import observables as obs
from powderwaves.wavefile import WaveRun


def triangle(s):
    s = np.asarray(s, float)
    return np.clip(np.minimum(s, 2.0 - s), 0.0, None)


def make_run(v=0.5, w0=4.0, D=np.inf, amp=1e-3, atten=np.inf, n_slices=40, wall_x=1.5, dt=1e-3,
             t_end=None, pol="P", energy=None, omega=0.3):
    """A synthetic run (module doc): slices at distance d = k + 0.5 from the wall; u along the
    drive = amp · exp(−d/atten) · g((t − d/v)/w(d)); the energy per slice = the square of the
    same pulse unless ``energy`` (n_t, n_slices) is given."""
    d = np.arange(n_slices) + 0.5
    w = w0 * (1 + d / D)
    if t_end is None:
        t_end = d[-1] / v + 2 * w[-1] + 1.0
    time = np.arange(int(round(t_end / dt)) + 1) * dt
    u = amp * np.exp(-d / atten)[None, :] * triangle((time[:, None] - d[None, :] / v) / w[None, :])
    zero = np.zeros_like(u)
    e = u**2 if energy is None else energy
    ux, uy = (u, zero) if pol == "P" else (zero, u)
    return WaveRun(polarization=pol, omega=omega, amplitude=amp, x=d + wall_x, time=time, ux=ux, uy=uy,
                   theta=zero.copy(), kinetic=0.5 * e, elastic=0.5 * e, wall_x=wall_x, length=float(n_slices))


def timed(v, r, w0=0.0, D=np.inf):
    """The exact velocity timed at level r of the pulse's peak (module doc)."""
    return 1.0 / (1.0 / v + r * w0 / D)


# ---- the time of flight -------------------------------------------------------------------

def test_tof_of_a_rigid_pulse_is_its_speed():
    run = make_run(v=0.5)
    assert obs.tof_velocity(run, rel=0.01) == pytest.approx(0.5, rel=1e-4)
    assert obs.tof_velocity(run, rel=0.5) == pytest.approx(0.5, rel=1e-4)


@pytest.mark.parametrize("rel", [0.01, 0.1, 0.3, 0.5])
def test_tof_of_a_spreading_pulse_depends_on_the_threshold_exactly(rel):
    # the drive amplitude is the pulse's peak: level rel of the amplitude is level rel of g
    run = make_run(v=0.5, w0=4.0, D=20.0)
    assert obs.tof_velocity(run, rel=rel) == pytest.approx(timed(0.5, rel, 4.0, 20.0), rel=2e-4)


def test_tof_window_skip_and_x_max_select_the_slices_by_distance_from_the_wall():
    # a pulse that is rigid beyond 10 d_max from the wall and has arrived everywhere nearer at
    # t = 0: the fit over d >= 10 is v, the fit including the near slices is not
    run = make_run(v=0.5)
    near = (run.x - run.wall_x) < 10
    run.ux[:, near] = run.amplitude
    assert obs.tof_velocity(run, skip=10.0) == pytest.approx(0.5, rel=1e-4)
    assert abs(obs.tof_velocity(run, skip=0.0) / 0.5 - 1) > 0.1
    # x_max: slices beyond 30 d_max get a later (slower) arrival; excluding them restores v
    far = (run.x - run.wall_x) > 30
    run.ux[:, far] = np.roll(run.ux[:, far], 3000, axis=0) * (np.arange(len(run.time)) >= 3000)[:, None]
    assert obs.tof_velocity(run, skip=10.0, x_max=30.0) == pytest.approx(0.5, rel=1e-4)
    assert abs(obs.tof_velocity(run, skip=10.0) / 0.5 - 1) > 0.01


def test_shear_polarization_times_uy_and_a_signal_below_threshold_is_not_reached():
    run = make_run(v=0.5, pol="S")
    assert obs.tof_velocity(run) == pytest.approx(0.5, rel=1e-4)
    # only the slices within 20 d_max exceed 1 % of the amplitude: the far ones are NaN
    run = make_run(v=0.5, atten=20 / math.log(100))
    ta = obs.arrival_times(run.time, run.ux, 0.01 * run.amplitude)
    d = run.x - run.wall_x
    assert np.all(np.isfinite(ta[d < 19.5])) and np.all(np.isnan(ta[d > 20.5]))
    # fewer than 3 reached slices: NaN
    assert math.isnan(obs.tof_velocity(run, skip=18.0))


@settings(max_examples=40, deadline=None)
@given(v=st.floats(0.05, 3.0), w0=st.floats(0.5, 10.0), D=st.floats(5.0, 200.0), rel=st.floats(0.01, 0.9),
       wall=st.floats(-5.0, 5.0))
def test_tof_recovers_the_exact_slope_for_any_pulse(v, w0, D, rel, wall):
    dt = 1e-2
    run = make_run(v=v, w0=w0, D=D, wall_x=wall, n_slices=30, dt=dt)
    # this pulse meets no far wall, but a wide one timed high (v = 3, w0 = 10, D = 5, rel = 0.9)
    # arrives after the round trip a wall at its length would give: the reflection cut, which
    # assumes that wall (tests/powderwaves/test_reflection_cut.py), is off here
    got = obs.tof_velocity(run, rel=rel, reflection_cut=False)
    exact = timed(v, rel, w0, D)
    # arrivals are late by less than one step dt: |δ(1/v)| ≲ dt/std(d) (std(d) ≈ 7.2 for
    # the 25 slices beyond skip = 5), with margin for the cross term
    sd = np.std(np.arange(30)[5:] + 0.5)
    assert abs(got / exact - 1) <= 4 * exact * dt / sd + 1e-9


# ---- the first signal ---------------------------------------------------------------------

@pytest.mark.parametrize("rel", [0.01, 0.2])
def test_first_signal_times_each_slice_at_its_own_maximum(rel):
    # attenuated and spreading: each slice's own peak is amp·exp(−d/ℓ), so the first signal at
    # level rel of it arrives at d/v + rel w(d) whatever the attenuation
    run = make_run(v=0.4, w0=6.0, D=15.0, atten=8.0)
    assert obs.first_signal_velocity(run, rel=rel) == pytest.approx(timed(0.4, rel, 6.0, 15.0), rel=2e-4)
    # the time of flight at the same level of the drive amplitude arrives ever later as the
    # pulse decays: a clearly lower velocity (or none)
    tof = obs.tof_velocity(run, rel=rel)
    assert not (tof > 0.9 * timed(0.4, rel, 6.0, 15.0))


def test_first_signal_floor_leaves_unreached_slices_out():
    run = make_run(v=0.5, w0=4.0, D=20.0)
    d = run.x - run.wall_x
    run.ux[:, d > 25] *= 1e-12  # below floor × amplitude: not reached
    # the slices within 25 d_max still give the exact slope
    assert obs.first_signal_velocity(run, rel=0.1) == pytest.approx(timed(0.5, 0.1, 4.0, 20.0), rel=3e-4)
    run.ux[:, d > 25] = 0.0
    assert obs.first_signal_velocity(run, rel=0.1) == pytest.approx(timed(0.5, 0.1, 4.0, 20.0), rel=3e-4)


# ---- the energy front ---------------------------------------------------------------------

def test_energy_front_velocity_is_exact_for_a_known_energy_pulse():
    # energy = the square of a non-decaying spreading pulse: the global maximum is 1 (times
    # amp²), the slice energy exceeds rel_e at g > sqrt(rel_e)
    run = make_run(v=0.6, w0=5.0, D=25.0)
    for rel_e in (0.01, 0.25):
        assert obs.energy_velocity(run, rel_energy=rel_e) == pytest.approx(
            timed(0.6, math.sqrt(rel_e), 5.0, 25.0), rel=2e-4)


def test_energy_that_stays_at_the_wall_has_no_front():
    run = make_run(v=0.6)
    e = np.zeros_like(run.kinetic)
    e[:, :3] = 1.0  # all the energy in the first three slices (d < 3)
    run.kinetic, run.elastic = e, np.zeros_like(e)
    assert math.isnan(obs.energy_velocity(run))
    ta = obs.energy_arrival_times(run)
    assert np.all(ta[:3] == 0) and np.all(np.isnan(ta[3:]))


# ---- the energy fraction near the wall ------------------------------------------------------

@pytest.mark.parametrize("lam", [3.0, 12.0])
def test_near_wall_fraction_of_an_exponential_profile(lam):
    # slice k (centre at d = k + 1/2) holds e^{−d/λ}: the 10 slices with d < 10 hold
    # (1 − q^10)/(1 − q^n) of the total, q = e^{−1/λ}
    n = 40
    q = math.exp(-1 / lam)
    e = np.exp(-(np.arange(n) + 0.5) / lam)[None, :].repeat(5, axis=0) * np.array([1, 2, 3, 4, 5.0])[:, None]
    run = make_run(n_slices=n, energy=e, t_end=0.004)
    frac = obs.energy_fraction_near_wall(run, width=10.0)
    assert frac.shape == (5,)
    np.testing.assert_allclose(frac, (1 - q**10) / (1 - q**n), rtol=1e-12)
    np.testing.assert_allclose(obs.energy_fraction_near_wall(run, width=5.0), (1 - q**5) / (1 - q**n), rtol=1e-12)


@settings(max_examples=50, deadline=None)
@given(width=st.floats(0.1, 45.0), wall=st.floats(-10.0, 10.0), n=st.integers(3, 40))
def test_near_wall_fraction_of_uniform_energy_counts_the_slices_within_width(width, wall, n):
    e = np.ones((3, n))
    run = make_run(n_slices=n, energy=e, wall_x=wall, t_end=0.002)
    frac = obs.energy_fraction_near_wall(run, width=width)
    d = np.arange(n) + 0.5
    np.testing.assert_allclose(frac, np.count_nonzero(d < width) / n, rtol=1e-12)


def test_near_wall_fraction_is_nan_without_energy():
    run = make_run(n_slices=10, energy=np.zeros((2, 10)), t_end=0.001)
    assert np.all(np.isnan(obs.energy_fraction_near_wall(run)))


# ---- drift and rotations ------------------------------------------------------------------

def test_energy_drift_after_the_drive():
    run = make_run(n_slices=4, energy=np.zeros((2, 4)), t_end=0.001, omega=1.0)
    T = 2 * math.pi
    run.time = np.linspace(0, 3 * T, 301)
    # during the drive the total may do anything; after it, it oscillates 10 ± 0.5
    E = np.where(run.time <= T, 100 * run.time, 10 + 0.5 * np.sin(7 * run.time))
    run.total = E
    after = E[run.time > T * (1 + 1e-9)]
    assert obs.energy_drift(run) == pytest.approx((after.max() - after.min()) / after.mean(), rel=1e-12)
    assert obs.energy_drift(run) == pytest.approx(1.0 / 10.0, rel=0.01)  # (10.5 − 9.5)/10
    run.total = np.where(run.time <= T, 100 * run.time, 10.0)
    assert obs.energy_drift(run) == 0.0


def test_rotation_parts_are_rms_over_slices():
    run = make_run(n_slices=4, energy=np.zeros((2, 4)), t_end=0.001)
    run.theta = np.array([[1.0, -1, 1, -1], [0, 0, 0, 2]])
    run.theta_rms = np.array([[3.0, 3, 3, 3], [0, 4, 0, 0]])
    coh, inc = obs.rotation_parts(run)
    np.testing.assert_allclose(coh, [1.0, 1.0])
    np.testing.assert_allclose(inc, [3.0, 2.0])


def test_summarize_carries_the_same_numbers():
    run = make_run(v=0.5, w0=4.0, D=20.0)
    s = obs.summarize(run, rel=0.3, rel_energy=0.25)
    assert s["tof_velocity"] == pytest.approx(timed(0.5, 0.3, 4.0, 20.0), rel=2e-4)
    assert s["energy_velocity"] == pytest.approx(timed(0.5, 0.5, 4.0, 20.0), rel=2e-4)
    assert s["polarization"] == "P" and s["omega"] == 0.3


def test_a_silent_run_arrives_nowhere():
    # no signal and no energy: no slice is reached (NaN), also where the threshold is 0
    # (rel × the largest energy of a run without energy): "exceeds" is strict
    run = make_run(n_slices=6, energy=np.zeros((4, 6)), t_end=0.003)
    run.ux[:] = 0.0
    assert np.all(np.isnan(obs.energy_arrival_times(run)))
    assert np.all(np.isnan(obs.arrival_times(run.time, run.ux, 0.0)))
    assert math.isnan(obs.energy_velocity(run)) and math.isnan(obs.tof_velocity(run))


def test_slope_fit_needs_three_finite_points_spread_in_time():
    assert obs.slope_fit([1.0, 2.0, 4.0], [0.5, 1.0, 2.0]) == pytest.approx(0.5)
    assert math.isnan(obs.slope_fit([1.0, 2.0, np.nan], [0.5, 1.0, 2.0]))
    assert math.isnan(obs.slope_fit([2.0, 2.0, 2.0], [0.5, 1.0, 2.0]))
    assert obs.slope_fit([1.0, 2.0], [0.5, 1.0], min_points=2) == pytest.approx(0.5)


def test_the_window_includes_a_slice_exactly_skip_from_the_wall():
    # slices at d = 0.5 … 7.5: with skip = 5.5 three slices are at least skip from the wall
    # (5.5, 6.5, 7.5): enough for a slope; with 5.6 only two: NaN
    run = make_run(v=0.5, n_slices=8)
    assert obs.tof_velocity(run, skip=5.5) == pytest.approx(0.5, rel=1e-3)
    assert math.isnan(obs.tof_velocity(run, skip=5.6))
    assert obs.first_signal_velocity(run, skip=5.5) == pytest.approx(0.5, rel=1e-3)
    assert obs.energy_velocity(run, skip=5.5) == pytest.approx(0.5, rel=1e-3)
    # and x_max bounds it inclusively too
    assert obs.tof_velocity(run, skip=0.0, x_max=2.5) == pytest.approx(0.5, rel=1e-3)
    assert math.isnan(obs.tof_velocity(run, skip=0.0, x_max=2.4))


# ---- the default conventions ----------------------------------------------------------------
# The defaults are the definitions of the module doc, shared by the DEM and the continuum and
# behind every velocity the comparison reports: arrival at 1 % (of the drive amplitude, of a
# slice's own maximum, of the run's largest slice energy), slices from 5 d_max of the wall on,
# the near-wall strip 10 d_max wide. A strongly spreading pulse (w0/D = 2) makes the timed
# velocity depend on the level at 1 %: 1/(1/v + 0.02) against 1/(1/v + 0.04) at 2 %.

def test_default_levels_time_the_documented_one_percent():
    run = make_run(v=0.5, w0=10.0, D=5.0)
    at1, at2 = timed(0.5, 0.01, 10.0, 5.0), timed(0.5, 0.02, 10.0, 5.0)
    assert abs(at2 / at1 - 1) > 5e-3  # the two levels are told apart at the tolerance below
    assert obs.tof_velocity(run) == pytest.approx(at1, rel=2e-4)
    assert obs.first_signal_velocity(run) == pytest.approx(at1, rel=2e-4)
    assert obs.summarize(run)["tof_velocity"] == pytest.approx(at1, rel=2e-4)
    # energy = u²: 1 % of the largest energy is the level √0.01 = 0.1 of the pulse
    e1 = timed(0.5, 0.1, 10.0, 5.0)
    assert obs.energy_velocity(run) == pytest.approx(e1, rel=2e-4)
    assert obs.summarize(run)["energy_velocity"] == pytest.approx(e1, rel=2e-4)
    d = run.x - run.wall_x
    np.testing.assert_allclose(obs.energy_arrival_times(run), d / 0.5 + 0.1 * 10.0 * (1 + d / 5.0), atol=2e-3)
    # the first signal at 1 % of each slice's own maximum, on an attenuated pulse
    run = make_run(v=0.5, w0=10.0, D=5.0, atten=8.0)
    assert obs.first_signal_velocity(run) == pytest.approx(at1, rel=2e-4)


def test_default_window_starts_five_d_max_from_the_wall():
    # slices at d = 0.5 … 7.5: three are ≥ 5 d_max from the wall, enough for a slope …
    run = make_run(v=0.5, n_slices=8)
    for f in (obs.tof_velocity, obs.first_signal_velocity, obs.energy_velocity):
        assert f(run) == pytest.approx(0.5, rel=1e-3), f
    assert obs.summarize(run)["tof_velocity"] == pytest.approx(0.5, rel=1e-3)
    # … and the five within 5 d_max are left out: arriving at t = 0 they do not bend the slope
    near = (run.x - run.wall_x) < 5
    run.ux[:, near] = run.amplitude
    run.kinetic[:, near] = run.elastic[:, near] = 0.5 * run.amplitude**2
    for f in (obs.tof_velocity, obs.first_signal_velocity, obs.energy_velocity):
        assert f(run) == pytest.approx(0.5, rel=1e-3), f
    assert obs.summarize(run)["energy_velocity"] == pytest.approx(0.5, rel=1e-3)


def test_default_floor_of_the_first_signal_is_1e_9_of_the_amplitude():
    # three slices beyond 5 d_max; the last one's signal at 1.5e-9 of the amplitude is above the
    # floor (timed: a slope), at 0.5e-9 below it (two slices left: no slope)
    run = make_run(v=0.5, n_slices=8)
    run.ux[:, -1] *= 1.5e-9
    assert obs.first_signal_velocity(run) == pytest.approx(0.5, rel=1e-3)
    run.ux[:, -1] *= 0.5 / 1.5
    assert math.isnan(obs.first_signal_velocity(run))
    # the floor is relative to the size of the drive, whatever its sign
    run.amplitude = -run.amplitude
    assert math.isnan(obs.first_signal_velocity(run))
    run.ux[:, -1] *= 3.0
    assert obs.first_signal_velocity(run) == pytest.approx(0.5, rel=1e-3)


def test_default_near_wall_strip_is_ten_d_max():
    n, lam = 40, 6.0
    q = math.exp(-1 / lam)
    e = np.exp(-(np.arange(n) + 0.5) / lam)[None, :].repeat(3, axis=0)
    run = make_run(n_slices=n, energy=e, t_end=0.002)
    np.testing.assert_allclose(obs.energy_fraction_near_wall(run), (1 - q**10) / (1 - q**n), rtol=1e-12)
    s = obs.summarize(run)["energy_fraction_near_wall"]
    assert s["width"] == 10.0
    np.testing.assert_allclose(s["fraction"], (1 - q**10) / (1 - q**n), rtol=1e-12)


def test_energy_drift_leaves_out_the_sample_at_the_end_of_the_drive():
    # a record exactly at t = 2π/ω (the drive ends on a step) still holds the driven state:
    # "after the drive" is strictly later (module doc: t > 2π/ω)
    run = make_run(n_slices=4, energy=np.zeros((2, 4)), t_end=0.001, omega=1.0)
    T = run.drive_duration
    run.time = np.concatenate([np.linspace(0, T, 11), T + np.linspace(0.5, 5.0, 10)])
    assert run.time[10] == T
    run.total = np.where(run.time <= T, 50.0, 10.0)
    assert obs.energy_drift(run) == 0.0


def test_a_drive_of_negative_sign_is_timed_like_its_mirror():
    # u → −u with the amplitude's sign: the same |u|, the same arrivals and velocity
    run = make_run(v=0.5, w0=4.0, D=20.0)
    run.amplitude = -run.amplitude
    run.ux = -run.ux
    assert obs.tof_velocity(run, rel=0.1) == pytest.approx(timed(0.5, 0.1, 4.0, 20.0), rel=2e-4)


def test_energy_drift_is_defined_from_two_samples_after_the_drive():
    # two records after the drive, totals 4 and 6: (6 − 4)/5 = 0.4; one record: undefined
    run = make_run(n_slices=4, energy=np.zeros((2, 4)), t_end=0.001, omega=1.0)
    T = run.drive_duration
    run.time = np.array([0.0, 0.5 * T, T, T + 1.0, T + 2.0])
    run.total = np.array([0.0, 9.0, 9.0, 4.0, 6.0])
    assert obs.energy_drift(run) == pytest.approx(0.4, rel=1e-12)
    run.time, run.total = run.time[:4], run.total[:4]
    assert math.isnan(obs.energy_drift(run))


@pytest.mark.parametrize("scale", [1e-12, 1e6])
def test_energy_ratios_do_not_depend_on_the_size_of_the_energy(scale):
    """The near-wall fraction and the drift are ratios of energies: a linear wave of amplitude
    A carries energy ∝ A², and a drive of 1e-6 d_max gives energies of ~1e-12 K_N d_max², so
    both must be the same at any scale of the energy."""
    n, lam = 40, 6.0
    e = np.exp(-(np.arange(n) + 0.5) / lam)[None, :] * np.array([1.0, 2.0, 3.0])[:, None]
    run = make_run(n_slices=n, energy=e, t_end=0.002)
    small = make_run(n_slices=n, energy=scale * e, t_end=0.002)
    f = obs.energy_fraction_near_wall(run)
    assert np.all(np.isfinite(f))
    np.testing.assert_allclose(obs.energy_fraction_near_wall(small), f, rtol=1e-12)
    for r, k in ((run, 1.0), (small, scale)):
        T = r.drive_duration
        r.time = np.array([0.0, T + 1.0, T + 2.0, T + 3.0])
        r.total = k * np.array([5.0, 10.0, 10.5, 9.5])
    assert obs.energy_drift(small) == pytest.approx(obs.energy_drift(run), rel=1e-12)
    assert obs.energy_drift(run) == pytest.approx(0.1, rel=1e-12)
