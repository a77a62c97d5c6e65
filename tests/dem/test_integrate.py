"""Undamped energy conservation, save/load continuing bitwise, thread-count independence."""
import numpy as np
import pytest

from dem import contact
from dem.simulate import run
from dem.io import Packing, read_packing, write_packing
from dem.lammps import fill_contacts



pytestmark = pytest.mark.usefixtures("one_thread")

def lattice(nx=8, ny=8, overlap=4e-5, seed=0, v=2e-6, mu=10.0):
    """A compressed triangular lattice of equal disks (every contact stays closed) with
    random small velocities and spins [d_max/t0]."""
    a = 1.0 - overlap
    pos = np.array([[(i + 0.5 * (j % 2)) * a, j * a * np.sqrt(3) / 2] for j in range(ny) for i in range(nx)])
    L = [nx * a, ny * a * np.sqrt(3) / 2]
    rng = np.random.default_rng(seed)
    n = len(pos)
    pk = Packing(lengths=L, position=pos + 0.01, radius=np.full(n, 0.5),
                 params=dict(Kn=1e5, Kt=1e5, mu=mu, F0=1.0, D0=0.0),
                 velocity=rng.normal(scale=v, size=(n, 2)), angular_velocity=rng.normal(scale=v, size=n))
    pk.velocity -= pk.velocity.mean(0)
    fill_contacts(pk)  # contacts from the geometry (all closed), zero springs
    return pk


def test_undamped_energy_conservation():
    pk = lattice()
    res = run(pk, 4000, damping=0.0, record_every=200)
    e = res.record["kinetic"] + res.record["elastic"]
    ke0 = res.record["kinetic"][0]
    assert ke0 > 0
    assert res.packing.n_contacts == 3 * pk.n  # no contact lost
    # energy exchanged between kinetic and elastic, total conserved to O(dt^2)
    assert np.ptp(res.record["kinetic"]) > 0.1 * ke0
    assert np.ptp(e) < 0.1 * ke0  # velocity-Verlet shadow-energy fluctuation ~ (omega dt)^2
    # halving dt reduces the fluctuation of the total ~4x (second order)
    res2 = run(pk, 8000, dt=0.05, damping=0.0, record_every=400)
    e2 = res2.record["kinetic"] + res2.record["elastic"]
    assert np.ptp(e2) < 0.4 * np.ptp(e)


def test_damped_energy_decreases():
    pk = lattice()
    res = run(pk, 2000, damping=0.3, record_every=100)
    e = res.record["kinetic"] + res.record["elastic"]
    ke0 = res.record["kinetic"][0]
    assert e[0] - e[-1] > 0.5 * ke0  # most of the kinetic energy dissipated
    assert np.all(np.diff(e) < 0.05 * ke0)  # never gains more than the Verlet fluctuation


def test_save_load_continues_bitwise(tmp_path):
    pk = lattice(mu=0.05, v=3e-5)  # sliding contacts and breaking: history matters
    a = run(pk, 600, damping=0.1).packing
    write_packing(tmp_path / "a.h5", a)
    b = read_packing(tmp_path / "a.h5")
    c1 = run(a, 600, damping=0.1).packing
    c2 = run(b, 600, damping=0.1).packing
    straight = run(pk, 1200, damping=0.1).packing
    for x in (c2, straight):
        assert np.array_equal(c1.position, x.position)
        assert np.array_equal(c1.velocity, x.velocity)
        assert np.array_equal(c1.angular_velocity, x.angular_velocity)
        assert np.array_equal(c1.tangential_spring, x.tangential_spring)
    assert np.abs(c1.tangential_force).max() > 1e-3  # the springs carry load: history matters


def test_thread_count_does_not_change_compression(two_threads):
    """The stripe-coloured scatter adds each grain's pairs in an order fixed by the geometry,
    not by the threads: plain loops, the parallel kernel on 1 thread and on 2 threads compared
    bitwise through a barostat compression of a damped gas with rolling springs, an
    attraction range, contacts made and broken and list rebuilds (15 stripes, so both
    threads work)."""
    import numba

    from dem.gas import make_gas
    from dem.params import AssemblyParams, ContactParams, SizeParams
    from dem.state import Sim

    if not two_threads:
        return  # run, and passed, in a subprocess with two Numba threads
    cp = ContactParams(Kr=2e3, mu_r=0.05, D0=0.02)
    gas = make_gas(AssemblyParams(n=150, phi_gas=0.45, v0=0.02, seed=3), SizeParams(), cp,
                   np.random.default_rng(3))
    out = []
    try:
        for threads, serial in ((1, True), (1, False), (2, False)):
            numba.set_num_threads(threads)
            sim = Sim.from_packing(gas)
            sim.serial = serial
            sim.par[contact.CN] = 0.3
            sim.par[contact.CT] = 0.2
            sim.drag = 0.01
            sim.set_barostat(0.5, inertial_number=0.05)
            sim.step(3000)
            out.append(sim)
    finally:
        numba.set_num_threads(1)
    a = out[0]
    assert a.nstripes >= 6 and a.rebuilds > 3 and np.count_nonzero(a.act) > 100 and np.abs(a.psi).max() > 0
    for b in out[1:]:
        for name in ("pos", "vel", "omega", "theta", "force", "torque", "L", "edot", "stress", "act", "xi", "psi"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_compression_time_step_is_stable_on_a_dense_lattice():
    """The time step of the compression ladder (AssemblyParams.dt_safety_compress, with the
    largest normal damping the ladder uses, ζ = 0.5 of critical, no tangential damping) keeps
    a dense triangular lattice stable (6 contacts per grain: stiffer than any packing here,
    z ≈ 3): the kinetic energy only decays. At 1.5× that step the explicit scheme is past its
    damped limit on this lattice and the perturbation grows (stable at s = 0.3, Kmax/K0 = 65 at s = 0.4;
    bench/bench_dem_timestep.py gives the limits of a real packing, s ≈ 0.55)."""
    from dem.params import AssemblyParams

    s = AssemblyParams().dt_safety_compress
    pk = lattice(v=2e-6)
    m_min = float(np.min(pk.mass)) if pk.mass is not None else 1.0
    grow = []
    for f in (1.0, 1.5):
        dt = f * s * np.sqrt(m_min)
        n = int(200 / dt)
        with np.errstate(all="ignore"):
            k = run(pk, n, dt=dt, damping=0.5, record_every=max(1, n // 100)).record["kinetic"]
        grow.append(np.max(k) / k[0] if np.all(np.isfinite(k)) else np.inf)
    assert grow[0] <= 1.0 + 1e-9
    assert grow[1] > 10.0
