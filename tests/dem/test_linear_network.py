"""The linearized contact network (dem.linear): seed Eq. (1) by hand, symmetry, positive
semi-definiteness, exactly the expected zero modes, the geometric term against a finite-difference
Hessian of a central pair potential, and one-line errors for an empty network."""
import subprocess
import sys

import numpy as np
import pytest

from powderwaves.errors import InputError
from dem import linear
from dem.io import Packing, write_packing


def _two_disks(Ri=0.4, Rj=0.3, angle=0.7, Kt=0.6e5):
    n = np.array([np.cos(angle), np.sin(angle)])
    ell = Ri + Rj - 1e-5
    pos = np.array([[2.0, 2.0], [2.0, 2.0] + ell * n])
    R = np.array([Ri, Rj])
    return linear.packing_from_contacts(pos, R, [5.0, 5.0], np.array([0]), np.array([1]), Kt=Kt)


def test_two_disk_force_law_by_hand():
    """−K q equals seed Eq. (1)-(2): F_ji = Kn δn n + Kt δt t, torque R_i n × F_ji, for random q."""
    pk = _two_disks()
    net = linear.network_from_packing(pk)
    K = linear.stiffness(net).toarray()
    rng = np.random.default_rng(0)
    q = rng.normal(size=6)
    n = net.normal[0]
    t = np.array([-n[1], n[0]])
    Ri, Rj = pk.radius
    du = q[3:5] - q[0:2]
    dn = du @ n
    dt_ = du @ t - (Ri * q[2] + Rj * q[5])
    kt = pk.params["Kt"] / pk.params["Kn"]
    F_on_i = dn * n + kt * dt_ * t
    expect = np.concatenate([F_on_i, [Ri * kt * dt_], -F_on_i, [Rj * kt * dt_]])
    np.testing.assert_allclose(-K @ q, expect, rtol=1e-13, atol=1e-13)
    # energy = ½ kn δn² + ½ kt δt²
    assert 0.5 * q @ K @ q == pytest.approx(0.5 * dn**2 + 0.5 * kt * dt_**2, rel=1e-13)


def test_geometric_term_central_matches_fd_hessian():
    """With the geometric term the translational block is the Hessian of a central potential
    U(ℓ) with U'(ℓ0) = −N (N > 0 repulsive): K_n n⊗n − (N/ℓ) t⊗t, checked by finite differences."""
    pk = _two_disks()
    Nf = 0.7  # [F0], repulsive
    pk.normal_force = np.array([Nf])
    pk.tangential_force = np.array([0.0])
    net = linear.network_from_packing(pk)
    Kg = linear.stiffness(net, geometric=True).toarray() * pk.params["Kn"]
    Kn = pk.params["Kn"]
    r0 = pk.position[1] - pk.position[0]
    l0 = np.linalg.norm(r0)

    def U(d):  # d = relative displacement u_j − u_i
        l = np.linalg.norm(r0 + d)
        return -Nf * (l - l0) + 0.5 * Kn * (l - l0) ** 2

    h = 1e-4
    H = np.zeros((2, 2))
    for a in range(2):
        for b in range(2):
            ea, eb = np.eye(2)[a] * h, np.eye(2)[b] * h
            H[a, b] = (U(ea + eb) - U(ea - eb) - U(-ea + eb) + U(-ea - eb)) / (4 * h * h)
    t = np.array([-r0[1], r0[0]]) / l0
    Kt = pk.params["Kt"]
    # K's (j, j) translational block minus the tangential spring Kt t⊗t is the Hessian in u_j
    np.testing.assert_allclose(Kg[3:5, 3:5] - Kt * np.outer(t, t), H, rtol=1e-6, atol=1e-3 * Nf / l0)
    # and the geometric part is destabilizing for repulsive N, of relative size N/(Kn ℓ)
    K0 = linear.stiffness(net).toarray() * Kn
    assert (Kg[3:5, 3:5] - K0[3:5, 3:5]) @ t @ t == pytest.approx(-Nf / l0, rel=1e-10)


def _network_with_mechanisms(seed=2):
    """A disordered test network plus: one rattler (contacts removed), one dangling grain
    (1 contact) and a dangling pair (a 1-contact grain hanging on a 2-contact grain)."""
    rng = np.random.default_rng(seed)
    pk = linear.disordered_test_packing(10, 10, rng)
    ci, cj = pk.ci.copy(), pk.cj.copy()
    deg = np.bincount(ci, minlength=pk.n) + np.bincount(cj, minlength=pk.n)
    keep = np.ones(len(ci), bool)
    rattler, dangle = 11, 47
    keep &= (ci != rattler) & (cj != rattler)
    inc = np.nonzero(((ci == dangle) | (cj == dangle)) & keep)[0]
    keep[inc[1:]] = False
    # dangling pair: grains a, b; b keeps only its contact with a, a keeps one other contact
    a, b = 73, None
    inc_a = np.nonzero(((ci == a) | (cj == a)) & keep)[0]
    other = [c for c in inc_a if rattler not in (ci[c], cj[c]) and dangle not in (ci[c], cj[c])]
    c_ab = other[0]
    b = cj[c_ab] if ci[c_ab] == a else ci[c_ab]
    c_anchor = other[1]
    for c in np.nonzero((ci == a) | (cj == a) | (ci == b) | (cj == b))[0]:
        if c not in (c_ab, c_anchor):
            keep[c] = False
    pk2 = linear.packing_from_contacts(pk.position, pk.radius, pk.lengths, ci[keep], cj[keep])
    return pk2, (rattler, dangle, a, b)


def test_stiffness_symmetric_psd_with_exact_zero_modes():
    pk, planted = _network_with_mechanisms()
    net = linear.network_from_packing(pk)
    K = linear.stiffness(net)
    Kd = K.toarray()
    assert np.abs(Kd - Kd.T).max() == 0.0
    md = net.mass_diag()
    s = 1 / np.sqrt(md)
    w = np.linalg.eigvalsh(s[:, None] * Kd * s[None, :])
    assert w.min() > -1e-10 * w.max()  # positive semi-definite
    keep, info = linear.backbone(net.n, net.ci, net.cj)
    assert info["n_rattlers"] >= 1
    assert not keep[list(planted)].any()  # the planted rattler, dangling grain and pair are peeled
    assert info["rounds"] >= 2  # the pair needs two rounds
    n_zero = int(np.sum(np.abs(w) < linear.ZERO_TOL * w.max()))
    # 2 translations + 3 per rattler + (3 − 2) per dangling grain ... = 2 + 3 n_removed − 2 n_removed_contacts
    assert info["expected_zero_modes"] == 2 + 3 * info["n_removed"] - 2 * info["n_removed_contacts"] > 8
    assert n_zero == info["expected_zero_modes"]
    # a clear gap above the zero modes
    assert np.sort(np.abs(w))[n_zero] > 1e3 * linear.ZERO_TOL * w.max()
    rep, bb, Kb = linear.analyse_floppy(net)
    assert rep.n_zero_backbone == 2 and rep.n_floppy_backbone == 0
    T = linear.translations(bb.n, bb.mass_diag())
    assert np.abs(Kb @ T).max() < 1e-12


def test_floppy_backbone_mechanism_detected_numerically():
    """A chain of three 2-contact grains bridging two anchors passes the local peeling (every
    grain has 2 contacts) but is a mechanism (9 dofs, 8 constraints): the measured null space of
    the backbone must find it, and the static solver must still equilibrate strain loads."""
    rng = np.random.default_rng(5)
    pk = linear.disordered_test_packing(12, 12, rng)
    ci, cj = pk.ci, pk.cj
    # pick a path of three grains p1-p2-p3 with an anchor at each end, strip their other contacts
    adj = {}
    for a, b in zip(ci, cj):
        adj.setdefault(a, set()).add(b)
        adj.setdefault(b, set()).add(a)
    p2 = 70
    nb = sorted(adj[p2])
    p1, p3 = next((x, y) for x in nb for y in nb if x < y and y not in adj[x])
    a1 = sorted(adj[p1] - {p2, p3} - adj[p3])[0]
    a3 = sorted(adj[p3] - {p2, p1, a1} - adj[p1])[0]
    allowed = {frozenset((p1, p2)), frozenset((p2, p3)), frozenset((a1, p1)), frozenset((p3, a3))}
    chain = {p1, p2, p3}
    keep = np.array([not ({a, b} & chain) or frozenset((a, b)) in allowed for a, b in zip(ci, cj)])
    pk2 = linear.packing_from_contacts(pk.position, pk.radius, pk.lengths, ci[keep], cj[keep])
    net = linear.network_from_packing(pk2)
    rep, bb, Kb = linear.analyse_floppy(net)
    assert rep.keep[[p1, p2, p3]].all()  # the local peeling does not see the chain
    rep0, _, _ = linear.analyse_floppy(linear.network_from_packing(pk))
    assert rep0.n_floppy_backbone == 0
    assert rep.n_floppy_backbone == 1
    from dem.moduli import compute_moduli

    r = compute_moduli(pk2, with_omega0=False)
    assert r["n_floppy_backbone"] == 1
    assert r["strain_unbalanced_fraction"] < 1e-8
    assert np.isfinite(r["C11"]) and r["C11"] > 0


def test_empty_network_is_bad_input(tmp_path):
    pk = Packing(lengths=[4.0, 4.0], position=[[1.0, 1.0], [3.0, 3.0]], radius=[0.5, 0.5],
                 params={"Kn": 1e5, "Kt": 1e5, "mu": 0.3, "F0": 1.0, "D0": 0.0})
    with pytest.raises(InputError, match="no contacts"):
        linear.network_from_packing(pk)
    f = tmp_path / "empty.h5"
    write_packing(f, pk)
    for cmd in (["moduli", str(f)], ["waves", str(f), "--polarization", "P", "--omega", "1", "--out", str(tmp_path / "w.h5")]):
        r = subprocess.run([sys.executable, "-m", "dem", *cmd], capture_output=True, text=True)
        assert r.returncode == 2
        assert r.stderr.count("\n") == 1 and "no contacts" in r.stderr and "Traceback" not in r.stderr


def test_geometric_term_with_a_tangential_force_is_the_symmetric_part_of_the_turning_force():
    """Module doc: a contact force of fixed magnitudes (force on j = N n − T t) turning with the
    branch has the Jacobian −G, G = −(N/ℓ) t⊗t − (T/ℓ) n⊗t; the stiffness keeps its symmetric
    part. The Jacobian here is taken by finite differences of the turned force itself."""
    pk = _two_disks()
    Nf, Tf = 0.7, 0.3  # [F0]
    pk.normal_force = np.array([Nf])
    pk.tangential_force = np.array([Tf])
    net = linear.network_from_packing(pk)
    Kn = pk.params["Kn"]
    dK = (linear.stiffness(net, geometric=True) - linear.stiffness(net)).toarray() * Kn
    n0, t0 = net.normal[0], net.tangent[0]
    r0 = pk.position[1] - pk.position[0]
    turn = 1.0 if n0[0] * t0[1] - n0[1] * t0[0] > 0 else -1.0  # t = n turned by ±90°, as the network's

    def f_j(d):
        n = (r0 + d) / np.linalg.norm(r0 + d)
        return Nf * n - Tf * turn * np.array([-n[1], n[0]])

    h = 1e-6
    G = -np.stack([(f_j(e) - f_j(-e)) / (2 * h) for e in np.eye(2) * h], axis=1)
    sym = 0.5 * (G + G.T)
    assert abs(Tf / np.linalg.norm(r0)) > 0.1 * np.abs(sym).max()  # the tangential part matters
    for blk, s in (((slice(3, 5), slice(3, 5)), 1), ((slice(0, 2), slice(0, 2)), 1), ((slice(0, 2), slice(3, 5)), -1)):
        np.testing.assert_allclose(dK[blk], s * sym, rtol=1e-6, atol=1e-9)
