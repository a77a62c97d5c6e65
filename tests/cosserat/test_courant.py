"""The explicit scheme at the step of what the drive reaches: a 1D P drive (beta = 0) moves u_x
only, stepped at Courant 1 it is d'Alembert's solution on the grid (exact at any element size);
the short last element column keeps the interior's stability limit (eigenvalues); the recorded
total is the scheme's exact invariant; a uniform 2D medium on elements 1 d_max high is the
1D medium."""
import math

import numpy as np
import pytest

from cosserat.fem1d import Model1D
from cosserat.material import make_material, seed_material
from cosserat.timestep import cfl_limit
from cosserat.waves import build_model, courant_exact, default_resolution, inert_dofs, run_waves
from powderwaves.drive import sine_drive
from powderwaves.observables import energy_drift, tof_velocity

MAT = seed_material()


def _free(model, pol, inert=True):
    dd = model.drive_dofs[pol]
    fixed = np.concatenate([model.drive_dofs["S" if pol == "P" else "P"], model.fixed_dofs])
    if inert:
        fixed = np.concatenate([fixed, inert_dofs(model.K, dd, fixed)])
    return np.setdiff1d(np.arange(model.N), np.concatenate([dd, fixed]))


def test_inert_dofs_are_what_the_coupling_leaves_out():
    m = Model1D(MAT, 12.0, order=1, n_per_slice=2, height=1.0)
    A = m.A
    free = _free(m, "P")
    assert np.all(free < A.off["uy"])  # P, beta = 0: u_x alone
    assert _free(m, "S").size == _free(m, "S", inert=False).size - (A.bu.N - 2)  # S: u_x is left out
    coupled = make_material(MAT.C11, MAT.G, MAT.alpha, MAT.rho, MAT.J, beta=0.05)
    mc = Model1D(coupled, 12.0, order=1, n_per_slice=2, height=1.0)
    assert _free(mc, "P").size == _free(mc, "P", inert=False).size  # beta couples u_x to theta
    assert not courant_exact(coupled, "P", 1, 1) and courant_exact(MAT, "P", 1, 1)
    assert not courant_exact(MAT, "S", 1, 1) and not courant_exact(MAT, "P", 2, 1)


@pytest.mark.parametrize("length, nps", [(30.0, 1), (30.0, 2), (30.37, 1)])
def test_courant_one_is_dalembert_on_the_grid(length, nps):
    """Slice means of u_x equal the exact d'Alembert solution g(t - x/C_p) - g(t - (2L - x)/C_p)
    + g(t - (2L + x)/C_p) (walls fixed after the drive) averaged over each slice as the P1 field
    is (trapezoid of the nodal values)
    to round-off, before the front reaches a short last column (L = 30.37) and, on a whole
    number of elements, also after the reflection."""
    A, w = 1e-3, 0.3
    m = Model1D(MAT, length, order=1, n_per_slice=nps, height=1.0)
    run, info = run_waves(m, "P", w, amplitude=A, t_end=2.5 * length / MAT.Cp, dt_out=0.01)
    c, h = MAT.Cp, m.h
    assert info["courant_exact"] and info["dt"] == pytest.approx(h / c, rel=1e-14)
    assert info["dt"] <= info["dt_crit"] and not info["blew_up"]
    g = np.vectorize(lambda t: sine_drive(t, A, w))
    x_full = math.floor(length + 1e-9)
    t = run.time[:, None]
    s = np.arange(x_full)[None, :]
    sub = np.arange(nps + 1)[None, None, :] / nps  # nodes of each slice
    xn = s[..., None] + sub
    tt = t[..., None]
    # the front, its reflection at the fixed far wall and that one's at the (resting) driven wall
    u = g(tt - xn / c) - g(tt - (2 * length - xn) / c) + g(tt - (2 * length + xn) / c)
    exact = (u[..., 1:] + u[..., :-1]).mean(axis=-1) / 2  # mean of the P1 field over the slice
    upto = run.time < (x_full - 1) / c if length != x_full else run.time <= run.time[-1]
    err = np.max(np.abs(run.ux[upto][:, :x_full] - exact[upto]))
    assert err < 1e-12 * A, err
    assert tof_velocity(run, rel=0.3, x_max=x_full - 5) == pytest.approx(c, rel=1e-12)


@pytest.mark.parametrize("w", [0.05, 0.3, 0.7])
def test_short_column_keeps_the_interior_limit(w):
    """Eigenvalues (dense): with the short column's masses raised the P limit is the uniform
    mesh's, >= h/C_p (without them it falls as the column narrows), and the coupled S limit is
    that of the same mesh without the short column within 1 %."""
    from cosserat.timestep import _symmetric_factor

    for nps in (1, 2):
        m = Model1D(MAT, 20.0 + w, order=1, n_per_slice=nps, height=1.0)
        free = _free(m, "P")
        dtc = cfl_limit(m.K, m.M_lumped_inv, free)
        assert dtc >= m.h / MAT.Cp * (1 - 1e-12)
        if w < 0.1:  # a narrow column would set the step: 0.32 (nps 1), 0.45 (nps 2) of h/C_p
            raw = m.A.lumped_inverse()  # the masses before the raise
            assert cfl_limit(m.K, raw, free) < 0.8 * m.h / MAT.Cp
        ref = Model1D(MAT, 20.0, order=1, n_per_slice=nps, height=1.0)
        dS, dref = cfl_limit(m.K, m.M_lumped_inv, _free(m, "S")), cfl_limit(ref.K, ref.M_lumped_inv, _free(ref, "S"))
        assert dS == pytest.approx(dref, rel=0.01)
        F = _symmetric_factor(m.M_lumped_inv[free][:, free])
        lam = np.linalg.eigvalsh((F.T @ m.K[free][:, free] @ F).toarray())
        assert lam[-1] * (m.h / MAT.Cp) ** 2 <= 4 * (1 + 1e-12)  # the Courant-1 step is stable


@pytest.mark.parametrize("pol", ["P", "S"])
def test_recorded_total_is_the_exact_invariant(pol):
    """After the drive the recorded total (the scheme's invariant) is constant to round-off, at
    Courant 1 (P) and at 0.9 of the coupled limit (S); the slice energies, with the centred
    velocity, sum to it within O((omega dt)^2)."""
    m = Model1D(MAT, 25.37, order=1, n_per_slice=2, height=1.0)
    run, info = run_waves(m, pol, 0.4, t_end=120.0)
    assert energy_drift(run) < 1e-10
    after = run.time > run.drive_duration
    tot = run.kinetic.sum(axis=1) + run.elastic.sum(axis=1)
    assert np.max(np.abs(tot[after] / run.total[after] - 1)) < 0.05


def test_default_resolution_and_2d_mesh_follow_what_the_run_needs():
    # exact arrivals: no floor, the dispersion rule alone (1, 2, 4, 8 at 0.05 ... 0.5 omega*)
    assert [default_resolution(MAT, w, 1, polarization="P") for w in (0.05, 0.1, 0.25, 0.5)] == [1, 2, 4, 8]
    assert default_resolution(MAT, 0.25, 1, polarization="S") == default_resolution(MAT, 0.25, 1) == 4
    assert default_resolution(MAT, 0.25, 1, polarization="P", dim=2) == 4
    m = build_model(MAT, 12.0, 6.0, 0.25, dim=2, polarization="P")
    assert m.ny == 6 and m.n_per_slice == 4  # uniform medium: elements 1 d_max high
    from cosserat.waves import default_ny

    assert default_ny(6.0, 4, grid={"x": None}) == 24  # a moduli field: square elements


def test_uniform_2d_on_tall_elements_equals_1d():
    """A uniform medium on the default 2D mesh (h_y = 1 d_max, h_x = 1/4) equals the 1D model
    to round-off (S drive: u_y and theta coupled) at the same step."""
    L, H = 20.0, 4.0
    m2 = build_model(MAT, L, H, 0.3, dim=2, polarization="S")
    r2, i2 = run_waves(m2, "S", 0.3, t_end=30.0)
    m1 = Model1D(MAT, L, order=1, n_per_slice=m2.n_per_slice, height=H)
    r1, _ = run_waves(m1, "S", 0.3, t_end=30.0, dt=i2["dt_requested"])
    for name in ("uy", "theta", "kinetic", "elastic"):
        a, b = getattr(r1, name), getattr(r2, name)
        assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(a)), name
