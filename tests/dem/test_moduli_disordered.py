"""Moduli of a small disordered network: properties that could fail.

* The condensed tensor equals the Love-Weber stress of the relaxed contact forces,
  σ = (1/A) Σ_c f_c ⊗ b_c, divided by the strain (an independent expression of C).
* Minor symmetry C_abcd = C_bacd: exact (round-off) with contact-point lever arms (a rigid
  rotation costs no energy), broken at O(h/ℓ) with the seed's radius lever arms.
* α ≤ α_affine (Cauchy-Schwarz in the K-norm with the uniform rotation as trial field).
* ω_rms² = θ0ᵀKθ0/θ0ᵀMθ0 = 4 α_aff / J_backbone (Rayleigh quotient of uniform rotation).
* The free-rotation series from the leapfrog kernel equals the exact discrete modal solution
  Σ_k c_k cos(ω̃_k t), 2 sin(ω̃ dt/2) = ω dt (dense eigen-decomposition) to round-off, and the
  continuous-time one Σ_k c_k cos(ω_k t) within the accumulated phase error.
"""
import numpy as np
import pytest

from dem import linear, moduli, waves


@pytest.fixture(scope="module")
def pk():
    return linear.disordered_test_packing(10, 10, np.random.default_rng(7))


def test_tensor_equals_love_weber_stress(pk):
    net = linear.network_from_packing(pk)
    rep, bb, K = linear.analyse_floppy(net)
    sol = linear.StaticSolver(K, bb.mass_diag(), rep.null_vectors)
    C, unb, X = moduli.stiffness_tensor(bb, K, sol)
    assert unb < 1e-10
    B = linear.deformation_operator(bb)
    G = linear.strain_operator(bb)
    nn, tt = bb.normal, bb.tangent
    for k in range(4):
        E = np.zeros(4)
        E[k] = 1.0
        e = (B @ X[:, k] + G @ E).reshape(-1, 3)
        dn, dt_ = e[:, 0], e[:, 1] + e[:, 2]
        f_on_j = -(dn[:, None] * nn + bb.kt * dt_[:, None] * tt)  # minus force on i, Eq. (1)
        # σ_ab = (1/A) Σ f_a b_b with f the force on j from i... tension-positive here: W = ½ σ:E
        sig = -np.einsum("ca,cb->ab", f_on_j, bb.branch) / bb.area
        np.testing.assert_allclose(sig.reshape(-1), C[:, k], rtol=1e-9, atol=1e-12)


def test_minor_symmetry(pk):
    rc = moduli.compute_moduli(pk, with_omega0=False, lever="contact")
    assert rc["minor_symmetry_defect"] < 1e-10
    rr = moduli.compute_moduli(pk, with_omega0=False, lever="radius")
    net = linear.network_from_packing(pk)
    h_over_l = np.max((pk.radius[net.ci] + pk.radius[net.cj] - net.ell) / net.ell)
    assert 0 < rr["minor_symmetry_defect"] < 2 * h_over_l


def test_alpha_bounds_and_rayleigh(pk):
    r = moduli.compute_moduli(pk, omega0_duration=40.0)
    assert 0 < r["alpha"] <= r["alpha_affine"]
    assert r["alpha_inertia"] <= r["alpha_affine"]
    assert r["omega_rms"] == pytest.approx(np.sqrt(4 * r["alpha_affine"] / r["J_backbone"]), rel=1e-12)
    assert r["moment_unbalanced_fraction"] < 1e-10


def test_free_rotation_matches_modal_solution(pk):
    net = linear.network_from_packing(pk)
    rep, bb, K = linear.analyse_floppy(net)
    md = bb.mass_diag()
    sysm = waves.LinearSystem(K, md)
    dt = 0.05 * sysm.dt_stable
    q0 = np.zeros(3 * bb.n)
    q0[2::3] = 1e-3
    w = np.zeros(3 * bb.n)
    w[2::3] = bb.mass / bb.mass.sum()
    t, series = sysm.free_run(q0, dt, 600, weights=w)
    s = 1 / np.sqrt(md)
    lam, V = np.linalg.eigh(s[:, None] * K.toarray() * s[None, :])
    Phi = V * s[:, None]  # M-orthonormal modes
    c = Phi.T @ (md * q0)
    om = np.sqrt(np.clip(lam, 0, None))
    exact = (w @ Phi) @ (c[:, None] * np.cos(om[:, None] * t[None, :]))
    # the leapfrog solution of each mode is exactly cos(ω̃ t), 2 sin(ω̃ dt/2) = ω dt
    om_lf = 2 / dt * np.arcsin(om * dt / 2)
    discrete = (w @ Phi) @ (c[:, None] * np.cos(om_lf[:, None] * t[None, :]))
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(series - discrete)) / scale < 1e-9
    # and the physical solution within the accumulated phase error ω³ dt² t / 24 of the top mode
    err = np.max(np.abs(series - exact)) / scale
    assert 1e-6 < err < sysm.omega_max**3 * dt**2 * t[-1] / 24


def test_static_alpha_modal_sum_equals_the_static_solve(pk):
    """The modal decomposition of the body-moment response (every mode) gives back the static
    solve's mean rotation, each mode adding a non-negative share; dropping the softest modes
    stiffens α by 1/(1 − their share)."""
    net = linear.network_from_packing(pk)
    rep, bb, K = linear.analyse_floppy(net)
    full = moduli.static_alpha_conditioning(bb, K, rep.null_vectors, n_modes=3 * bb.n)
    assert full["alpha_near_floppy_modes"] == 3 * bb.n - rep.null_vectors.shape[1]
    assert full["alpha_near_floppy_share"] == pytest.approx(1.0, rel=1e-9)
    m = moduli.compute_moduli(pk, with_omega0=False)
    assert m["alpha_floppy_fraction"] == pytest.approx(m["moment_unbalanced_fraction"], abs=1e-12)
    share = m["alpha_near_floppy_share"]
    assert 0 < share < 1 and m["alpha_near_floppy_modes"] == moduli.NEAR_FLOPPY_MODES
    assert m["alpha_without_near_floppy"] == pytest.approx(m["alpha"] / (1 - share), rel=1e-9)
    assert m["alpha_ill_posed"] == (m["alpha_floppy_fraction"] > moduli.ILL_POSED_FLOPPY
                                    or share > moduli.ILL_POSED_NEAR_FLOPPY)
