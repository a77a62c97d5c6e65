"""Time stepping: the CFL limit is sharp (just above blows up / is refused, just below is
stable), Newmark is stable at any step with the known (ω dt)²/12 period error, energy is
conserved after the drive ends."""
import math

import numpy as np
import pytest

from powderwaves.errors import InputError
from powderwaves.observables import energy_drift
from cosserat.fem1d import Model1D
from cosserat.material import seed_material
from cosserat.timestep import Drive, cfl_limit, newmark
from cosserat.waves import run_waves


@pytest.fixture(scope="module")
def model():
    return Model1D(seed_material(), 30.0, order=1, n_per_slice=4, height=1.0)


@pytest.mark.parametrize("order", [1, 2])
def test_cfl_limit_matches_dense_eigenvalues(order):
    # > 400 dofs: the banded (reverse Cuthill-McKee + LAPACK) path, checked against dense
    model = Model1D(seed_material(), 30.0, order=order, n_per_slice=8 // order, height=1.0)
    assert model.N > 400
    pres = np.concatenate([model.drive_dofs["P"], model.drive_dofs["S"], model.fixed_dofs])
    free = np.setdiff1d(np.arange(model.N), pres)
    dtc = cfl_limit(model.K, model.M_lumped_inv, free)
    A = (model.M_lumped_inv @ model.K).toarray()[np.ix_(free, free)]
    wmax = math.sqrt(np.max(np.real(np.linalg.eigvals(A))))
    assert dtc == pytest.approx(2 / wmax, rel=1e-8)


def test_explicit_step_above_cfl_refused_or_blows_up(model):
    # (the highest mode of this mesh is longitudinal: drive P so that it is excited)
    run, info = run_waves(model, "P", 0.5, t_end=2.0)
    dtc = info["dt_crit"]
    with pytest.raises(InputError, match="CFL limit"):
        run_waves(model, "P", 0.5, dt=1.02 * dtc, t_end=30.0)
    run, info = run_waves(model, "P", 0.5, dt=1.02 * dtc, t_end=400.0, force=True)
    assert info["blew_up"] and info["blowup_time"] < 400.0
    # just below: bounded, and energy after the drive conserved to O((w dt)^2)
    run, info = run_waves(model, "P", 0.5, dt=0.98 * dtc, t_end=400.0, dt_out=1.0)
    assert not info["blew_up"]
    assert np.max(np.abs(run.ux)) < 2.5 * run.amplitude
    assert energy_drift(run) < 0.05


@pytest.mark.parametrize("scheme, tol", [("explicit", 1e-10), ("newmark", 1e-9)])
def test_energy_conserved_after_drive(model, scheme, tol):
    """The explicit total is the exact invariant of central differences (docstring of
    cosserat.timestep), Newmark's energy is exactly conserved for the free linear system."""
    run, info = run_waves(model, "P", 0.2, scheme=scheme, dt=0.2 if scheme == "newmark" else None, t_end=60.0)
    assert info["t_end"] > run.drive_duration
    d = energy_drift(run)
    assert d < tol, d
    assert run.total_energy[-1] > 0


def test_newmark_stable_at_large_steps(model):
    run, info = run_waves(model, "S", 0.05, t_end=60.0)
    dtc = info["dt_crit"]
    ref, _ = run_waves(model, "S", 0.05, scheme="newmark", dt=0.5, t_end=300.0)
    run, info = run_waves(model, "S", 0.05, scheme="newmark", dt=20 * dtc, t_end=300.0)
    assert not info["blew_up"] and info["dt"] > 10 * dtc
    # bounded (the 50 d_max long pulse reflects on the fixed end of this short sample: up to 2A)
    assert np.max(np.abs(run.uy)) == pytest.approx(np.max(np.abs(ref.uy)), rel=0.05)
    assert energy_drift(run) < 1e-9


def test_newmark_period_error_law():
    """timestep.newmark on a 2-dof system: dof 0 is the driven wall, dof 1 an oscillator
    of frequency w0 coupled to it. After the one-period drive dof 1 oscillates freely; its
    period from zero crossings has the average-acceleration elongation
    (w0 dt)^2/12 (+O(dt^4)), exactly 2 pi / ((2/dt) arctan(w0 dt/2)); x4 per halving."""
    import scipy.sparse as sp

    w0 = 2.0
    K = sp.csr_matrix([[1.0, -0.5], [-0.5, w0 * w0]])
    M = sp.identity(2, format="csr")
    errs = []
    for dt in (0.2, 0.1, 0.05):
        drive = Drive(omega=1.0, amplitude=1.0)
        ts, us = [], []
        newmark(K, M, np.array([0]), np.array([], int), drive, dt, 60.0,
                lambda t, u, v: (ts.append(t), us.append(u[1])))
        ts, us = np.array(ts), np.array(us)
        sel = ts > drive.duration + dt
        ts, us = ts[sel], us[sel]
        i = np.where(np.sign(us[1:]) != np.sign(us[:-1]))[0]
        tz = ts[i] - us[i] * (ts[i + 1] - ts[i]) / (us[i + 1] - us[i])
        period = 2 * np.mean(np.diff(tz))
        assert period == pytest.approx(2 * np.pi / (2 / dt * np.arctan(w0 * dt / 2)), rel=2e-3)
        errs.append(period / (2 * np.pi / w0) - 1)
        assert errs[-1] == pytest.approx((w0 * dt) ** 2 / 12, rel=0.1)
    assert errs[0] / errs[1] == pytest.approx(4, rel=0.05)


def test_newmark_matches_explicit_at_small_steps(model):
    """Explicit (lumped) and Newmark with the same lumped mass integrate the same
    semi-discrete system: their difference is the time discretization and falls when
    the explicit step halves (measured ratio ~2.3 rather than the smooth-forcing 4: the
    drive's velocity jumps at t = 0 and 2 pi/omega are not resolved by either scheme)."""
    r2, i2 = run_waves(model, "S", 0.3, scheme="newmark", dt=0.01, t_end=40.0, dt_out=0.05, mass="lumped")
    errs = []
    for f in (0.8, 0.4):
        dtc = i2["dt_crit"]
        r1, i1 = run_waves(model, "S", 0.3, scheme="explicit", dt=f * dtc, t_end=40.0, dt_out=0.05)
        u2 = np.stack([np.interp(r1.time, r2.time, r2.uy[:, s]) for s in range(r2.uy.shape[1])], axis=1)
        sel = r1.time <= r2.time[-1]
        errs.append(np.max(np.abs(r1.uy[sel] - u2[sel])) / np.max(np.abs(u2[sel])))
    assert errs[0] < 0.03 and errs[0] / errs[1] > 1.8, errs


def test_drive_matches_dem_definition():
    d = Drive(omega=0.5, amplitude=2e-3)
    t = np.linspace(0, 30, 301)
    u = d.value(t)
    assert np.allclose(u[t <= 4 * np.pi], 2e-3 * np.sin(0.5 * t[t <= 4 * np.pi]))
    assert np.all(u[t > 4 * np.pi + 1e-9] == 0)
    eps = 1e-6
    assert np.allclose(d.velocity(t[1:-1]), (d.value(t[1:-1] + eps) - d.value(t[1:-1] - eps)) / (2 * eps),
                       atol=1e-8)


def test_2d_cfl_bound_is_safe_and_exact_limit_enforced():
    from cosserat.fem2d import Model2D
    from cosserat.timestep import cfl_bound

    m2 = Model2D(seed_material(), 8.0, 2.0, n_per_slice=2, ny=4)
    pres = np.concatenate([m2.drive_dofs["P"], m2.drive_dofs["S"], m2.fixed_dofs])
    free = np.setdiff1d(np.arange(m2.N), pres)
    exact = cfl_limit(m2.K, m2.M_lumped_inv, free)
    bound = cfl_bound(m2.K, m2.M_lumped_inv, free)
    assert 0.5 * exact < bound <= exact
    with pytest.raises(InputError, match="CFL limit"):
        run_waves(m2, "P", 0.5, dt=1.02 * exact, t_end=10.0)
    run, info = run_waves(m2, "P", 0.5, dt=0.98 * exact, t_end=100.0)
    assert info["dt_crit"] == pytest.approx(exact) and not info["blew_up"]


def _compare_compiled(model, pol, every=3, t_end=30.0):
    from cosserat.slices import FrameBuffer
    from cosserat.timestep import central_difference, central_difference_reference

    dd = model.drive_dofs[pol]
    fixed = np.concatenate([model.drive_dofs["S" if pol == "P" else "P"], model.fixed_dofs])
    free = np.setdiff1d(np.arange(model.N), np.concatenate([dd, fixed]))
    dtc = cfl_limit(model.K, model.M_lumped_inv, free)
    drive = Drive(0.5, 1e-3)
    rec = model.recorder(lumped=True)
    buf = FrameBuffer(rec)
    r0 = central_difference_reference(model.K, model.M_lumped_inv, dd, fixed, drive, 0.9 * dtc, t_end, buf,
                                      record_every=every, dt_crit=dtc)
    out = {}
    for par in (False, True):
        r1, rc = central_difference(model.K, model.M_lumped_inv, dd, fixed, drive, 0.9 * dtc, t_end, rec,
                                    record_every=every, dt_crit=dtc, parallel=par)
        out[par] = rc.arrays()
        assert r1.steps == r0.steps and not r1.blew_up
    a = buf.arrays()
    disp = max(np.max(np.abs(a["ux"])), np.max(np.abs(a["uy"])))
    for k in a:
        # a P drive leaves u_y and theta at round-off: those are compared on the displacement scale
        scale = disp if k in ("ux", "uy", "theta") else np.max(np.abs(a[k]))
        assert np.max(np.abs(a[k] - out[False][k])) <= 1e-12 * scale, k
        assert np.array_equal(out[False][k], out[True][k]), k  # row-parallel: the same arithmetic per row


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("pol", ["P", "S"])
def test_compiled_stepping_equals_python_loop_1d(order, pol):
    _compare_compiled(Model1D(seed_material(), 15.0, order=order, n_per_slice=4 // order, height=2.0), pol)


@pytest.mark.parametrize("order, shape", [(1, "tri"), (1, "quad"), (2, "tri")])
def test_compiled_stepping_equals_python_loop_2d(order, shape):
    from cosserat.fem2d import Model2D

    m2 = Model2D(seed_material(), 6.0, 2.0, order=order, n_per_slice=2, ny=3, shape=shape)
    _compare_compiled(m2, "S", every=2, t_end=20.0)
    _compare_compiled(m2, "P", every=1, t_end=10.0)


def _chain(n=10, h=1.0, c=1.0):
    """A P1 bar of n elements: stiffness c²/h tridiag(−1, 2, −1), consistent mass h/6 tridiag(1, 4, 1)
    (dof 0 the driven wall, dof n fixed)."""
    import scipy.sparse as sp

    main = np.full(n + 1, 2.0)
    main[[0, -1]] = 1.0
    off = np.ones(n)
    K = sp.diags([-off, main, -off], [-1, 0, 1]) * (c * c / h)
    M = sp.diags([off, 2 * main, off], [-1, 0, 1]) * (h / 6)
    return K.tocsr(), M.tocsr()


def _consistent_newmark_error(drive, steps_per_drive):
    """Largest error of Newmark's free displacements (and velocities) on :func:`_chain` against
    ``solve_ivp`` of the same semi-discrete system in w = u_I + B u_D (the test below)."""
    from scipy.integrate import solve_ivp

    K, M = _chain()
    n = K.shape[0] - 1
    free = np.arange(1, n)
    dt = drive.duration / steps_per_drive  # the wall stops on a step
    ts, us, vs = [], [], []
    newmark(K, M, np.array([0]), np.array([n]), drive, dt, 1.6 * drive.duration,
            lambda t, u, v: (ts.append(t), us.append(u.copy()), vs.append(v.copy())),
            record_every=steps_per_drive // 100)
    ts, us, vs = np.array(ts), np.array(us)[:, free], np.array(vs)[:, free]
    Kd, Md = K.toarray(), M.toarray()
    MII, KII = Md[np.ix_(free, free)], Kd[np.ix_(free, free)]
    B = np.linalg.solve(MII, Md[free, 0])
    A_w = np.linalg.solve(MII, KII)
    b_w = np.linalg.solve(MII, KII @ B - Kd[free, 0])  # ẅ = −M_II⁻¹K_II w + M_II⁻¹(K_II B − K_ID) u_D
    m = free.size

    def rhs(t, y):
        return np.concatenate([y[m:], -A_w @ y[:m] + b_w * float(drive.value(t))])

    T = drive.duration
    s1 = solve_ivp(rhs, (0, T), np.zeros(2 * m), rtol=1e-11, atol=1e-13, dense_output=True, method="DOP853")
    s2 = solve_ivp(rhs, (T, ts[-1]), s1.y[:, -1], rtol=1e-11, atol=1e-13, dense_output=True, method="DOP853")
    y = np.array([s1.sol(t) if t <= T else s2.sol(t) for t in ts])
    u_ref = y[:, :m] - B[None, :] * drive.value(ts)[:, None]
    v_ref = y[:, m:] - B[None, :] * drive.velocity(ts)[:, None]
    away = np.abs(ts - T) > 1.5 * dt  # the velocity jumps at the wall's stop
    return np.max(np.abs(us - u_ref)), np.max(np.abs(vs[away] - v_ref[away])), np.max(np.abs(u_ref))


@pytest.mark.parametrize("omega, cycles", [(0.5, 1.0), (0.8, 1.5)])
def test_newmark_with_a_consistent_mass_moves_the_free_dofs_with_the_walls_inertia(omega, cycles):
    """Newmark with a consistent mass (M_ID ≠ 0: the wall's own acceleration pushes its
    neighbour, and its velocity jumps at the start and the end of the drive are impulses) against
    an independent integration of the same semi-discrete system M_II ü_I = −K_II u_I − K_ID u_D −
    M_ID ü_D. In w = u_I + B u_D, B = M_II⁻¹ M_ID, it reads M_II ẅ = −K_II u_I − K_ID u_D: no ü_D
    and no impulse, w starts from rest (u_D(0) = 0, and the impulse makes ẇ(0⁺) = 0) and stays C¹
    through the wall's stop; ``solve_ivp`` (rtol 1e-11) integrates it. Newmark's error is then
    second order in Δt (the period error (ωΔt)²/12 accumulated by the mesh's highest modes):
    measured 6.3e-5 and 1.6e-5 of the amplitude at 2000 and 4000 steps per drive (ω = 0.5; 1.0e-4
    and 2.5e-5 at ω = 0.8).
    Leaving out M_ID (the wall's inertia) moves the first free dof by ~B·A ≈ A/4."""
    drive = Drive(omega=omega, amplitude=1.0, cycles=cycles)
    e1, ev1, size = _consistent_newmark_error(drive, 2000)
    e2, ev2, _ = _consistent_newmark_error(drive, 4000)
    assert size > 0.3  # the pulse crossed the bar
    assert e2 < 5e-5 and ev2 < 5e-5 * omega * 4, (e2, ev2)
    assert e1 / e2 == pytest.approx(4.0, rel=0.15), (e1, e2)


def test_compiled_blowup_is_reported_at_the_step_the_reference_reports():
    """A forced step 5 % above the CFL limit grows the highest mode by |z| ≈ 1.9 per step
    (module doc: z² − (2 − ω²Δt²) z + 1 = 0 at ωΔt = 2.1). Both implementations stop at the
    first recorded state with max|u| > 10⁴ × the drive amplitude: the same step, and the state
    before it is still below that bound."""
    from cosserat.timestep import central_difference, central_difference_reference

    model = Model1D(seed_material(), 15.0, order=1, n_per_slice=4, height=2.0)
    dd = model.drive_dofs["P"]
    fixed = np.concatenate([model.drive_dofs["S"], model.fixed_dofs])
    free = np.setdiff1d(np.arange(model.N), np.concatenate([dd, fixed]))
    dtc = cfl_limit(model.K, model.M_lumped_inv, free)
    drive = Drive(0.5, 1e-3)
    umax = []
    r0 = central_difference_reference(model.K, model.M_lumped_inv, dd, fixed, drive, 1.05 * dtc, 400.0,
                                      lambda t, u, v, E: umax.append(np.max(np.abs(u))), dt_crit=dtc, force=True)
    r1, _ = central_difference(model.K, model.M_lumped_inv, dd, fixed, drive, 1.05 * dtc, 400.0,
                               model.recorder(lumped=True), dt_crit=dtc, force=True, parallel=False)
    assert r0.blew_up and r1.blew_up
    assert r1.steps == r0.steps and r1.blowup_time == r0.blowup_time
    assert umax[-1] > 1e4 * 1e-3 >= umax[-2]


class _Count:
    def __init__(self):
        self.n = 0

    def update(self, k):
        self.n += k


def test_step_count_and_progress_match_the_steps_taken():
    """Each step advances the progress report by one; a run that ends at t = 0 takes none."""
    import scipy.sparse as sp
    from cosserat.timestep import central_difference_reference

    K = sp.csr_matrix([[1.0, -0.5], [-0.5, 4.0]])
    M = sp.identity(2, format="csr")
    drive = Drive(omega=1.0, amplitude=1.0)
    for t_end, n in ((1.0, 10), (0.0, 0)):
        p = _Count()
        res = newmark(K, M, np.array([0]), np.array([], int), drive, 0.1, t_end, lambda t, u, v: None,
                      progress=p)
        assert res.steps == p.n == n, (t_end, res.steps, p.n)
        p = _Count()
        res = central_difference_reference(K, M, np.array([0]), np.array([], int), drive, 0.1, t_end,
                                           lambda t, u, v, E: None, progress=p)
        assert res.steps == p.n == n, (t_end, res.steps, p.n)
