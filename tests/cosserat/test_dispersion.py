"""Analytic plane waves: the dispersion determinant, limits, the band gap, complex k, velocities."""
import math

import numpy as np
import pytest

from cosserat import dispersion as an
from cosserat.material import make_material, seed_material

K = np.array([1e-3, 0.03, 0.3, 1.0, 3.0, 10.0, 100.0])


@pytest.mark.parametrize("extra", [{}, {"beta": 0.1}, {"gamma": 0.02}, {"beta": -0.15, "gamma": 0.005}])
def test_branches_satisfy_determinant_to_roundoff(extra):
    m = seed_material(**extra)
    br = an.branches(m, K)
    for b in an.BRANCHES:
        rel = an.determinant(m, K, br[b]) / an.determinant_scale(m, K, br[b])
        assert np.all(np.abs(rel) < 1e-12), (b, rel)
    # and the three branches are distinct roots (not one root found thrice)
    w = np.sort(np.vstack([br[b] for b in an.BRANCHES]), axis=0)
    assert np.all(np.diff(w, axis=0) > 0)


def test_limits_small_and_large_k():
    m = seed_material()
    br = an.branches(m, [1e-5, 1e5])
    assert br["L"][0] / 1e-5 == pytest.approx(m.Cp, rel=1e-12)
    assert br["T_acoustic"][0] / 1e-5 == pytest.approx(m.Cs, rel=1e-8)
    assert br["T_optical"][0] == pytest.approx(m.omega0, rel=1e-8)
    lo, hi = m.band_gap
    assert br["T_acoustic"][1] == pytest.approx(lo, rel=1e-8)
    assert br["T_optical"][1] / 1e5 == pytest.approx(math.sqrt((m.G + m.alpha) / m.rho), rel=1e-8)
    # gap: no transverse branch inside (lo, hi) over a fine k grid
    k = np.linspace(1e-3, 200, 20001)
    b = an.branches(m, k)
    assert b["T_acoustic"].max() < lo * (1 + 1e-12) and b["T_optical"].min() >= hi * (1 - 1e-12)


def test_alpha_to_zero_is_classical():
    m = make_material(0.46, 0.16, 1e-10, 1.0186, 0.0846)
    k = np.array([0.1, 1.0, 5.0])
    br = an.branches(m, k)
    # optical branch becomes the classical shear wave, the acoustic one a zero-frequency rotation
    assert np.allclose(br["T_optical"] / k, m.Cs, rtol=1e-6)
    assert np.all(br["T_acoustic"] < 1e-4)
    assert m.band_gap[1] < 1e-4
    # J -> 0 (omega0 -> infinity): acoustic branch classical at all k shown
    mj = make_material(0.46, 0.16, 0.158, 1.0186, 1e-10)
    assert np.allclose(an.branches(mj, k)["T_acoustic"] / k, mj.Cs, rtol=1e-6)


def test_complex_k_in_the_gap():
    m = seed_material()
    lo, hi = m.band_gap
    for w in np.linspace(lo, hi, 7)[1:-1]:
        ks = an.wavenumbers(m, w)
        for kk in ks:  # every root solves the (complex) determinant
            d = an._det_polynomial(m, w)(kk)
            assert abs(d) < 1e-10 * abs(an.determinant_scale(m, abs(kk), w))
        k2 = an.transverse_k2(m, w)
        assert k2 < 0
        assert an.decay_rate(m, w) == pytest.approx(math.sqrt(-k2), rel=1e-10)
        # the other root is the propagating longitudinal wave
        assert np.any(np.isclose(ks.real, w / m.Cp, rtol=1e-10) & (ks.imag == 0))
    # outside the gap the transverse wave propagates: real k
    assert an.transverse_k2(m, 0.5 * lo) > 0 and an.transverse_k2(m, 1.2 * hi) > 0


def test_group_velocity_matches_finite_difference_and_phase_velocity():
    m = seed_material(beta=0.08, gamma=0.01)
    k = np.array([0.2, 1.0, 4.0])
    dk = 1e-6
    vg = an.group_velocities(m, k)["sorted"]
    wp = np.sort(np.vstack([an.branches(m, k + dk)[b] for b in an.BRANCHES]), axis=0)
    wm = np.sort(np.vstack([an.branches(m, k - dk)[b] for b in an.BRANCHES]), axis=0)
    assert np.allclose(vg.T, (wp - wm) / (2 * dk), rtol=1e-6, atol=1e-9)
    pv = an.phase_velocity(seed_material(), [1e-4])
    assert pv["L"][0] == pytest.approx(seed_material().Cp)


def test_numerical_band_gap_equals_closed_form_when_uncoupled():
    m = seed_material()
    lo, hi = an.scan_band_gap(m)
    assert lo == pytest.approx(m.band_gap[0], rel=1e-9) and hi == pytest.approx(m.band_gap[1], rel=1e-9)
    # a couple stress makes the acoustic branch unbounded: it crosses omega0, no complete gap
    mg = seed_material(gamma=0.05)
    assert an.band_gap(mg) is None
    kk = np.linspace(0.1, 100, 2000)
    assert an.branches(mg, kk)["T_acoustic"].max() > mg.omega0
    # with beta != 0 only the longitudinal-like wave propagates inside the (shifted) gap
    mb = seed_material(beta=0.1)
    g = an.band_gap(mb)
    assert g is not None and g[0] < g[1]
    assert an._n_propagating(mb, 0.5 * (g[0] + g[1])) == 1 and an._n_propagating(mb, 0.5 * g[0]) == 2
