"""The FIRE velocity rule of the ladder (dem.integrate.fire_step): a grain that touches nothing
flies on untouched, a bonded pair with no damping at all is brought to rest at its equilibrium
overlap (plain velocity Verlet keeps it oscillating), serial and parallel paths are bitwise
the same."""
import numpy as np
import pytest

from dem.io import Packing
from dem.lammps import fill_contacts
from dem.state import Sim

pytestmark = pytest.mark.usefixtures("one_thread")

KN = 1e5


def _sim(pos, vel, L=(10.0, 10.0), radius=0.5):
    n = len(pos)
    pk = Packing(lengths=list(L), position=np.array(pos, float), radius=np.full(n, radius),
                 params=dict(Kn=KN, Kt=KN, mu=0.3, F0=1.0, D0=0.0), velocity=np.array(vel, float),
                 angular_velocity=np.zeros(n))
    fill_contacts(pk)
    return Sim.from_packing(pk, damping=0.0)


def _pair_and_free(v, w=2e-6):
    """A bonded pair along x, overlapping 1.5 F0/K_n (pushed apart), closing at w each, and a
    free grain far away moving at (v, -v/2) [d_max/t0]. The excess elastic and kinetic energy
    of the pair (1.25e-6 + 4e-7 F0 d_max) is below the depth of the well (5e-6): it stays bonded."""
    h = 1.5 / KN
    pos = [[2.0, 5.0], [3.0 - h, 5.0], [7.0, 2.0]]
    vel = [[w, 0.0], [-w, 0.0], [v, -0.5 * v]]
    return _sim(pos, vel)


def test_free_grain_keeps_its_velocity():
    """No contact, no force: the rule leaves the grain alone (no drag), while the pair, whose
    closing motion goes uphill (P < 0), is stopped at the first step."""
    v = 1e-4
    sim = _pair_and_free(v)
    sim.set_fire(True)
    x0 = sim.pos[2].copy()
    sim.step(1)
    assert np.array_equal(sim.vel[2], [v, -0.5 * v])
    assert np.all(sim.vel[:2] == 0.0)  # reset: F·v < 0 on the compressed, closing pair
    sim.step(99)
    assert np.array_equal(sim.vel[2], [v, -0.5 * v])
    np.testing.assert_allclose(sim.pos[2], x0 + 100 * sim.dt * np.array([v, -0.5 * v]), rtol=0, atol=1e-12)
    assert sim.fire[6] >= 1  # resets counted


def test_undamped_pair_relaxes_to_the_bond():
    """Contact damping 0: plain Verlet keeps the pair oscillating about the equilibrium overlap
    F0/K_n; with the rule every uphill step stops it, so it comes to rest there."""
    h0 = 1.0 / KN  # equilibrium overlap: K_n h = F0
    plain = _pair_and_free(1e-4)
    swing = []
    for _ in range(40):
        plain.step(100)
        swing.append(abs(1.0 - (plain.pos[1, 0] - plain.pos[0, 0]) - h0) * KN)  # [F0]
    fire = _pair_and_free(1e-4)
    fire.set_fire(True)
    fire.step(4000)

    def overlap(s):
        return 1.0 - (s.pos[1, 0] - s.pos[0, 0])

    def pair_force(s):
        f, _ = s.static_forces()
        return float(np.abs(f[:2]).max())

    assert plain.act.any() and max(swing[-10:]) > 0.1  # bonded, and still swinging by > 0.1 F0
    assert pair_force(fire) < 1e-6
    assert abs(overlap(fire) - h0) < 1e-6 * h0 + 1e-12
    assert 0.5 * np.sum(fire.mass[:2] * (fire.vel[:2] ** 2).sum(1)) < 1e-20


def test_local_damping_spares_free_grains_and_stops_the_pair():
    """Local (Cundall) damping 0.7 and no contact damping: the free grain flies on at its speed
    (no net force, no damping), the bonded pair comes to rest at F0/K_n."""
    from dem.integrate import FIRE_LOCAL

    v = 1e-4
    sim = _pair_and_free(v)
    sim.fire[FIRE_LOCAL] = 0.7
    sim.step(3000)
    assert np.array_equal(sim.vel[2], [v, -0.5 * v])
    f, _ = sim.static_forces()
    assert float(np.abs(f[:2]).max()) < 1e-6  # [F0]
    assert abs(1.0 - (sim.pos[1, 0] - sim.pos[0, 0]) - 1.0 / KN) < 1e-11


def test_network_drag_spares_free_grains():
    """The drag of the ladder restricted to grains that touch something: the free grain keeps
    its velocity exactly, while the plain lab-frame drag slows it by (1 - dt drag) per step;
    the bonded pair's relative motion decays under both."""
    from dem.integrate import FIRE_NETWORK_DRAG

    v, rate, n = 1e-4, 0.005, 2000
    net = _pair_and_free(v)
    net.fire[FIRE_NETWORK_DRAG] = rate
    net.step(n)
    lab = _pair_and_free(v)
    lab.drag = rate
    lab.step(n)
    plain = _pair_and_free(v)
    plain.step(n)
    assert np.array_equal(net.vel[2], [v, -0.5 * v])
    assert abs(lab.vel[2, 0]) < 0.5 * v  # exp(-rate n dt) = exp(-2) of it is left

    def pair_energy(s):  # engine units (K_n = 1): kinetic + elastic about the bond's overlap
        h = 1.0 - (s.pos[1, 0] - s.pos[0, 0])
        return 0.5 * float(np.sum(s.mass[:2] * (s.vel[:2] ** 2).sum(1))) + 0.5 * (h - 1.0 / KN) ** 2

    for s in (net, lab):  # a drag on v takes the oscillation energy at its own rate: exp(-2) = 0.135
        assert 0.1 < pair_energy(s) / pair_energy(plain) < 0.17


def test_serial_and_parallel_bitwise():
    """The block sums of the rule are in a fixed order: the same trajectory either way."""
    rng = np.random.default_rng(2)
    nx, ny = 40, 30  # 1200 grains: above the plain-loop threshold, several blocks
    a = 1.0 - 4e-5
    pos = np.array([[(i + 0.5 * (j % 2)) * a, j * a * np.sqrt(3) / 2] for j in range(ny) for i in range(nx)])
    L = (nx * a, ny * a * np.sqrt(3) / 2)
    vel = rng.normal(scale=2e-5, size=pos.shape)
    out = []
    for serial in (True, False):
        s = _sim(pos + 0.01, vel, L=L)
        s.serial = serial
        s.set_fire(True)
        s.fire[7] = 0.3  # local damping as well
        s.fire[8] = 0.005  # and the network drag
        s.step(300)
        out.append((s.pos.copy(), s.vel.copy(), s.omega.copy(), s.fire.copy()))
    for x, y in zip(*out):
        assert np.array_equal(x, y)


def test_default_cohesive_pack_has_no_contactless_grain(tmp_path):
    """The default ladder (FIRE rule, no lab-frame drag) in the aspect-holding cell of the seed
    scenes, N = 160 at P* = 1: every rung converged, every grain touches at least one other
    (the drag-held ladder left 9 of these 160 grains, 5.6 %, touching nothing), L_x/L_y = 2
    to round-off, and the JSON reports the fractions and |sigma_xy|/P. The residual shear stress
    of so small a rectangular cell (a few % of P) is not bounded here: removing it needs a shear
    degree of freedom of the cell, which the engine does not have."""
    from dem import measure
    from dem.assemble import assemble
    from dem.packing import contactless_warning
    from dem.params import AssemblyParams, ContactParams

    ap = AssemblyParams(n=160, seed=3, cell_shape="aspect")
    final, ladder, info = assemble(ap)
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    assert len(rungs) == len(ap.pressures) and all(h["converged"] for h in rungs)
    s = measure.summary(final)
    deg = np.bincount(final.ci, minlength=final.n) + np.bincount(final.cj, minlength=final.n)
    assert deg.min() >= 1
    assert s["contactless_fraction"] == 0.0
    assert s["single_contact_fraction"] == np.mean(deg == 1)
    assert abs(s["aspect"] - 2.0) < 1e-9
    assert abs(s["pressure"] - 1.0) < 1e-3
    assert s["shear_stress_ratio"] == pytest.approx(abs(s["stress_xy"]) / s["pressure"])
    assert contactless_warning(s, ContactParams()) is None
    # the warning itself: the same summary with one grain touching nothing
    bad = dict(s, contactless_fraction=1.0 / s["n"])
    assert "1 of 160 grains" in contactless_warning(bad, ContactParams())
    assert contactless_warning(bad, ContactParams(F0=0.0)) is None
