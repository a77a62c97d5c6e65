"""Two-disk contact law by hand, force = −∂U (finite differences), ΣF = 0, Στ + Σ r×f = 0."""
import copy
import math

import numpy as np
import pytest

from dem import contact
from dem.io import Packing
from dem.simulate import evaluate, run
from dem.state import Sim


pytestmark = pytest.mark.usefixtures("one_thread")

KN = 1e5


def two_disks(h, r=(0.5, 0.4), v_rel=(0.0, 0.0), params=None, history=True):
    p = dict(Kn=KN, Kt=KN, mu=0.3, F0=1.0, D0=0.0)
    p.update(params or {})
    d = r[0] + r[1] - h
    pk = Packing(lengths=[20, 20], position=[[5, 5], [5 + d, 5]], radius=list(r), params=p,
                 velocity=[[0, 0], list(v_rel)])
    if history:
        pk.ci = np.array([0])
        pk.cj = np.array([1])
        pk.normal = np.array([[1.0, 0]])
        pk.overlap = np.array([h])
        pk.normal_force = contact.normal_force([h], KN, 1.0, 0.0)
        pk.tangential_force = np.zeros(1)
        pk.tangential_spring = np.zeros(1)
    return pk


def test_equilibrium_overlap_is_F0_over_Kn():
    pk = two_disks(3e-5)
    res = run(pk, 20000, damping=0.5)
    assert res.packing.overlap[0] == pytest.approx(1.0 / KN, rel=1e-6)
    assert abs(res.packing.normal_force[0]) < 1e-6


def test_tensile_strength_is_F0():
    # just in contact (h = 0+): the pair pulls with F0; just out (h < 0, D0 = 0): nothing
    f = evaluate(two_disks(1e-12)).force
    assert f[0, 0] == pytest.approx(1.0, rel=1e-6) and f[1, 0] == pytest.approx(-1.0, rel=1e-6)
    f = evaluate(two_disks(-1e-9)).force
    assert np.all(f == 0)


@pytest.mark.parametrize("frac,bound", [(0.95, True), (1.05, False)])
def test_escape_velocity_of_the_adhesion_well(frac, bound):
    # undamped: the pair at h = F0/Kn separates iff its kinetic energy ½ m_eff K_n v² [F0 d_max]
    # (v in d_max/t0, t0 = sqrt(m/K_n)) exceeds the well F0²/(2 K_n): v_c = F0/(K_n sqrt(m_eff))
    r = (0.5, 0.4)
    m = [4 * x * x for x in r]
    meff = m[0] * m[1] / (m[0] + m[1])
    vc = 1.0 / (KN * math.sqrt(meff))  # [d_max/t0]
    pk = two_disks(1.0 / KN, r=r, v_rel=(frac * vc, 0.0))
    res = run(pk, 3000, damping=0.0)
    assert (res.packing.n_contacts == 1) == bound


def test_coulomb_limit_and_spring_growth():
    h = 1.0 / KN  # equilibrium overlap: N_e = F0, Coulomb limit 0.3 F0
    vt = 1e-7  # [d_max/t0] tangential velocity of disk 1 (disk 0 moves opposite)
    pk = two_disks(h, r=(0.5, 0.5), v_rel=(0.0, vt), params=dict(mu=0.3))
    pk.inertia = np.full(2, 1e12)  # rotations frozen: the contact must slide
    pk.mass = np.full(2, 1e12)  # translations driven at constant velocity
    sim = Sim.from_packing(pk, damping=0.0)
    sim.dt = 0.1
    sim.vel[0] = [0, -vt]
    Ts, Ne = [], []
    for _ in range(300):
        sim.step(1)
        c = sim.contact_arrays()
        Ts.append(c["tangential_force"][0])
        Ne.append(KN * c["overlap"][0])
    Ts, Ne = np.array(Ts), np.array(Ne)
    assert np.all(np.abs(Ts) <= 0.3 * Ne * (1 + 1e-12))
    sliding = np.abs(np.abs(Ts) - 0.3 * Ne) < 1e-9 * Ne
    assert sliding.sum() >= 3  # the spring reached the Coulomb limit and slid: |T| = mu N_e
    # before sliding the spring grows by the relative tangential displacement: T = Kt (2 vt) t
    # (engine units: velocities d_max/t0, dt in t0, T = Kt xi in F0)
    assert Ts[0] == pytest.approx(KN * 2 * vt * sim.dt, rel=0.05)
    assert Ts[1] == pytest.approx(2 * Ts[0], rel=0.05)


@pytest.mark.parametrize("zeta", [0.0, 0.2, 0.5])
def test_normal_damping_restitution(zeta):
    # without adhesion, a linear spring-dashpot gives e = exp(-pi zeta / sqrt(1 - zeta^2))
    v = 1e-3
    pk = two_disks(-1e-3, v_rel=(-v, 0.0), params=dict(F0=0.0), history=False)
    res = run(pk, 3000, damping=zeta, dt=0.01)  # contact lasts ~170 steps
    out = res.packing
    vrel = out.velocity[1, 0] - out.velocity[0, 0]
    e = vrel / v
    assert out.n_contacts == 0
    assert e == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=0.02, abs=2e-3)
    if zeta > 0:
        assert e < 0.9


def _random_cluster(n=12, seed=3, box=40.0):
    rng = np.random.default_rng(seed)
    # a compact cluster of overlapping disks far from the cell boundaries
    radius = rng.uniform(0.25, 0.5, n)
    pos = np.zeros((n, 2))
    for i in range(1, n):
        while True:
            j = rng.integers(0, i)
            ang = rng.uniform(0, 2 * np.pi)
            d = radius[i] + radius[j] - rng.uniform(1e-5, 4e-5)
            p = pos[j] + d * np.array([np.cos(ang), np.sin(ang)])
            dd = np.sqrt(((pos[:i] - p) ** 2).sum(1))
            if np.all(dd > radius[:i] + radius[i] - 5e-5):
                pos[i] = p
                break
    pos += box / 2
    pk = Packing(lengths=[box, box], position=pos, radius=radius, params=dict(Kn=KN, Kt=KN, mu=0.5, F0=1.0, D0=0.0))
    return pk


def _sim_with_history(seed=3):
    pk = _random_cluster(seed=seed)
    sim = Sim.from_packing(pk, damping=0.0)
    rng = np.random.default_rng(seed + 1)
    act = sim.act.copy()
    # all listed touching pairs in contact, with random small springs (below the Coulomb limit)
    for k in range(len(sim.nbr)):
        pass
    sim.compute_forces(update=True)  # activates touching pairs
    sim.xi[:] = np.where(sim.act != 0, rng.uniform(-2e-6, 2e-6, len(sim.xi)), 0.0)
    del act
    sim.compute_forces(update=False)
    return sim


def _energy_after(sim, i, dof, eps):
    """Elastic energy after displacing grain i by eps along dof (0: x, 1: y, 2: rotation),
    with the tangential spring advanced by the incremental rule (frozen otherwise)."""
    pos = sim.pos.copy()
    vel = np.zeros_like(sim.vel)
    om = np.zeros_like(sim.omega)
    if dof < 2:
        pos[i, dof] += eps
        vel[i, dof] = eps / sim.dt
    else:
        om[i] = eps / sim.dt
    act = sim.act.copy()
    xi = sim.xi.copy()
    psi = sim.psi.copy()
    sim_d = copy.copy(sim)  # same list and stripes, displaced state
    sim_d.pos, sim_d.vel, sim_d.omega = pos, vel, om
    sim_d.edot = np.zeros(2)
    sim_d._scatter(act, xi, psi, sim.par, True, np.zeros_like(sim.force), np.zeros_like(sim.torque),
                   np.zeros_like(sim.srow), np.zeros(4))
    return contact.elastic_energy(pos, sim.radius, sim.L, sim.start, sim.nbr, sim.shx, sim.shy, act, xi, psi,
                                  contact.param_vector(sim.params))


def test_force_is_minus_gradient_of_energy():
    sim = _sim_with_history()
    F, T = sim.force_F0()
    assert np.count_nonzero(sim.act) >= 11
    eps = 1e-8
    for i in range(len(sim.radius)):
        for dof in range(3):
            g = (_energy_after(sim, i, dof, eps) - _energy_after(sim, i, dof, -eps)) / (2 * eps)
            ref = F[i, dof] if dof < 2 else T[i]
            assert -g == pytest.approx(ref, rel=2e-4, abs=2e-4 * (1 + np.abs(F).max()))


def test_total_force_and_angular_momentum_balance():
    sim = _sim_with_history(seed=5)
    F, T = sim.force_F0()
    assert np.abs(F.sum(0)).max() < 1e-9 * np.abs(F).max() * len(F)
    # internal forces (cluster away from the periodic boundaries): with the convention
    # torque = R_i T (lever arm R_i, not the distance to a contact point), each contact
    # contributes (R_i + R_j − |r_ij|) T = h T to Σ τ_i + Σ r_i × F_i: check this identity
    L = (sim.pos[:, 0] * F[:, 1] - sim.pos[:, 1] * F[:, 0]).sum() + T.sum()
    c = sim.contact_arrays()
    hT = float((c["overlap"] * c["tangential_force"]).sum())
    assert abs(hT) > 1e-7  # the springs are loaded
    assert abs(L - hT) < 1e-9 * (np.abs(F).max() * 40)
    assert np.abs(F).max() > 0.1  # non-trivial forces


@pytest.mark.parametrize("h,D0", [(2e-5, 0.0), (1e-12, 0.0), (3e-5, 0.1), (-0.04, 0.1)])
def test_contact_table_force_is_the_numpy_reference(h, D0):
    # the kernel's per-contact N (contact_table) and the numpy reference of the law agree
    sim = Sim.from_packing(two_disks(h, params=dict(D0=D0)))
    c = sim.contact_arrays()
    assert len(c["i"]) == 1
    ref = contact.normal_force(c["overlap"], KN, 1.0, D0)
    assert c["normal_force"][0] == pytest.approx(float(ref[0]), rel=1e-12, abs=1e-12)
    # force on grain 0 from grain 1: −N n with n = +x
    assert evaluate(two_disks(h, params=dict(D0=D0))).force[0, 0] == pytest.approx(-float(ref[0]), rel=1e-9,
                                                                                   abs=1e-9)


@pytest.mark.parametrize("ang", [math.pi / 2, 2.3])
def test_normal_damping_restitution_along_any_direction(ang):
    # the dashpot acts on the normal relative velocity n·(v_j − v_i) whatever the contact's
    # direction: the restitution of a head-on collision along ang is the same e(ζ)
    zeta, v = 0.3, 1e-3
    n = np.array([math.cos(ang), math.sin(ang)])
    r = (0.5, 0.4)
    p = dict(Kn=KN, Kt=KN, mu=0.3, F0=0.0, D0=0.0)
    x0 = np.array([5.0, 5.0])
    pk = Packing(lengths=[20, 20], position=[x0, x0 + (r[0] + r[1] + 1e-3) * n], radius=list(r), params=p,
                 velocity=[[0, 0], list(-v * n)])
    out = run(pk, 3000, damping=zeta, dt=0.01).packing
    e = float((out.velocity[1] - out.velocity[0]) @ n) / v
    assert out.n_contacts == 0
    assert e == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=0.02)


@pytest.mark.parametrize("ang", [0.4, 2.3])
def test_contact_table_geometry_of_an_oblique_pair(ang):
    # the table's normal is the unit vector from i to j, its overlap R_i + R_j − d, its force
    # the law's, and the elastic energy the reference U(h) of that overlap (h = 5 F0/K_n:
    # N = 4 F0, U = 7.5e-5 F0 d_max)
    h = 5e-5
    n = np.array([math.cos(ang), math.sin(ang)])
    r = (0.5, 0.4)
    p = dict(Kn=KN, Kt=KN, mu=0.3, F0=1.0, D0=0.0)
    x0 = np.array([8.0, 8.0])
    pk = Packing(lengths=[20, 20], position=[x0, x0 + (r[0] + r[1] - h) * n], radius=list(r), params=p)
    pk.ci, pk.cj = np.array([0]), np.array([1])
    pk.normal, pk.overlap = n[None, :].copy(), np.array([h])
    pk.normal_force = contact.normal_force([h], KN, 1.0, 0.0)
    pk.tangential_force = np.zeros(1)
    pk.tangential_spring = np.zeros(1)
    sim = Sim.from_packing(pk)
    c = sim.contact_arrays()
    assert len(c["i"]) == 1
    i, j = int(c["i"][0]), int(c["j"][0])
    d = sim.pos[j] - sim.pos[i]
    np.testing.assert_allclose(c["normal"][0], d / np.linalg.norm(d), rtol=0, atol=1e-12)
    assert abs(abs(c["normal"][0] @ n) - 1) < 1e-12
    assert c["overlap"][0] == pytest.approx(h, rel=1e-6)
    assert c["normal_force"][0] == pytest.approx(KN * h - 1.0, rel=1e-6)
    U = contact.contact_energy(np.array([h]), 0.0, 0.0, KN, KN, 0.0, 1.0, 0.0)
    assert float(U[0]) == pytest.approx(0.5 * KN * h * h - h, rel=1e-12)
    assert sim.elastic_energy() == pytest.approx(float(U[0]), rel=1e-6)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_coulomb_cap_holds_for_either_direction_of_sliding(sign):
    # a tangential spring stretched far beyond the cap (K_t ξ = 100 F0 ≫ μ N_e) gives a
    # tangential force of magnitude μ N_e = μ K_n h with the spring's sign, either way
    h = 3e-5  # N_e = K_n h = 3 F0: cap 0.9 F0 at μ = 0.3
    pk = two_disks(h)
    pk.tangential_spring = np.array([sign * 100.0 / KN])
    pk.tangential_force = np.array([sign * 100.0])
    out = evaluate(pk)
    free = evaluate(two_disks(h))
    ft = out.force[0, 1] - free.force[0, 1]  # the contact is along x: y is tangential
    assert abs(ft) == pytest.approx(0.3 * KN * h, rel=1e-9)
    # the same direction as the force of a spring stretched below the cap (0.1 F0)
    below = evaluate(_stretched(h, sign * 0.1 / KN)).force[0, 1] - free.force[0, 1]
    assert abs(below) == pytest.approx(0.1, rel=1e-6) and np.sign(ft) == np.sign(below)


def _stretched(h, xi):
    pk = two_disks(h)
    pk.tangential_spring = np.array([xi])
    pk.tangential_force = np.array([KN * xi])
    return pk
