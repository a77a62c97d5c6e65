"""``compare study``: a tiny scene end to end, the cache (rerun, a changed parameter, an
interrupted study) and the one-line refusal of bad scenes.

The tiny scene: 100 grains, a one-rung ladder to P* = 1 with capped steps (the packing may end
unconverged: accepted), one frequency, both polarizations, both continuum models.
"""
import json
import math
import shutil
from pathlib import Path

import pytest

TINY = (Path(__file__).resolve().parents[2] / "scenes" / "tiny.toml").read_text()


def _numbers(results: dict) -> dict:
    """results.json without what may differ between equal studies (times, the version line)."""
    r = dict(results)
    r.pop("timings")
    r["packing"] = json.loads(json.dumps(r["packing"]))
    for s in r["packing"]["samples"].values():
        s.pop("seconds")
    # the costs are wall times of this run
    r["cost_accuracy"] = [{k: v for k, v in x.items() if k != "cost_s"} for x in r["cost_accuracy"]]
    mc = json.loads(json.dumps(r["model_choice"]))
    # the levels are ranked by their measured cost: on the tiny scene the DEM and the 1D FE cost
    # about the same and swap places from run to run, so what follows from the ranking (each
    # question's chosen level, whether a DEM choice held) is left out; the errors are kept
    mc.pop("level_order")
    mc.pop("answered_by_a_continuum", None)
    for q in mc["questions"]:
        for k in ("cost_s", "level", "medium", "error"):
            q.pop(k, None)
    b = mc["before_the_runs"]
    for k in ("held", "n", "share_held", "agree"):
        b.pop(k, None)
    for x in b["checked"]:
        for k in ("held", "own_level", "own_medium", "agrees", "reason"):
            x.pop(k, None)
    r["model_choice"] = mc
    return r


@pytest.fixture(scope="module")
def study(tmp_path_factory, one_thread):
    from compare.scene import load_scene
    from compare.study import run_study

    d = tmp_path_factory.mktemp("study")
    (d / "tiny.toml").write_text(TINY)
    scene = load_scene(d / "tiny.toml")
    res = run_study(scene, d / "out", progress_disable=True)
    results = json.loads((d / "out" / "results.json").read_text())
    return {"dir": d, "scene": scene, "res": res, "results": results}


def test_end_to_end_writes_report_and_results(study):
    out = study["dir"] / "out"
    import html as h

    html = h.unescape((out / "report.html").read_text())
    assert html.count("data:image/png;base64,") >= 5  # force network, dispersion, fields, fractions, velocities
    # the note on the seed comparison is measured from the packings' own Φ and z
    r = study["results"]
    phi, z = r["packing"]["phi"]["mean"], r["packing"]["z"]["mean"]
    assert f"Φ = {phi:.3f}, z = {z:.2f} against the seed's 0.80, 3.5" in html
    assert ("provisional" in html) == (max(abs(phi / 0.8 - 1), abs(z / 3.5 - 1)) > 0.02)
    assert (out / "figures" / "velocities.png").exists() and (out / "figures" / "force_network.png").exists()
    r = study["results"]
    assert r["packing"]["samples"]["3"]["n"] == 100
    assert r["scene"]["experiment"]["omegas"] == [0.2]
    assert all(v["misses"] == v["entries"] for v in study["res"]["stages"].values())
    # the classical continuum far below the band gap: its P front travels at the packing's C_p
    cp = r["moduli"]["Cp"]["mean"]
    v = r["waves"]["summary"]["classical"]["P|0.2"]["tof_velocity"]["mean"]
    assert v is not None and abs(v / cp - 1) < 0.1, (v, cp)
    # the study's own chart: one row per question and level, the DEM's error 0, every continuum
    # row's error its measured distance to the DEM
    rows = r["cost_accuracy"]
    assert {"polarization", "omega", "observable", "level", "cost_s", "error"} <= set(rows[0])
    assert {x["level"] for x in rows} >= {"analytic", "fem1d", "dem"}
    for x in rows:
        if x["level"] == "dem":
            assert x["error"] == 0.0 and x["cost_s"] > 0
        elif x["branch"] is None and x["value"] is not None and x["dem"]:
            e = abs(x["value"] - x["dem"]) if x["observable"] == "energy_fraction_near_wall" else abs(x["value"] / x["dem"] - 1)
            assert x["error"] == pytest.approx(e, rel=1e-9, abs=1e-12)
    # the fem1d velocity of a medium is its run's, the analytic one its plane wave: far below any
    # gap the classical P plane wave is C_p itself
    cl = [x for x in rows if x["level"] == "analytic" and x["medium"] == "classical" and x["polarization"] == "P"
          and x["observable"] == "tof_velocity"]
    assert cl and all(abs(x["value"] / cp - 1) < 1e-6 for x in cl)
    # one model-choice key; every wave question of the scene has the study's choice, and the choices
    # made before the runs are each checked against the rows
    assert "model_selection" not in r
    mc = r["model_choice"]
    wq = [q for q in mc["questions"] if q["branch"] is None]
    assert {(q["polarization"], q["observable"]) for q in wq} == {(p, n) for p in ("P", "S")
                                                                 for n in study["scene"].observables.which}
    for q in wq:
        within = [x for x in rows if x["polarization"] == q["polarization"] and x["observable"] == q["observable"]
                  and x["branch"] is None and x["level"] != "dem" and x["error"] is not None and x["error"] <= 0.1]
        assert within or q["level"] == "dem"
        assert q["level"] == "dem" or q["error"] <= 0.1
    b = mc["before_the_runs"]
    assert len(b["checked"]) == len(wq) and b["n"] <= len(wq)
    assert all(x["held"] is None or x["held"] == (x["measured_error"] is not None and x["measured_error"] <= 0.1)
               for x in b["checked"] if x["level"] != "dem")
    assert (out / "figures" / "cost_accuracy.png").exists()
    # the dispersion branches are questions too: L, T, R frequencies and widths at sampled k
    dq = [q for q in mc["questions"] if q["branch"] is not None]
    assert {q["observable"] for q in dq} >= {"omega_L", "omega_T", "omega_R", "width_L"}


def test_rerun_is_all_cache_hits(study):
    # the speed-up of a rerun (about tenfold) is a benchmark, bench/bench_wallclock.py: a
    # wall-clock ratio flakes on a loaded machine
    from compare.study import run_study

    res = run_study(study["scene"], study["dir"] / "out", progress_disable=True)
    assert all(v["hits"] == v["entries"] and v["misses"] == 0 for v in res["stages"].values())
    assert _numbers(json.loads((study["dir"] / "out" / "results.json").read_text())) == _numbers(study["results"])


def test_changed_wave_parameter_recomputes_only_what_depends_on_it(study):
    from dataclasses import replace

    from compare.study import run_study

    sc = study["scene"]
    changed = replace(sc, experiment=replace(sc.experiment, safety=0.4))  # the DEM's time step only
    res = run_study(changed, study["dir"] / "out", progress_disable=True)["stages"]
    recomputed = {s for s, v in res.items() if v["misses"]}
    assert recomputed == {"waves", "contrast", "report"}, res
    assert res["waves"]["misses"] == 2 and res["continuum"]["hits"] == 4
    # the records are both models': the continuum records as often as the DEM, for the contrast
    changed = replace(sc, experiment=replace(sc.experiment, records=40))
    res = run_study(changed, study["dir"] / "out", progress_disable=True)["stages"]
    assert {s for s, v in res.items() if v["misses"]} == {"waves", "continuum", "contrast", "report"}, res


def test_interrupted_study_resumes_with_the_same_results(study, tmp_path, monkeypatch):
    from compare import study as st

    src = study["dir"] / "out" / "cache"
    out = tmp_path / "out"
    (out / "cache").mkdir(parents=True)
    for e in src.glob("packing-*"):  # the study was interrupted after its packing
        shutil.copytree(e, out / "cache" / e.name)
    calls = []
    real = st.continuum_item

    def breaking(item):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(item)
        return real(item)

    monkeypatch.setattr(st, "continuum_item", breaking)
    with pytest.raises(KeyboardInterrupt):
        st.run_study(study["scene"], out, progress_disable=True)
    assert not (out / "results.json").exists()
    monkeypatch.setattr(st, "continuum_item", real)
    res = st.run_study(study["scene"], out, progress_disable=True)["stages"]
    # what was done before the interruption is reused, the rest computed
    assert res["packing"]["hits"] == 1 and res["moduli"]["hits"] == 1 and res["waves"]["hits"] == 2
    assert res["continuum"]["hits"] == 2 and res["continuum"]["misses"] == 2
    assert _numbers(json.loads((out / "results.json").read_text())) == _numbers(study["results"])


def test_fitted_continuum_depends_on_the_fit_and_nothing_else_does(study):
    """The keys of the plan: a fit parameter changes the fit, the cosserat-fit continuum runs,
    the contrast and the report, and no other entry."""
    from dataclasses import replace

    from compare.study import STAGES, plan

    sc = replace(study["scene"], continuum=replace(study["scene"].continuum,
                                                   models=["classical", "cosserat-static", "cosserat-fit"]))
    a = plan(sc, study["dir"] / "out")
    b = plan(replace(sc, fit=replace(sc.fit, n_boot=7)), study["dir"] / "out")
    changed = {s for s in STAGES if [e.key for e in a.entries(s)] != [e.key for e in b.entries(s)]}
    assert changed == {"fit", "continuum", "contrast", "report"}
    same = {k for k in a.continuum if a.continuum[k].key == b.continuum[k].key}
    assert same == {k for k in a.continuum if k[0] != "cosserat-fit"}


def test_command_line_overrides_the_scene(study, cli_json):
    d = study["dir"]
    base = cli_json("compare", "study", d / "tiny.toml", "--out", d / "out", "--dry-run", "--json")
    assert base["stages"]["packing"]["hits"] == 1
    o = cli_json("compare", "study", d / "tiny.toml", "--out", d / "out", "--dry-run", "--json",
                 "--omega", "0.2,0.5", "--force-model", "classical", "--n", "90")
    assert o["scene"]["experiment"]["omegas"] == [0.2, 0.5] and o["scene"]["assembly"]["n"] == 90
    assert o["stages"]["waves"]["entries"] == 4 and o["stages"]["continuum"]["entries"] == 4
    assert o["stages"]["packing"]["misses"] == 1  # another N: another packing


@pytest.mark.parametrize("text, key", [
    ("[experiment]\nomegaz = [1.0]\n", "'omegaz'"),
    ("[experiment]\nomegas = [-1.0]\n", "omegas"),
    ("[continuum]\nmodels = ['elastic']\n", "models"),
    ("[continuum]\ndim = 3\n", "dim"),
    ("[assembly]\nn = 'many'\n", "n"),
    ("[assembly]\nnn = 10\n", "'nn'"),
    ("[reportt]\n", "[reportt]"),
    ("[experiment\nomegas = 1\n", "not valid TOML"),
    ("[observables]\nwhich = ['speed']\n", "which"),
])
def test_bad_scene_is_refused_in_one_line(tmp_path, run_cli, text, key):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    r = run_cli("compare", "study", f, "--out", tmp_path / "out")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and key in lines[0], r.stderr
    assert not (tmp_path / "out").exists()


def test_paper_and_quick_scenes_validate():
    from compare.scene import load_scene

    scenes = Path(__file__).resolve().parents[2] / "scenes"
    p = load_scene(scenes / "paper.toml")
    assert p.assembly.n == 6300 and p.experiment.samples == [1, 2, 3]
    assert p.experiment.omegas == [0.05, 0.1, 0.25, 0.5, 1.0, 2.0, 4.7, 8.0]
    assert p.assembly.pressures[-1] == 1.0 and p.experiment.polarizations == ["P", "S"]
    q = load_scene(scenes / "quick.toml")
    assert 300 <= q.assembly.n <= 400 and q.continuum.dim == 1 and len(q.experiment.samples) == 1
    assert math.isclose(q.assembly.pressures[-1], 1.0)
    # the field study's packings and DEM waves are the paper study's: the same keys
    from compare.study import plan

    f = load_scene(scenes / "paper_field.toml")
    assert f.field_windows == [2.0, 3.0, 4.0, 8.0, 16.0, 100.0] and f.models == ["cosserat-static"] and f.continuum.field_per_slice == 4
    a, b = plan(p, "/nonexistent/a"), plan(f, "/nonexistent/a")
    assert [e.key for e in a.packing.values()] == [e.key for e in b.packing.values()]
    assert all(b.waves[k].key == a.waves[k].key for k in b.waves)


def test_interrupted_packing_resumes_from_its_checkpoint(study, tmp_path, monkeypatch):
    """An interruption inside the packing stage keeps the DEM's checkpoint in the entry; the
    rerun continues from it (dem pack --resume's path) and ends with the packing of an
    uninterrupted run."""
    import dem.assemble
    from compare import study as st

    real = dem.assemble.assemble

    def stopping(*a, **kw):
        if kw.get("resume"):
            return real(*a, **kw)
        if real(*a, stop_after_steps=50000, **kw) is None:  # stopped right after a checkpoint
            raise KeyboardInterrupt
        raise AssertionError("the tiny packing should need more than 50000 steps")

    monkeypatch.setattr(dem.assemble, "assemble", stopping)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        st.run_study(study["scene"], out, progress_disable=True)
    ckpts = list((out / "cache").glob("packing-*/packing.h5.ckpt.h5"))
    assert len(ckpts) == 1 and not list((out / "cache").glob("packing-*/entry.json"))
    res = st.run_study(study["scene"], out, progress_disable=True)["stages"]
    assert res["packing"]["misses"] == 1 and not ckpts[0].exists()
    entry = json.loads(next((out / "cache").glob("packing-*/entry.json")).read_text())
    assert entry["result"]["summary"]["resumed"] is True
    assert _numbers(json.loads((out / "results.json").read_text())) == _numbers(study["results"])


def test_every_run_lasts_until_its_front_crosses_the_sample(study):
    """Read from the cache entries: every DEM and continuum run lasts at least L_free / C of its
    polarization (C_s for S, not C_p) and a quarter period after the drive, and the continuum
    run of a question lasts as long as the DEM run of it."""
    from powderwaves.drive import AFTER_DRIVE

    cache = study["dir"] / "out" / "cache"
    dem = {}
    for f in cache.glob("waves-*/entry.json"):
        e = json.loads(f.read_text())
        p, r = e["params"], e["result"]["run"]
        c = r["Cs"] if p["polarization"] == "S" else r["Cp"]
        assert r["Cs"] < 0.8 * r["Cp"]
        assert r["t_end"] >= r["length"] / c * (1 - 1e-12), (p["polarization"], r)
        assert r["t_end"] >= (1 + AFTER_DRIVE) * 2 * math.pi / p["omega"] * (1 - 1e-12)
        dem[(p["polarization"], p["omega"])] = r["t_end"]
    assert {k[0] for k in dem} == {"P", "S"}
    n = 0
    for f in cache.glob("continuum-*/entry.json"):
        e = json.loads(f.read_text())
        p, r = e["params"], e["result"]
        t_dem = dem[(p["polarization"], p["omega"])]
        assert r["solver"]["t_end"] >= t_dem and r["solver"]["t_end"] < t_dem * 1.01, (p, r["solver"], t_dem)
        n += 1
    assert n >= 2 * len(study["scene"].models)  # (earlier tests of the module add entries)


def test_the_contrast_reads_the_continuum_runs_and_solves_none(study, monkeypatch):
    """The contrast's key hangs on the continuum entries of its sample, and recomputing it calls
    no continuum solver."""
    from compare import contrast, study as st

    pl = st.plan(study["scene"], study["dir"] / "out")
    for s, e in pl.contrast.items():
        assert {c.key for (m, s_, p, w), c in pl.continuum.items() if s_ == s} <= set(e.deps)
        shutil.rmtree(e.dir)

    def no(*a, **k):
        raise AssertionError("the contrast solved a continuum")

    monkeypatch.setattr(contrast.Contrast, "_simulate", no)
    res = st.run_study(study["scene"], study["dir"] / "out", progress_disable=True)["stages"]
    assert res["contrast"]["misses"] == 1 and res["continuum"]["misses"] == 0


def test_a_changed_compare_module_changes_the_key_of_the_stage_it_runs(tmp_path, monkeypatch):
    """Each stage's code version hashes the compare module that computes it: an edit of that
    module changes its stage's key (and the report's), and no other stage's."""
    import inspect
    import os

    from compare import cache, study as st

    root = Path(cache.__file__).resolve().parents[1]
    for part in ("dem", "cosserat", "powderwaves", "compare"):
        shutil.copytree(root / part, tmp_path / part, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "_ROOT", str(tmp_path))
    stages = [s for s in cache.STAGE_CODE]

    def versions():
        cache._code_cache.clear()
        return {s: cache.code_version(s) for s in stages}

    fns = {"packing": st.compute_packing, "moduli": st.compute_moduli, "dispersion": st.compute_dispersion,
           "fit": st.compute_fit, "contrast": st.compute_contrast}
    from compare.stages import continuum, field, grid, waves

    fns.update(waves=waves.compute_wave, continuum=continuum.compute_continuum, grid=grid.compute_grid,
               field=field.compute_field)
    base = versions()
    for stage, fn in fns.items():
        rel = os.path.relpath(inspect.getsourcefile(fn), root).replace(os.sep, "/")
        assert rel in cache.STAGE_CODE[stage], (stage, rel)
        f = tmp_path / rel
        text = f.read_text()
        f.write_text(text + "\nedited_by_the_test = 1\n")  # code: a comment no longer moves a key
        changed = {s for s, v in versions().items() if v != base[s]}
        f.write_text(text)
        assert stage in changed and "report" in changed, (stage, changed)
        assert changed <= {stage, "report"} | ({"continuum", "field", "contrast"} if rel == "compare/media.py" else set())
    cache._code_cache.clear()


def test_field_level_runs_its_subset_and_the_contrast_and_report_read_it(study, tmp_path):
    """[continuum] models "cosserat-field": one grid per (sample, w), one 2D run per field
    question (here P only), nothing of the DEM or of the 1D media recomputed; the contrast
    holds the field level where it ran (and only there) with what it recovers; the report has
    its section; the field run carries the continuum's incoherent rotation and conserves energy
    after the drive."""
    import numpy as np

    from compare.scene import load_scene
    from compare.study import run_study
    from powderwaves.observables import energy_drift
    from powderwaves.wavefile import read_waves

    out = tmp_path / "out"
    shutil.copytree(study["dir"] / "out" / "cache", out / "cache")
    (tmp_path / "f.toml").write_text(TINY + '\n[continuum]\nmodels = ["classical", "cosserat-static", '
                                     '"cosserat-field"]\nfield_window = 4\nfield_polarizations = ["P"]\n')
    sc = load_scene(tmp_path / "f.toml")
    res = run_study(sc, out, progress_disable=True)["stages"]
    assert {s for s, v in res.items() if v["misses"]} == {"grid", "field", "contrast", "report"}, res
    assert res["grid"]["entries"] == 1 and res["field"]["entries"] == 1
    # the copied cache holds the fixture's own contrast: read the one this run made
    before = {p.name for p in (study["dir"] / "out" / "cache").glob("contrast-*")}
    made = [p for p in (out / "cache").glob("contrast-*") if p.name not in before]
    assert len(made) == 1, made
    con = json.loads((made[0] / "contrast.json").read_text())
    byp = {r["polarization"]: r for r in con["runs"]}
    assert "cosserat-field-w4" in byp["P"]["models"] and "cosserat-field-w4" not in byp["S"]["models"]
    f = byp["P"]["field"]["cosserat-field-w4"]
    assert np.isfinite(f["area_dem"]) and np.isfinite(f["localization"]) and np.isfinite(f["incoherent"])
    assert "field" not in byp["S"]
    r = json.loads((out / "results.json").read_text())["field"]
    assert [t["window"] for t in r["table"]] == [4.0] and r["grids"][0]["mean_deviation_tensor"] < 1e-9
    assert "id='field'" in (out / "report.html").read_text()
    attrs, runs = read_waves(next((out / "cache").glob("field-*/waves.h5")))
    assert attrs["model"] == "cosserat-field-w4-2d" and runs[0].theta_rms is not None
    assert np.max(runs[0].theta_rms) > 0  # the heterogeneous medium turns across its height
    assert energy_drift(runs[0]) < 1e-2


def test_contrast_command_refuses_a_bad_field_in_one_line(study, run_cli):
    out = study["dir"] / "out" / "cache"
    waves = next(out.glob("waves-*/waves.h5"))
    mod = next(out.glob("moduli-*/moduli.json"))
    for bad in ("x=g.h5", "4", "0=g.h5", f"4={study['dir'] / 'none.h5'}"):
        r = run_cli("compare", "contrast", waves, "--moduli", mod, "--field", bad, "--out", study["dir"] / "ct")
        assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "--field" in r.stderr, (bad, r.stderr)


def test_packing_samples_left_over_use_the_idle_cores():
    """Three samples on a LocalCluster of two one-thread workers: two run side by side, the
    third after them on one worker of two threads; the results stay in sample order. A
    remote cluster, a serial runner or a number of samples that fills the workers is left
    as it is."""
    import functools

    from compare import study as st

    calls = []

    def runner(fn, items, desc="", **kw):
        calls.append(([it["label"] for it in items], kw))
        return [fn(it) for it in items]

    local = functools.partial(runner, scheduler="local", workers=2, threads_per_worker=1)
    assert st._tail_threads(local, 3) == (2, {"workers": 1, "threads_per_worker": 2})
    assert st._tail_threads(local, 5) == (4, {"workers": 1, "threads_per_worker": 2})
    assert st._tail_threads(local, 2) is None and st._tail_threads(local, 1) is None
    assert st._tail_threads(functools.partial(runner, scheduler="tcp://h:8786"), 3) is None
    assert st._tail_threads(st.run_items, 3) is None
    entries = {s: SimpleEntry(s) for s in (3, 1, 2)}
    out = st._per_sample(local, lambda it: it["label"], entries, "packings", spread=True)
    assert out == {3: "sample 3", 1: "sample 1", 2: "sample 2"}
    loc = {"scheduler": "local"}
    assert calls == [(["sample 3", "sample 1"], dict(loc, workers=2, threads_per_worker=1)),
                     (["sample 2"], dict(loc, workers=1, threads_per_worker=2))]


class SimpleEntry:
    def __init__(self, s):
        self.stage, self.params, self.deps, self.root = "packing", {"seed": s}, [], "/nonexistent"
