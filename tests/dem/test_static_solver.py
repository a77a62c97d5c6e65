"""The static solve of the linear network and the relaxed couple modulus α, checked against a
second, dense solve (numpy least squares on the full stiffness matrix).

* StaticSolver: K x = f_p to round-off, where f_p is the load with its null-space part
  removed; x equals the minimum-norm dense solution made M-orthogonal to the null space.
* α (dem.moduli): the body moment per unit area m is carried by the backbone grains in
  proportion to their mass, τ_i = m A m_i/Σm, and α = m/(4⟨θ⟩) with the mass-averaged
  rotation. The masses here are drawn independently of the radii (unequal and not ∝ R²), so a
  moment spread per grain, or an unweighted mean, gives a different α.
"""
import numpy as np
import pytest

from dem import linear, moduli


def _network(seed, nx=10, ny=10, random_mass=True):
    rng = np.random.default_rng(seed)
    pk = linear.disordered_test_packing(nx, ny, rng)
    if random_mass:
        pk.mass = rng.uniform(0.3, 3.0, len(pk.radius))
        pk.inertia = 0.5 * pk.mass * pk.radius**2
    net = linear.network_from_packing(pk)
    rep, bb, K = linear.analyse_floppy(net)
    return pk, rep, bb, K


@pytest.mark.parametrize("seed", [7, 11])
def test_static_solver_residual_and_dense_solution(seed):
    _, rep, bb, K = _network(seed)
    md = bb.mass_diag()
    Phi = rep.null_vectors
    assert Phi.shape[1] >= 2  # at least the two translations
    np.testing.assert_allclose(Phi.T @ (md[:, None] * Phi), np.eye(Phi.shape[1]), atol=1e-8)
    sol = linear.StaticSolver(K, md, Phi)
    rng = np.random.default_rng(seed + 100)
    F = rng.normal(size=(K.shape[0], 3))
    X, unb = sol.solve(F)
    Fp = F - (md[:, None] * Phi) @ (Phi.T @ F)  # null-space part of the load removed
    Kd = K.toarray()
    res = np.linalg.norm(Kd @ X - Fp, axis=0) / np.linalg.norm(F, axis=0)
    assert res.max() < 1e-9
    # the removed part is what the solver reports as unbalanced (a random load works on the
    # translations, so it is not zero)
    assert unb == pytest.approx(np.linalg.norm(F - Fp) / np.linalg.norm(F), rel=1e-9)
    assert unb > 1e-3
    # the dense minimum-norm solution, made M-orthogonal to the null space, is the same x
    Xd = np.linalg.lstsq(Kd, Fp, rcond=1e-12)[0]
    Xd -= Phi @ (Phi.T @ (md[:, None] * Xd))
    np.testing.assert_allclose(X, Xd, rtol=1e-7, atol=1e-7 * np.abs(Xd).max())
    assert np.abs(Phi.T @ (md[:, None] * X)).max() < 1e-9 * np.abs(X).max()


def test_static_solver_on_a_mechanism_keeps_the_residual_zero_off_the_null_space():
    # a backbone with a floppy mechanism (a 3-grain chain, tests/dem/test_linear_network.py):
    # the load's part on the mechanism is removed and the rest is equilibrated exactly
    rng = np.random.default_rng(5)
    pk = linear.disordered_test_packing(12, 12, rng)
    adj = {}
    for a, b in zip(pk.ci, pk.cj):
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)
    p2 = 70
    nb = sorted(adj[p2])
    p1, p3 = next((x, y) for x in nb for y in nb if x < y and y not in adj[x])
    a1 = sorted(adj[p1] - {p2, p3} - adj[p3])[0]
    a3 = sorted(adj[p3] - {p2, p1, a1} - adj[p1])[0]
    allowed = {frozenset((p1, p2)), frozenset((p2, p3)), frozenset((a1, p1)), frozenset((p3, a3))}
    chain = {p1, p2, p3}
    keep = np.array([not ({a, b} & chain) or frozenset((a, b)) in allowed for a, b in zip(pk.ci, pk.cj)])
    pk2 = linear.packing_from_contacts(pk.position, pk.radius, pk.lengths, pk.ci[keep], pk.cj[keep])
    rep, bb, K = linear.analyse_floppy(linear.network_from_packing(pk2))
    assert rep.n_floppy_backbone == 1
    md = bb.mass_diag()
    sol = linear.StaticSolver(K, md, rep.null_vectors)
    f = np.zeros(K.shape[0])
    f[2::3] = 1.0  # a uniform body moment works on the mechanism (it has rotations)
    x, unb = sol.solve(f)
    Phi = rep.null_vectors
    fp = f - md * (Phi @ (Phi.T @ f))
    assert unb > 1e-6
    assert np.linalg.norm(K @ x - fp) < 1e-9 * np.linalg.norm(f)


@pytest.mark.parametrize("seed", [7, 11])
def test_alpha_on_unequal_masses_equals_a_dense_second_solve(seed):
    pk, rep, bb, K = _network(seed)
    assert np.ptp(pk.mass / pk.radius**2) > 1.0  # masses not ∝ R²
    r = moduli.compute_moduli(pk, with_omega0=False)
    # the dense solve: τ_i = m A m_i / Σ m over the backbone, forces zero
    m_body = 1.0
    f = np.zeros(3 * bb.n)
    f[2::3] = m_body * bb.area * bb.mass / bb.mass.sum()
    assert abs(f[2::3].sum() - m_body * bb.area) < 1e-12 * bb.area  # the whole moment applied
    Kd = K.toarray()
    x = np.linalg.lstsq(Kd, f, rcond=1e-12)[0]
    assert np.linalg.norm(Kd @ x - f) < 1e-9 * np.linalg.norm(f)  # no part on a mechanism
    th = x[2::3]
    alpha_m = m_body / (4 * np.sum(bb.mass * th) / bb.mass.sum())
    alpha_I = m_body / (4 * np.sum(bb.inertia * th) / bb.inertia.sum())
    assert r["alpha"] == pytest.approx(alpha_m, rel=1e-8)
    assert r["alpha_inertia"] == pytest.approx(alpha_I, rel=1e-8)
    # the weighting matters at this spread of masses: the per-grain α is distinguishable
    f1 = np.zeros(3 * bb.n)
    f1[2::3] = m_body * bb.area / bb.n
    th1 = np.linalg.lstsq(Kd, f1, rcond=1e-12)[0][2::3]
    alpha_grain = m_body / (4 * np.sum(bb.mass * th1) / bb.mass.sum())
    assert abs(alpha_grain / alpha_m - 1) > 1e-3
    assert 0 < r["alpha"] <= r["alpha_affine"]
