"""Wall-driven waves on the continuum: time of flight, the exact half-space solution,
band-gap evanescence, 2D = 1D, space-varying moduli, output layout."""
import numpy as np
import pytest

from powderwaves.observables import energy_drift, summarize, tof_velocity
from powderwaves.wavefile import read_waves, write_waves
from cosserat.dispersion import decay_rate, semi_infinite_response
from cosserat.fem1d import Model1D
from cosserat.fem2d import Model2D
from cosserat.material import seed_material
from cosserat.timestep import Drive
from cosserat.waves import run_waves

MAT = seed_material()


@pytest.mark.parametrize("omega", [0.05, 0.2])
def test_time_of_flight_P_equals_Cp(omega):
    """The longitudinal wave is non-dispersive (beta = 0): TOF = C_p within 1 %."""
    mod = Model1D(MAT, 85.0, order=1, n_per_slice=4, height=42.5)
    run, info = run_waves(mod, "P", omega)
    assert tof_velocity(run) == pytest.approx(MAT.Cp, rel=0.01)


def test_time_of_flight_S_equals_Cs_at_low_omega():
    """At omega = 0.02 the 1 % threshold arrival is within 1 % of C_s. (It drifts up with
    omega, +1.2 % at 0.05, +1.9 % at 0.2: the front of the pulse is shaped by the
    dispersion of the acoustic branch; the exact half-space solution shows the same,
    see the next test.)"""
    mod = Model1D(MAT, 85.0, order=1, n_per_slice=4, height=42.5)
    run, info = run_waves(mod, "S", 0.02, scheme="newmark", dt=0.1, t_end=85 / MAT.Cs * 0.95)
    assert tof_velocity(run) == pytest.approx(MAT.Cs, rel=0.01)


@pytest.mark.parametrize("omega", [0.05, 0.3])
def test_fe_matches_exact_half_space_solution(omega):
    """Independent check of the whole time-domain chain: the FE slice fields equal the
    Fourier synthesis of the exact plane-wave response (same drive), and both give the
    same time of flight with powderwaves.observables."""
    mod = Model1D(MAT, 60.0, order=2, n_per_slice=8, height=1.0)
    t_end = 60 / MAT.front_speed
    run, info = run_waves(mod, "S", omega, scheme="newmark", dt=0.02, t_end=t_end, dt_out=0.1)
    d = Drive(omega, run.amplitude)
    # exact slice means: 4-point Gauss-Legendre average over each slice [j, j+1]
    g, wg = np.polynomial.legendre.leggauss(4)
    xs = (run.x[:, None] + 0.5 * g[None, :]).ravel()
    t, u = semi_infinite_response(MAT, "S", d.value, xs, t_end, dt=0.02)
    u = (u.reshape(len(t), run.x.size, 4) * (0.5 * wg)).sum(axis=2)
    ue = np.stack([np.interp(run.time, t, u[:, s]) for s in range(u.shape[1])], axis=1)
    err = np.max(np.abs(ue - run.uy)) / run.amplitude
    assert err < 0.01, err
    from dataclasses import replace

    ex = replace(run, uy=ue)
    assert tof_velocity(run) == pytest.approx(tof_velocity(ex), rel=3e-3)


@pytest.mark.parametrize("frac", [0.9, 0.95])
def test_band_gap_drive_is_evanescent_with_analytic_decay(frac):
    """A steady transverse drive at omega inside the gap (sin^2 ramp over 40 periods, then
    100 periods steady) gives slice amplitudes (lock-in at omega) decaying as
    exp(-kappa x) with kappa = Im k of the analytic dispersion within 5 %."""
    w = frac * MAT.omega0
    kap = decay_rate(MAT, w)
    mod = Model1D(MAT, 20.0, order=2, n_per_slice=8, height=1.0)
    ramp, n = 40, 140
    T = 2 * np.pi / w
    run, info = run_waves(mod, "S", w, cycles=n, ramp_cycles=ramp, t_end=n * T, dt_out=T / 16)
    sel = run.time > (ramp + 5) * T
    ph = np.exp(-1j * w * run.time[sel]) * np.hanning(sel.sum())
    amp = np.abs(ph @ run.uy[sel])
    # slice means of exp(-kappa x) over [j, j+1] have ratio exp(-kappa) exactly
    j = np.where(amp > 1e-4 * amp[0])[0]
    j = j[j == np.arange(j.size)][:5]
    slope = -np.polyfit(run.x[j], np.log(amp[j]), 1)[0]
    assert slope == pytest.approx(kap, rel=0.05), (slope, kap)
    # and no energy leaves: the far slices stay quiet
    assert amp[-1] < 1e-5 * amp[0]


def test_2d_homogeneous_equals_1d():
    L, H = 30.0, 2.0
    for shape in ("tri", "quad"):
        m2 = Model2D(MAT, L, H, order=1, n_per_slice=4, ny=3, shape=shape)
        r2, i2 = run_waves(m2, "S", 0.2, t_end=40.0)
        m1 = Model1D(MAT, L, order=1, n_per_slice=4, height=H)
        r1, i1 = run_waves(m1, "S", 0.2, t_end=40.0, dt=i2["dt_requested"])
        for name in ("uy", "theta", "kinetic", "elastic"):
            a, b = getattr(r1, name), getattr(r2, name)
            assert np.max(np.abs(a - b)) < 0.01 * np.max(np.abs(a)), (shape, name)
        assert tof_velocity(r2) == pytest.approx(tof_velocity(r1), rel=0.01)
        assert np.all(np.abs(r2.ux) < 1e-12)  # no spurious P motion from the y-periodicity


def test_2d_p2_and_newmark_equal_1d():
    L, H = 20.0, 1.0
    m2 = Model2D(MAT, L, H, order=2, n_per_slice=2, ny=2)
    m1 = Model1D(MAT, L, order=2, n_per_slice=2, height=H)
    r2, _ = run_waves(m2, "P", 0.3, scheme="newmark", dt=0.1, t_end=25.0)
    r1, _ = run_waves(m1, "P", 0.3, scheme="newmark", dt=0.1, t_end=25.0)
    assert np.max(np.abs(r1.ux - r2.ux)) < 0.01 * np.max(np.abs(r1.ux))


def test_2d_space_varying_moduli():
    L, H = 20.0, 4.0
    x = np.linspace(0, L, 11)
    y = np.linspace(0, H, 5)
    X, Y = np.meshgrid(x, y, indexing="ij")
    const = {k: np.full(X.shape, getattr(MAT, k)) for k in ("C11", "G", "alpha", "rho", "J")}
    grid = {"x": x, "y": y, **const}
    hom = Model2D(MAT, L, H, n_per_slice=2, ny=8)
    gm = Model2D(MAT, L, H, n_per_slice=2, ny=8, grid=grid)
    assert abs(hom.K - gm.K).max() < 1e-12 and abs(hom.M - gm.M).max() < 1e-12
    # a stiffer upper half (shear modulus x 2 for y > H/2): the S front arrives earlier,
    # energy is still conserved after the drive
    var = dict(grid, G=np.where(Y > H / 2, 2 * MAT.G, MAT.G))
    hm = Model2D(MAT, L, H, n_per_slice=2, ny=8, grid=var)
    r0, _ = run_waves(hom, "S", 0.3, t_end=45.0)
    r1, _ = run_waves(hm, "S", 0.3, t_end=45.0)
    assert tof_velocity(r1) > 1.05 * tof_velocity(r0)
    assert energy_drift(r1) < 5e-3
    bad = dict(grid, C11=np.where(X > 10, 0.1, MAT.C11))
    from powderwaves.errors import InputError
    from cosserat.fem2d import validate_grid

    with pytest.raises(InputError, match="not positive definite"):
        validate_grid(bad)


def test_waves_file_layout_and_summary(tmp_path):
    mod = Model1D(MAT, 20.0, order=1, n_per_slice=4, height=2.0)
    run, info = run_waves(mod, "S", 0.5, t_end=30.0)
    assert np.allclose(run.x, np.arange(20) + 0.5)
    assert run.ux.shape == run.uy.shape == run.theta.shape == run.kinetic.shape == (run.time.size, 20)
    p = tmp_path / "w.h5"
    write_waves(p, [run], model="cosserat-1d", config={"a": 1})
    attrs, runs = read_waves(p)
    assert attrs["model"] == "cosserat-1d" and runs[0].polarization == "S"
    s = summarize(runs[0])
    assert set(s) >= {"omega", "tof_velocity", "energy_velocity", "energy_fraction_near_wall", "energy_drift"}
    # a transverse wave carries a coherent rotation in quadrature with the displacement: for a
    # harmonic at ω below ω0, J θ̈ = −4α(θ − ½ ∂x u_y) gives θ = ∂x u_y/(2(1 − ω²/ω0²)) =
    # −∂t u_y/(2 C_s (1 − ω²/ω0²)), a phase of π/2 to u_y. On slices the one-period pulse has
    # fully crossed: θ uncorrelated with u_y (measured |corr| ≤ 3e-3), locked to ∂t u_y
    # (corr ≤ −0.989), with the harmonic's factor within 6 % (the pulse's spectrum, FE dispersion)
    pred = -1 / (2 * MAT.Cs * (1 - (0.5 / MAT.omega0) ** 2))
    for s in (2, 3, 4):
        u, th = run.uy[:, s], run.theta[:, s]
        ut = np.gradient(u, run.time)
        corr = lambda a, b: float(a @ b / np.linalg.norm(a) / np.linalg.norm(b))  # noqa: E731
        assert abs(corr(th, u)) < 0.02, (s, corr(th, u))
        assert corr(th, ut) < -0.98, (s, corr(th, ut))
        a = np.linalg.lstsq(np.stack([ut, u], 1), th, rcond=None)[0][0]
        assert a == pytest.approx(pred, rel=0.1), (s, a, pred)


def test_xdmf_export(tmp_path):
    import meshio

    m2 = Model2D(MAT, 10.0, 2.0, n_per_slice=2, ny=4)
    col = m2.xdmf_collector(max_frames=5)
    run, info = run_waves(m2, "S", 0.5, t_end=15.0, frames=col)
    path = str(tmp_path / "f.xdmf")
    m2.write_xdmf(path, col)
    with meshio.xdmf.TimeSeriesReader(path) as r:
        pts, cells = r.read_points_cells()
        assert pts.shape[0] == m2.mesh.p.shape[1]
        t, pd, cd = r.read_data(r.num_steps - 1)
        assert pd["u"].shape == (pts.shape[0], 3) and "theta" in cd
        assert 1 < r.num_steps <= 5


@pytest.mark.parametrize("extra", [{"beta": 0.1}, {"gamma": 0.02}])
def test_2d_equals_1d_with_coupling_and_couple_stress(extra):
    """The beta and gamma terms of the 2D forms reduce to the 1D ones for y-independent fields."""
    mat = seed_material(**extra)
    m1 = Model1D(mat, 12.0, order=1, n_per_slice=4, height=2.0)
    m2 = Model2D(mat, 12.0, 2.0, order=1, n_per_slice=4, ny=3)
    for pol in ("P", "S"):
        r1, _ = run_waves(m1, pol, 0.5, scheme="newmark", dt=0.05, t_end=15.0)
        r2, _ = run_waves(m2, pol, 0.5, scheme="newmark", dt=0.05, t_end=15.0)
        for name in ("ux", "uy", "theta", "kinetic", "elastic"):
            a, b = getattr(r1, name), getattr(r2, name)
            assert np.max(np.abs(a - b)) <= 1e-6 * max(np.max(np.abs(a)), 1e-3 * r1.amplitude), (pol, name)


def test_longitudinal_wave_carries_rotation_only_with_beta():
    """beta = 0: a P drive leaves theta and u_y exactly zero; beta != 0: the L wave carries a
    rotation (the volumetric-rotational coupling the seed's DEM L-waves suggest)."""
    for beta, expect in ((0.0, False), (0.1, True)):
        mod = Model1D(seed_material(beta=beta), 20.0, order=1, n_per_slice=4, height=1.0)
        run, _ = run_waves(mod, "P", 0.5, t_end=20.0)
        rot = np.max(np.abs(run.theta))
        assert (rot > 1e-3 * run.amplitude) == expect, rot
        if not expect:
            assert rot == 0.0 and np.max(np.abs(run.uy)) == 0.0


def test_drive_band_against_the_sampled_spectrum():
    """The band edge of drive_band (closed-form spectrum, Parseval total) equals the one of
    the FFT of the sampled wall velocity, zero-padded."""
    from cosserat.waves import drive_band

    w = 0.5
    dt = 2 * np.pi / w / 4000
    t = np.arange(0, 2 * np.pi / w, dt)
    v = np.zeros(2**22)
    v[:t.size] = w * np.cos(w * t)
    P = np.abs(np.fft.rfft(v)) ** 2
    W = 2 * np.pi * np.fft.rfftfreq(v.size, dt)
    c = np.cumsum(P) / np.sum(P)
    for f in (0.8, 0.9, 0.95):
        assert drive_band(w, f) == pytest.approx(W[np.searchsorted(c, f)], rel=0.01), f


@pytest.mark.parametrize("order", [1, 2])
def test_elements_per_wavelength_meets_the_accuracy(order):
    from cosserat.waves import _EPW, dispersion_error, elements_per_wavelength

    k = 2 * np.pi / 4.0
    n = elements_per_wavelength(MAT, order, k, 0.01)
    lam = 2 * np.pi / k
    assert dispersion_error(MAT, k, lam / n, order)[0] <= 0.01
    coarser = _EPW[np.searchsorted(_EPW, n) - 1]
    assert dispersion_error(MAT, k, lam / coarser, order)[0] > 0.01
    if order == 2:  # P2 needs well under half the elements of P1 for the same error
        assert n < 0.4 * elements_per_wavelength(MAT, 1, k, 0.01)


def test_default_resolution_follows_the_wavelength():
    from cosserat.waves import default_resolution

    # coarser as the drive slows, down to the floor (four elements per d_max: the arrival
    # thresholds' limit); without the floor one element per d_max at 0.05 omega*
    n = [default_resolution(MAT, w, 1) for w in (0.05, 0.1, 0.25, 0.5)]
    assert n == sorted(n) and n[0] == 4 and n[-1] > n[0]
    assert [default_resolution(MAT, w, 1, lo=1) for w in (0.05, 0.1)] == [1, 2]
    assert default_resolution(MAT, 0.25, 2, lo=1) < default_resolution(MAT, 0.25, 1, lo=1)
    assert default_resolution(MAT, 0.25, 1, accuracy=0.001) > default_resolution(MAT, 0.25, 1)


@pytest.mark.parametrize("order", [1, 2])
def test_default_resolution_arrivals(order):
    """At the default resolution the P arrival is C_p within 1 % (P1) and the S arrival equals
    that of a 4x finer P2 mesh within 1 %; P2 on the coarser mesh that its dispersion alone would
    allow (one element per d_max) is 2-8 % fast (5.5 % at the step of its u_x alone, which a P
drive steps when beta = 0): the 30 % arrival sees the drive's front (its
    velocity jump), which needs the element size, not the order (docs/cosserat.md)."""
    from cosserat.waves import default_resolution

    w = 0.25
    nps = default_resolution(MAT, w, order)
    mod = Model1D(MAT, 60.0, order=order, n_per_slice=nps, height=1.0)
    run, _ = run_waves(mod, "P", w)
    err = tof_velocity(run) / MAT.Cp - 1
    # P1 within 1 %; P2 at the same floor 1.4 % fast (its lumped mass rings more at the front)
    assert abs(err) < 0.01 if order == 1 else 0.005 < err < 0.02, err
    fine = Model1D(MAT, 60.0, order=2, n_per_slice=4 * nps, height=1.0)
    ref, _ = run_waves(fine, "S", w)
    run, _ = run_waves(mod, "S", w)
    assert tof_velocity(run) == pytest.approx(tof_velocity(ref), rel=0.01)
    if order == 2:
        coarse = Model1D(MAT, 60.0, order=2, n_per_slice=default_resolution(MAT, w, 2, lo=1), height=1.0)
        run, _ = run_waves(coarse, "P", w)
        assert 0.02 < tof_velocity(run) / MAT.Cp - 1 < 0.08
