"""The free-flight jump of the aggregation stage (dem.clusters.free_flight): the predicted
first contact between clusters against step-by-step dynamics, the jump itself (rigid
translation, momentum, clock), and its effect on a small assembly (one cluster instead of the
step cap) with a bitwise resume through jumps."""
import json

import h5py
import numpy as np
import pytest

from dem.assemble import assemble
from dem.clusters import cluster_labels, flight_to_contact, free_flight, internal_kinetic_energy
from dem.params import AssemblyParams, ContactParams
from dem.state import Sim

pytestmark = pytest.mark.usefixtures("one_thread")


def cross_gaps(sim, lab):
    """Smallest surface gap [d_max] between grains of different clusters (brute force, minimum image)."""
    d = sim.pos[None, :, :] - sim.pos[:, None, :]
    d -= sim.L * np.round(d / sim.L)
    gap = np.sqrt((d**2).sum(2)) - (sim.radius[:, None] + sim.radius[None, :])
    return float(gap[lab[:, None] != lab[None, :]].min())


def first_contact_step(sim, lab, max_steps):
    """Steps of plain velocity Verlet until two grains of different clusters overlap."""
    for k in range(1, max_steps + 1):
        sim.step(1)
        if cross_gaps(sim, lab) < 0:
            return k
    raise AssertionError("no contact")


def free_disks():
    """Three free disks in a small periodic cell; the first contact is across the boundary."""
    pos = np.array([[0.4, 2.0], [4.3, 2.1], [2.0, 0.8]])
    rad = np.array([0.5, 0.35, 0.4])
    vel = np.array([[-0.01, 0.0], [0.012, 0.001], [0.0, 0.003]])
    sim = Sim([5.0, 4.0], pos, rad, ContactParams(), velocity=vel)
    sim.rebuild()
    sim.compute_forces()
    return sim


def two_dimers():
    """Two bonded dimers at the equilibrium overlap F0/K_n (zero force), closing obliquely."""
    h = 1e-5  # F0/K_n [d_max]
    pos = np.array([[5.0, 5.0], [6.0 - h, 5.0], [12.0, 5.3], [12.0, 6.1 - h]])
    rad = np.array([0.5, 0.5, 0.4, 0.4])
    vel = np.array([[0.002, 0.0], [0.002, 0.0], [-0.001, 0.0002], [-0.001, 0.0002]])
    sim = Sim([30.0, 10.0], pos, rad, ContactParams(), velocity=vel)
    sim.set_history([0, 2], [1, 3], [0.0, 0.0])
    sim.compute_forces()
    return sim


def labels_of(sim):
    c = sim.contact_arrays()
    return cluster_labels(len(sim.radius), c["i"], c["j"])


def test_flight_to_contact_matches_step_by_step_dynamics():
    sim = free_disks()
    lab = np.arange(3)
    t, i, j, speed, t_cap = flight_to_contact(sim.pos, sim.radius, sim.L, sim.vel.copy(), lab, max_shift=3.0)
    assert {i, j} == {0, 1}  # 0 and 1 meet through the x boundary
    assert speed == pytest.approx(np.linalg.norm(sim.vel[1] - sim.vel[0]))
    k = first_contact_step(sim, lab, 20000)
    assert (k - 1) * sim.dt <= t <= k * sim.dt
    # a window too short to reach the contact: none reported
    sim = free_disks()
    t2, i2, _, _, t_cap2 = flight_to_contact(sim.pos, sim.radius, sim.L, sim.vel.copy(), lab, max_shift=0.05)
    assert t2 == np.inf and i2 == -1 and t_cap2 < t


def test_free_flight_jump_is_the_free_flight_of_rigid_clusters():
    ref = two_dimers()
    lab = labels_of(ref)
    assert len(np.unique(lab)) == 2
    assert internal_kinetic_energy(ref, lab) < 1e-20
    k_ref = first_contact_step(ref, lab, 100000)

    sim = two_dimers()
    p0 = (sim.mass[:, None] * sim.vel).sum(0)
    rel0 = sim.pos[1] - sim.pos[0], sim.pos[3] - sim.pos[2]
    c0 = sim.contact_arrays()
    margin = 0.01
    jump = free_flight(sim, lab, margin=margin, max_shift=20.0)
    assert jump > 0 and sim.time == jump
    # the clusters moved rigidly: bonds, contact forces and momentum as before
    assert np.allclose(sim.pos[1] - sim.pos[0], rel0[0], atol=1e-12)
    assert np.allclose(sim.pos[3] - sim.pos[2], rel0[1], atol=1e-12)
    c1 = sim.contact_arrays()
    assert np.array_equal(c0["i"], c1["i"]) and np.allclose(c0["normal_force"], c1["normal_force"], atol=1e-9)
    assert np.array_equal((sim.mass[:, None] * sim.vel).sum(0), p0)
    # what is left is the last `margin` of the approach, at the closing speed
    t, _, _, speed, _ = flight_to_contact(sim.pos, sim.radius, sim.L, sim.vel.copy(), lab, max_shift=1.0)
    assert t == pytest.approx(margin / speed, rel=1e-6)
    assert 0 < cross_gaps(sim, lab) <= margin
    # and the dynamics from there touches when the uninterrupted run does
    k = first_contact_step(sim, lab, 100000)
    assert abs(jump + k * sim.dt - k_ref * ref.dt) <= 2 * ref.dt


def test_free_flight_ends_aggregation_with_one_cluster():
    """N = 160, seed 3: without the jump the aggregation is still two clusters at the
    5e5-step cap (a small cluster drifting through a pore); with it the
    stage ends by its criterion, one static cluster, in fewer steps."""
    kw = dict(n=160, seed=3, pressures=[0.01], rung_max_steps=500, final_rung_max_steps=500)
    _, _, info = assemble(AssemblyParams(**kw))
    agg = info["history"][0]
    assert agg["one_cluster"] and agg["static"] and not agg["capped"] and agg["flights"] >= 1
    assert agg["flight_time"] > 0
    _, _, info = assemble(AssemblyParams(agg_free_flight=False, agg_max_steps=agg["steps"], **kw))
    plain = info["history"][0]
    assert plain["capped"] and plain["clusters"] > 1 and plain["flights"] == 0


def test_resume_through_free_flights(tmp_path):
    ap = AssemblyParams(n=60, seed=4, pressures=[0.01], rung_max_steps=2000, final_rung_max_steps=2000,
                        checkpoint_steps=5000)
    final_a, _, info_a = assemble(ap, out=tmp_path / "a.h5")
    agg = info_a["history"][0]
    assert agg["flights"] >= 2
    out_b = tmp_path / "b.h5"
    assert assemble(ap, out=out_b, stop_after_steps=agg["steps"] // 2) is None
    with h5py.File(str(out_b) + ".ckpt.h5") as f:
        st = json.loads(f.attrs["assembly_state"])
    assert st["stage"] == "aggregate" and 1 <= st["agg"]["flights"] < agg["flights"]
    final_b, _, info_b = assemble(ap, out=out_b, resume=True)
    assert info_b["history"][0]["flights"] == agg["flights"]
    assert final_a.steps == final_b.steps and final_a.time == final_b.time
    assert np.array_equal(final_a.position, final_b.position)
    assert np.array_equal(final_a.tangential_spring, final_b.tangential_spring)


def test_free_flight_of_a_slow_approach_within_the_margin():
    """Two clusters already closer than ``margin`` and closing at 1e-7 d_max/t0 (two large
    clusters meeting at the end of an aggregation, measured at N = 6300 seed 3: 2e-8 d_max/t0
    at a gap of 0.01 d_max): the jump leaves ``min_left`` of the approach to the dynamics
    instead of not jumping at all."""
    sim = two_dimers()
    lab = labels_of(sim)
    speed = 1e-7
    sim.vel[:] = 0.0
    sim.vel[2:, 0] = -speed  # the second dimer closes along x
    t0, *_ = flight_to_contact(sim.pos, sim.radius, sim.L, sim.vel.copy(), lab, max_shift=20.0)
    # place it 0.005 d_max short of the contact
    sim.pos[2:, 0] -= (t0 * speed - 0.005)
    sim.rebuild()
    t1, *_ = flight_to_contact(sim.pos, sim.radius, sim.L, sim.vel.copy(), lab, max_shift=20.0)
    assert t1 == pytest.approx(0.005 / speed, rel=1e-6)
    assert free_flight(sim, lab, margin=0.01, max_shift=20.0) == 0.0  # within the margin: no jump
    jump = free_flight(sim, lab, margin=0.01, max_shift=20.0, min_left=50.0)
    assert jump == pytest.approx(t1 - 50.0, rel=1e-9)
    t2, *_ = flight_to_contact(sim.pos, sim.radius, sim.L, sim.vel.copy(), lab, max_shift=20.0)
    assert t2 == pytest.approx(50.0, rel=1e-6)
    assert cross_gaps(sim, lab) > 0
