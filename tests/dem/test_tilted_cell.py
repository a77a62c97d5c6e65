"""The periodic cell with a tilt (a_1 = (L_x, 0), a_2 = (xy, L_y)) and its shear degree of
freedom: the neighbour list against an enumeration of images, invariance under lattice
translations, −∂U/∂γ = A σ_xy with the incremental spring rule, undamped energy
conservation on an exact lattice that closes only through the tilt, the incremental shear
stiffness of a real packing against the independent linear network (dem.moduli), and the
barostat's shear degree of freedom nulling the shear stress."""
import copy
import math

import numpy as np
import pytest

from dem import contact, integrate, neighbors
from dem.integrate import TILT_RATE, TILT_XY
from dem.io import Packing, read_packing, write_packing
from dem.lammps import fill_contacts
from dem.simulate import run
from dem.state import Sim

pytestmark = pytest.mark.usefixtures("one_thread")


def tilted_lattice(nx=8, ny=7, overlap=4e-5, seed=0, v=2e-6, mu=10.0):
    """A compressed triangular lattice of equal disks with an odd number of rows: periodic
    only in the cell of tilt xy = a/2 (the rows alternate their offset), every contact closed,
    random small velocities and spins [d_max/t0]."""
    a = 1.0 - overlap
    pos = np.array([[(i + 0.5 * (j % 2)) * a, j * a * np.sqrt(3) / 2] for j in range(ny) for i in range(nx)])
    rng = np.random.default_rng(seed)
    n = len(pos)
    pk = Packing(lengths=[nx * a, ny * a * np.sqrt(3) / 2], position=pos + 0.01, radius=np.full(n, 0.5),
                 params=dict(Kn=1e5, Kt=1e5, mu=mu, F0=1.0, D0=0.0), tilt=0.5 * a,
                 velocity=rng.normal(scale=v, size=(n, 2)), angular_velocity=rng.normal(scale=v, size=n))
    pk.velocity -= pk.velocity.mean(0)
    fill_contacts(pk)
    return pk


@pytest.mark.parametrize("n,L,xy,extra,seed", [
    (400, (30.0, 15.0), 0.37, 0.1, 0),
    (300, (12.0, 12.0), -2.1, 0.3, 1),
    (200, (14.0, 9.0), 1e-4, 0.2, 2),
    (20, (2.5, 6.0), 0.4, 0.2, 3),  # fewer than 3 list cells along x
    (30, (6.0, 2.4), -0.3, 0.0, 4),  # fewer than 3 along y
])
def test_neighbour_list_in_a_tilted_cell_equals_the_image_enumeration(n, L, xy, extra, seed):
    rng = np.random.default_rng(seed)
    L = np.asarray(L, float)
    pos = rng.random((n, 2)) * L * 3 - L  # outside the cell too: the wrap brings them in
    radius = rng.uniform(0.25, 0.5, n)
    neighbors.wrap_positions(pos, L, xy)
    assert np.all((pos >= 0) & (pos < L))
    cell = 2 * radius.max() + extra
    start, nbr, shx, shy = neighbors.build(pos, radius, L, extra, cell, xy)
    got = set()
    for i in range(n):
        assert np.all(np.diff(nbr[start[i]:start[i + 1]]) > 0)
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            d = pos[j] - pos[i] + shx[k] * np.array([L[0], 0.0]) + shy[k] * np.array([xy, L[1]])
            assert np.linalg.norm(d) < radius[i] + radius[j] + extra + 1e-12
            got.add((i, int(j)))
    ref = set(neighbors.brute_force_pairs(pos, radius, L, extra, xy))
    assert got == ref and len(ref) > 0
    # the stripes of the race-free scatter stay disjoint per colour across the tilted seam
    sstart, srows, ns = integrate.stripes(pos, L, cell, xy)
    stripe = np.empty(n, int)
    for s in range(ns):
        stripe[srows[sstart[s]:sstart[s + 1]]] = s
    if ns >= 3:
        for i in range(n):
            for j in nbr[start[i]:start[i + 1]]:
                assert (stripe[j] - stripe[i]) % ns in (0, 1, ns - 1)


def test_moving_grains_by_lattice_vectors_changes_nothing():
    pk = tilted_lattice(mu=0.05, v=3e-5)
    a = run(pk, 300, damping=0.1).packing  # springs loaded, some sliding
    rng = np.random.default_rng(1)
    moved = copy.deepcopy(a)
    m = rng.integers(-2, 3, size=(a.n, 2))
    moved.position = a.position + m[:, :1] * np.array([a.lengths[0], 0.0]) + m[:, 1:] * np.array(
        [a.tilt, a.lengths[1]])
    s1, s2 = Sim.from_packing(a), Sim.from_packing(moved)
    assert np.allclose(s1.pos, s2.pos, rtol=0, atol=1e-12)  # wrapped back to the same place
    assert np.allclose(s1.force, s2.force, rtol=1e-9, atol=1e-15)
    assert s1.stress == pytest.approx(s2.stress, rel=1e-9, abs=1e-15)
    assert s1.elastic_energy() == pytest.approx(s2.elastic_energy(), rel=1e-12)


def _shear_energy(sim, eps):
    """Elastic energy [F0 d_max] after a simple shear x ← x + eps y of grains and cell, the
    tangential springs advanced by the incremental rule over one step of shear rate eps/dt."""
    s = copy.copy(sim)
    s.pos = sim.pos.copy()
    s.pos[:, 0] += eps * s.pos[:, 1]
    s.tilt = sim.tilt.copy()
    s.tilt[TILT_XY] += eps * sim.L[1]
    s.tilt[TILT_RATE] = eps / sim.dt
    s.vel = np.zeros_like(sim.vel)
    s.omega = np.zeros_like(sim.omega)
    s.edot = np.zeros(2)
    act, xi, psi = sim.act.copy(), sim.xi.copy(), sim.psi.copy()
    s._scatter(act, xi, psi, sim.par, True, np.zeros_like(sim.force), np.zeros_like(sim.torque),
               np.zeros_like(sim.srow), np.zeros(4))
    return contact.elastic_energy(s.pos, s.radius, s.L, s.start, s.nbr, s.shx, s.shy, act, xi, psi,
                                  contact.param_vector(s.params), s.tilt[TILT_XY])


def test_shear_stress_is_minus_the_energy_gradient_in_the_shear():
    """σ_xy = −(1/A) ∂U/∂γ (compression positive, σ = (1/A) Σ f_{i→j} ⊗ r_ij) for the simple
    shear of a tilted cell whose springs carry load, by central differences."""
    pk = tilted_lattice(mu=10.0, v=3e-5)
    a = run(pk, 400, damping=0.0).packing
    sim = Sim.from_packing(a, damping=0.0)
    sim.compute_forces()
    assert np.abs(a.tangential_force).max() > 1e-3  # the springs are loaded
    eps = 1e-9
    dU = (_shear_energy(sim, eps) - _shear_energy(sim, -eps)) / (2 * eps)
    sxy = sim.stress_tensor()[0, 1]  # [F0/d_max]
    area = sim.L[0] * sim.L[1]
    assert -dU / area == pytest.approx(sxy, rel=1e-4)


def test_undamped_energy_is_conserved_in_a_tilted_cell():
    pk = tilted_lattice()
    res = run(pk, 4000, damping=0.0, record_every=200)
    e = res.record["kinetic"] + res.record["elastic"]
    ke0 = res.record["kinetic"][0]
    assert res.packing.n_contacts == 3 * pk.n  # all closed, the ones across the tilted seam too
    assert res.packing.tilt == pk.tilt
    assert np.ptp(res.record["kinetic"]) > 0.1 * ke0
    assert np.ptp(e) < 0.1 * ke0
    p0 = (pk.mass[:, None] * pk.velocity).sum(0)
    p1 = (res.packing.mass[:, None] * res.packing.velocity).sum(0)
    assert np.abs(p1 - p0).max() < 1e-12


def test_tilted_packing_round_trips_and_continues_bitwise(tmp_path):
    pk = tilted_lattice(mu=0.05, v=3e-5)
    a = run(pk, 300, damping=0.1).packing
    a.tilt_rate = 1e-7
    write_packing(tmp_path / "a.h5", a)
    b = read_packing(tmp_path / "a.h5")
    assert (b.tilt, b.tilt_rate) == (a.tilt, a.tilt_rate)
    c1, c2 = run(a, 300, damping=0.1).packing, run(b, 300, damping=0.1).packing
    assert np.array_equal(c1.position, c2.position) and np.array_equal(c1.tangential_spring, c2.tangential_spring)


def test_incremental_shear_stiffness_is_the_linear_network_modulus(small_packing):
    """A real packing sheared quasistatically (γ = ±2e-6 at a constant shear rate of the
    cell, then relaxed, the springs loading incrementally) stiffens its shear stress by
    −dσ_xy/dγ = (C_xyxy + C_xyyx)/2 of dem.moduli, the linear network: two independent
    methods (the nonlinear engine in a tilting cell; the stiffness matrix of the contacts)."""
    from dem.moduli import compute_moduli

    pk = read_packing(small_packing)
    C = compute_moduli(pk, with_omega0=False)["C_tensor"]  # order xx, xy, yx, yy [K_N]
    want = 0.5 * (C[1][1] + C[1][2])
    for g in (2e-6, -2e-6):
        sim = Sim.from_packing(pk, damping=0.5)
        sim.dt = 0.3 * math.sqrt(sim.mass.min())
        sim.set_barostat(None)
        sim.compute_forces()
        s0 = sim.stress_tensor()
        nramp = 2000
        sim.tilt[TILT_RATE] = g / (nramp * sim.dt)  # a fixed cell keeps its prescribed shear rate
        sim.step(nramp)
        sim.tilt[TILT_RATE] = 0.0
        sim.step(15000)
        gam = sim.tilt[TILT_XY] / sim.L[1]
        assert gam == pytest.approx(g, rel=1e-9)
        d = (sim.stress_tensor() - s0) / pk.params["Kn"]
        assert -0.5 * (d[0, 1] + d[1, 0]) / gam == pytest.approx(want, rel=0.02)


def test_shear_degree_of_freedom_nulls_the_shear_stress(small_packing):
    """The barostat with the shear degree of freedom brings |σ_xy| from its residual value in
    the rectangular cell to below 1e-3 P by a tilt of the size σ_xy/G; without it σ_xy stays."""
    from dem.moduli import compute_moduli

    pk = read_packing(small_packing)
    P = pk.pressure
    out = {}
    for shear in (False, True):
        sim = Sim.from_packing(pk, damping=0.5)
        sim.dt = 0.3 * math.sqrt(sim.mass.min())
        sim.set_barostat(P, cell_mass=0.5, damping_rate=0.5, inertial_number=0.03, shear=shear)
        s0 = sim.stress_tensor()
        sim.step(30000)
        out[shear] = (s0, sim.stress_tensor(), sim.shear_strain)
    s0, s_off, g_off = out[False]
    assert g_off == 0.0
    sxy0 = 0.5 * (s0[0, 1] + s0[1, 0])
    assert abs(sxy0) > 5e-3 * P  # the packing has a residual shear stress to remove
    assert abs(0.5 * (s_off[0, 1] + s_off[1, 0]) - sxy0) < 0.1 * abs(sxy0)
    _, s_on, g_on = out[True]
    assert abs(0.5 * (s_on[0, 1] + s_on[1, 0])) < 1e-3 * P
    C = compute_moduli(pk, with_omega0=False)["C_tensor"]
    G = 0.5 * (C[1][1] + C[1][2]) * pk.params["Kn"]  # [F0/d_max]
    assert g_on == pytest.approx(sxy0 / G, rel=0.5)  # the elastic strain, in sign and size


def test_tilted_packing_round_trips_through_a_lammps_triclinic_data_file(tmp_path):
    from dem.lammps import read_lammps_data, write_lammps_data

    pk = tilted_lattice()
    write_lammps_data(tmp_path / "t.data", pk)
    assert "xy xz yz" in (tmp_path / "t.data").read_text()
    back = read_lammps_data(tmp_path / "t.data", pk.params)
    assert back.tilt == pk.tilt and back.n_contacts == pk.n_contacts == 3 * pk.n
    assert np.allclose(back.position, pk.position, atol=1e-12)
