"""The time of flight leaves out the slices that the far wall's reflection reaches first.

Exact d'Alembert fields of a sample between a driven wall (x = 0, u = f(t)) and a fixed far wall
(x = L, u = 0): u(x, t) = Σ_n [f(t − (2nL + x)/c) − f(t − (2(n+1)L − x)/c)], the pulse and its
inverted reflections off both walls (the sum telescopes to f(t) at x = 0 and vanishes at x = L). With the seed's
one-period drive f(t) = A sin(ωt) on [0, 2π/ω) and a pulse longer than the sample (c·2π/ω ≫ L),
the slices next to the far wall, where the incident pulse and its reflection cancel, reach 30 %
of A late or never: they time the reflection, not the pulse.
"""
import numpy as np

from powderwaves import observables as ob
from powderwaves.drive import sine_drive
from powderwaves.wavefile import WaveRun


def _run(c=0.74, omega=0.05, L=38.9, A=1e-6, dt=0.05):
    d = np.arange(-1.5, 41.0, 1.0)  # slice centres from the driven wall [d_max], two past L
    t = np.arange(0.0, 2 * L / c * 1.6, dt)
    f = np.vectorize(lambda s: sine_drive(s, A, omega) if s >= 0 else 0.0)
    dd = np.clip(d, 0.0, L)[None, :]
    u = sum(f(t[:, None] - (2 * n * L + dd) / c) - f(t[:, None] - (2 * (n + 1) * L - dd) / c) for n in range(3))
    u[:, d > L] = 0.0  # inside the fixed wall
    z = np.zeros_like(u)
    return WaveRun(polarization="P", omega=omega, amplitude=A, x=d + 2.0, time=t, ux=u, uy=z, theta=z,
                   kinetic=z, elastic=z, wall_x=2.0, length=L)


def test_the_thirty_percent_arrival_of_a_long_pulse_is_the_medium_velocity():
    run = _run()
    c = 0.74
    v_cut = ob.tof_velocity(run, rel=0.3)
    v_all = ob.tof_velocity(run, rel=0.3, reflection_cut=False)
    # the exact field's 30 % level travels at c (a constant delay asin(0.3)/ω after the front);
    # the grid of the record (dt = 0.05 t0, slices 1 d_max) sets the error: measured −0.07 %
    assert abs(v_cut / c - 1) < 2e-3
    # without the cut, the slices beside the far wall drag the slope down (measured −62 %)
    assert v_all / c - 1 < -0.1


def test_the_cut_keeps_every_slice_when_no_reflection_is_recorded():
    run = _run()
    early = run.time < 0.9 * 38.9 / 0.74  # the record ends before the front reaches the far wall
    short = WaveRun(polarization="P", omega=run.omega, amplitude=run.amplitude, x=run.x, time=run.time[early],
                    ux=run.ux[early], uy=run.uy[early], theta=run.theta[early], kinetic=run.kinetic[early],
                    elastic=run.elastic[early], wall_x=run.wall_x, length=run.length)
    ta = ob.arrival_times(short.time, short.ux, 0.3 * short.amplitude)
    assert ob.before_reflection(short, ta).all()
    assert ob.tof_velocity(short, rel=0.3) == ob.tof_velocity(short, rel=0.3, reflection_cut=False)


def test_the_first_front_is_never_cut():
    """At the front's own threshold each slice's arrival precedes its reflection by construction."""
    run = _run()
    ta = ob.arrival_times(run.time, run.ux, 0.01 * run.amplitude)
    assert ob.before_reflection(run, ta).all()


def _fine_run(A=1e-6, c=0.74, omega=0.05, L=38.9, dt=0.02, far_slices=True, length=None):
    """The d'Alembert field of the module doc on a finer time grid, up to the reflection's return
    to the driven wall; without ``far_slices`` the slices stop at the last centre inside L."""
    d = np.arange(-1.5, 41.0 if far_slices else L, 1.0)
    t = np.arange(0.0, 2 * L / c + 5.0, dt)
    T = 2 * np.pi / omega

    def f(s):
        return np.where((s >= 0) & (s < T), A * np.sin(omega * s), 0.0)

    dd = np.clip(d, 0.0, L)[None, :]
    u = sum(f(t[:, None] - (2 * n * L + dd) / c) - f(t[:, None] - (2 * (n + 1) * L - dd) / c) for n in range(2))
    u[:, d > L] = 0.0
    z = np.zeros_like(u)
    return WaveRun(polarization="P", omega=omega, amplitude=A, x=d + 2.0, time=t, ux=u, uy=z, theta=z,
                   kinetic=z, elastic=z, wall_x=2.0, length=L if length is None else length), d


def test_the_cut_is_the_round_trip_of_the_one_percent_front():
    """By hand: before its reflection the slice at x (clipped to the sample, 0 ≤ x ≤ L) moves as
    A sin(ω(t − x/c)), so the 1 % front reaches it at t_f(x) = x/c + asin(0.01)/ω; the farthest
    slice inside L is at x_L = 38.5, and the cut keeps an arrival ta iff ta ≤ 2 t_f(x_L) − t_f(x)
    = (2 x_L − x)/c + asin(0.01)/ω. Arrivals 0.1 t0 inside and outside that line (the record's
    step of 0.02 t0 moves the line by less than 0.04 t0; a 2 % front would move it by 0.2 t0)."""
    c, omega = 0.74, 0.05
    run, d = _fine_run(c=c, omega=omega)
    x = np.clip(d, 0.0, 38.9)
    line = (2 * 38.5 - x) / c + np.arcsin(0.01) / omega
    inside = d <= 38.5
    assert ob.before_reflection(run, line - 0.1)[inside].all()
    assert not ob.before_reflection(run, line + 0.1)[inside].any()
    # past the fixed wall the field is zero: no front there, and nothing is cut
    assert ob.before_reflection(run, line + 0.1)[~inside].all()
    # a slice never reached (NaN arrival) is not cut either: the time of flight leaves it out itself
    assert ob.before_reflection(run, np.full(d.shape, np.nan)).all()


def test_a_drive_of_negative_sign_is_cut_like_its_mirror():
    run, d = _fine_run(A=1e-6)
    neg, _ = _fine_run(A=-1e-6)
    assert np.array_equal(neg.ux, -run.ux)
    ta = ob.arrival_times(run.time, run.ux, 0.3 * run.amplitude)
    assert not ob.before_reflection(run, ta).all()  # the cut acts on this record
    assert np.array_equal(ob.before_reflection(neg, ta), ob.before_reflection(run, ta))
    assert ob.tof_velocity(neg, rel=0.3) == ob.tof_velocity(run, rel=0.3)
    assert abs(ob.tof_velocity(run, rel=0.3) / 0.74 - 1) < 2e-3


def test_without_a_usable_length_the_farthest_slice_is_the_far_wall():
    """A record with no length (older files: NaN), or a length that leaves no slice inside, is cut
    at its farthest slice; with the slices ending inside L that is the same slice as with L."""
    run, d = _fine_run(far_slices=False)
    ta = ob.arrival_times(run.time, run.ux, 0.3 * run.amplitude)
    ref = ob.before_reflection(run, ta)
    assert not ref.all()
    for length in (float("nan"), -10.0):
        other, _ = _fine_run(far_slices=False, length=length)
        assert np.array_equal(ob.before_reflection(other, ta), ref), length
