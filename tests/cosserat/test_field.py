"""The heterogeneous, locally anisotropic medium of a moduli grid (cosserat.field in Model2D):
a uniform grid is the homogeneous medium, a laminate has the exact layered long-wave moduli,
a 90° rotation swaps the x and y wave speeds, a non-positive tensor is refused."""
import numpy as np
import pytest
import scipy.sparse.linalg as spl

from powderwaves.errors import InputError
from cosserat import field
from cosserat.fem2d import Model2D, validate_grid
from cosserat.material import seed_material
from cosserat.waves import run_waves

MAT = seed_material()


def aniso_grid(x, y, comps: dict, alpha=None, rho=None, J=None) -> dict:
    shape = (len(x), len(y))
    g = {"x": np.asarray(x, float), "y": np.asarray(y, float)}
    for k, v in comps.items():
        g[k] = np.broadcast_to(np.asarray(v, float), shape).copy()
    for k, v in (("alpha", alpha), ("rho", rho), ("J", J)):
        g[k] = np.broadcast_to(np.asarray(getattr(MAT, k) if v is None else v, float), shape).copy()
    return g


def test_uniform_grid_is_the_homogeneous_run():
    L, H = 20.0, 2.0
    g = aniso_grid(np.linspace(0.5, L - 0.5, 20), np.linspace(0.5, H - 0.5, 2), field.isotropic(MAT.C11, MAT.G))
    hom = Model2D(MAT, L, H, n_per_slice=2, ny=4)
    fm = Model2D(MAT, L, H, n_per_slice=2, ny=4, grid=g)
    assert fm.describe()["anisotropic"] and not hom.describe()["anisotropic"]
    for pol in ("P", "S"):
        r0, i0 = run_waves(hom, pol, 0.3, t_end=25.0)
        r1, i1 = run_waves(fm, pol, 0.3, t_end=25.0)
        assert i0["dt"] == i1["dt"]
        # to 1e-10 of the drive amplitude (1e-3 d_max; rotations of the same order in rad)
        # and of the largest slice energy (a field that is round-off in both, e.g. u_y of a
        # P run, is compared on that scale)
        e_scale = max(np.max(r0.kinetic), np.max(r0.elastic))
        for name in ("ux", "uy", "theta", "kinetic", "elastic"):
            a, b = getattr(r0, name), getattr(r1, name)
            scale = e_scale if name in ("kinetic", "elastic") else 1e-3
            assert np.max(np.abs(a - b)) <= 1e-10 * scale, (pol, name)
        main = r0.ux if pol == "P" else r0.uy
        assert np.max(np.abs(main)) > 0.5e-3  # the comparison is on a real wave


def lowest_mode(model, pol: str) -> float:
    """ω of the lowest non-zero mode of the sample with free walls whose displacement along
    the polarization projects most on cos(πx/L) [ω*]. Free walls put the strain's zeros
    there, so the boundary layer a laminate forms at a wall costs no energy to first order."""
    w, V = spl.eigsh(model.K.tocsc(), k=14, M=model.M.tocsc(), sigma=-1e-6, which="LM")
    u = (model.T @ V)[: model.bu.N]
    comp = model.bu.nodal_dofs[0 if pol == "P" else 1]
    xs = model.bu.doflocs[0, comp]
    proj = np.abs(np.cos(np.pi * xs / model.length) @ u[comp]) / np.linalg.norm(u, axis=0)
    proj[w < 1e-10] = 0  # the two translations
    k = int(np.argmax(proj))
    return float(np.sqrt(w[k]))


def test_laminate_long_wave_velocities_are_the_layered_averages():
    """Two layers of 1 d_max, contrast 4 in every modulus and 2 in ρ. Layers across the wave
    (normal to x): C_xxxx and C_xyxy harmonic means (Reuss); layers along the wave (normal
    to y): C_xyxy harmonic, the P modulus the exact Backus average
    ⟨C_xxxx − C_xxyy²/C_yyyy⟩ + ⟨C_xxyy/C_yyyy⟩²/⟨1/C_yyyy⟩ (Voigt when C_xxyy = 0);
    ρ always the arithmetic mean. The lowest free-wall mode of the laminate matches that of
    the homogeneous effective medium on the same mesh (so the FE error cancels) within 0.1 %
    (measured: below 3e-4),
    while the Voigt and Reuss moduli differ by 56 %."""
    L, H = 40.0, 2.0
    soft = field.isotropic(MAT.C11, MAT.G)
    soft["Cxxyy"] = 0.3 * MAT.C11
    stiff = {k: 4 * v for k, v in soft.items()}
    rho_s, rho_h = MAT.rho, 2 * MAT.rho

    def avg(f, a, b):
        return 0.5 * (f(a) + f(b))

    def harm(k):
        return 1 / avg(lambda c: 1 / c[k], soft, stiff)

    backus = (avg(lambda c: c["Cxxxx"] - c["Cxxyy"] ** 2 / c["Cyyyy"], soft, stiff)
              + avg(lambda c: c["Cxxyy"] / c["Cyyyy"], soft, stiff) ** 2 / avg(lambda c: 1 / c["Cyyyy"], soft, stiff))
    rho = 0.5 * (rho_s + rho_h)
    across_x = np.arange(L) + 0.5  # windows of 1 d_max along x, alternating
    lay_x = (np.arange(len(across_x)) % 2).astype(bool)
    cases = {
        "across": (across_x, np.array([H / 2]), lay_x[:, None], {"P": harm("Cxxxx"), "S": harm("Cxyxy")}),
        "along": (np.array([L / 2]), np.array([0.5, 1.5]), np.array([[False, True]]), {"P": backus, "S": harm("Cxyxy")}),
    }
    for name, (x, y, hard, expect) in cases.items():
        comps = {k: np.where(hard, stiff[k], soft[k]) for k in soft}
        g = aniso_grid(x, y, comps, rho=np.where(hard, rho_h, rho_s))
        lam = Model2D(MAT, L, H, n_per_slice=4, ny=8, grid=g)
        for pol in ("P", "S"):
            # the homogeneous medium with the expected modulus along the wave
            eff = dict(soft)
            eff["Cxxxx" if pol == "P" else "Cxyxy"] = expect[pol]
            ge = aniso_grid([L / 2], [H / 2], eff, rho=rho)
            ref = Model2D(MAT, L, H, n_per_slice=4, ny=8, grid=ge)
            w_lam, w_ref = lowest_mode(lam, pol), lowest_mode(ref, pol)
            assert w_lam == pytest.approx(w_ref, rel=1e-3), (name, pol, w_lam, w_ref)
    voigt, reuss = avg(lambda c: c["Cxxxx"], soft, stiff), harm("Cxxxx")
    assert voigt / reuss > 1.5


def test_rotating_the_tensor_by_90_degrees_swaps_the_x_and_y_speeds():
    """An orthotropic tensor with C_xxxx = 3 C_yyyy and a coupling term: the P wave along x of
    the rotated medium (time of flight in the FE) runs at the speed of the original along y,
    √(C_yyyy/ρ), and rotating back gives the original tensor."""
    c = {"Cxxxx": 0.6, "Cyyyy": 0.2, "Cxxyy": 0.08, "Cxyxy": 0.12, "Cxxxy": 0.02, "Cyyxy": -0.01}
    r = field.rotate(c, np.pi / 2)
    assert r["Cxxxx"] == pytest.approx(c["Cyyyy"]) and r["Cyyyy"] == pytest.approx(c["Cxxxx"])
    assert r["Cxyxy"] == pytest.approx(c["Cxyxy"]) and r["Cxxyy"] == pytest.approx(c["Cxxyy"])
    assert r["Cxxxy"] == pytest.approx(-c["Cyyxy"]) and r["Cyyxy"] == pytest.approx(-c["Cxxxy"])
    back = field.rotate(r, -np.pi / 2)
    assert all(back[k] == pytest.approx(c[k], abs=1e-14) for k in c)
    L, H = 40.0, 1.0
    orth = {**c, "Cxxxy": 0.0, "Cyyxy": 0.0}  # pure P along the axes
    speeds = {}
    for tag, comps in (("orig", orth), ("rot", field.rotate(orth, np.pi / 2))):
        m = Model2D(MAT, L, H, n_per_slice=4, ny=2, grid=aniso_grid([L / 2], [H / 2], comps))
        # lowest free-wall mode ω = c π/L (FE dispersion of the lowest mode is below 1e-3 here)
        speeds[tag] = lowest_mode(m, "P") * L / np.pi
    assert speeds["orig"] == pytest.approx(np.sqrt(orth["Cxxxx"] / MAT.rho), rel=2e-3)
    assert speeds["rot"] == pytest.approx(np.sqrt(orth["Cyyyy"] / MAT.rho), rel=2e-3)


def test_not_positive_definite_refused_in_one_line():
    x, y = np.array([0.5, 1.5]), np.array([0.5])
    c = field.isotropic(MAT.C11, MAT.G)
    bad = dict(c, Cxxyy=np.array([[c["Cxxyy"]], [1.2 * MAT.C11]]))  # C_xxyy² > C_xxxx C_yyyy at x = 1.5
    g = aniso_grid(x, y, bad)
    with pytest.raises(InputError, match=r"not positive definite at x=1.5") as e:
        validate_grid(g)
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match=r"not positive definite at element \d+ \(x=1"):
        Model2D(MAT, 2.0, 1.0, n_per_slice=2, ny=2, grid=g)
    with pytest.raises(InputError, match="alpha=-"):
        validate_grid(aniso_grid(x, y, c, alpha=-0.1))


def test_theta_spread_is_the_spread_across_the_height_of_the_rotation_field():
    """The continuum's incoherent rotation (ThetaSpread, the spread of θ across the height at
    the same x): zero for a uniform medium (a plane wave, S drive: θ varies along x only),
    non-zero for a medium layered across the height (P drive), and there equal to the
    mass-weighted spread about the mean over the same x computed independently from the θ
    basis's own interpolation at the quadrature points (the spread about the slice mean
    bounds it from above)."""
    L, H = 12.0, 4.0
    iso = field.isotropic(MAT.C11, MAT.G)
    uni = Model2D(MAT, L, H, n_per_slice=2, ny=8, grid=aniso_grid([0.5, L - 0.5], [1.0, 3.0], iso))
    sp = field.ThetaSpread(uni)
    r, _ = run_waves(uni, "S", 0.3, amplitude=1e-3, t_end=20.0, frames=sp)
    th = sp.array()
    assert th.shape == r.theta.shape and np.max(np.abs(r.theta)) > 1e-5
    assert np.max(th) <= 1e-9 * np.max(np.abs(r.theta))
    # two layers across the height, stiffer and with another α above
    lay = {k: np.array([[v, 3 * v]] * 2) for k, v in iso.items()}
    g = aniso_grid([0.5, L - 0.5], [1.0, 3.0], lay, alpha=np.array([[MAT.alpha, 4 * MAT.alpha]] * 2),
                   rho=np.array([[MAT.rho, 1.5 * MAT.rho]] * 2))
    m = Model2D(MAT, L, H, n_per_slice=2, ny=8, grid=g)
    sp = field.ThetaSpread(m)
    states = []

    def frames(t, u):
        sp(t, u)
        states.append(u)

    r, _ = run_waves(m, "P", 0.3, amplitude=1e-3, t_end=20.0, frames=frames)
    th = sp.array()
    assert th.shape == r.theta.shape and np.max(th) > 1e-3 * 1e-3  # a layered medium turns its layers apart
    # independent: θ at the quadrature points from the basis, weights ρ dx, slice by centroid;
    # the mean over the same x from the layered medium's symmetry: the qp of an element and
    # of its y-translates share x, so the mean at x is over the elements of the same column
    bt = m.bt
    rho = m.coef["rho"]
    X = bt.mapping.F(bt.X)
    xc = m.mesh.p[0, m.mesh.t].mean(axis=0)
    es = np.minimum((xc // 1.0).astype(int), m.n_slices - 1)
    k = len(states) // 2
    full = m.T @ states[k]
    q = np.asarray(bt.interpolate(full[m.bu.N:]))  # (nel, nqp)
    w = rho * bt.dx
    h = H / 8
    for s in (0, 3, 7):
        sel = es == s
        xs, ys, qs, ws = X[0][sel], X[1][sel], q[sel], w[sel]
        dev2 = 0.0
        for i in range(xs.shape[0]):
            for j in range(xs.shape[1]):
                same = (np.abs(xs - xs[i, j]) < 1e-9) & (np.abs(np.mod(ys - ys[i, j] + 0.5 * h, h) - 0.5 * h) < 1e-9)
                mean_x = np.sum(ws[same] * qs[same]) / np.sum(ws[same])
                dev2 += ws[i, j] * (qs[i, j] - mean_x) ** 2
        ref = np.sqrt(dev2 / np.sum(ws))
        mean = np.sum(ws * qs) / np.sum(ws)
        about_slice = np.sqrt(np.sum(ws * (qs - mean) ** 2) / np.sum(ws))
        assert abs(mean - r.theta[k, s]) <= 1e-9 * max(abs(mean), 1e-12) + 1e-15
        assert abs(th[k, s] - ref) <= 1e-9 * ref + 1e-15, (s, th[k, s], ref)
        assert th[k, s] <= about_slice * (1 + 1e-12)
