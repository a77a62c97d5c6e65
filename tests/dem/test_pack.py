"""Pressure control, a small assembly, resume reproducing the uninterrupted run bitwise,
the CLI (pack, import, plot) and its bad-input handling."""
import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

from dem import contact
from dem.assemble import assemble
from dem.gas import make_gas
from dem.io import read_ladder, read_packing, write_packing
from dem.params import AssemblyParams, ContactParams, SizeParams
from dem.state import Sim


pytestmark = pytest.mark.usefixtures("one_thread")

ENV = dict(os.environ, MPLBACKEND="Agg")


def small(**kw):
    d = dict(n=80, pressures=[0.1, 1.0], seed=3, agg_max_steps=4000, rung_max_steps=6000,
             final_rung_max_steps=6000, checkpoint_steps=2000, check_every=500)
    d.update(kw)
    return AssemblyParams(**d)


def test_pressure_control_reaches_target():
    # a dense random gas compressed by the barostat alone to P* = 1: equilibrium to the tolerances
    ap = AssemblyParams(n=80, phi_gas=0.45, v0=0.0, seed=2)
    gas = make_gas(ap, SizeParams(), ContactParams(), np.random.default_rng(2))
    sim = Sim.from_packing(gas)
    sim.par[contact.CN] = 0.5
    sim.drag = 0.005
    sim.set_barostat(1.0, inertial_number=0.03)
    for _ in range(800):
        sim.step(500)
        s = sim.stress * 1e5
        f = np.sqrt((sim.force**2).sum(1)).max() * 1e5  # the norm, as asserted below
        if max(abs(s[0] - 1), abs(s[1] - 1)) < 1e-3 and f < 1e-4:
            break
    s = sim.stress * 1e5
    assert abs(s[0] - 1.0) < 1e-3 and abs(s[1] - 1.0) < 1e-3
    assert np.sqrt((sim.force**2).sum(1)).max() * 1e5 < 1e-4


def test_aspect_holding_cell_reaches_mean_pressure():
    """keep_aspect: L_x/L_y stays what it was (one strain rate for both axes) while the mean
    stress is driven to P* = 1; the free cell on the same gas changes its aspect."""
    ap = AssemblyParams(n=80, phi_gas=0.45, v0=0.0, seed=2)
    gas = make_gas(ap, SizeParams(), ContactParams(), np.random.default_rng(2))
    aspects = {}
    for keep in (True, False):
        sim = Sim.from_packing(gas)
        sim.par[contact.CN] = 0.5
        sim.drag = 0.005
        a0 = sim.L[0] / sim.L[1]
        sim.set_barostat(1.0, inertial_number=0.03, keep_aspect=keep)
        for _ in range(800):
            sim.step(500)
            s = sim.stress * 1e5
            f = np.sqrt((sim.force**2).sum(1)).max() * 1e5
            err = abs(0.5 * (s[0] + s[1]) - 1) if keep else max(abs(s[0] - 1), abs(s[1] - 1))
            if err < 1e-3 and f < 1e-4:
                break
        assert err < 1e-3 and f < 1e-4
        aspects[keep] = sim.L[0] / sim.L[1] / a0 - 1.0
        assert sim.L[0] < 0.95 * gas.lengths[0]  # it was compressed
    assert abs(aspects[True]) < 1e-12
    assert abs(aspects[False]) > 1e-4


def test_resume_reproduces_uninterrupted_run(tmp_path):
    ap = small()
    out_a = tmp_path / "a.h5"
    final_a, ladder_a, _ = assemble(ap, out=out_a)
    out_b = tmp_path / "b.h5"
    assert assemble(ap, out=out_b, stop_after_steps=5000) is None  # "interrupted"
    assert os.path.exists(str(out_b) + ".ckpt.h5")
    final_b, ladder_b, _ = assemble(ap, out=out_b, resume=True)
    assert final_a.steps == final_b.steps and len(ladder_a) == len(ladder_b) == 2
    for x, y in [(final_a, final_b)] + list(zip(ladder_a, ladder_b)):
        assert np.array_equal(x.position, y.position)
        assert np.array_equal(x.velocity, y.velocity)
        assert np.array_equal(x.lengths, y.lengths)
        assert np.array_equal(x.ci, y.ci) and np.array_equal(x.tangential_spring, y.tangential_spring)


def test_creep_switch_and_resume_through_it(tmp_path):
    """relax_patience = 500 steps (one check): the relaxation stalls and the rung goes back to
    the densifying damping several times (creep switches), the rung still converges, and a run
    interrupted after some switches, in a densifying stretch, resumes bitwise (the creep state
    is checkpointed)."""
    ap = AssemblyParams(n=80, seed=3, pressures=[0.01], relax_patience=500, checkpoint_steps=500)
    final_a, _, info_a = assemble(ap, out=tmp_path / "a.h5")
    agg, rung = info_a["history"]
    assert rung["converged"] and rung["creep_switches"] >= 2
    out_b = tmp_path / "b.h5"
    # the checkpoint one check before the last switch to the relaxation damping: densifying
    stop = agg["steps"] + rung["relax_at"] - ap.check_every
    assert assemble(ap, out=out_b, stop_after_steps=stop) is None
    with h5py.File(str(out_b) + ".ckpt.h5") as f:
        st = json.loads(f.attrs["assembly_state"])
    assert st["creep"]["switches"] >= 1 and not st["relaxing"]
    final_b, _, info_b = assemble(ap, out=out_b, resume=True)
    assert info_b["history"][1]["creep_switches"] == rung["creep_switches"]
    assert final_a.steps == final_b.steps
    assert np.array_equal(final_a.position, final_b.position)
    assert np.array_equal(final_a.tangential_spring, final_b.tangential_spring)


def test_cluster_count_matches_graph_components():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from dem.clusters import n_clusters

    rng = np.random.default_rng(0)
    for n in (1, 7, 300):
        for m in (0, n // 2, n, 3 * n):
            ci, cj = rng.integers(0, n, m), rng.integers(0, n, m)
            ref = connected_components(coo_matrix((np.ones(m), (ci, cj)), shape=(n, n)), directed=False)[0]
            assert n_clusters(n, ci, cj) == ref


def test_aggregation_ends_with_one_static_cluster():
    """Default aggregation protocol at small N: the stage ends because every grain is in one
    cluster and the kinetic energy per grain is below the bond energy, not at the step cap;
    the first compressed state is still one cluster."""
    from dem.clusters import n_clusters
    from dem.params import bond_energy

    ap = AssemblyParams(n=60, pressures=[0.01], seed=4, rung_max_steps=2000)
    final, ladder, info = assemble(ap)
    agg = info["history"][0]
    assert agg["stage"] == "aggregate"
    assert agg["one_cluster"] and agg["static"] and not agg["capped"]
    assert agg["clusters"] == 1 and agg["steps"] < ap.agg_max_steps
    assert agg["ke"] < bond_energy(ContactParams())
    assert n_clusters(final.n, final.ci, final.cj) == 1


def test_aggregation_cap_is_reported():
    ap = AssemblyParams(n=60, pressures=[0.01], seed=4, agg_max_steps=5000, rung_max_steps=1000)
    _, _, info = assemble(ap)
    agg = info["history"][0]
    assert agg["capped"] and not agg["one_cluster"] and agg["clusters"] > 1


def test_every_rung_converges_to_the_tolerances():
    """Default ladder (0.01 ... 1) and tolerances at N = 80: every rung ends converged, and the
    stored equilibrium states, re-evaluated from the file data with frozen history, meet the
    tolerances (force and torque/R < 1e-4 F0, both normal stresses within 1e-3 of P*)."""
    from dem import measure
    from dem.simulate import evaluate

    ap = AssemblyParams(n=80, seed=3)
    final, ladder, info = assemble(ap)
    rungs = [h for h in info["history"] if h["stage"] == "ladder"]
    assert len(rungs) == len(ladder) == 5
    assert all(h["converged"] for h in rungs)
    for st, P in zip(ladder, ap.pressures):
        eq = measure.equilibrium(st)
        assert eq["max_force_imbalance"] < ap.force_tol
        assert (np.abs(evaluate(st).torque) / st.radius).max() < ap.force_tol
        s = eq["stress"]
        assert abs(s[0, 0] - P) < ap.stress_tol * P and abs(s[1, 1] - P) < ap.stress_tol * P


def run_cli(*args, check_rc=None):
    p = subprocess.run([sys.executable, "-m", "dem", *args], capture_output=True, text=True, env=ENV)
    if check_rc is not None:
        assert p.returncode == check_rc, p.stderr
    return p


def test_cli_pack_import_plot(tmp_path):
    out = tmp_path / "p.h5"
    scene = tmp_path / "s.toml"
    scene.write_text("[assembly]\nagg_max_steps = 3000\nrung_max_steps = 3000\nfinal_rung_max_steps = 3000\n")
    p = run_cli("pack", "--n", "60", "--pressure", "0.3,1", "--seed", "1", "--out", str(out), "--json",
                "--config", str(scene), "--accept-unconverged", check_rc=0)  # capped at 3000 steps
    js = json.loads(p.stdout.strip().splitlines()[-1])
    for k in ("n", "phi", "z", "z_nonrattler", "rattler_fraction", "pressure", "max_force_imbalance", "steps",
              "seconds"):
        assert k in js
    assert js["n"] == 60 and 0.3 < js["phi"] < 0.95
    pk = read_packing(out)
    assert len(read_ladder(out)) == 2 and pk.pressure_target == 1.0
    with h5py.File(out) as f:
        for k in ("Kn", "Kt", "mu", "F0", "D0", "pressure", "seed", "n_grains", "phi", "z", "format_version"):
            assert k in f.attrs
        assert f["contacts/normal_force"].attrs["unit"].startswith("F0")
    # the stored contact forces are those of the geometry and history
    nrm = np.linalg.norm(pk.normal, axis=1)
    assert np.allclose(nrm, 1)
    assert np.allclose(pk.normal_force, contact.normal_force(pk.overlap, 1e5, 1.0, 0.0))
    # LAMMPS round trip: same contacts from the geometry
    from dem.lammps import write_lammps_data

    write_lammps_data(tmp_path / "p.data", pk)
    run_cli("import", str(tmp_path / "p.data"), "--format", "lammps-data", "--out", str(tmp_path / "q.h5"),
            check_rc=0)
    q = read_packing(tmp_path / "q.h5")
    assert set(zip(q.ci.tolist(), q.cj.tolist())) == set(zip(pk.ci.tolist(), pk.cj.tolist()))
    assert np.allclose(q.normal_force, pk.normal_force, atol=1e-6)
    run_cli("plot", str(out), "--out", str(tmp_path / "f.png"), check_rc=0)
    assert (tmp_path / "f.png").stat().st_size > 1000


@pytest.mark.parametrize("args", [
    ["pack", "--n", "1", "--out", "X"],
    ["pack", "--n", "0", "--out", "X"],
    ["pack", "--n", "50", "--pressure", "0.1,-1", "--out", "X"],
    ["pack", "--n", "50", "--pressure", "0", "--out", "X"],
    ["pack", "--n", "50", "--Kn", "0", "--out", "X"],
    ["pack", "--n", "50", "--Kn", "-5", "--out", "X"],
    ["pack", "--n", "50", "--d-min", "2", "--out", "X"],
    ["pack", "--n", "50", "--d-min", "-0.1", "--out", "X"],
    ["pack", "--n", "50", "--pressure", "abc", "--out", "X"],
    ["plot", "MISSING.h5", "--out", "X.png"],
    ["plot", "NOTH5", "--out", "X.png"],
    ["plot", "WRONG.h5", "--out", "X.png"],
    ["import", "NOTH5", "--out", "X.h5"],
    ["import", "MISSING.data", "--out", "X.h5"],
])
def test_cli_bad_input(tmp_path, args):
    (tmp_path / "NOTH5").write_text("hello\n")
    with h5py.File(tmp_path / "WRONG.h5", "w") as f:
        f["x"] = 1
    args = [str(tmp_path / a) if a in ("X", "X.png", "X.h5", "MISSING.h5", "NOTH5", "WRONG.h5", "MISSING.data")
            else a for a in args]
    p = run_cli(*args)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert not (tmp_path / "X").exists()


@pytest.mark.slow
def test_full_default_pack_reaches_equilibrium(tmp_path):
    """Default protocol, N = 1600 (≈ 2–3 min on one core): every rung converged, the final
    state at P* = 1 within the tolerances, dense (Φ ≈ 0.79, z ≈ 2.9–3.0 measured; the
    bounds below are sanity ranges, not the measured values)."""
    from dem import measure

    final, ladder, info = assemble(AssemblyParams(n=1600, seed=1), out=tmp_path / "p.h5")
    s = measure.summary(final)
    assert len(ladder) == 5
    assert all(h["converged"] for h in info["history"] if h["stage"] == "ladder")
    assert s["max_force_imbalance"] < 1e-4 and s["max_torque_imbalance"] < 1e-4
    assert abs(s["pressure"] - 1) < 1e-3
    assert 0.7 < s["phi"] < 0.85 and 2.5 < s["z"] < 4.0


def test_assembly_stages_one_by_one_equal_assemble():
    """assemble() is start, run_stage (aggregation), run_stage (ladder), finish: called one by
    one they give bitwise the same final state, and each leaves the stage it should."""
    from dem.assemble import finish, run_stage, start

    ap = small()
    final_a, ladder_a, _ = assemble(ap)
    a = start(ap)
    assert a.stage == "aggregate" and a.sim.steps == 0
    assert run_stage(a)
    assert a.stage == "ladder" and a.rung == 0 and a.history[-1]["stage"] == "aggregate"
    assert run_stage(a)
    assert a.stage == "done" and len(a.ladder) == len(ap.pressures)
    final_b, ladder_b, info = finish(a)
    assert info["steps"] == final_a.steps == final_b.steps
    for name in ("position", "rotation", "velocity", "normal_force", "tangential_spring"):
        assert np.array_equal(getattr(final_a, name), getattr(final_b, name)), name
    assert [p.steps for p in ladder_a] == [p.steps for p in ladder_b]


def test_shear_release_ends_shear_free_and_resumes_through_it(tmp_path):
    """cell_shear = "release" (the seed preset's protocol at N = 80): the last rung, once in
    equilibrium in the rectangle, frees the cell's tilt and ends with |σ_xy| < stress_tol P by
    a small tilt; a run interrupted after the release resumes bitwise (the release step, the
    tilt and its rate are checkpointed)."""
    ap = AssemblyParams(n=80, seed=1, pressures=[0.1, 0.3, 1.0], v0=0.05, cell_shape="aspect",
                        cell_shear="release", checkpoint_steps=500)
    cp, sp = ContactParams(Kn=1e5, Kt=1e5, mu=0.3, D0=1e-3), SizeParams(d_min=0.5)
    final_a, _, info_a = assemble(ap, cp, sp, out=tmp_path / "a.h5")
    agg, r0, r1, r2 = info_a["history"]
    assert r2["converged"] and r2["shear_at"] is not None and r0["shear_at"] is None
    s = final_a.engine_stress
    assert abs(0.5 * (s[2] + s[3])) < ap.stress_tol * 0.5 * (s[0] + s[1])
    assert final_a.tilt != 0.0 and abs(final_a.tilt / final_a.lengths[1]) < 1e-3
    stop = agg["steps"] + r0["steps"] + r1["steps"] + r2["shear_at"] + ap.check_every
    assert stop < final_a.steps  # the interruption falls after the release, before the end
    out_b = tmp_path / "b.h5"
    assert assemble(ap, cp, sp, out=out_b, stop_after_steps=stop) is None
    with h5py.File(str(out_b) + ".ckpt.h5") as f:
        assert json.loads(f.attrs["assembly_state"])["shear_at"] == r2["shear_at"]
    final_b, _, _ = assemble(ap, cp, sp, out=out_b, resume=True)
    assert final_a.steps == final_b.steps and final_a.tilt == final_b.tilt
    assert np.array_equal(final_a.position, final_b.position)
    assert np.array_equal(final_a.tangential_spring, final_b.tangential_spring)
