"""The closed-form transverse wavenumber and the exact half-space response of
cosserat.dispersion against independent expressions (the FE comparison of tests/cosserat/
test_waves.py checks the same functions more slowly, through a whole wave run).

* k(Ω) inverts the branches: on either propagating band, the k at which the eigen-solved
  branch has frequency Ω; −k at −Ω (causality: energy to +x); in the gap purely imaginary,
  with Im k the decay rate found from the roots of det(K(k) − Ω²M) (a polynomial in k).
* P is not dispersive: the response to a wall displacement u_D(t) is u_D(t − x/C_p).
* S: the wall moves as u_D (x = 0), and nothing arrives before the fastest characteristic,
  x/√((μ + α)/ρ); a slow pulse (spectrum below the gap) peaks a little after x/C_s.
"""
import math

import numpy as np
import pytest

from cosserat import dispersion as D
from cosserat.material import seed_material

MAT = seed_material()
AMP, T0, TC = 1e-3, 6.0, 20.0


def drive(t):
    return AMP * np.exp(-4 * ((np.asarray(t, float) - TC) / T0) ** 2)


def test_transverse_wavenumber_inverts_both_propagating_bands():
    k = np.array([0.1, 0.5, 1.0, 2.0])
    b = D.branches(MAT, k)
    for name in ("T_acoustic", "T_optical"):
        w = b[name]
        np.testing.assert_allclose(D.transverse_wavenumber(MAT, w), k, rtol=1e-9, atol=0)
        np.testing.assert_allclose(D.transverse_wavenumber(MAT, -w), -k, rtol=1e-9, atol=0)
        np.testing.assert_allclose(D.transverse_k2(MAT, w), k**2, rtol=1e-9)


def test_transverse_wavenumber_in_the_gap_is_the_decay_of_the_roots():
    lo, hi = MAT.band_gap
    for w in np.linspace(lo, hi, 6)[1:-1]:
        k = D.transverse_wavenumber(MAT, np.array([w]))[0]
        assert k.real == 0 and k.imag > 0
        assert D.transverse_k2(MAT, w) < 0
        assert k.imag == pytest.approx(D.decay_rate(MAT, w), rel=1e-9)
    # just outside the gap the wave propagates again: a real k
    assert D.transverse_wavenumber(MAT, np.array([0.99 * lo]))[0].imag == 0
    assert D.transverse_wavenumber(MAT, np.array([1.01 * hi]))[0].imag == 0


def test_half_space_P_response_is_the_delayed_drive():
    x = np.array([0.0, 5.0, 15.0])
    t, u = D.semi_infinite_response(MAT, "P", drive, x, 60.0, dt=0.05)
    assert t[0] == 0 and t[-1] == pytest.approx(60.0, abs=0.05)
    # measured 1.3e-15 of the amplitude
    np.testing.assert_allclose(u, drive(t[:, None] - x[None, :] / MAT.Cp), atol=1e-12 * AMP)


def test_half_space_S_response_is_causal_and_slow_pulses_travel_at_Cs():
    x = np.array([0.0, 5.0, 10.0])
    t, u = D.semi_infinite_response(MAT, "S", drive, x, 60.0, dt=0.05)
    np.testing.assert_allclose(u[:, 0], drive(t), atol=1e-12 * AMP)  # measured 2e-16
    # the drive is below 1e-9 of its peak before `lead`; the fastest characteristic carries
    # it to x no earlier than lead + x/√((μ+α)/ρ) (measured ≤ 3e-5 of the amplitude there,
    # the synthesis' round-off; a wave sent towards −x would wrap round and arrive early)
    lead = TC - T0 * math.sqrt(math.log(1e9) / 4)
    cf = math.sqrt((MAT.G + MAT.alpha) / MAT.rho)
    assert cf == pytest.approx(D.summary(MAT)["optical_speed_high_k"])
    for j in (1, 2):
        before = t < lead + x[j] / cf
        assert np.abs(u[before, j]).max() < 1e-4 * AMP
        assert np.abs(u[:, j]).max() > 0.8 * AMP
    # the pulse's spectrum (ω ≲ 0.7) lies below the gap (1.94): it peaks near x/C_s, later
    # (the acoustic branch bends below C_s k; measured 3.6 % later at x = 10), never earlier
    tp = t[np.argmax(u[:, 2])]
    assert x[2] / MAT.Cs <= tp - TC < 1.06 * x[2] / MAT.Cs


def test_the_closed_forms_refuse_a_coupled_medium():
    # k(Ω) in closed form and the half-space synthesis hold for β = γ = 0 only
    for extra in ({"beta": 0.1}, {"gamma": 0.01}):
        with pytest.raises(ValueError):
            D.semi_infinite_response(seed_material(**extra), "S", drive, [1.0], 10.0)


@pytest.mark.parametrize("n", [1500, 1234, 777])
def test_scanned_gap_edges_do_not_depend_on_the_scan_grid(n):
    # the scan brackets each edge between two grid frequencies and bisects: the edges are the
    # closed form to round-off on any grid (by default ω0 falls on a grid node, which hides an
    # edge bracketed one interval off)
    lo, hi = D.scan_band_gap(MAT, n=n)
    assert lo == pytest.approx(MAT.band_gap[0], rel=1e-9) and hi == pytest.approx(MAT.band_gap[1], rel=1e-9)


@pytest.mark.parametrize("w_frac", [0.3, 0.5, 0.8])
def test_coupled_wavenumbers_solve_the_determinant_and_decay_forward(w_frac):
    # β ≠ 0 and γ > 0: the roots in k² are complex inside the shifted gap; every returned k
    # solves det(K(k) − ω²M) = 0 and has Im k ≥ 0 (a wave decaying towards +x)
    m = seed_material(beta=0.12, gamma=0.004)
    g = D.scan_band_gap(m)
    w = g[0] + w_frac * (g[1] - g[0]) if g else w_frac * m.omega0
    ks = D.wavenumbers(m, w)
    assert ks.size == 3
    for kk in ks:
        assert kk.imag >= 0
        assert abs(D._det_polynomial(m, w)(kk)) < 1e-10 * abs(D.determinant_scale(m, abs(kk), w))
    assert np.any(ks.imag > 0)
