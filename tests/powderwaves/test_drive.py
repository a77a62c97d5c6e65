"""The one-period sine drive (seed §2.3): its values and support, its derivatives, and the two
models that use it (the DEM's wall and the continuum's Drive) driving the same u(t)."""
import math

import numpy as np
import pytest

from powderwaves import drive


@pytest.mark.parametrize("omega", [0.05, 1.0, 4.7])
def test_value_and_one_period_support(omega):
    A = 2.5e-6
    T = 2 * math.pi / omega
    assert drive.duration(omega) == T and drive.duration(omega, 3.0) == pytest.approx(3 * T, rel=1e-15)
    for frac in (0.0, 0.1, 0.25, 0.5, 0.75, 0.999):
        t = frac * T
        assert drive.sine_drive(t, A, omega) == A * math.sin(omega * t)
    assert drive.sine_drive(0.25 * T, A, omega) == pytest.approx(A, rel=1e-15)  # crest A at a quarter period
    assert drive.sine_drive(0.75 * T, A, omega) == pytest.approx(-A, rel=1e-15)
    for t in (-1e-9, -T, T, T * (1 + 1e-12), 1.5 * T, 10 * T):  # before and after: at rest
        assert drive.sine_drive(t, A, omega) == 0.0
        assert drive.sine_drive_velocity(t, A, omega) == 0.0
        assert drive.sine_drive_acceleration(t, A, omega) == 0.0
    # the displacement is continuous at the end (sin 2π = 0), the velocity jumps by -Aω
    assert abs(drive.sine_drive(T * (1 - 1e-12), A, omega)) < 1e-10 * A
    assert drive.sine_drive_velocity(T * (1 - 1e-12), A, omega) == pytest.approx(A * omega, rel=1e-9)
    # several cycles extend the support
    assert drive.sine_drive(1.25 * T, A, omega, cycles=2.0) == pytest.approx(A, rel=1e-12)


def test_derivatives_by_finite_differences():
    A, w = 1.3, 0.8
    T = 2 * math.pi / w
    h = 1e-5
    for t in np.linspace(0.05 * T, 0.95 * T, 11):
        fd_v = (drive.sine_drive(t + h, A, w) - drive.sine_drive(t - h, A, w)) / (2 * h)
        fd_a = (drive.sine_drive_velocity(t + h, A, w) - drive.sine_drive_velocity(t - h, A, w)) / (2 * h)
        assert fd_v == pytest.approx(drive.sine_drive_velocity(t, A, w), abs=1e-8)
        assert fd_a == pytest.approx(drive.sine_drive_acceleration(t, A, w), abs=1e-8)


def test_dem_wall_and_continuum_drive_give_the_same_u():
    """The DEM records its driven wall (slices 0 and 1 lie inside the 2 d_max wall strip and
    hold only wall grains, all displaced by u(t)); the continuum's Drive at those times, and
    the DEM's compiled kernel function, give the same numbers."""
    from cosserat.timestep import Drive
    from dem import linear, waves

    pk = linear.disordered_test_packing(20, 8, np.random.default_rng(5))
    setup = waves.WaveSetup(pk)
    omega, A = 0.9, 1e-6
    T = 2 * math.pi / omega
    r = waves.run_wave(setup, "P", omega, amplitude=A, t_end=1.6 * T, n_records=60)
    assert r.time.min() == 0 and r.time.max() > T  # records before and after the end of the drive
    wall = r.ux[:, 0]
    cont = Drive(omega=omega, amplitude=A).value(r.time)
    np.testing.assert_allclose(wall, cont, rtol=0, atol=1e-15 * A)
    np.testing.assert_allclose(r.ux[:, 1], cont, rtol=0, atol=1e-15 * A)
    assert np.all(wall[r.time >= T] == 0.0) and np.max(np.abs(wall)) == pytest.approx(A, rel=0.02)
    kern = np.array([waves._sine_drive(t, A, omega) for t in r.time])
    np.testing.assert_array_equal(kern, cont)
    # the other wall component stays at rest, and an S drive moves u_y instead
    assert np.all(r.uy[:, 0] == 0.0)
    s = waves.run_wave(setup, "S", omega, amplitude=A, t_end=1.6 * T, n_records=60)
    np.testing.assert_allclose(s.uy[:, 0], Drive(omega=omega, amplitude=A).value(s.time), rtol=0, atol=1e-15 * A)


def test_continuum_drive_envelope_builds_on_the_shared_sine():
    from cosserat.timestep import Drive

    w, A = 1.7, 0.4
    t = np.linspace(-1, 5 * 2 * math.pi / w, 2001)
    plain = Drive(omega=w, amplitude=A)
    np.testing.assert_array_equal(plain.value(t), [drive.sine_drive(x, A, w) for x in t])
    np.testing.assert_array_equal(plain.velocity(t), [drive.sine_drive_velocity(x, A, w) for x in t])
    ramped = Drive(omega=w, amplitude=A, cycles=3.0, ramp_cycles=1.0)
    Tr = 2 * math.pi / w
    e = np.where(t < Tr, np.sin(0.5 * math.pi * np.clip(t / Tr, 0, 1)) ** 2, 1.0)
    np.testing.assert_allclose(ramped.value(t), e * [drive.sine_drive(x, A, w, 3.0) for x in t], atol=1e-15)
    # velocity and acceleration are the derivatives of the enveloped value (inside the support)
    h = 1e-6
    inside = (t > 0.01) & (t < 3 * Tr - 0.01) & (np.abs(t - Tr) > 0.01)  # the envelope's d²e/dt² jumps at Tr
    fd = (ramped.value(t + h) - ramped.value(t - h)) / (2 * h)
    np.testing.assert_allclose(fd[inside], ramped.velocity(t)[inside], atol=1e-7)
    fd2 = (ramped.velocity(t + h) - ramped.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(fd2[inside], ramped.acceleration(t)[inside], atol=1e-6)
    assert float(ramped.value(3.0)) == pytest.approx(float(ramped.value(np.array([3.0]))[0]), abs=0)


def test_one_run_length_rule_for_the_dem_and_the_continuum():
    """The DEM and the continuum last the same time on the same sample: the front of the driven
    polarization (C_p for P, C_s for S) crosses the free length, and the run goes on at least
    AFTER_DRIVE of a period after the drive ends."""
    from cosserat.material import make_material
    from cosserat.waves import default_t_end
    from dem import linear, moduli, waves
    from powderwaves.errors import InputError

    pk = linear.triangular_lattice(40, 4)
    m = moduli.compute_moduli(pk, with_omega0=False)
    setup = waves.WaveSetup(pk)
    lfree = setup.Lx - 2 * setup.wall_width
    mat = make_material(C11=m["C11"], G=m["G"], alpha=1.0, rho=m["rho"], J=m["J"])
    assert mat.Cs < 0.9 * mat.Cp
    for omega in (0.05, 1.0, 8.0):
        tail = (1 + drive.AFTER_DRIVE) * 2 * math.pi / omega
        for pol, c in (("P", mat.Cp), ("S", mat.Cs)):
            t_dem = setup.default_t_end(omega, mat.Cp, mat.Cs, pol)
            assert t_dem == pytest.approx(default_t_end(mat, lfree, omega, pol), rel=1e-12)
            assert t_dem == pytest.approx(max(lfree / c, tail), rel=1e-12)
            assert t_dem >= lfree / c and t_dem >= tail
    # an S run is never timed by C_p: without C_s its length is refused, not guessed
    with pytest.raises(InputError):
        setup.default_t_end(1.0, mat.Cp, None, "S")
    with pytest.raises(InputError):
        drive.run_length(10.0, 0.0, 1.0)
