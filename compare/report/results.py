"""The numbers of a study's report, every one of them, as ``results.json`` holds them.

:func:`collect` reads the study's cache entries and returns the results (the packings and
their spread; the moduli and how well the static α is posed; the continuum media; the
dispersion; the observables of every wave run and their mean and sd over the samples; the
cost and error of every level for every question and the choices made before and after the
runs; the fit and the contrast; timings and versions; the seed's numbers beside ours) and the
objects the figures draw from (:class:`Numbers`).

Units: moduli in K_N, velocities in d_max ω*, ω in ω*, lengths in d_max, time in t0.
"""
from __future__ import annotations

import math
import platform
from dataclasses import dataclass

import numpy as np

from powderwaves import observables as obs

MODULI_KEYS = ("C11", "C22", "C12", "G", "B", "alpha", "alpha_affine", "omega0", "rho", "J", "Cp", "Cs")
# how well the static (body-moment) α is posed: dem.moduli.static_alpha_conditioning
ALPHA_KEYS = ("alpha", "alpha_floppy_fraction", "alpha_near_floppy_share", "alpha_without_near_floppy",
              "alpha_omega0", "alpha_ill_posed")
# the seed's published numbers (Buklakov, Roux & Grekova 2023, §2.2 and §3.3)
SEED = {"phi": 0.80, "z": 3.5, "C11": 0.46, "C11_spread": 0.02, "G": 0.16, "alpha": 0.158, "omega0": 4.7,
        "Cp": 0.640, "Cs": 0.385, "energy_drop_S": 0.25, "energy_drop_P": 1.0}


def seed_note(packing: dict) -> str:
    """How far the packings' state (Φ, z: the calibration targets of the seed preset) is from
    the seed's, which decides how far the seed's other numbers can be compared."""
    phi, z = (packing.get(k, {}).get("mean") for k in ("phi", "z"))
    if phi is None or z is None:
        return "no packing measured"
    dphi, dz = phi / SEED["phi"] - 1, z / SEED["z"] - 1
    text = (f"These packings have Φ = {phi:.3f}, z = {z:.2f} against the seed's 0.80, 3.5 "
            f"({100 * dphi:+.1f} %, {100 * dz:+.1f} %).")
    if max(abs(dphi), abs(dz)) > 0.02:
        text += (" They are not the seed's material state: every comparison with the seed's numbers is "
                 "provisional, a prediction of a different state.")
    return text


def _mean_std(vals):
    v = np.array([x for x in vals if x is not None and np.isfinite(x)], float)
    if not len(v):
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "n": int(len(v))}


def _observe(run, o) -> dict:
    """The observables of one run: the time of flight at ``rel`` (the bulk), the DEM's
    precursors (the front at ``front_rel`` × A, the first signal at ``first_rel`` × each slice's
    maximum), the energy velocity, the final near-wall energy fraction."""
    frac = obs.energy_fraction_near_wall(run, o.near_wall)
    fin = frac[np.isfinite(frac)]
    return {"tof_velocity": obs.tof_velocity(run, rel=o.rel, skip=o.skip),
            "front_velocity": obs.tof_velocity(run, rel=o.front_rel, skip=o.skip),
            "energy_velocity": obs.energy_velocity(run, rel_energy=o.rel_energy, skip=o.skip),
            "first_signal_velocity": obs.first_signal_velocity(run, rel=o.first_rel, skip=o.skip),
            "energy_fraction_near_wall": float(fin[-1]) if len(fin) else float("nan"),
            "energy_drift": obs.energy_drift(run), "t_end": float(run.time[-1]) if len(run.time) else float("nan")}


def _read(entry):
    from powderwaves.wavefile import read_waves

    return read_waves(entry.path("waves.h5"))[1][0]


def energy_drop(omegas, v):
    """The lowest ω [ω*] at which the energy velocity falls below half its value at the lowest
    ω, or is not measured at all (the energy reaches no far slice: it stays at the wall);
    None: no such drop within the sweep, or nothing measured at the lowest ω."""
    if len(v) < 2 or v[0] is None or not np.isfinite(v[0]):
        return None
    for w, x in zip(omegas[1:], v[1:]):
        if x is None or not np.isfinite(x) or x < 0.5 * v[0]:
            return float(w)
    return None


# the wave observables a continuum is asked (the DEM's precursors are reported, not asked)
WAVE_QUESTIONS = ("tof_velocity", "energy_velocity", "energy_fraction_near_wall")


def before_the_runs(scene, material, medium: str) -> list[dict]:
    """For each wave question of the scene that compare.select answers, the level chosen before
    the runs (:func:`compare.select.choose` on ``material``, the ``medium`` built from the
    first sample's moduli, with the chart that ships with the package), as (level, medium) of
    :mod:`compare.choice`; ``[study] force_model`` forces the level of that medium."""
    from .. import select
    from ..choice import SELECT_LEVEL

    if material is None:
        return []
    o, ex = scene.observables, scene.experiment
    force = scene.study.force_model or None
    if force is not None:
        force = "classical" if force == "classical" else f"fem{scene.continuum.dim}d"
    chart = select.default_chart()
    out = []
    for p in ex.polarizations:
        for w in ex.omegas:
            for n in o.which:
                if n not in WAVE_QUESTIONS:
                    continue
                q = select.Question(p, w, n, threshold=o.rel, width=o.near_wall)
                c = select.choose(q, material, o.tolerance, force=force, chart=chart)
                lev, med = SELECT_LEVEL[c.model]
                out.append({"polarization": p, "branch": None, "omega": w, "observable": n, "k": None,
                            "level": lev, "medium": medium if med == "medium" else med, "select_level": c.model,
                            "reason": c.reason, "estimated_error": c.estimate.get("error")})
    return out


def _analytic(medium_mat, polarization: str, omega: float):
    """(value, cost_s) of the plane-wave velocity of a medium [d_max ω*]: C_p or C_s for the
    classical medium, the reduced Cosserat group velocity at ω otherwise (NaN in a band gap)."""
    import time

    from .. import select

    t0 = time.perf_counter()
    v = select.cosserat_velocity(medium_mat, polarization, omega)
    return v, time.perf_counter() - t0


def _gap(medium: str, mat):
    """The medium's band gap [ω*], None where it has none (the classical medium: α → 0 leaves a
    gap of width ~√(α/J) at ω ~ 0, an artefact of the decoupling, not a gap)."""
    g = mat.band_gap
    return None if medium == "classical" or not g[1] > g[0] else list(g)


def _n_within(rows, questions, tolerance) -> int:
    """How many of ``questions`` some continuum level answers within ``tolerance``."""
    from ..choice import question_key

    ok = {question_key(r) for r in rows if r["level"] != "dem" and r["error"] is not None and r["error"] <= tolerance}
    return sum(question_key(q) in ok for q in questions)


def cost_accuracy(scene, pl, summary: dict, materials: dict, dispersion_obj=None) -> list[dict]:
    """One row per question and level (polarization, omega, observable, level, medium, cost_s,
    error, value, dem): the wave questions answered by the analytic plane wave of each medium,
    by the study's continuum runs (``fem{dim}d``, cost: the mean compute time of the runs of the
    samples) and by the DEM (its runs' time); and, with ``dispersion_obj`` (the first sample's
    compare.dispersion.Dispersion), each branch's ω and width at ``branch_k`` sampled k, answered
    by each medium's dispersion relation and by the DEM's dispersion stage (its time)."""
    from ..choice import absolute_error, relative_error

    ex, o = scene.experiment, scene.observables
    lev_fe = f"fem{scene.continuum.dim}d"
    rows = []

    def mean_seconds(entries):
        v = [e.seconds() for e in entries if e.done]
        return float(np.mean(v)) if v else None

    for p in ex.polarizations:
        for w in ex.omegas:
            key = f"{p}|{w:g}"
            dem_cost = mean_seconds([pl.waves[(s, p, w)] for s in ex.samples])
            for n in o.which:
                if n not in WAVE_QUESTIONS:
                    continue
                ref = summary["dem"][key][n]["mean"]
                err = absolute_error if n == "energy_fraction_near_wall" else relative_error
                base = {"polarization": p, "branch": None, "omega": w, "observable": n, "k": None, "dem": ref}
                rows.append({**base, "level": "dem", "medium": "dem", "cost_s": dem_cost, "error": 0.0, "value": ref})
                for m, mat in materials.items():
                    if mat is None or m.endswith("_error"):
                        continue
                    if n != "energy_fraction_near_wall":
                        v, c = _analytic(mat, p, w)
                        v = v if math.isfinite(v) else None
                        rows.append({**base, "level": "analytic", "medium": m, "cost_s": c,
                                     "error": err(v, ref), "value": v})
                    if key in summary.get(m, {}):
                        v = summary[m][key][n]["mean"]
                        rows.append({**base, "level": lev_fe, "medium": m,
                                     "cost_s": mean_seconds([pl.continuum[(m, s, p, w)] for s in ex.samples]),
                                     "error": err(v, ref), "value": v})
    if dispersion_obj is not None and o.branches:
        rows += _branch_rows(o, dispersion_obj, materials, mean_seconds(list(pl.dispersion.values())))
    return rows


def _branch_rows(o, d, materials, disp_cost) -> list[dict]:
    """The dispersion rows of :func:`cost_accuracy`: each branch's ω and width at ``o.branch_k``
    sampled k of the DEM dispersion ``d`` (its cost ``disp_cost`` [s]), answered by each medium's
    dispersion relation."""
    import time

    from cosserat.dispersion import branches as cbranches

    from ..choice import relative_error

    rows = []
    ks = np.asarray(d.k, float)
    idx = np.unique(np.linspace(0, len(ks) - 1, o.branch_k).round().astype(int))
    names = {"L": "L", "T": "T_acoustic", "R": "T_optical"}
    for b in o.branches:
        pol = "P" if b == "L" else "S"
        for i in idx:
            k = float(ks[i])
            wd = float(d.omega[b][i])
            if not math.isfinite(wd):
                continue
            eta = float(d.eta[b][i]) if hasattr(d, "eta") else 0.0
            wid = max(float(d.width[b][i]) - eta, 0.0) if math.isfinite(d.width[b][i]) else None
            for obs_name, ref in ((f"omega_{b}", wd), (f"width_{b}", wid)):
                base = {"polarization": pol, "branch": b, "omega": wd, "observable": obs_name, "k": k,
                        "dem": ref}
                rows.append({**base, "level": "dem", "medium": "dem", "cost_s": disp_cost, "error": 0.0,
                             "value": ref})
                for m, mat in materials.items():
                    if mat is None or m.endswith("_error"):
                        continue
                    t0 = time.perf_counter()
                    v = float(cbranches(mat, [k])[names[b]][0])
                    c = time.perf_counter() - t0
                    if obs_name.startswith("omega"):
                        e = relative_error(v, ref)
                        val = v
                    else:  # a continuum line has no width: the error is the DEM's HWHM / ω
                        val = 0.0
                        e = None if ref is None else ref / wd
                    rows.append({**base, "level": "analytic", "medium": m, "cost_s": c, "error": e, "value": val})
    return rows


IDENTIFIABLE_SPREAD = 0.3  # a fitted parameter is identified when its spread is below this fraction of it


def identifiability(fit, models, material_errors) -> dict | None:
    """Whether the fit identifies its free parameters on these samples, and why not: it
    converged, no parameter at a bound, and each free parameter's bootstrap sd (else its
    standard error) below :data:`IDENTIFIABLE_SPREAD` of its value."""
    if fit is None:
        return None
    if "error" in fit:
        return {"identifiable": False, "text": "The fit is not identifiable here: " + fit["error"]
                + (" The medium cosserat-fit is therefore not run." if "cosserat-fit" in models else "")}
    spread = fit.get("bootstrap_std") or fit.get("stderr") or {}
    why = []
    if not fit.get("success"):
        why.append("the least squares did not converge")
    if fit.get("at_bound"):
        why.append(f"{', '.join(map(str, fit['at_bound']))} at a bound")
    for k in fit.get("free") or []:
        v, e = (fit.get("params") or {}).get(k), spread.get(k)
        if v is None or e is None or not (math.isfinite(v) and math.isfinite(e)):
            why.append(f"{k} has no measured spread")
        elif abs(v) <= 1e-9 * max(abs(e), 1e-300) or abs(v) < 1e-12:
            why.append(f"{k} fitted to 0 (± {e:.2g}): the data do not tell it from 0")
        elif abs(e / v) > IDENTIFIABLE_SPREAD:
            rel = abs(e / v)
            why.append(f"{k} = {v:.3g} ± {e:.2g} ({'> 1000' if rel > 10 else f'{100 * rel:.0f}'} % > "
                       f"{100 * IDENTIFIABLE_SPREAD:g} %)")
    free = ", ".join(fit.get("free") or [])
    held = ", ".join(k for k in (fit.get("params") or {}) if k not in (fit.get("free") or []))
    n = fit.get("n_samples")
    if why:
        text = (f"The fit of {free} (held: {held}) is not identifiable on {n} sample(s): " + "; ".join(why) + ".")
    else:
        text = (f"The fit of {free} (held: {held}) is identifiable on {n} sample(s): every free parameter's spread "
                f"is below {100 * IDENTIFIABLE_SPREAD:g} % of it.")
    if "cosserat-fit" not in models:
        text += " The medium cosserat-fit is not among the scene's [continuum] models."
    elif "cosserat-fit" in material_errors:
        text += " The medium cosserat-fit could not be built: " + material_errors["cosserat-fit"]
    return {"identifiable": not why, "text": text, "reasons": why}



PACKING_KEYS = ("n", "phi", "z", "z_nonrattler", "rattler_fraction", "pressure", "max_force_imbalance", "converged",
                "steps", "seconds", "lengths", "stress_xx", "stress_yy", "shear_stress_ratio", "shear_strain")
OBSERVABLES = ("tof_velocity", "front_velocity", "energy_velocity", "first_signal_velocity",
               "energy_fraction_near_wall")
STAGES = ("packing", "moduli", "waves", "dispersion", "fit", "continuum", "grid", "field", "contrast")
UNITS = {"moduli": "K_N", "velocity": "d_max omega*", "omega": "omega*", "length": "d_max", "time": "t0",
         "rho": "m/d_max^2", "J": "m"}


@dataclass
class Numbers:
    """The results of a study (``results``, the dict written as ``results.json`` less its
    ``figures``) and what the figures are drawn from: the continuum media built
    (``materials``: name → cosserat Material), the first sample's DEM dispersion
    (``dispersion0``, None without one), the cost-accuracy rows and the study's own choice
    per question (``rows``, ``own``: compare.choice)."""

    results: dict
    materials: dict
    dispersion0: object
    rows: list
    own: dict


def packing_results(pl, seeds) -> dict:
    """Each sample's packing summary (:data:`PACKING_KEYS`) and Φ, z and the rattler fraction's
    mean and sd over the samples."""
    packs = {s: pl.packing[s].load()["summary"] for s in seeds}
    return {"samples": {str(s): {k: packs[s].get(k) for k in PACKING_KEYS} for s in seeds},
            **{k: _mean_std([packs[s][k] for s in seeds]) for k in ("phi", "z", "rattler_fraction")}}


def moduli_results(pl, seeds) -> dict:
    """Each sample's moduli (:data:`MODULI_KEYS`) and how well its static α is posed
    (:data:`ALPHA_KEYS`), with their mean and sd over the samples; ``alpha_omega0`` = J ω0²/4,
    the couple modulus of the free rotation (medium cosserat-omega0)."""
    mods = {s: pl.moduli[s].load()["moduli"] for s in seeds}
    for s in seeds:
        w0, J = mods[s].get("omega0"), mods[s].get("J")
        mods[s]["alpha_omega0"] = (J * w0 ** 2 / 4) if (w0 and J) else None
    return {"samples": {str(s): {k: mods[s].get(k) for k in MODULI_KEYS} for s in seeds},
            **{k: _mean_std([mods[s].get(k) for s in seeds]) for k in MODULI_KEYS + ("alpha_omega0",)},
            "alpha_samples": {str(s): {k: mods[s].get(k) for k in ALPHA_KEYS} for s in seeds},
            "alpha_ill_posed_rule": mods[seeds[0]].get("alpha_ill_posed_rule"),
            "alpha_near_floppy_modes": mods[seeds[0]].get("alpha_near_floppy_modes")}


def build_materials(scene, pl, continuum_material):
    """(materials, errors, fit result): each continuum medium of the scene built from the
    first sample's moduli record (and the fit's file), a medium that cannot be built reported
    in ``errors`` by name; the fit stage's result (None without a fit)."""
    from powderwaves.moduli import ModuliRecord

    rec0 = ModuliRecord.read(pl.moduli[scene.experiment.samples[0]].path("moduli.json"))
    fit_entry = pl.fit.get("all")
    fit_res = fit_entry.load() if fit_entry is not None else None
    fit_file = fit_entry.path("fit.json") if fit_res and "file" in fit_res else None
    materials, errors = {}, {}
    for m in scene.models:
        try:
            materials[m] = continuum_material(m, rec0, fit_file)
        except Exception as e:  # noqa: BLE001 - a medium that cannot be built is reported, not fatal here
            errors[m] = str(e)
    return materials, errors, fit_res


def dispersion_results(pl, seeds, materials):
    """(dispersion, first sample's Dispersion): each sample's branches (k, ω, width, velocity of
    L, T, R), the method and direction, and each medium's band gap; ({}, None) without the
    dispersion stage."""
    if not pl.dispersion:
        return {}, None
    import pickle

    out, d0 = {}, None
    for s, e in pl.dispersion.items():
        with open(e.path("dispersion.pkl"), "rb") as f:
            d = pickle.load(f)
        out[str(s)] = {"k": d.k.tolist(), **{p: {"omega": d.omega[p].tolist(), "width": d.width[p].tolist(),
                                                "velocity": d.velocity[p].tolist()} for p in ("L", "T", "R")},
                       "omega0_shoulder": getattr(d, "omega0_shoulder", None), "method": d.method,
                       "direction": d.direction}
        if s == seeds[0]:
            d0 = d
    out["band_gaps"] = {m: _gap(m, x) for m, x in materials.items()}
    return out, d0


def wave_results(scene, pl):
    """(per_sample, summary): the observables of every run, model → "pol|omega" → sample →
    :func:`_observe`, and their mean and sd over the samples, model → "pol|omega" → name."""
    o = scene.observables
    table = {m: {} for m in ["dem"] + scene.models}
    for (s, p, w), e in pl.waves.items():
        table["dem"].setdefault(f"{p}|{w:g}", {})[str(s)] = _observe(_read(e), o)
    for (m, s, p, w), e in pl.continuum.items():
        table[m].setdefault(f"{p}|{w:g}", {})[str(s)] = _observe(_read(e), o)
    summary = {m: {k: {n: _mean_std([v[n] for v in per.values()]) for n in OBSERVABLES} for k, per in t.items()}
               for m, t in table.items()}
    return table, summary


def model_choice(scene, pl, summary, materials, dispersion0):
    """(rows, own, choice): the cost and error of every level for every question
    (:func:`cost_accuracy`), the study's own choice per question, and the model choices of the
    report: the questions with their chosen level, how many a continuum answers (chosen, and
    within the tolerance whatever its cost), the choices made before the runs (compare.select)
    checked against the rows, the levels ranked by cost, and the rule in words."""
    from ..choice import check, level_order, own_choice

    tol = scene.observables.tolerance
    rows = cost_accuracy(scene, pl, summary, materials, dispersion0)
    before_medium = "cosserat-omega0" if "cosserat-omega0" in materials else "cosserat-static"
    checked = check(before_the_runs(scene, materials.get(before_medium), before_medium), rows, tol)
    own = own_choice(rows, tol)
    questions = [{"polarization": k[0], "branch": k[1], "omega": k[2], "observable": k[3], "k": k[4],
                  "dem": r["dem"], "level": r["level"], "medium": r["medium"], "error": r["error"],
                  "cost_s": r["cost_s"]} for k, r in own.items() if r is not None]
    wave_q = [q for q in questions if q["branch"] is None]
    disp_q = [q for q in questions if q["branch"] is not None]
    choice = {
        "tolerance": tol, "questions": questions,
        "answered_by_a_continuum": {"wave": sum(q["level"] != "dem" for q in wave_q), "wave_of": len(wave_q),
                                    "dispersion": sum(q["level"] != "dem" for q in disp_q),
                                    "dispersion_of": len(disp_q)},
        # whatever its cost: some continuum level within the tolerance of the DEM
        "within_tolerance_by_a_continuum": {
            "wave": _n_within(rows, wave_q, tol), "wave_of": len(wave_q),
            "dispersion": _n_within(rows, disp_q, tol), "dispersion_of": len(disp_q)},
        "before_the_runs": {"medium": before_medium, **checked},
        "level_order": level_order(rows),
        "rule": ("After the runs: the cheapest level (levels ranked by the median of their measured costs in this "
                 "study, the DEM among them) whose error against the DEM is within the tolerance (relative for "
                 "velocities and frequencies, absolute for the energy fraction, HWHM/omega for a width). Before the runs: compare.select on the "
                 f"{before_medium} medium of the first sample's moduli with the shipped chart; a continuum choice "
                 "held when its measured error is within the tolerance, a DEM choice when the study's own choice is "
                 "the DEM too; questions where the DEM measured nothing (no arrival) are left out")}
    return rows, own, choice


def energy_drops(ex, summary) -> dict:
    """polarization → the DEM's energy velocity drop (:func:`energy_drop`) over the swept ω."""
    ws = sorted(ex.omegas)
    return {p: energy_drop(ws, [summary["dem"][f"{p}|{w:g}"]["energy_velocity"]["mean"] for w in ws])
            for p in ex.polarizations}


def fit_results(fit_res) -> dict | None:
    """The fit's parameters, their spreads and quality (compare.fit), or {"error"} when no fit
    could be made; None without a fit stage."""
    if fit_res is None:
        return None
    if "error" in fit_res:
        return {"error": fit_res["error"]}
    fit = {k: fit_res["fit"].get(k) for k in ("params", "free", "stderr", "chi2_red", "n_points", "n_samples",
                                              "success", "at_bound", "omega0", "positive_definite", "material")}
    fit["bootstrap_std"] = (fit_res["fit"].get("bootstrap") or {}).get("std")
    return fit


def timings_versions(pl):
    """(timings, versions): the compute time of every stage's entries [s] (from the cache), and
    the versions of the package, Python, each stage's code and the numerical libraries."""
    from ..cache import code_version, package_version

    timings = {st: float(sum(e.seconds() for e in pl.entries(st))) for st in STAGES}
    versions = {"powderwaves": package_version(), "python": platform.python_version(),
                "code": {st: code_version(st) for st in STAGES + ("report",)}}
    for mod in ("numpy", "scipy", "numba", "skfem", "h5py", "matplotlib"):
        try:
            versions[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001
            versions[mod] = None
    return timings, versions


def ours(scene, packing, moduli, summary, fit, drops) -> dict:
    """Our numbers set beside the seed's (:data:`SEED`), in the project's α convention."""
    o, w_lo = scene.observables, min(scene.experiment.omegas)
    tof_lo = {p: summary["dem"].get(f"{p}|{w_lo:g}", {}).get("tof_velocity") for p in ("P", "S")}
    alpha_fit = None
    if fit and "error" not in fit and "alpha" in (fit.get("params") or {}):
        alpha_fit = {"mean": fit["params"]["alpha"], "std": (fit.get("bootstrap_std") or fit.get("stderr") or {}).get("alpha"),
                     "n": fit.get("n_samples")}
    return {"phi": packing["phi"], "z": packing["z"],
            **{k: moduli[k] for k in ("C11", "G", "alpha", "omega0", "Cp", "Cs", "alpha_omega0")},
            "alpha_ill_posed_samples": [s for s, d in moduli["alpha_samples"].items() if d.get("alpha_ill_posed")],
            "alpha_convention": "project: body moment m = 4 alpha <theta>; seed's alpha = m/<theta> = 4 alpha",
            "alpha_fit": alpha_fit, "tof_P_lowest_omega": tof_lo["P"], "tof_S_lowest_omega": tof_lo["S"],
            "lowest_omega": w_lo, "arrival_threshold": o.rel,
            "energy_drop_S": drops.get("S"), "energy_drop_P": drops.get("P")}


def collect(scene, pl, continuum_material) -> Numbers:
    """Every number of the report of the study planned as ``pl`` (module doc);
    ``continuum_material(model, record, fit_file)``: the Material of a continuum medium."""
    seeds = scene.experiment.samples
    packing, moduli = packing_results(pl, seeds), moduli_results(pl, seeds)
    materials, material_errors, fit_res = build_materials(scene, pl, continuum_material)
    dispersion, d0 = dispersion_results(pl, seeds, materials)
    table, summary = wave_results(scene, pl)
    rows, own, choice = model_choice(scene, pl, summary, materials, d0)
    drops = energy_drops(scene.experiment, summary)
    fit = fit_results(fit_res)
    contrast = {str(s): e.load()["errors"] for s, e in pl.contrast.items()}
    timings, versions = timings_versions(pl)
    results = {"title": scene.report.title, "fit_identifiable": identifiability(fit, scene.models, material_errors),
               "note": seed_note(packing), "scene": scene.as_dict(), "versions": versions,
               "packing": packing, "moduli": moduli, "materials": {m: v.to_dict() for m, v in materials.items()},
               "material_errors": material_errors, "dispersion": dispersion,
               "waves": {"per_sample": table, "summary": summary}, "energy_velocity_drop": drops,
               "model_choice": choice, "cost_accuracy": rows, "fit": fit, "contrast": contrast, "seed_paper": SEED,
               "ours": ours(scene, packing, moduli, summary, fit, drops), "timings": timings}
    return Numbers(results, materials, d0, rows, own)
