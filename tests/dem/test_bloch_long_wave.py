"""Fast counterpart of the slow Bloch-versus-static check (tests/dem/test_waves_physics.py):
on a small disordered network, the long-wave limit of its Bloch waves equals the static
tensor's Christoffel velocities, exactly (to O(k²)).

The Bloch stiffness K(k) is built here from the contact law (seed Eq. 1), independently of
dem.linear: contact c between i and its neighbour j across the image shift s_c sees
δ_n = n·(u_j e^{ik·s_c} − u_i), δ_t = t·(u_j e^{ik·s_c} − u_i) − (l_i θ_i + l_j θ_j e^{ik·s_c}),
W = ½ K_n δ_n² + ½ K_t δ_t². Its two lowest eigenvalues ω²(k) of K(k) q = ω² M q divided by
k² tend to the eigenvalues of Γ_ac = C_abcd n_b n_d / ρ with C the statically condensed tensor
of dem.moduli (non-affine relaxation of the fluctuations and the rotations included): the
theorem behind the slow check, which a finite cell can only approach at its longest waves.
"""
import numpy as np
import pytest

from dem import linear, moduli


@pytest.fixture(scope="module")
def network():
    pk = linear.disordered_test_packing(8, 8, np.random.default_rng(7))
    net = linear.network_from_packing(pk, lever="contact")
    rep, bb, K = linear.analyse_floppy(net)
    assert rep.n_floppy_backbone == 0
    sol = linear.StaticSolver(K, bb.mass_diag(), rep.null_vectors)
    C, unb, _ = moduli.stiffness_tensor(bb, K, sol)
    assert unb < 1e-10
    return bb, K, C


def bloch_stiffness(net, k):
    """K(k) (3N × 3N, Hermitian) from the contact law (module doc) [K_N]."""
    n, nc = net.n, net.n_contacts
    shift = net.branch - (net.position[net.cj] - net.position[net.ci])  # image shift s_c
    ph = np.exp(1j * (shift @ np.asarray(k, float)))
    nn = net.normal
    tt = np.stack([-nn[:, 1], nn[:, 0]], axis=1)
    B = np.zeros((2 * nc, 3 * n), complex)
    c = np.arange(nc)
    for a in range(2):
        B[2 * c, 3 * net.ci + a] = -nn[:, a]
        B[2 * c, 3 * net.cj + a] = nn[:, a] * ph
        B[2 * c + 1, 3 * net.ci + a] = -tt[:, a]
        B[2 * c + 1, 3 * net.cj + a] = tt[:, a] * ph
    B[2 * c + 1, 3 * net.ci + 2] = -net.lever_i
    B[2 * c + 1, 3 * net.cj + 2] = -net.lever_j * ph
    w = np.empty(2 * nc)
    w[0::2] = 1.0  # K_n in units of K_N
    w[1::2] = net.kt
    return B.conj().T @ (w[:, None] * B)


def test_bloch_stiffness_at_k0_is_the_network_stiffness(network):
    bb, K, _ = network
    np.testing.assert_allclose(bloch_stiffness(bb, (0.0, 0.0)).real, K.toarray(), atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 0.7, 1.9])
def test_long_wave_bloch_velocities_are_the_static_christoffel_velocities(network, angle):
    bb, _, C = network
    rho = bb.mass.sum() / bb.area
    n = np.array([np.cos(angle), np.sin(angle)])
    G = np.zeros((2, 2))
    for a in range(2):
        for c in range(2):
            G[a, c] = sum(C[2 * a + b, 2 * c + d] * n[b] * n[d] for b in range(2) for d in range(2))
    c_static = np.sqrt(np.linalg.eigvalsh(G / rho))
    s = 1 / np.sqrt(bb.mass_diag())
    errs = []
    for kk in (2e-3, 1e-3):
        Kk = bloch_stiffness(bb, kk * n)
        lam = np.linalg.eigvalsh(s[:, None] * Kk * s[None, :])[:2]
        c_bloch = np.sqrt(lam) / kk
        errs.append(np.abs(c_bloch / c_static - 1).max())
    # O(k²): halving k quarters the error (or it is at round-off already)
    # (measured 3.5e-7 … 5.5e-7 at k = 1e-3, four times that at 2e-3)
    assert errs[1] < 2e-6, errs
    assert errs[1] < 0.3 * errs[0] or errs[1] < 1e-8, errs
    # a genuinely non-affine network: the affine (Voigt) tensor's waves are clearly faster, so
    # the agreement above tests the relaxation, not an affine identity
    Gs = linear.strain_operator(bb)
    Caff = Gs.T @ (linear.block_diag_Q(linear.contact_matrices(bb)) @ Gs) / bb.area
    Ga = np.array([[sum(Caff[2 * a + b, 2 * c + d] * n[b] * n[d] for b in range(2) for d in range(2))
                    for c in range(2)] for a in range(2)])
    c_aff = np.sqrt(np.linalg.eigvalsh(Ga / rho))
    assert np.all(c_aff > 1.05 * c_static), (c_aff, c_static)
