"""The slice recorder (cosserat.slices) on constructed fields: the slice means of a polynomial
the elements represent exactly are its exact averages over each slice (the partial last slice
included), and the slice energies add up to ½uᵀKu and ½vᵀMv (lumped or consistent) exactly."""
import numpy as np
import pytest

from cosserat.material import make_material


def _mean(f, a, b):
    """Exact average over [a, b] of the polynomial f(x) = sum c_k x^k (coefficients c)."""
    P = np.polynomial.Polynomial(f).integ()
    return (P(b) - P(a)) / (b - a)


def _expected(f, length):
    edges = np.append(np.arange(int(np.ceil(length - 1e-9))), length)
    return np.array([_mean(f, a, b) for a, b in zip(edges[:-1], edges[1:])])


def _fields(order, theta_dg):
    fx = [0.3, -0.2, 0.05] if order == 2 else [0.3, -0.2]  # ux(x): degree ≤ order
    fy = [1.0, 0.1]
    # θ: P0 for a discontinuous P1 theta element (constant), DG-P1 or continuous: linear
    ft = [0.01] if (theta_dg and order == 1) else [0.01, 0.002]
    return fx, fy, ft


MATS = {"reduced": make_material(C11=1.0, G=0.4, alpha=0.05, rho=1.2, J=0.1),
        "couple-stress": make_material(C11=1.0, G=0.4, alpha=0.05, rho=1.2, J=0.1, gamma=0.02)}


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("mat", list(MATS))
def test_1d_slice_means_and_energy_sums(order, mat):
    from cosserat.fem1d import Model1D

    m = Model1D(MATS[mat], 6.5, order=order, n_per_slice=4, height=2.0)
    A = m.A
    fx, fy, ft = _fields(order, A.theta_dg)
    P = np.polynomial.polynomial.polyval
    u = np.zeros(m.N)
    xu, xt = A.bu.doflocs[0], A.bt.doflocs[0]
    u[A.off["ux"]:A.off["ux"] + A.bu.N] = P(xu, fx)
    u[A.off["uy"]:A.off["uy"] + A.bu.N] = P(xu, fy)
    u[A.off["theta"]:] = P(xt, ft)
    _check(m, u, fx, fy, ft)


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("shape", ["tri", "quad"])
@pytest.mark.parametrize("mat", list(MATS))
def test_2d_slice_means_and_energy_sums(order, shape, mat):
    from cosserat.fem2d import Model2D

    m = Model2D(MATS[mat], 6.5, 1.5, order=order, n_per_slice=2, ny=3, shape=shape)
    fx, fy, ft = _fields(order, m.theta == "dg")
    P = np.polynomial.polynomial.polyval
    full = np.zeros(m.Nf)
    sx, sy = m.bu.split_indices()
    full[sx] = P(m.bu.doflocs[0, sx], fx)
    full[sy] = P(m.bu.doflocs[0, sy], fy)
    full[m.bu.N:] = P(m.bt.doflocs[0], ft)
    # fields uniform in y are periodic: the reduced state is the full one on the kept dofs
    u = (m.T.T @ full) / np.asarray(m.T.sum(axis=0)).ravel()
    assert np.allclose(m.T @ u, full, rtol=0, atol=1e-14)
    _check(m, u, fx, fy, ft)


def _check(m, u, fx, fy, ft):
    rng = np.random.default_rng(7)
    for lumped in (True, False):
        rec = m.recorder(lumped=lumped)
        ux, uy, th = rec.fields(u)
        assert len(ux) == m.n_slices == 7
        for got, f in ((ux, fx), (uy, fy), (th, ft)):
            assert np.allclose(got, _expected(f, m.length), rtol=0, atol=1e-13), (got, _expected(f, m.length))
        w, v = rng.standard_normal(m.N), rng.standard_normal(m.N)
        e = rec.elastic(w)
        assert e.shape == (7,) and np.isclose(e.sum(), 0.5 * w @ (m.K @ w), rtol=1e-12, atol=0)
        k = rec.kinetic(v)
        M = m.M_lumped if lumped else m.M
        assert np.isclose(k.sum(), 0.5 * v @ (M @ v), rtol=1e-12, atol=0)
        assert np.all(k >= 0)
    return rng


def test_1d_motion_inside_one_slice_has_its_energy_there():
    """The slices do not overlap: a velocity on the u_x dofs strictly inside slice 2 (their
    basis functions live in its elements) gives kinetic energy to slice 2 only."""
    from cosserat.fem1d import Model1D

    m = Model1D(MATS["reduced"], 6.5, order=2, n_per_slice=4)
    x = m.A.bu.doflocs[0]
    v = np.zeros(m.N)
    inside = np.nonzero((x > 2 + 1e-9) & (x < 3 - 1e-9))[0]
    v[m.A.off["ux"] + inside] = 1.0
    for lumped in (True, False):
        k = m.recorder(lumped=lumped).kinetic(v)
        assert k[2] > 0 and np.all(k[np.arange(7) != 2] == 0), (lumped, k)
