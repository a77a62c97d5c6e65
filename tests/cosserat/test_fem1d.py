"""1D finite elements: Bloch dispersion converges to the analytic branches at the expected
rates (2 for P1, 4 for P2), agrees with an independent periodic mesh, and the
discontinuous theta element does not lock."""
import numpy as np
import pytest

from cosserat import dispersion as an
from cosserat.fem1d import bloch_dispersion, periodic_modes
from cosserat.material import seed_material

KS = np.array([0.3, 1.0, 3.0])  # below, at, above the acoustic knee (omega0/Cs ~ 6.9)
NS = (5, 10, 20, 40)


def _errors(mat, order, mass, theta="auto"):
    ref = an.branches(mat, KS)
    e = []
    for n in NS:
        f = bloch_dispersion(mat, KS, order=order, elements_per_wavelength=n, mass=mass, theta=theta)
        e.append([np.max(np.abs(f[b] / ref[b] - 1)) for b in an.BRANCHES])
    return np.array(e)  # (len(NS), 3)


@pytest.mark.parametrize("order, rate", [(1, 2.0), (2, 4.0)])
@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_bloch_convergence_rate(order, rate, mass):
    mat = seed_material()
    e = _errors(mat, order, mass)
    slopes = np.log2(e[:-1] / e[1:])
    # the asymptotic slope (last refinement) of every branch is the expected one
    assert np.all(np.abs(slopes[-1] - rate) < 0.15), slopes
    if order == 2:
        assert np.all(e[NS.index(20)] < 1e-4), e  # P2 at 20 elements per wavelength


def test_bloch_convergence_coupled_medium():
    mat = seed_material(beta=0.1)
    e = _errors(mat, 2, "consistent")
    assert np.all(np.abs(np.log2(e[-2] / e[-1]) - 4) < 0.2)
    assert np.all(e[NS.index(20)] < 1e-4)


def test_bloch_equals_periodic_mesh():
    """Independent route: all eigenfrequencies of a MeshLine1DG periodic cell of length L
    are the Bloch frequencies at k = 2 pi n / L (same element size)."""
    mat = seed_material()
    L, nel = 12.0, 48
    for order in (1, 2):
        w = np.sort(periodic_modes(mat, L, nel, order=order))
        k = 2 * np.pi * np.arange(1, 6) / L
        f = bloch_dispersion(mat, k, order=order, h=L / nel)
        for b in an.BRANCHES:
            d = np.min(np.abs(w[:, None] - f[b][None, :]), axis=0)
            assert np.all(d < 1e-9 * (1 + f[b])), (order, b, d)
        # uniform rotation mode at omega0 and the two rigid translations at 0
        assert np.min(np.abs(w - mat.omega0)) < 1e-9
        assert np.sum(w < 1e-6) == 2


def test_discontinuous_theta_does_not_lock():
    """As alpha/mu grows the P1 / continuous-P1 pair locks (psi = 0 not representable),
    the P1 / P0 pair does not: at 10 elements per wavelength its acoustic error stays
    at the classical (kh)^2 level while the equal-order error grows with alpha."""
    k = np.array([0.5])
    err = {}
    for a in (0.158, 15.8, 158.0):
        mat = seed_material(alpha=a)
        ref = an.branches(mat, k)["T_acoustic"]
        for th in ("dg", "cg"):
            f = bloch_dispersion(mat, k, order=1, elements_per_wavelength=10, theta=th)["T_acoustic"]
            err[(a, th)] = abs(f[0] / ref[0] - 1)
    assert err[(158.0, "dg")] < 0.02 and err[(158.0, "dg")] < 2 * err[(0.158, "dg")]
    assert err[(158.0, "cg")] > 10 * err[(158.0, "dg")]
    assert err[(158.0, "cg")] > err[(15.8, "cg")] > err[(0.158, "cg")]


def test_200_point_curve_is_finite():
    # its speed (under 2 s) is a benchmark: bench/bench_wallclock.py
    mat = seed_material()
    f = bloch_dispersion(mat, np.linspace(0.05, 20, 200), order=2, elements_per_wavelength=20)
    assert np.all(np.isfinite(f["T_optical"]))
