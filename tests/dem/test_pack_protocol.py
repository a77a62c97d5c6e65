"""The protocol knobs of the ladder: the isotropic final cell (cell_shape = "release"), the
friction of the loading rungs (mu_compress) and preconsolidation (preconsolidation,
unloading), on one 80-grain assembly; their bad inputs."""
import json

import h5py
import numpy as np
import pytest

from dem import measure
from dem.assemble import assemble
from dem.params import AssemblyParams, ContactParams, SizeParams
from powderwaves.errors import InputError

pytestmark = pytest.mark.usefixtures("one_thread")

CP = dict(Kn=1e5, Kt=1e5, mu=0.3, D0=1e-3)


def knobs(**kw):
    d = dict(n=80, seed=1, pressures=[0.1, 0.3, 1.0], v0=0.05, cell_shape="release", cell_shear="release",
             mu_compress=0.1, preconsolidation=3.0, unloading=[2.0], checkpoint_steps=500)
    d.update(kw)
    return AssemblyParams(**d)


@pytest.fixture(scope="module")
def run_knobs(tmp_path_factory):
    ap = knobs()
    out = tmp_path_factory.mktemp("knobs") / "a.h5"
    final, ladder, info = assemble(ap, ContactParams(**CP), SizeParams(d_min=0.5), out=out)
    return ap, final, ladder, info


def _tangential_ratio(pk, Kn):
    """|T| / (μ-free cap N_e = K_n max(h, 0)) per contact with N_e > 0."""
    ne = Kn * np.maximum(pk.overlap, 0.0)
    keep = ne > 1e-9
    return np.abs(pk.tangential_force[keep]) / ne[keep]


def test_ladder_runs_the_preconsolidation_path(run_knobs):
    """The rungs are the ladder, P*_max, the unloading and the final P*; each converged rung's
    stored state meets the tolerances when re-evaluated from the file (force, torque, each
    normal stress within stress_tol of its own P*); the unloaded state at P* = 1 is denser
    than the loading rung at the same P* (the contacts made under P*_max are kept by adhesion)."""
    ap, final, ladder, info = run_knobs
    assert ap.ladder == [0.1, 0.3, 1.0, 3.0, 2.0, 1.0] and ap.top_rung == 3
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    assert [h["kind"] for h in rungs] == ["load", "load", "load", "top", "unload", "unload"]
    assert all(h["converged"] for h in rungs)
    assert [st.pressure_target for st in ladder] == ap.ladder
    for k, st in enumerate(ladder):
        eq = measure.equilibrium(st)
        P = ap.ladder[k]
        assert eq["max_force_imbalance"] < ap.force_tol, k
        tol = ap.stress_tol * P
        s = eq["stress"]
        if k == len(ladder) - 1:  # released: each normal stress
            assert abs(s[0, 0] - P) < tol and abs(s[1, 1] - P) < tol
        else:  # aspect held: the mean
            assert abs(0.5 * (s[0, 0] + s[1, 1]) - P) < tol
    assert final.phi > ladder[2].phi


def test_friction_is_reduced_while_loading_and_restored_before_the_end(run_knobs):
    """Up to the top rung's first equilibrium the contacts slide at mu_compress (every stored
    loading rung has |T| <= mu_c N_e, the largest within 20 % of it); the contact law's μ is restored there
    (mu_at in the rung's history), the final state is certified with μ and stored with μ."""
    ap, final, ladder, info = run_knobs
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    assert [h["mu"] for h in rungs] == [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]
    assert rungs[3]["mu_at"] is not None and rungs[3]["mu_at"] < rungs[3]["steps"]
    for k in range(ap.top_rung):
        r = _tangential_ratio(ladder[k], CP["Kn"])
        assert 0.08 < r.max() <= 0.1 * (1 + 1e-9), k  # bound by mu_c, not far from it
    assert final.params["mu"] == 0.3
    assert measure.equilibrium(final)["max_force_imbalance"] < ap.force_tol
    assert _tangential_ratio(final, CP["Kn"]).max() <= 0.3 * (1 + 1e-9)


def test_release_makes_the_final_stress_isotropic_at_the_held_aspect(run_knobs):
    """cell_shape = "release": the aspect held at 2 through the ladder (a normal-stress
    deviator on the rungs before), then both normal stresses and the shear driven to P and 0:
    the final deviator and shear below stress_tol, the aspect moved by an elastic strain only."""
    ap, final, ladder, info = run_knobs
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    assert all(h["aspect"] == pytest.approx(2.0, rel=1e-12) for h in rungs[:-1])
    assert rungs[-1]["shear_at"] is not None and all(h["shear_at"] is None for h in rungs[:-1])
    assert max(abs(h["deviator"]) for h in rungs[:-1]) > 10 * ap.stress_tol  # what the release removes
    s = measure.summary(final)
    assert abs(s["stress_xx"] - s["stress_yy"]) / (2 * s["pressure"]) < ap.stress_tol
    assert abs(s["stress_xy"]) / s["pressure"] < ap.stress_tol
    assert s["aspect"] != 2.0 and s["aspect"] == pytest.approx(2.0, rel=1e-3)
    assert rungs[-1]["aspect"] == pytest.approx(s["aspect"], rel=1e-12)


def test_resume_through_the_friction_restoration_is_bitwise(run_knobs, tmp_path):
    """An interruption after μ is restored on the top rung resumes bitwise (mu_at is checkpointed)."""
    ap, final_a, _, info = run_knobs
    cp, sp = ContactParams(**CP), SizeParams(d_min=0.5)
    hist = info["history"]
    stop = sum(h["steps"] for h in hist[:ap.top_rung + 1]) + hist[ap.top_rung + 1]["mu_at"] + ap.check_every
    out = tmp_path / "b.h5"
    assert assemble(ap, cp, sp, out=out, stop_after_steps=stop) is None
    with h5py.File(str(out) + ".ckpt.h5") as f:
        st = json.loads(f.attrs["assembly_state"])
    assert st["rung"] > ap.top_rung or st["mu_at"] is not None
    final_b, _, _ = assemble(ap, cp, sp, out=out, resume=True)
    assert final_a.steps == final_b.steps
    assert np.array_equal(final_a.position, final_b.position)
    assert np.array_equal(final_a.tangential_spring, final_b.tangential_spring)


@pytest.mark.parametrize("kw,msg", [
    (dict(preconsolidation=1.0), "must exceed"),
    (dict(preconsolidation=3.0, unloading=[0.5]), "must fall"),
    (dict(preconsolidation=3.0, unloading=[2.0, 2.5]), "must fall"),
    (dict(unloading=[2.0]), "needs preconsolidation"),
    (dict(mu_compress=-0.1), "mu_compress"),
    (dict(unloading=["a"]), "unloading"),
])
def test_bad_protocol_knobs_are_refused(kw, msg):
    with pytest.raises(InputError, match=msg):
        AssemblyParams(pressures=[0.1, 1.0], **kw)


def test_friction_is_restored_after_a_capped_top_rung():
    """A top rung that ends at its step cap before its equilibrium at mu_compress: its history
    says it ended at μ_c, and the unloading rungs after it run at the law's μ."""
    ap = knobs(rung_max_steps=1000, final_rung_max_steps=1000, unloading=[])
    _, _, info = assemble(ap, ContactParams(**CP), SizeParams(d_min=0.5))
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    assert [h["kind"] for h in rungs] == ["load", "load", "load", "top", "unload"]
    assert not rungs[3]["converged"] and rungs[3]["mu"] == 0.1 and rungs[3]["mu_at"] is None
    assert rungs[4]["mu"] == 0.3


def test_seed_preset_assembly_is_bitwise_the_same_on_one_and_two_threads(two_threads):
    """The seed preset's protocol (scenes/seed.toml) at N = 1200, so that two threads run the
    striped parallel scatter: the aggregation (cluster counts, free flights, internal damping)
    and the ladder's first rungs (barostat at the held aspect, the reduced friction), cut by
    their caps, end in the same state, bit for bit, on one and on two threads."""
    import numba
    import tomllib
    from pathlib import Path

    from dem.params import SECTIONS

    if not two_threads:
        return  # run, and passed, in a subprocess with two Numba threads
    with open(Path(__file__).parents[2] / "scenes" / "seed.toml", "rb") as f:
        tab = tomllib.load(f)
    tab["assembly"].update(n=1200, seed=2, agg_max_steps=6000, rung_max_steps=1500, final_rung_max_steps=1500)
    cp, sp, ap = (SECTIONS[s](**tab[s]) for s in ("contact", "sizes", "assembly"))
    out = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            final, ladder, info = assemble(ap, cp, sp)
            out.append((final, info))
    finally:
        numba.set_num_threads(1)
    (a, ia), (b, ib) = out
    assert ia["steps"] == ib["steps"] > 9000 and len(ia["history"]) == 1 + len(ap.ladder)
    assert json.dumps(ia["history"]) == json.dumps(ib["history"])
    for name in ("position", "velocity", "rotation", "angular_velocity", "lengths", "ci", "cj", "normal_force",
                 "tangential_spring"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
