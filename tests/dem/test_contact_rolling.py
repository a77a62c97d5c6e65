"""Rolling resistance and tangential damping of the contact law, by hand on two disks, and
force = −∂U with a rolling spring.

The law (dem.contact): the rolling spring ψ grows by (ω_i − ω_j) dt, the moment on i is
M = −K_r ψ (+K_r ψ on j), capped at |M| ≤ μ_r N_e; the tangential dashpot adds
c_t 2 sqrt(m_ij K_t) v_t to T while the contact sticks (m_ij = m_i m_j/(m_i + m_j)).
Expected values below are derived from those statements, not read back from the engine.
"""
import copy
import math

import numpy as np
import pytest

from dem import contact
from dem.io import Packing
from dem.state import Sim

pytestmark = pytest.mark.usefixtures("one_thread")

KN = 1e5


def pair(h=1.0 / KN, r=(0.5, 0.5), **params):
    """Two disks along x in contact with overlap h [d_max] (h = F0/K_n: N = 0, N_e = F0)."""
    p = dict(Kn=KN, Kt=KN, mu=0.3, F0=1.0, D0=0.0)
    p.update(params)
    d = r[0] + r[1] - h
    pk = Packing(lengths=[20, 20], position=[[5, 5], [5 + d, 5]], radius=list(r), params=p)
    pk.ci, pk.cj = np.array([0]), np.array([1])
    pk.normal = np.array([[1.0, 0]])
    pk.overlap = np.array([h])
    pk.normal_force = contact.normal_force([h], KN, 1.0, 0.0)
    pk.tangential_force = np.zeros(1)
    pk.tangential_spring = np.zeros(1)
    return pk


def test_rolling_moment_is_minus_Kr_psi_up_to_the_cap_then_unloads_elastically():
    Kr, mu_r = 5.0, 0.02  # [F0 d_max], [d_max]: cap μ_r N_e = 0.02 F0 d_max at N_e = F0
    sim = Sim.from_packing(pair(Kr=Kr, mu_r=mu_r), damping=0.0)
    dpsi = 1e-4  # rolling increment per update [rad]
    w = 0.5 * dpsi / sim.dt
    # counter-rotation of equal disks: R_i ω_i + R_j ω_j = 0, the tangential spring stays 0
    sim.omega[:] = [w, -w]
    cap = mu_r * 1.0  # μ_r N_e [F0 d_max]
    psi = 0.0
    for n in range(60):
        sim.compute_forces(update=True)
        psi = min(psi + dpsi, cap / Kr)
        F, T = sim.force_F0()
        M = -Kr * psi
        assert T[0] == pytest.approx(M, rel=1e-9, abs=1e-15), n
        assert T[1] == pytest.approx(-M, rel=1e-9, abs=1e-15), n
        assert np.abs(F).max() < 1e-9  # rolling creates no force
    assert abs(T[0]) == pytest.approx(cap, rel=1e-12)  # the cap was reached and held
    # reverse: the spring unloads from the cap at the same stiffness (no jump to −cap)
    sim.omega[:] = [-w, w]
    for n in range(10):
        sim.compute_forces(update=True)
        psi -= dpsi
        F, T = sim.force_F0()
        assert T[0] == pytest.approx(-Kr * psi, rel=1e-9), n
    assert abs(T[0]) < cap


def test_rolling_cap_scales_with_the_elastic_normal_force():
    # twice the overlap at the same F0: N_e = 2 F0, the cap doubles; the adhesion F0 does not
    # count (the cap is on N_e = K_n h, not on N = K_n h − F0 = F0)
    Kr, mu_r = 5.0, 0.02
    sim = Sim.from_packing(pair(h=2.0 / KN, Kr=Kr, mu_r=mu_r), damping=0.0)
    sim.omega[:] = [0.5, -0.5]
    sim.dt = 0.1  # one update rolls 0.1 rad: far past the cap
    sim.compute_forces(update=True)
    _, T = sim.force_F0()
    assert T[0] == pytest.approx(-mu_r * 2.0, rel=1e-9)


def test_free_rolling_oscillation_has_the_frequency_of_the_rolling_spring():
    # equal disks counter-rotating: ψ̈ = ω̇_i − ω̇_j = −K_r ψ (1/I_i + 1/I_j), Ω = sqrt(2 K_r / I)
    # [1/t0 with K_r/K_n]; the tangential spring stays unloaded by symmetry. A flipped sign
    # of M makes ψ grow exponentially instead.
    Kr = 5.0
    sim = Sim.from_packing(pair(Kr=Kr, mu_r=10.0), damping=0.0)
    I = sim.inertia[0]
    Om = math.sqrt(2 * (Kr / KN) / I)  # [1/t0]
    w0 = 2e-5
    sim.omega[:] = [w0, -w0]
    period = 2 * math.pi / Om
    n = int(round(0.5 * period / sim.dt))
    ts, ws = [], []
    for _ in range(40):
        sim.step(n // 40)
        ts.append(sim.time)
        ws.append(sim.omega[0])
    ts, ws = np.array(ts), np.array(ws)
    np.testing.assert_allclose(ws, w0 * np.cos(Om * ts), atol=2e-3 * w0)
    assert abs(sim.omega[0] + sim.omega[1]) < 1e-12 * w0 + 1e-18


def test_tangential_dashpot_decays_a_sticking_oscillation_at_its_damping_ratio():
    # rotations frozen, no normal damping: the relative tangential displacement is a damped
    # oscillator m_ij ξ̈ = −K_t ξ − ζ 2 sqrt(m_ij K_t) ξ̇, whose successive maxima of ξ̇ shrink
    # by exp(−2π ζ/sqrt(1 − ζ²)) per period. Amplitude far below the Coulomb limit.
    zeta = 0.1
    pk = pair(damping_t=zeta)
    pk.inertia = np.full(2, 1e12)
    sim = Sim.from_packing(pk, damping=0.0)
    v = 1e-7
    sim.vel[0] = [0, -0.5 * v]
    sim.vel[1] = [0, 0.5 * v]
    sim.dt = 0.01
    meff = sim.mass[0] * sim.mass[1] / (sim.mass[0] + sim.mass[1])
    Om = math.sqrt(1.0 / meff) * math.sqrt(1 - zeta**2)  # [1/t0], K_t = K_n
    vt = []
    for _ in range(int(3.2 * 2 * math.pi / Om / sim.dt)):
        sim.step(1)
        vt.append(sim.vel[1, 1] - sim.vel[0, 1])
    vt = np.array(vt)
    peaks = [k for k in range(1, len(vt) - 1) if vt[k] > vt[k - 1] and vt[k] >= vt[k + 1] and vt[k] > 0]
    assert len(peaks) >= 3
    ratio = vt[peaks[2]] / vt[peaks[1]]
    assert ratio == pytest.approx(math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2)), rel=5e-3)
    # period of the damped oscillator
    assert (peaks[2] - peaks[1]) * sim.dt == pytest.approx(2 * math.pi / Om, rel=5e-3)
    c = sim.contact_arrays()
    assert abs(c["tangential_force"][0]) < 0.01 * 0.3  # never near the Coulomb limit


def test_tangential_dashpot_is_off_while_sliding():
    # past the Coulomb limit the force is exactly μ N_e, whatever the damping
    pk = pair(damping_t=0.5, mu=0.3)
    pk.inertia = np.full(2, 1e12)
    sim = Sim.from_packing(pk, damping=0.0)
    sim.vel[1] = [0, 1e-3]
    sim.dt = 0.1  # one update slides the spring far past μ N_e / K_t = 3e-6
    sim.compute_forces(update=True)
    F, _ = sim.force_F0()
    assert F[0, 1] == pytest.approx(0.3 * 1.0, rel=1e-9)  # T on 0 along +y (toward 1's motion)


# ---- force and torque = −∂U with rolling springs --------------------------------------------

def _cluster(seed, Kr):
    rng = np.random.default_rng(seed)
    n = 10
    radius = rng.uniform(0.3, 0.5, n)
    pos = np.zeros((n, 2))
    for i in range(1, n):
        while True:
            j = rng.integers(0, i)
            ang = rng.uniform(0, 2 * np.pi)
            p = pos[j] + (radius[i] + radius[j] - rng.uniform(1e-5, 4e-5)) * np.array([np.cos(ang), np.sin(ang)])
            if np.all(np.sqrt(((pos[:i] - p) ** 2).sum(1)) > radius[:i] + radius[i] - 5e-5):
                pos[i] = p
                break
    pk = Packing(lengths=[40, 40], position=pos + 20, radius=radius,
                 params=dict(Kn=KN, Kt=0.5 * KN, mu=0.5, F0=1.0, D0=0.0, Kr=Kr, mu_r=1.0))
    sim = Sim.from_packing(pk, damping=0.0)
    sim.compute_forces(update=True)
    on = sim.act != 0
    sim.xi[:] = np.where(on, rng.uniform(-2e-6, 2e-6, len(sim.xi)), 0.0)
    sim.psi[:] = np.where(on, rng.uniform(-1e-3, 1e-3, len(sim.psi)), 0.0)
    sim.compute_forces(update=False)
    return sim


def _energy_after(sim, i, dof, eps):
    pos = sim.pos.copy()
    vel = np.zeros_like(sim.vel)
    om = np.zeros_like(sim.omega)
    if dof < 2:
        pos[i, dof] += eps
        vel[i, dof] = eps / sim.dt
    else:
        om[i] = eps / sim.dt
    act, xi, psi = sim.act.copy(), sim.xi.copy(), sim.psi.copy()
    s = copy.copy(sim)
    s.pos, s.vel, s.omega = pos, vel, om
    s.edot = np.zeros(2)
    s._scatter(act, xi, psi, sim.par, True, np.zeros_like(sim.force), np.zeros_like(sim.torque),
               np.zeros_like(sim.srow), np.zeros(4))
    return contact.elastic_energy(pos, sim.radius, sim.L, sim.start, sim.nbr, sim.shx, sim.shy, act, xi, psi,
                                  contact.param_vector(sim.params))


@pytest.mark.parametrize("seed", [2, 7])
def test_force_and_torque_are_minus_gradient_with_rolling_springs(seed):
    Kr = 50.0  # [F0 d_max]: rolling moments K_r ψ ~ 0.05 F0 d_max, comparable to R T
    sim = _cluster(seed, Kr)
    F, T = sim.force_F0()
    assert np.count_nonzero(sim.act) >= 9
    roll = np.abs(Kr * sim.psi).max()
    assert roll > 0.3 * np.abs(T).max()  # the rolling moments weigh in the torques
    eps = 1e-8
    for i in range(len(sim.radius)):
        for dof in range(3):
            g = (_energy_after(sim, i, dof, eps) - _energy_after(sim, i, dof, -eps)) / (2 * eps)
            ref = F[i, dof] if dof < 2 else T[i]
            assert -g == pytest.approx(ref, rel=2e-4, abs=2e-4 * (1 + np.abs(F).max())), (i, dof)


def test_tangential_spring_follows_the_affine_motion_of_a_deforming_cell():
    # at rest in a cell deforming at strain rates (ε̇_x, ε̇_y) and shear rate γ̇, the contact
    # sees the affine relative velocity (ε̇_x b_x + γ̇ b_y, ε̇_y b_y) of its branch b: the spring
    # grows by its tangential part t·v_aff dt (each rate enters with its own sign and lever)
    from dem.integrate import TILT_RATE

    ang = 0.5
    r = (0.5, 0.4)
    d = r[0] + r[1] - 1.0 / KN
    pk = pair(r=r)
    pk.position = np.array([[5.0, 5.0], [5.0 + d * np.cos(ang), 5.0 + d * np.sin(ang)]])
    pk.normal = np.array([[np.cos(ang), np.sin(ang)]])
    sim = Sim.from_packing(pk, damping=0.0)
    for ex, ey, g in ((1e-6, 0.0, 0.0), (0.0, -2e-6, 0.0), (0.0, 0.0, 3e-6), (1e-6, -2e-6, 3e-6)):
        sim.xi[:] = 0.0
        sim.edot[:] = [ex, ey]
        sim.tilt[TILT_RATE] = g
        sim.compute_forces(update=True)
        bx, by = d * np.cos(ang), d * np.sin(ang)
        tx, ty = -np.sin(ang), np.cos(ang)
        expected = ((ex * bx + g * by) * tx + ey * by * ty) * sim.dt
        got = sim.contact_arrays()["tangential_spring"][0]
        assert got == pytest.approx(expected, rel=1e-9, abs=1e-30), (ex, ey, g)
        assert abs(got) > 0
