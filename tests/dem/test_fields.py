"""Moduli fields of a packing (dem.fields): the window means are the sample's moduli (tiling
and overlapping windows; energy and Love–Weber windowing agree on the mean), a perfect lattice
gives a uniform field, the grid file is read by the 2D continuum."""
import h5py
import numpy as np
import pytest

from dem import fields, linear, moduli
from dem.io import read_packing


@pytest.fixture(scope="module")
def pk(small_packing):
    return read_packing(small_packing)


@pytest.mark.parametrize("width,overlap", [(3.0, False), (4.0, True)])
def test_window_means_equal_the_sample_moduli(pk, width, overlap):
    """Arithmetic means of the tensor, α_affine, ρ, J and the harmonic mean of the static α
    equal dem.moduli.compute_moduli of the packing to 1e-9 (round-off: an exact
    decomposition of the sample's energy)."""
    f = fields.compute_fields(pk, width, overlap=overlap, with_omega0=False)
    r = moduli.compute_moduli(pk, with_omega0=False)
    m = fields.window_means(f)
    assert f["Cxxxx"].shape == tuple(f["meta"]["n_windows"])
    assert np.abs(m["C_tensor"] - np.array(r["C_tensor"])).max() <= 1e-9 * np.abs(r["C_tensor"]).max()
    for k in ("Cxxxx", "Cyyyy", "alpha", "alpha_affine", "rho", "J"):
        assert m[k] == pytest.approx(r[k], rel=1e-9), k
    assert np.mean(f["C11"]) == pytest.approx(r["C11"], rel=1e-9)
    assert np.mean(f["G"]) == pytest.approx(r["G"], rel=1e-9)
    # a disordered packing: the windows differ (a field, not a copy of the mean)
    assert np.std(f["Cxxxx"]) > 0.02 * np.mean(f["Cxxxx"])
    assert np.all(f["orientation"] >= 0) and np.all(f["orientation"] < np.pi)


def test_love_weber_windows_have_the_same_mean(pk):
    """Love–Weber per window, σ^w(E_J):E_I = (1/A_w) Σ_c (Q e(J))·(G E_I) (contact force on the
    affine branch), is a different field from the energy windowing but has the same mean,
    because the relaxed network is in equilibrium (Σ_c (Q e)·(B x) = 0)."""
    f = fields.compute_fields(pk, 3.0, with_omega0=False)
    net = linear.network_from_packing(pk)
    rep, bb, K = linear.analyse_floppy(net)
    solver = linear.StaticSolver(K, bb.mass_diag(), rep.null_vectors)
    C, _, x = moduli.stiffness_tensor(bb, K, solver)
    Q = linear.contact_matrices(bb)
    G = linear.strain_operator(bb)
    e = (linear.deformation_operator(bb) @ x + G).reshape(-1, 3, 4)
    ga = G.reshape(-1, 3, 4)
    S = np.einsum("cai,cab,cbj->cij", ga, Q, e)
    win = fields.Windows(net.lengths, 3.0)
    mid = fields._wrap(bb.position[bb.ci] + 0.5 * bb.branch, net.lengths, net.tilt)
    lw = win.sum(win.bin(mid), S) / win.area
    assert np.abs(lw.mean(axis=(0, 1)) - C).max() <= 1e-9 * np.abs(C).max()
    assert np.abs(lw - f["C_tensor"]).max() > 1e-3 * np.abs(C).max()


def test_perfect_lattice_gives_a_uniform_field(lattice):
    """Windows holding whole unit cells of the triangular lattice (12 x 12 grains, 2 x 2
    windows of 6 columns x 3 row pairs) all carry the lattice's tensor and density."""
    lat = lattice(12, 12)
    shifted = linear.packing_from_contacts(lat.position + np.array([0.1, 0.0]), lat.radius, lat.lengths,
                                           lat.ci, lat.cj)  # no contact midpoint on a window edge
    f = fields.compute_fields(shifted, 5.5, with_omega0=False)
    assert f["meta"]["n_windows"] == [2, 2]
    C = np.array(f["meta"]["sample"]["C_tensor"])
    assert np.abs(f["C_tensor"] - C).max() <= 1e-10 * np.abs(C).max()
    assert np.ptp(f["rho"]) <= 1e-12 and np.max(f["anisotropy"]) < 1e-6


def test_cli_writes_a_grid_the_continuum_reads(small_packing, tmp_path, cli_json, run_cli):
    from cosserat.fem2d import Model2D, load_moduli_grid
    from cosserat.material import seed_material

    out = tmp_path / "grid.h5"
    r = cli_json("dem", "moduli", small_packing, "--grid", "4", "--out", out, "--json", "--omega0-duration", "40")
    assert r["mean_deviation_tensor"] < 1e-9 and r["mean_deviation_alpha"] < 1e-9
    assert r["stats"]["Cxxxx"]["std_over_mean"] > 0
    with h5py.File(out) as h:
        assert h.attrs["format"] == fields.FORMAT
        assert h["Cxxxx"].attrs["unit"] == "K_N" and h["rho"].attrs["unit"] == "m/d_max^2"
        assert h["orientation"].attrs["unit"] == "rad"
    g = load_moduli_grid(str(out))
    L = r["grid"]["lengths"]
    m = Model2D(seed_material(), L[0], L[1], n_per_slice=1, grid=g)
    assert m.describe()["anisotropic"]
    w = cli_json("cosserat", "waves", "--dim", "2", "--moduli-grid", out, "--polarization", "P", "--omega", "0.5",
                 "--C11", "0.4", "--G", "0.12", "--alpha", "0.08", "--rho", "1", "--J", "0.08",
                 "--length", "8", "--height", "4", "--elements-per-slice", "1", "--t-end", "4",
                 "--out", tmp_path / "w.h5", "--json")
    assert w["model"] == "cosserat-field"
    bad = run_cli("dem", "moduli", small_packing, "--overlap")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    bad = run_cli("dem", "moduli", small_packing, "--grid", "-1")
    assert bad.returncode == 2 and "--grid" in bad.stderr
