"""``python -m compare study SCENE.toml --out DIR``: a whole DEM-against-continuum study, cached.

Stages, in order (each a function of this module)::

    packing (per sample) ─► moduli (per sample) ─► waves (DEM; sample × polarization × ω)
            └─► dispersion (first or every sample) ─► fit (compare.fit, one for all samples)
    moduli (+ fit for "cosserat-fit") ─► continuum (model × sample × polarization × ω)
    packing ─► grid (sample × window w: the moduli fields, dem.fields)
    moduli + grid ─► field (w × sample × the field runs' polarization × ω: the 2D field medium)
    waves + continuum + field ─► contrast (compare.contrast, per sample)
    all of them ─► report (DIR/report.html, DIR/results.json, DIR/figures/)

Cache. Every stage result lives in ``DIR/cache/<stage>-<key>/``; ``key`` is a hash of the
stage's resolved parameters, the keys of the entries it reads (so a changed parameter changes
the key of its stage and of every stage downstream, and of nothing else) and the code version
(the package version and a hash of the source files of the packages the stage runs). An entry
is complete when its ``entry.json`` exists, written atomically last, after the entry's own
files (also written atomically): a rerun reuses every complete entry, an interrupted study
finds the entries done before the interruption and redoes only the rest; an interrupted
packing resumes from the DEM's own checkpoint in its entry (``dem pack --resume``'s).

Sweep items (the DEM waves and the continuum runs) go through :func:`run_items`, serial
here; each item reads and writes its own cache entry, so a parallel runner with the same
signature (``compare.sweep``) computes the same files.
"""
from __future__ import annotations

import os
import shutil
import time
from dataclasses import asdict, dataclass
from dataclasses import field as _field

from powderwaves.errors import InputError, Unconverged

from .cache import Entry, code_version, package_version  # noqa: F401 - the study's cache API

STAGES = ("packing", "moduli", "waves", "dispersion", "fit", "continuum", "grid", "field", "contrast", "report")


def run_items(fn, items, desc: str = "items"):
    """``[fn(item) for item in items]``, serial, with a progress bar (item k of n, the time
    left). ``fn`` and the items are plain picklable objects (a module-level function and
    dicts), so a distributed runner with the same signature can take its place."""
    from powderwaves.progress import progress

    out = []
    with progress(total=len(items), desc=desc, unit="item") as bar:
        for it in items:
            bar.set_postfix_str(it.get("label", "") if isinstance(it, dict) else str(it))
            out.append(fn(it))
            bar.update(1)
    return out


def _cached(entry: Entry, compute) -> dict:
    """The entry's result: loaded when complete, else ``compute(entry)`` then saved."""
    from powderwaves.progress import check_interrupt

    if entry.done:
        return entry.load()
    # a Ctrl-C swallowed inside a C library (numba, matplotlib's backends) ends the study here
    check_interrupt()
    os.makedirs(entry.dir, exist_ok=True)
    t0 = time.perf_counter()
    result = compute(entry)
    out = entry.save(result, time.perf_counter() - t0)
    check_interrupt()
    return out


# ------------------------------------------------------------------------------ stage work
# each stage's work lives in its own module of compare.stages, whose code its cache key hashes
from .media import material as continuum_material  # noqa: E402,F401 - (medium, record, fit) -> Material
from .stages.contrast import compute_contrast  # noqa: E402
from .stages.dispersion import compute_dispersion  # noqa: E402
from .stages.fit import compute_fit  # noqa: E402
from .stages.moduli import compute_moduli  # noqa: E402
from .stages.packing import compute_packing  # noqa: E402


def packing_item(item: dict) -> dict:
    """One sample's packing into its cache entry (resumed from its checkpoint if one is there)."""
    return _cached(Entry(**item["entry"]), compute_packing)


def moduli_item(item: dict) -> dict:
    """One sample's moduli into its cache entry."""
    return _cached(Entry(**item["entry"]), lambda e: compute_moduli(e, item["packing"]))


def dispersion_item(item: dict) -> dict:
    """One sample's DEM dispersion into its cache entry."""
    return _cached(Entry(**item["entry"]), lambda e: compute_dispersion(e, item["packing"]))


def wave_item(item: dict) -> dict:
    """One DEM wave run (sample, polarization, ω) into its cache entry; returns its result."""
    from .stages.waves import compute_wave

    return _cached(Entry(**item["entry"]), lambda e: compute_wave(e, item["packing"], item["moduli"]))


def continuum_item(item: dict) -> dict:
    """One continuum run (medium, sample, polarization, ω) into its cache entry."""
    from .stages.continuum import compute_continuum

    return _cached(Entry(**item["entry"]), lambda e: compute_continuum(e, item["moduli"], item.get("fit")))


def field_item(item: dict) -> dict:
    """One run of the field medium (window, sample, polarization, ω) into its cache entry."""
    from .stages.field import compute_field

    return _cached(Entry(**item["entry"]), lambda e: compute_field(e, item["moduli"], item["grid"]))


# ------------------------------------------------------------------------------ the study
@dataclass
class Plan:
    """The entries of a study (keys from the parameters only, so a dry run knows them all)."""

    packing: dict = _field(default_factory=dict)  # seed -> Entry
    moduli: dict = _field(default_factory=dict)  # seed -> Entry
    waves: dict = _field(default_factory=dict)  # (seed, pol, ω) -> Entry
    continuum: dict = _field(default_factory=dict)  # (model, seed, pol, ω) -> Entry
    dispersion: dict = _field(default_factory=dict)  # seed -> Entry
    fit: dict = _field(default_factory=dict)  # "all" -> Entry (one fit to every sample's dispersion)
    grid: dict = _field(default_factory=dict)  # (seed, window) -> Entry (the moduli fields)
    field: dict = _field(default_factory=dict)  # (label, seed, pol, ω) -> Entry (the field medium's runs)
    contrast: dict = _field(default_factory=dict)  # seed -> Entry
    report: Entry | None = None

    def entries(self, stage: str) -> list:
        return [self.report] if stage == "report" else list(getattr(self, stage).values())


def plan(scene, out: str) -> Plan:
    from .media import field_label

    root = os.path.join(os.path.abspath(out), "cache")
    ex, co = scene.experiment, scene.continuum
    pl = Plan()
    for seed in ex.samples:
        cp, sp, ap = scene.packing_params(seed)
        pe = Entry("packing", {"contact": asdict(cp), "sizes": asdict(sp), "assembly": asdict(ap)}, [], root)
        pl.packing[seed] = pe
        pl.moduli[seed] = Entry("moduli", asdict(scene.moduli), [pe.key], root)
        if scene.dispersion.enabled and (scene.dispersion.samples == "all" or seed == ex.samples[0]):
            dp = {k: v for k, v in asdict(scene.dispersion).items() if k not in ("enabled", "samples")}
            pl.dispersion[seed] = Entry("dispersion", dp, [pe.key], root)
    if pl.dispersion and scene.fit.enabled:
        fp = {k: v for k, v in asdict(scene.fit).items() if k != "enabled"}
        first = ex.samples[0]
        pl.fit["all"] = Entry("fit", fp, [e.key for e in pl.dispersion.values()] + [pl.moduli[first].key], root)
    fit_keys = [e.key for e in pl.fit.values()]
    for seed in ex.samples:
        pe, me = pl.packing[seed], pl.moduli[seed]
        for pol in ex.polarizations:
            for w in ex.omegas:
                pl.waves[(seed, pol, w)] = Entry(
                    "waves", {"polarization": pol, "omega": w, "amplitude": ex.amplitude, "wall_width": ex.wall_width,
                              "records": ex.records, "safety": ex.safety, "t_end": ex.t_end}, [pe.key, me.key], root)
                for m in scene.models:
                    pl.continuum[(m, seed, pol, w)] = Entry(
                        "continuum", {"model": m, "dim": co.dim, "order": co.order, "length": co.length,
                                      "polarization": pol, "omega": w, "amplitude": ex.amplitude,
                                      "wall_width": ex.wall_width, "t_end": ex.t_end, "records": ex.records},
                        [me.key] + (fit_keys if m == "cosserat-fit" else []), root)
        for win in scene.field_windows:
            ge = Entry("grid", {"window": win, "overlap": False}, [pe.key], root)
            pl.grid[(seed, win)] = ge
            for pol, w in scene.field_runs():
                pl.field[(field_label(win), seed, pol, w)] = Entry(
                    "field", {"window": win, "dim": 2, "order": co.order, "length": co.length,
                              "per_slice": co.field_per_slice, "polarization": pol, "omega": w,
                              "amplitude": ex.amplitude, "wall_width": ex.wall_width, "t_end": ex.t_end,
                              "records": ex.records}, [me.key, ge.key], root)
        if scene.contrast.enabled:
            # the contrast reads the DEM and the continuum stages' runs: it solves nothing again
            wk = [pl.waves[(seed, p, w)].key for p in ex.polarizations for w in ex.omegas]
            ck = [pl.continuum[(m, seed, p, w)].key for m in scene.models for p in ex.polarizations for w in ex.omegas]
            ck += [e.key for k, e in pl.field.items() if k[1] == seed]
            # figures of the first sample only: the report shows that one
            cp_ = {"near_wall": scene.observables.near_wall, "skip": scene.observables.skip, "order": co.order,
                   "figures": seed == ex.samples[0]}
            pl.contrast[seed] = Entry("contrast", cp_, wk + ck + [me.key], root)
    deps = [e.key for s in STAGES[:-1] for e in pl.entries(s)]
    rp = {"report": asdict(scene.report), "observables": asdict(scene.observables), "scene": scene.as_dict()}
    pl.report = Entry("report", rp, deps, root)
    return pl


def describe(pl: Plan) -> dict:
    """{stage: {"entries", "hits", "misses"}}: what a run would reuse and compute."""
    out = {}
    for s in STAGES:
        es = pl.entries(s)
        hits = sum(e.done for e in es)
        out[s] = {"entries": len(es), "hits": hits, "misses": len(es) - hits}
    return out


REPORT_FILES = ("report.html", "results.json")


def run_study(scene, out: str, runner=None, dry_run: bool = False, progress_disable: bool | None = None) -> dict:
    """Run (or, ``dry_run``, only plan) the study of ``scene`` into the folder ``out``.

    Returns {"stages": {stage: {entries, hits, misses, seconds}}, "report", "results", ...}:
    the hits and misses found before the run (a miss is computed). ``runner``: the sweep
    runner (signature of :func:`run_items`; default serial)."""
    from powderwaves.files import check_out
    from powderwaves.progress import progress

    check_out(out, folder=True)
    pl = plan(scene, out)
    before = describe(pl)
    if dry_run:
        return {"dry_run": True, "out": os.path.abspath(out), "stages": before,
                "keys": {s: [e.key for e in pl.entries(s)] for s in STAGES}, "scene": scene.as_dict()}
    os.makedirs(os.path.join(out, "cache"), exist_ok=True)
    runner = runner or run_items
    seconds = {}
    ex = scene.experiment
    # stage k of n and the time left; the sweeps inside a stage show their own bars
    with progress(total=len(STAGES), desc="study", disable=progress_disable, unit="stage") as bar:
        def stage(name, fn):
            bar.set_description_str(f"study: {name}")
            t0 = time.perf_counter()
            r = fn()
            seconds[name] = time.perf_counter() - t0
            bar.update(1)
            return r

        # the samples' packings, moduli and dispersions are independent: they go through the
        # sweep runner as the wave runs do (on a LocalCluster, one sample per worker)
        packs = stage("packing", lambda: _per_sample(runner, packing_item, pl.packing, "packings", spread=True))
        _check_converged(scene, packs)
        pfile = {s: pl.packing[s].path(packs[s]["file"]) for s in packs}
        mods = stage("moduli", lambda: _per_sample(runner, moduli_item, pl.moduli, "moduli", packing=pfile))
        mfile = {s: pl.moduli[s].path("moduli.json") for s in mods}
        items = [{"entry": _spec(e), "packing": pfile[k[0]], "moduli": mfile[k[0]],
                  "label": f"sample {k[0]} {k[1]} ω={k[2]:g}"} for k, e in pl.waves.items()]
        stage("waves", lambda: runner(wave_item, items, desc="DEM waves"))
        stage("dispersion", lambda: _per_sample(runner, dispersion_item, pl.dispersion, "dispersion", packing=pfile))
        fits = stage("fit", lambda: _fit_stage(pl, mfile[ex.samples[0]]))
        fit_file = None
        if "all" in fits and "file" in fits["all"]:
            fit_file = pl.fit["all"].path("fit.json")
        elif "cosserat-fit" in scene.models:
            raise InputError("the fit stage made no fit (" + fits.get("all", {}).get("error", "no dispersion")
                             + "): continuum model 'cosserat-fit' cannot run")
        citems = [{"entry": _spec(e), "moduli": mfile[k[1]], "fit": fit_file,
                   "label": f"{k[0]} sample {k[1]} {k[2]} ω={k[3]:g}"} for k, e in pl.continuum.items()]
        stage("continuum", lambda: runner(continuum_item, citems, desc="continuum"))
        stage("grid", lambda: _grid_stage(pl, pfile))
        fitems = [{"entry": _spec(e), "moduli": mfile[k[1]],
                   "grid": pl.grid[(k[1], pl.field[k].params["window"])].path("grid.h5"),
                   "label": f"{k[0]} sample {k[1]} {k[2]} ω={k[3]:g}"} for k, e in pl.field.items()]
        stage("field", lambda: runner(field_item, fitems, desc="field medium"))
        stage("contrast", lambda: _contrast_stage(scene, pl, mfile))

        def report():
            from compare.report import build_report

            return _cached(pl.report, lambda en: build_report(scene, pl, en.dir, continuum_material))

        stage("report", report)
    _publish(pl.report, out)
    stages = {s: dict(before[s], seconds=seconds.get(s, 0.0)) for s in STAGES}
    return {"out": os.path.abspath(out), "report": os.path.join(os.path.abspath(out), "report.html"),
            "results": os.path.join(os.path.abspath(out), "results.json"), "stages": stages,
            "samples": ex.samples, "models": scene.models}


def _per_sample(runner, fn, entries: dict, desc: str, spread: bool = False, **files) -> dict:
    """{seed: fn(item)} over one item per sample (its entry, and each ``files`` map's file of that
    sample), through the sweep ``runner``. ``spread``: on a LocalCluster, the samples left over
    once every worker has one (the third of three on two workers) run after the others with
    the cores of the idle workers as threads (:func:`_tail_threads`)."""
    seeds = list(entries)
    items = [dict({"entry": _spec(entries[s]), "label": f"sample {s}"}, **{k: f[s] for k, f in files.items()})
             for s in seeds]
    tail = _tail_threads(runner, len(items)) if spread else None
    if tail is None:
        return dict(zip(seeds, runner(fn, items, desc=desc)))
    k, opts = tail
    return dict(zip(seeds, runner(fn, items[:k], desc=desc) + runner(fn, items[k:], desc=desc, **opts)))


def _tail_threads(runner, n_items: int):
    """(k, options) when ``runner`` is compare.sweep's on a LocalCluster of W workers of T threads
    and n_items = qW + r with q, r > 0: the first k = qW items fill the workers, the last r
    run on r workers of W T // r threads, so no core idles while they run (a DEM packing is
    bitwise the same on any thread count). None otherwise (serial, a remote cluster, r = 0)."""
    kw = getattr(runner, "keywords", None)
    if not kw or kw.get("scheduler") != "local":
        return None
    from .sweep import cores

    t = kw.get("threads_per_worker") or 1
    w = kw.get("workers") or max(1, cores() // t)
    q, r = divmod(n_items, w)
    if q == 0 or r == 0 or (w * t) // r <= t:
        return None
    return q * w, {"workers": r, "threads_per_worker": (w * t) // r}


def _check_converged(scene, packs) -> None:
    """Refuse (Unconverged) the packings that ended at the step cap unless the scene accepts
    them ([study] accept_unconverged), then with a warning."""
    from powderwaves.progress import warn

    bad = [s for s, r in packs.items() if not r["summary"]["converged"]]
    if bad:
        msg = f"packing of sample(s) {', '.join(map(str, bad))} ended unconverged at the step cap"
        if not scene.study.accept_unconverged:
            raise Unconverged(msg + " (kept in the cache; [study] accept_unconverged = true or "
                                    "--accept-unconverged uses it)")
        warn(msg + " (accepted)")


def _fit_stage(pl, moduli_file) -> dict:
    """The fit entries, each fitted to every sample's dispersion (read only on a cache miss)."""
    import pickle

    def disps():
        out = []
        for e in pl.dispersion.values():
            with open(e.path("dispersion.pkl"), "rb") as f:
                out.append(pickle.load(f).as_dict(maps=False))
        return out

    return {k: _cached(e, lambda en: compute_fit(en, disps(), moduli_file)) for k, e in pl.fit.items()}


def _contrast_stage(scene, pl, mfile) -> dict:
    """Each sample's contrast entry: its DEM runs against each continuum medium's runs."""
    ex = scene.experiment

    def runs(s, m=None):
        return [(pl.waves[(s, p, w)] if m is None else pl.continuum[(m, s, p, w)]).path("waves.h5")
                for p in ex.polarizations for w in ex.omegas]

    def given(s):
        g = {m: runs(s, m) for m in scene.models}
        for (m, s_, p, w), e in pl.field.items():  # the field levels run a subset: the contrast takes what is there
            if s_ == s:
                g.setdefault(m, []).append(e.path("waves.h5"))
        return g

    return {s: _cached(e, lambda en, s=s: compute_contrast(en, runs(s), mfile[s], given(s)))
            for s, e in pl.contrast.items()}


def _grid_stage(pl, pfile) -> dict:
    """The moduli grid of each (sample, window width) the field levels run on."""
    from .stages.grid import compute_grid

    return {k: _cached(e, lambda en, k=k: compute_grid(en, pfile[k[0]])) for k, e in pl.grid.items()}


def _spec(e: Entry) -> dict:
    return {"stage": e.stage, "params": e.params, "deps": e.deps, "root": e.root}


def _publish(entry: Entry, out: str) -> None:
    """Copy the report entry's files to DIR (report.html, results.json, figures/), atomically each."""
    for name in REPORT_FILES:
        with open(entry.path(name), "rb") as f:
            data = f.read()
        from powderwaves.files import atomic_path

        with atomic_path(os.path.join(out, name)) as tmp:
            with open(tmp, "wb") as g:
                g.write(data)
    src = entry.path("figures")
    dst = os.path.join(out, "figures")
    tmp = dst + ".tmp"
    if os.path.exists(tmp):
        shutil.rmtree(tmp)
    shutil.copytree(src, tmp)
    if os.path.exists(dst):
        shutil.rmtree(dst)
    os.replace(tmp, dst)
