"""cosserat.timestep.Drive with its sin² ramp, by hand: u_D(t) = e(t) A sin(ωt) with
e = sin²(πt/(2T_r)) for t < T_r = ramp_cycles·2π/ω and 1 after; its velocity and acceleration
are the time derivatives of that value (checked by central differences, on the ramp and after
it); and the blow-up test of a run, |u| > 10⁴|A| or non-finite, whatever the sign of A."""
import math

import numpy as np
import pytest

from cosserat.timestep import Drive, _blowup


@pytest.fixture
def drive():
    return Drive(omega=0.8, amplitude=1e-3, cycles=4.0, ramp_cycles=1.5)


def test_ramped_value_is_the_sin2_envelope_times_the_sine(drive):
    Tr = 1.5 * 2 * math.pi / 0.8
    t = np.array([0.1, 0.3 * Tr, 0.5 * Tr, 0.9 * Tr, 1.2 * Tr, 0.99 * drive.duration])
    e = np.where(t < Tr, np.sin(math.pi * t / (2 * Tr)) ** 2, 1.0)
    np.testing.assert_allclose(drive.value(t), e * 1e-3 * np.sin(0.8 * t), rtol=1e-12, atol=1e-18)
    assert drive.value(np.array([0.5 * Tr]))[0] == pytest.approx(0.5 * 1e-3 * math.sin(0.4 * Tr), rel=1e-12)
    # no ramp: exactly the DEM's sine
    plain = Drive(omega=0.8, amplitude=1e-3, cycles=4.0)
    np.testing.assert_allclose(plain.value(t), 1e-3 * np.sin(0.8 * t), rtol=1e-12)


def test_velocity_and_acceleration_are_the_derivatives_of_the_value(drive):
    Tr = 1.5 * 2 * math.pi / 0.8
    h = 1e-4
    # on the ramp, at its end's neighbourhood (after it: e = 1, de = dde = 0), and late in the drive
    t = np.array([0.2 * Tr, 0.6 * Tr, 0.97 * Tr, 1.05 * Tr, 1.7 * Tr, 0.9 * drive.duration])
    v_fd = (drive.value(t + h) - drive.value(t - h)) / (2 * h)
    a_fd = (drive.velocity(t + h) - drive.velocity(t - h)) / (2 * h)
    scale_v, scale_a = 1e-3 * 0.8, 1e-3 * 0.8**2
    np.testing.assert_allclose(drive.velocity(t), v_fd, rtol=0, atol=1e-7 * scale_v)
    np.testing.assert_allclose(drive.acceleration(t), a_fd, rtol=0, atol=1e-7 * scale_a)
    # the envelope matters: on the ramp the velocity is not the plain sine's
    plain = Drive(omega=0.8, amplitude=1e-3, cycles=4.0)
    assert abs(drive.velocity(np.array([0.6 * Tr]))[0] - plain.velocity(np.array([0.6 * Tr]))[0]) > 0.1 * scale_v


@pytest.mark.parametrize("amp", [1e-3, -1e-3])
def test_blowup_is_relative_to_the_size_of_the_drive(amp):
    u = np.array([0.0, 5e-4, -2e-3])
    assert not _blowup(u, amp)
    assert _blowup(np.array([0.0, 20.0]), amp)
    assert _blowup(np.array([0.0, np.nan]), amp)
