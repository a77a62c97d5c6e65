"""The report of a study: ``report.html`` (self-contained: figures embedded as base64 PNG),
``results.json`` (every number of the report) and ``figures/`` (each figure as PNG and PDF).

Sections: the scene and versions; the packings (force network, Φ, z); the moduli with their
spread over the samples; the dispersion maps with the continuum branches and the band gap;
wave figures as the seed's (displacement and rotation against x, energy fraction near the
wall against t); velocities and near-wall energy fractions against ω for the DEM and each
continuum; the model choices (the cheapest continuum within the scene's tolerance of the
DEM, per observable); timings; the seed's published numbers beside ours.

Units: moduli in K_N, velocities in d_max ω*, ω in ω*, lengths in d_max, time in t0.
"""
from __future__ import annotations

import base64
import html
import json
import math
import os
import platform

import numpy as np

from powderwaves import observables as obs
from powderwaves.files import dumps, write_text_atomic
from powderwaves.style import figure_style, savefig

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


def _save(fig, figdir, name, formats) -> str:
    for ext in formats:
        savefig(fig, os.path.join(figdir, f"{name}.{ext}"))
    return os.path.join(figdir, f"{name}.png")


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
    from . import select
    from .choice import SELECT_LEVEL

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

    from . import select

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
    from .choice import question_key

    ok = {question_key(r) for r in rows if r["level"] != "dem" and r["error"] is not None and r["error"] <= tolerance}
    return sum(question_key(q) in ok for q in questions)


def cost_accuracy(scene, pl, summary: dict, materials: dict, dispersion_obj=None) -> list[dict]:
    """One row per question and level (polarization, omega, observable, level, medium, cost_s,
    error, value, dem): the wave questions answered by the analytic plane wave of each medium,
    by the study's continuum runs (``fem{dim}d``, cost: the mean compute time of the runs of the
    samples) and by the DEM (its runs' time); and, with ``dispersion_obj`` (the first sample's
    compare.dispersion.Dispersion), each branch's ω and width at ``branch_k`` sampled k, answered
    by each medium's dispersion relation and by the DEM's dispersion stage (its time)."""
    import time

    from .choice import absolute_error, relative_error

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
    d = dispersion_obj
    if d is not None and o.branches:
        from cosserat.dispersion import branches as cbranches

        disp_cost = mean_seconds(list(pl.dispersion.values()))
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


def build_report(scene, pl, outdir: str, continuum_material) -> dict:
    """Write report.html, results.json and figures/ of the study planned as ``pl`` into ``outdir``;
    ``continuum_material(model, record)``: the Material of a continuum model."""
    from powderwaves.moduli import ModuliRecord

    from .cache import code_version, package_version

    figdir = os.path.join(outdir, "figures")
    os.makedirs(figdir, exist_ok=True)
    fmts = scene.report.formats
    ex, o = scene.experiment, scene.observables
    seeds = ex.samples
    figs = {}

    # ---- packings and moduli
    packs = {s: pl.packing[s].load()["summary"] for s in seeds}
    mods = {s: pl.moduli[s].load()["moduli"] for s in seeds}
    packing = {"samples": {str(s): {k: packs[s].get(k) for k in ("n", "phi", "z", "z_nonrattler", "rattler_fraction",
                                                                   "pressure", "max_force_imbalance", "converged",
                                                                   "steps", "seconds", "lengths", "stress_xx",
                                                                   "stress_yy", "shear_stress_ratio", "shear_strain")}
                             for s in seeds},
               **{k: _mean_std([packs[s][k] for s in seeds]) for k in ("phi", "z", "rattler_fraction")}}
    for s in seeds:  # the couple modulus of the free rotation, α = J ω0²/4 (medium cosserat-omega0)
        w0, J = mods[s].get("omega0"), mods[s].get("J")
        mods[s]["alpha_omega0"] = (J * w0 ** 2 / 4) if (w0 and J) else None
    moduli = {"samples": {str(s): {k: mods[s].get(k) for k in MODULI_KEYS} for s in seeds},
              **{k: _mean_std([mods[s].get(k) for s in seeds]) for k in MODULI_KEYS + ("alpha_omega0",)},
              "alpha_samples": {str(s): {k: mods[s].get(k) for k in ALPHA_KEYS} for s in seeds},
              "alpha_ill_posed_rule": mods[seeds[0]].get("alpha_ill_posed_rule"),
              "alpha_near_floppy_modes": mods[seeds[0]].get("alpha_near_floppy_modes")}
    if scene.report.force_network:
        from dem.io import read_packing
        from dem.plot import force_network

        with figure_style() as plt:
            pk = read_packing(pl.packing[seeds[0]].path("packing.h5"))
            fig, ax = plt.subplots(figsize=(8, 8 * pk.lengths[1] / pk.lengths[0] + 0.6))
            force_network(pk, ax=ax)
            figs["force_network"] = _save(fig, figdir, "force_network", fmts)
            plt.close(fig)

    # ---- materials of the continuum models (first sample for the figures)
    rec0 = ModuliRecord.read(pl.moduli[seeds[0]].path("moduli.json"))
    fit_entry = pl.fit.get("all")
    fit_res = fit_entry.load() if fit_entry is not None else None
    fit_file = fit_entry.path("fit.json") if fit_res and "file" in fit_res else None
    materials, material_errors = {}, {}
    for m in scene.models:
        try:
            materials[m] = continuum_material(m, rec0, fit_file)
        except Exception as e:  # noqa: BLE001 - a medium that cannot be built is reported, not fatal here
            material_errors[m] = str(e)

    # ---- dispersion
    dispersion = {}
    disp0 = None
    if pl.dispersion:
        import pickle

        from .plot_dispersion import dispersion_map_media

        for s, e in pl.dispersion.items():
            with open(e.path("dispersion.pkl"), "rb") as f:
                d = pickle.load(f)
            dispersion[str(s)] = {"k": d.k.tolist(), **{p: {"omega": d.omega[p].tolist(), "width": d.width[p].tolist(),
                                                           "velocity": d.velocity[p].tolist()} for p in ("L", "T", "R")},
                                  "omega0_shoulder": getattr(d, "omega0_shoulder", None), "method": d.method,
                                  "direction": d.direction}
            if s == seeds[0]:
                disp0 = d
                with figure_style() as plt:
                    ax = dispersion_map_media(d, materials)
                    figs["dispersion_map"] = _save(ax[0].figure, figdir, "dispersion_map", fmts)
                    plt.close(ax[0].figure)
        dispersion["band_gaps"] = {m: _gap(m, x) for m, x in materials.items()}

    # ---- waves: observables of every run
    models = ["dem"] + scene.models
    table = {m: {} for m in models}  # model -> "pol|omega" -> {seed: observables}
    for (s, p, w), e in pl.waves.items():
        table["dem"].setdefault(f"{p}|{w:g}", {})[str(s)] = _observe(_read(e), o)
    for (m, s, p, w), e in pl.continuum.items():
        table[m].setdefault(f"{p}|{w:g}", {})[str(s)] = _observe(_read(e), o)
    names = ("tof_velocity", "front_velocity", "energy_velocity", "first_signal_velocity", "energy_fraction_near_wall")
    summary = {m: {k: {n: _mean_std([v[n] for v in per.values()]) for n in names} for k, per in t.items()}
               for m, t in table.items()}

    # ---- cost against accuracy of every level, measured in this study, and the choices made
    # before the runs (compare.select) checked against it
    from .choice import check, level_order, own_choice

    rows = cost_accuracy(scene, pl, summary, materials, disp0)
    before_medium = "cosserat-omega0" if "cosserat-omega0" in materials else "cosserat-static"
    before = before_the_runs(scene, materials.get(before_medium), before_medium)
    checked = check(before, rows, o.tolerance)
    own = own_choice(rows, o.tolerance)
    questions = []
    for k, r in own.items():
        if r is None:
            continue
        questions.append({"polarization": k[0], "branch": k[1], "omega": k[2], "observable": k[3], "k": k[4],
                          "dem": r["dem"], "level": r["level"], "medium": r["medium"], "error": r["error"],
                          "cost_s": r["cost_s"]})
    wave_q = [q for q in questions if q["branch"] is None]
    disp_q = [q for q in questions if q["branch"] is not None]
    model_choice = {
        "tolerance": o.tolerance, "questions": questions,
        "answered_by_a_continuum": {"wave": sum(q["level"] != "dem" for q in wave_q), "wave_of": len(wave_q),
                                    "dispersion": sum(q["level"] != "dem" for q in disp_q),
                                    "dispersion_of": len(disp_q)},
        # whatever its cost: some continuum level within the tolerance of the DEM
        "within_tolerance_by_a_continuum": {
            "wave": _n_within(rows, wave_q, o.tolerance), "wave_of": len(wave_q),
            "dispersion": _n_within(rows, disp_q, o.tolerance), "dispersion_of": len(disp_q)},
        "before_the_runs": {"medium": before_medium, **checked},
        "level_order": level_order(rows),
        "rule": ("After the runs: the cheapest level (levels ranked by the median of their measured costs in this "
                 "study, the DEM among them) whose error against the DEM is within the tolerance (relative for "
                 "velocities and frequencies, absolute for the energy fraction, HWHM/omega for a width). Before the runs: compare.select on the "
                 f"{before_medium} medium of the first sample's moduli with the shipped chart; a continuum choice "
                 "held when its measured error is within the tolerance, a DEM choice when the study's own choice is "
                 "the DEM too; questions where the DEM measured nothing (no arrival) are left out")}
    fca = cost_accuracy_figure(rows, own, o.tolerance, figdir, fmts)
    if fca:
        figs["cost_accuracy"] = fca

    # ---- energy velocity drop (DEM)
    drops = {}
    for p in ex.polarizations:
        ws = sorted(ex.omegas)
        drops[p] = energy_drop(ws, [summary["dem"][f"{p}|{w:g}"]["energy_velocity"]["mean"] for w in ws])

    # ---- wave figures (first sample): fields at the lowest and highest ω, DEM and continuum
    s0 = seeds[0]
    # the wave figures set the DEM beside one medium: the first of these the study has
    cmodel = next((m for m in ("cosserat-fit", "cosserat-omega0", "cosserat-static", "classical")
                   if m in scene.models), scene.models[0])
    with figure_style() as plt:
        for p in ex.polarizations:
            for w in sorted({min(ex.omegas), max(ex.omegas)}):
                runs = [("DEM", _read(pl.waves[(s0, p, w)]))]
                if (cmodel, s0, p, w) in pl.continuum:
                    runs.append((cmodel, _read(pl.continuum[(cmodel, s0, p, w)])))
                fig, ax = plt.subplots(len(runs), 2, figsize=(10, 3.3 * len(runs)), squeeze=False,
                                       constrained_layout=True)
                comp = "u_x" if p == "P" else "u_y"
                for row, (label, r) in zip(ax, runs):
                    n = len(r.time)
                    idx = np.unique(np.linspace(n // 5, n - 1, 5).astype(int)) if n else []
                    u = obs.drive_component(r)
                    for i in idx:
                        x = r.x - r.wall_x  # distance from the driven wall, the same axis for every model
                        row[0].plot(x, u[i] / r.amplitude, label=rf"$t$ = {r.time[i]:.3g} $t_0$")
                        line, = row[1].plot(x, r.theta[i] / r.amplitude)
                        if r.theta_rms is not None:
                            row[1].plot(x, r.theta_rms[i] / r.amplitude, ls="--", lw=0.8, color=line.get_color())
                    row[0].set(xlabel=r"distance from the driven wall $x$ [$d_{\max}$]", ylabel=rf"${comp}/A$",
                               title=rf"{label}: {p}, $\omega$ = {w:g} $\omega^*$")
                    row[1].set(xlabel=r"distance from the driven wall $x$ [$d_{\max}$]", ylabel=r"$\theta\,d_{\max}/A$"
                               + (r" (dashed: $\theta_{\rm rms}$)" if r.theta_rms is not None else ""),
                               title="rotations")
                    row[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
                figs[f"fields_{p}_w{w:g}"] = _save(fig, figdir, f"fields_{p}_w{w:g}", fmts)
                plt.close(fig)
            fig, ax = plt.subplots(figsize=(8, 4))
            colors = plt.cm.viridis(np.linspace(0, 0.9, len(ex.omegas)))
            for w, c in zip(sorted(ex.omegas), colors):
                r = _read(pl.waves[(s0, p, w)])
                ax.plot(r.time, obs.energy_fraction_near_wall(r, o.near_wall), color=c, label=f"DEM {w:g}")
                if (cmodel, s0, p, w) in pl.continuum:
                    rc = _read(pl.continuum[(cmodel, s0, p, w)])
                    ax.plot(rc.time, obs.energy_fraction_near_wall(rc, o.near_wall), color=c, ls="--",
                            label=f"{cmodel} {w:g}")
            ax.set(xlabel=r"$t$ [$t_0$]", ylabel=rf"energy fraction within {o.near_wall:g} $d_{{\max}}$ of the wall",
                   title=f"{p} waves", ylim=(0, 1.05))
            ax.legend(title=r"model, $\omega/\omega^*$", fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
            figs[f"energy_fraction_{p}"] = _save(fig, figdir, f"energy_fraction_{p}", fmts)
            plt.close(fig)

        # ---- velocities and energy fractions against ω, every model
        fig, ax = plt.subplots(len(ex.polarizations), 3, figsize=(14, 3.6 * len(ex.polarizations)), squeeze=False,
                               constrained_layout=True)
        from .media import COLORS, MARKERS

        styles = {m: (COLORS[m], MARKERS[m] + ("-" if m == "dem" else "--")) for m in COLORS}
        ws = sorted(ex.omegas)
        for row, p in zip(ax, ex.polarizations):
            for a, n, lab in zip(row, ("tof_velocity", "energy_velocity", "energy_fraction_near_wall"),
                                 (f"time of flight at {100 * o.rel:g} % of A [$d_{{\\max}}\\omega^*$]", "energy front [$d_{\\max}\\omega^*$]",
                                  f"final energy fraction within {o.near_wall:g} $d_{{\\max}}$")):
                for m in models:
                    c, st = styles.get(m, ("gray", "x-"))
                    vals = [summary[m][f"{p}|{w:g}"][n] for w in ws]
                    y = np.array([v["mean"] if v["mean"] is not None else np.nan for v in vals], float)
                    e = np.array([v["std"] if v["std"] is not None else 0.0 for v in vals], float)
                    a.errorbar(ws, y, yerr=e, fmt=st, color=c, ms=4, capsize=2,
                               label=("DEM" if m == "dem" else m) + (" (± sd over samples)" if len(seeds) > 1 else ""))
                    miss = ~np.isfinite(y)
                    if miss.any():  # a frequency with no measured value is shown, not dropped
                        a.plot(np.array(ws)[miss], np.zeros(miss.sum()), "x", color=c, ms=7,
                               label=f"{'DEM' if m == 'dem' else m}: not measured")
                if n == "tof_velocity":  # the DEM's precursors beside its bulk arrival
                    for pn, ls, lab_ in (("front_velocity", ":", f"DEM front at {100 * o.front_rel:g} % of A (precursor)"),
                                         ("first_signal_velocity", "-.",
                                          f"DEM first signal at {100 * o.first_rel:g} % of each slice's max (precursor)")):
                        yv = [summary["dem"][f"{p}|{w:g}"][pn]["mean"] for w in ws]
                        a.plot(ws, [np.nan if v is None else v for v in yv], ls=ls, color="0.35", lw=1.2, label=lab_)
                if n != "energy_fraction_near_wall":
                    ref = moduli["Cp" if p == "P" else "Cs"]["mean"]
                    if ref:
                        a.axhline(ref, color="0.4", ls=":", lw=0.9, label=f"static $C_{{{'p' if p == 'P' else 's'}}}$")
                if len(ws) > 1:
                    from matplotlib.ticker import NullFormatter

                    a.set_xscale("log")
                    a.set_xticks(ws, [f"{w:g}" for w in ws])  # only the swept ω: no crowded log ticks
                    a.xaxis.set_minor_formatter(NullFormatter())
                a.set(xlabel=r"$\omega/\omega^*$", ylabel=lab, title=f"{p} waves")
        seen = {}
        for a in ax.flat:
            for h, lab in zip(*a.get_legend_handles_labels()):
                seen.setdefault(lab, h)
        fig.legend(list(seen.values()), list(seen.keys()), loc="outside right upper", fontsize=8)
        figs["velocities"] = _save(fig, figdir, "velocities", fmts)
        plt.close(fig)

    # ---- the fit and the contrast (compare.fit, compare.contrast)
    fit = None
    if fit_res is not None:
        fit = {"error": fit_res["error"]} if "error" in fit_res else {
            k: fit_res["fit"].get(k) for k in ("params", "free", "stderr", "chi2_red", "n_points", "n_samples",
                                               "success", "at_bound", "omega0", "positive_definite", "material")}
        if fit is not None and "error" not in fit:
            fit["bootstrap_std"] = (fit_res["fit"].get("bootstrap") or {}).get("std")
    contrast = {}
    for s_, e in pl.contrast.items():
        contrast[str(s_)] = e.load()["errors"]
        if s_ == seeds[0]:
            import shutil

            for f in sorted(os.listdir(e.path("figures"))):
                stem, ext = os.path.splitext(f)
                if ext.lstrip(".") in fmts:
                    shutil.copy(e.path(os.path.join("figures", f)), os.path.join(figdir, f"contrast_{f}"))
                if ext == ".png":
                    figs[f"contrast_{stem}"] = os.path.join(figdir, f"contrast_{f}")

    # ---- the field medium (compare.report_field: the seed's hypothesis)
    from .report_field import field_results

    field_res, field_figs = field_results(scene, pl, figdir, fmts)
    figs.update(field_figs)

    # ---- timings (compute time of every entry, from the cache) and versions
    timings = {}
    for st in ("packing", "moduli", "waves", "dispersion", "fit", "continuum", "grid", "field", "contrast"):
        timings[st] = float(sum(e.seconds() for e in pl.entries(st)))
    versions = {"powderwaves": package_version(), "python": platform.python_version(),
                "code": {st: code_version(st) for st in ("packing", "moduli", "waves", "dispersion", "fit", "continuum",
                                                        "grid", "field", "contrast", "report")}}
    for mod in ("numpy", "scipy", "numba", "skfem", "h5py", "matplotlib"):
        try:
            versions[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001
            versions[mod] = None

    w_lo = min(ex.omegas)
    tof_lo = {p: summary["dem"].get(f"{p}|{w_lo:g}", {}).get("tof_velocity") for p in ("P", "S")}
    alpha_fit = None
    if fit and "error" not in fit and "alpha" in (fit.get("params") or {}):
        alpha_fit = {"mean": fit["params"]["alpha"], "std": (fit.get("bootstrap_std") or fit.get("stderr") or {}).get("alpha"),
                     "n": fit.get("n_samples")}
    ours = {"phi": packing["phi"], "z": packing["z"],
            **{k: moduli[k] for k in ("C11", "G", "alpha", "omega0", "Cp", "Cs", "alpha_omega0")},
            "alpha_ill_posed_samples": [s for s, d in moduli["alpha_samples"].items() if d.get("alpha_ill_posed")],
            "alpha_convention": "project: body moment m = 4 alpha <theta>; seed's alpha = m/<theta> = 4 alpha",
            "alpha_fit": alpha_fit, "tof_P_lowest_omega": tof_lo["P"], "tof_S_lowest_omega": tof_lo["S"],
            "lowest_omega": w_lo, "arrival_threshold": o.rel,
            "energy_drop_S": drops.get("S"), "energy_drop_P": drops.get("P")}
    fit_identifiable = identifiability(fit, scene.models, material_errors)
    results = {"title": scene.report.title, "fit_identifiable": fit_identifiable, "note": seed_note(packing), "scene": scene.as_dict(), "versions": versions,
               "packing": packing, "moduli": moduli, "materials": {m: v.to_dict() for m, v in materials.items()},
               "material_errors": material_errors,
               "dispersion": dispersion, "waves": {"per_sample": table, "summary": summary},
               "energy_velocity_drop": drops, "model_choice": model_choice, "cost_accuracy": rows, "fit": fit, "contrast": contrast, "field": field_res, "seed_paper": SEED, "ours": ours,
               "timings": timings, "figures": {k: os.path.basename(v) for k, v in figs.items()},
               "units": {"moduli": "K_N", "velocity": "d_max omega*", "omega": "omega*", "length": "d_max",
                         "time": "t0", "rho": "m/d_max^2", "J": "m"}}
    write_text_atomic(os.path.join(outdir, "results.json"), dumps(results) + "\n")
    write_text_atomic(os.path.join(outdir, "report.html"), _html(results, figs))
    return {"files": ["report.html", "results.json", "figures"], "figures": sorted(results["figures"].values())}


# ------------------------------------------------------------------------------ HTML
def _x4(d):
    """A {mean, std, n} in the project's α convention as the seed's (× 4)."""
    if not d or d.get("mean") is None:
        return d
    return {"mean": 4 * d["mean"], "std": None if d.get("std") is None else 4 * d["std"], "n": d.get("n")}


def _ill(o) -> str:
    bad = o.get("alpha_ill_posed_samples") or []
    return f" <b>(ill-posed on sample(s) {', '.join(bad)}: Moduli)</b>" if bad else ""


def _choices_html(r, figs) -> str:
    mc = r["model_choice"]
    tol = mc["tolerance"]
    a = mc["answered_by_a_continuum"]
    w = mc["within_tolerance_by_a_continuum"]
    b = mc["before_the_runs"]
    out = ["<h2 id='choices'>Model choices: cost against accuracy, measured in this study</h2>",
           "<p>Every question (an observable of one drive, or a point of a dispersion branch) answered by "
           "each level — the analytic plane wave of each medium, the study's continuum runs, the DEM — with "
           "its cost (wall seconds of this run on this machine: the compute time of its cache entries) and "
           f"its error against the DEM. {html.escape(mc['rule'])}.</p>",
           f"<p><b>Within {tol:g} of the DEM by some continuum level</b>: {w['wave']} of {w['wave_of']} wave "
           f"questions, {w['dispersion']} of {w['dispersion_of']} dispersion questions; <b>chosen</b> (a continuum "
           f"the cheapest level within the tolerance, levels ranked by their median cost here: "
           f"{', '.join(mc.get('level_order', []))}): {a['wave']} wave and {a['dispersion']} dispersion "
           "questions.</p>"]
    if "cost_accuracy" in figs:
        out.append(_img(figs["cost_accuracy"], "Cost against error of every level and question (colour: medium; "
                                               "marker: level; ringed: the level the study chooses; dotted: the "
                                               "tolerance; errors at the top edge: the level gives no answer)"))
    rows = []
    for q in mc["questions"]:
        what = q["observable"] if q["branch"] is None else f"{q['observable']} at k = {q['k']:.3g}"
        rows.append([q["polarization"], _n(q["omega"]), html.escape(what), _n(q["dem"]),
                     html.escape(f"{q['level']} {q['medium']}" if q["level"] != "dem" else "dem"),
                     _n(q["error"], 2), _n(q["cost_s"], 2)])
    out.append("<details><summary>the study's choice for every question</summary>"
               + _tbl(["pol.", "ω/ω*", "question", "DEM", "cheapest level within the tolerance", "error", "cost [s]"],
                      rows) + "</details>")
    if b.get("checked"):
        sh = b.get("share_held")
        out.append(f"<p><b>Before the runs</b> (compare.select on the {html.escape(b['medium'])} medium of the first "
                   "sample's moduli and the chart shipped with the package): "
                   f"{b['held']} of {b['n']} choices held when checked against this study's rows"
                   + (f" ({100 * sh:.0f} %)" if sh is not None else "")
                   + f"; {b['agree']} of {len(b['checked'])} are the level this study chooses.</p>")
        out.append(_tbl(["pol.", "ω/ω*", "observable", "chosen before", "estimated error", "checked with",
                         "measured error", "held", "this study's choice", "why"],
                        [[x["polarization"], _n(x["omega"]), x["observable"],
                          html.escape(f"{x['level']} {x['medium']}" if x["level"] != "dem" else "dem"),
                          _n(x["estimated_error"], 2), html.escape(str(x["checked_with"])), _n(x["measured_error"], 2),
                          _n(x["held"]), html.escape(f"{x['own_level']} {x['own_medium']}"
                                                     if x["own_level"] not in (None, "dem") else str(x["own_level"])),
                          f"<details class='why'><summary>{html.escape(x['reason'].split(':')[0])}</summary>"
                          f"{html.escape(x['reason'])}</details>"]
                         for x in b["checked"]]))
    return "\n".join(out)


def cost_accuracy_figure(rows: list, own: dict, tolerance: float, figdir: str, fmts) -> str | None:
    """figures/cost_accuracy: error against cost, one point per level and question, in three
    panels (velocities, energy fraction, dispersion), the study's chosen level ringed."""
    from .media import COLORS

    if not rows:
        return None
    marker = {"analytic": "s", "fem1d": "^", "fem2d": "D", "dem": "o"}
    panels = [("velocities", lambda r: r["branch"] is None and r["observable"] != "energy_fraction_near_wall"),
              ("energy fraction near the wall", lambda r: r["observable"] == "energy_fraction_near_wall"),
              ("dispersion branches", lambda r: r["branch"] is not None)]
    panels = [(t, f) for t, f in panels if any(f(r) for r in rows)]
    chosen = {id(v) for v in own.values() if v is not None}
    with figure_style() as plt:
        fig, axs = plt.subplots(1, len(panels), figsize=(4.6 * len(panels) + 2.2, 4.0), squeeze=False,
                                constrained_layout=True)
        costs = [r["cost_s"] for r in rows if r["cost_s"]]
        cmin = max(min(costs) / 3, 1e-7) if costs else 1e-6
        floor, top = 1e-4, 10.0
        for a, (title, f) in zip(axs[0], panels):
            for r in rows:
                if not f(r) or r["level"] == "dem":
                    continue
                x = r["cost_s"] or cmin
                y = top if r["error"] is None else min(max(r["error"], floor), top)
                a.plot(x, y, marker[r["level"]], color=COLORS.get(r["medium"], "gray"), ms=5, alpha=0.8, mfc="none"
                       if r["error"] is None else None, ls="none")
                if id(r) in chosen:
                    a.plot(x, y, "o", ms=11, mfc="none", mec="k", mew=1.0, ls="none")
            dem = [r for r in rows if f(r) and r["level"] == "dem" and r["cost_s"]]
            for r in dem:
                a.plot(r["cost_s"], floor, "o", color="k", ms=5, ls="none")
                if id(r) in chosen:
                    a.plot(r["cost_s"], floor, "o", ms=11, mfc="none", mec="k", mew=1.0, ls="none")
            a.axhline(tolerance, color="0.4", ls=":", lw=1.0)
            a.set_xscale("log")
            a.set_yscale("log")
            from matplotlib.ticker import LogLocator, NullFormatter

            a.xaxis.set_major_locator(LogLocator(base=10, numticks=6))  # decades only: minor labels overlap
            a.xaxis.set_minor_formatter(NullFormatter())
            a.set_ylim(floor / 2, top * 2)
            a.set(xlabel="cost [s, this run]", ylabel="error against the DEM", title=title)
        from matplotlib.lines import Line2D

        h = [Line2D([], [], color=c, marker="s", ls="none", label=m) for m, c in COLORS.items() if m != "dem"
             and any(r["medium"] == m for r in rows)]
        h += [Line2D([], [], color="0.3", marker=mk, ls="none", mfc="none", label=lv) for lv, mk in marker.items()
              if any(r["level"] == lv for r in rows)]
        h += [Line2D([], [], color="k", marker="o", ms=11, mfc="none", ls="none", label="chosen by this study"),
              Line2D([], [], color="0.4", ls=":", label=f"tolerance {tolerance:g}")]
        fig.legend(handles=h, loc="outside right upper", fontsize=8)
        path = _save(fig, figdir, "cost_accuracy", fmts)
        plt.close(fig)
    return path


def _n(v, digits=3):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, float)):
        return f"{v:.{digits}g}"
    return html.escape(str(v))


def _ms(d, digits=3):
    if not d or d.get("mean") is None:
        return "—"
    return f"{d['mean']:.{digits}g} ± {d['std']:.2g}" if d.get("n", 0) > 1 else f"{d['mean']:.{digits}g}"


def _img(path, alt):
    with open(path, "rb") as f:
        b = base64.b64encode(f.read()).decode()
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{b}"><figcaption>{html.escape(alt)}</figcaption></figure>'


def _tbl(head, rows):
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


CSS = """body{font-family:system-ui,sans-serif;max-width:1150px;margin:1em auto;padding:0 1em;color:#222}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}figure{margin:.8em 0}img{max-width:100%}
figcaption{font-size:.85em;color:#555}.note{background:#fff4d6;border:1px solid #e0c060;padding:.5em .8em}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.8em}.why{text-align:left;font-size:.9em}"""


def _html(r, figs) -> str:
    sc = r["scene"]
    ex = sc["experiment"]
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(r['title'])}</title>"
           f"<style>{CSS}</style></head><body><h1>{html.escape(r['title'])}</h1>",
           f"<p class='note'>{html.escape(r['note'])}</p>"]
    out.append("<h2 id='scene'>Scene and versions</h2>")
    out.append(f"<p>Scene <code>{html.escape(sc['source'])}</code>: N = {sc['assembly']['n']} grains, "
               f"P* ladder {sc['assembly']['pressures']}, samples (packing seeds) {ex['samples']}, polarizations "
               f"{ex['polarizations']}, ω/ω* = {ex['omegas']}, A = {ex['amplitude']:g} d<sub>max</sub>; continuum "
               f"models {sc['study']['force_model'] or sc['continuum']['models']} ({sc['continuum']['dim']}D).</p>")
    v = r["versions"]
    out.append(_tbl(["package", "version"], [[k, html.escape(str(x))] for k, x in v.items() if k != "code"]
                    + [[f"code of stage {k}", html.escape(x)] for k, x in v["code"].items()]))
    out.append("<details><summary>resolved configuration (JSON)</summary><pre>"
               + html.escape(json.dumps(sc, indent=1)) + "</pre></details>")

    out.append("<h2 id='packing'>Packings</h2>")
    pk = r["packing"]
    def _dev(d):
        if d.get("stress_xx") is None or not d.get("pressure"):
            return None
        return 0.5 * (d["stress_xx"] - d["stress_yy"]) / d["pressure"]

    out.append(_tbl(["sample", "N", "Φ", "z", "z (non-rattlers)", "rattlers", "P*", "|σ<sub>xy</sub>|/P",
                     "(σ<sub>xx</sub> − σ<sub>yy</sub>)/2P", "cell shear γ", "max |F| [F0]", "converged", "steps"],
                    [[s, _n(d["n"]), _n(d["phi"], 4), _n(d["z"], 4), _n(d["z_nonrattler"], 4), _n(d["rattler_fraction"]),
                      _n(d["pressure"], 4), _n(d.get("shear_stress_ratio"), 2), _n(_dev(d), 2),
                      _n(d.get("shear_strain"), 2), _n(d["max_force_imbalance"], 2), _n(d["converged"]),
                      _n(d["steps"], 6)]
                     for s, d in pk["samples"].items()]
                    + [["mean ± sd", "", _ms(pk["phi"], 4), _ms(pk["z"], 4), "", _ms(pk["rattler_fraction"]), "", "",
                        "", "", "", "", ""]]))
    if "force_network" in figs:
        out.append(_img(figs["force_network"], "Force network of the first sample (seed Fig. 1): width ∝ |N|, "
                                               "red compressive, green tensile, blue ≈ 0"))

    out.append("<h2 id='moduli'>Moduli</h2><p>Moduli in K<sub>N</sub>, ρ in m/d<sub>max</sub>², J in m, "
               "ω0 in ω*, C<sub>p</sub>, C<sub>s</sub> in d<sub>max</sub>ω*; spread: sample standard deviation "
               "over the samples.</p>")
    md = r["moduli"]
    out.append(_tbl(["sample"] + list(MODULI_KEYS),
                    [[s] + [_n(d[k], 4) for k in MODULI_KEYS] for s, d in md["samples"].items()]
                    + [["mean ± sd"] + [_ms(md[k], 4) for k in MODULI_KEYS]]))
    out.append("<p>How well the static α is posed (dem.moduli.static_alpha_conditioning): the fraction of the "
               "uniform body moment in the floppy modes of the backbone stiffness (no static rotation balances "
               f"it), the share of the mean rotation carried by the {r['moduli'].get('alpha_near_floppy_modes')} "
               "softest non-floppy modes, "
               "and the α the moment gives without them; flagged ill-posed when "
               + html.escape(r["moduli"].get("alpha_ill_posed_rule") or "") + ". α<sub>ω0</sub> = J ω0²/4 is the "
               "couple modulus of the free rotation (medium cosserat-omega0). α in K<sub>N</sub>, the project's "
               "convention (moment = 4α⟨θ⟩).</p>")
    out.append(_tbl(["sample", "α static", "floppy fraction of the moment", "near-floppy share of ⟨θ⟩",
                     "α without the near-floppy modes", "α(ω0) = J ω0²/4", "static α ill-posed"],
                    [[s, _n(d.get("alpha"), 3), _n(d.get("alpha_floppy_fraction"), 2),
                      _n(d.get("alpha_near_floppy_share"), 2), _n(d.get("alpha_without_near_floppy"), 3),
                      _n(d.get("alpha_omega0"), 3), "<b>yes</b>" if d.get("alpha_ill_posed") else "no"]
                     for s, d in r["moduli"]["alpha_samples"].items()]))
    mats = r["materials"]
    if mats or r.get("material_errors"):
        from .media import ORIGIN

        out.append(_tbl(["continuum medium", "where α comes from", "C11", "G", "α", "ρ", "J", "ω0 [ω*]",
                         "band gap [ω*]"],
                        [[m, html.escape(ORIGIN.get(m, "")), _n(x["C11"]), _n(x["G"]), _n(x["alpha"]), _n(x["rho"]),
                          _n(x["J"]), _n(x["omega0"]),
                          (f"{_n(x['band_gap'][0])} – {_n(x['band_gap'][1])}" if x["band_gap"][1] > x["band_gap"][0]
                           and m != "classical" else "none")] for m, x in mats.items()]
                        + [[m, html.escape(e), "", "", "", "", "", "", "not built"]
                           for m, e in r.get("material_errors", {}).items()]))

    out.append("<h2 id='dispersion'>Dispersion</h2>")
    if "dispersion_map" in figs:
        out.append(_img(figs["dispersion_map"], "Spectral functions S_L, S_T, S_R of the first sample's linear "
                                                "network (circles: their peaks), with each continuum medium's "
                                                "branches and band-gap edges"))
        bg = r["dispersion"].get("band_gaps") or {}
        if bg:
            out.append("<p>Band gaps of the media: " + "; ".join(
                f"{html.escape(m)}: " + (f"{g[0]:.3g} – {g[1]:.3g} ω*" if g else "none") for m, g in bg.items())
                + ".</p>")
    else:
        out.append("<p>Not computed ([dispersion] enabled = false).</p>")

    out.append("<h2 id='waves'>Waves</h2>")
    for k in sorted(figs):
        if k.startswith("fields_"):
            out.append(_img(figs[k], f"Displacement along the drive and rotations against x at five times, "
                                     f"{k.split('_')[1]} wave, ω = {k.split('_w')[1]} ω* (seed Figs. 3, 4, 6, 7)"))
    for k in sorted(figs):
        if k.startswith("energy_fraction_"):
            out.append(_img(figs[k], f"Fraction of the energy near the driven wall against time, {k[-1]} waves "
                                     "(seed Fig. 13); dashed: continuum"))
    out.append("<h2 id='velocities'>Velocities and energy fractions against ω</h2>")
    ob = r["scene"]["observables"]
    out.append(_img(figs["velocities"], f"Time of flight (arrival at {100 * ob['rel']:g} % of A: the bulk of the "
                                        "pulse) with the DEM's precursors, energy-front velocity and the final "
                                        "near-wall energy fraction against ω, DEM and each continuum (seed Figs. "
                                        "14, 15); × at zero: not measured"))
    summ = r["waves"]["summary"]
    rows = []
    for key in summ["dem"]:
        p, w = key.split("|")
        for m in summ:
            d = summ[m].get(key, {})
            rows.append([f"{p}", w, m] + [_ms(d.get(n)) for n in ("tof_velocity", "energy_velocity",
                                                                  "front_velocity", "first_signal_velocity",
                                                                  "energy_fraction_near_wall")])
    out.append(_tbl(["pol.", "ω/ω*", "model", f"time of flight ({100 * ob['rel']:g} % of A)", "energy front",
                     f"front at {100 * ob['front_rel']:g} % of A (precursor)",
                     f"first signal ({100 * ob['first_rel']:g} % of the slice max; precursor)",
                     "final near-wall fraction"], rows))
    dr = r["energy_velocity_drop"]
    out.append("<p>Energy velocity drop (DEM; lowest ω at which the energy front is below half its value at the "
               "lowest ω): " + ", ".join(f"{p}: {_n(x)} ω*" for p, x in dr.items()) + ".</p>")

    out.append("<h2 id='fits'>Fitted parameters</h2>")
    ft = r.get("fit")
    if ft is None:
        out.append("<p>No fit ([fit] enabled = false or no dispersion).</p>")
    elif "error" in ft:
        out.append(f"<p>No fit could be made: {html.escape(ft['error'])}</p>")
    else:
        bs = ft.get("bootstrap_std") or {}
        out.append("<p>The reduced Cosserat medium fitted to the DEM dispersion (compare.fit, weighted least "
                   f"squares, {ft['n_points']} points of {ft['n_samples']} sample(s), reduced χ² = "
                   f"{_n(ft['chi2_red'])}, converged: {_n(ft['success'])}).</p>")
        out.append(_tbl(["parameter", "fitted", "stderr", "bootstrap sd", "free"],
                        [[k, _n(v, 4), _n(ft["stderr"].get(k)), _n(bs.get(k)), "yes" if k in ft["free"] else "held"]
                         for k, v in ft["params"].items()]))
        out.append(f"<p>ω0 of the fitted medium: {_n(ft['omega0'])} ω*; at a bound: {html.escape(str(ft['at_bound']))}.</p>")
        idn = r.get("fit_identifiable") or {}
        if idn:
            out.append("<p>" + html.escape(idn["text"]) + "</p>")
    ct = r.get("contrast") or {}
    if ct:
        out.append("<h2 id='contrast'>Contrast: the DEM waves against the continua on the DEM's durations</h2>"
                   "<p>compare.contrast on the runs of the waves and continuum stages (the same durations: "
                   "powderwaves.drive.run_length): rms over the runs of the relative error of each velocity, "
                   "and the rms difference of the near-wall energy fraction against time.</p>")
        rows = []
        for s_, per in ct.items():
            for m, bypol in per.items():
                for pol, d in bypol.items():
                    rows.append([s_, m, pol] + [_n((d.get(q) or {}).get("rms_relative_error"), 2)
                                                for q in ("arrival_0.3", "arrival_0.01", "first_signal",
                                                          "energy_velocity")]
                                + [_n((d.get("energy_fraction") or {}).get("rms_l2"), 2)])
        out.append(_tbl(["sample", "medium", "pol.", "arrival 30 %", "arrival 1 % (precursor)",
                         "first signal (precursor)", "energy front", "energy fraction (rms)"], rows))
        for k in sorted(figs):
            if k.startswith("contrast_"):
                out.append(_img(figs[k], f"compare.contrast: {k[len('contrast_'):].replace('_', ' ')}"))
    from .report_field import field_html

    out.append(field_html(r.get("field"), figs, _img))
    out.append(_choices_html(r, figs))
    out.append("<h2 id='timings'>Timings</h2>")
    out.append(_tbl(["stage", "compute time [s]"], [[k, f"{x:.1f}"] for k, x in r["timings"].items()]))

    out.append("<h2 id='seed'>The seed's numbers and ours</h2>"
               f"<p class='note'>{html.escape(r['note'])}</p>")
    s, o = r["seed_paper"], r["ours"]
    rows = [["Φ", "0.80", _ms(o["phi"], 4)], ["z", "3.5", _ms(o["z"], 4)],
            ["C11 [K_N]", "0.46 ± 0.02", _ms(o["C11"])], ["μ = G [K_N]", "≈ 0.16", _ms(o["G"])],
            ["α static [K_N], the project's convention (moment = 4α⟨θ⟩)", "0.158 / 4 = 0.040",
             _ms(o["alpha"]) + _ill(o)],
            ["α static [K_N], the seed's convention (moment / ⟨θ⟩ = 4α)", "0.158", _ms(_x4(o["alpha"])) + _ill(o)],
            ["α<sub>ω0</sub> = J ω0²/4 [K_N], the project's convention", "— (the seed gives no J)",
             _ms(o.get("alpha_omega0"))],
            ["ω0 [ω*]", "4.7", _ms(o["omega0"])],
            ["C_p [d_max ω*]", "0.640", _ms(o["Cp"])], ["C_s [d_max ω*]", "0.385", _ms(o["Cs"])]]
    if o.get("alpha_fit"):
        rows.append(["α fitted to the DEM dispersion [K_N], the project's convention", "—", _ms(o["alpha_fit"])])
        rows.append(["α fitted to the DEM dispersion [K_N], the seed's convention (4α)", "—",
                     _ms(_x4(o["alpha_fit"]))])
    for p, c in (("P", "C_p"), ("S", "C_s")):
        if o.get(f"tof_{p}_lowest_omega"):
            rows.append([f"DEM time of flight, {p}, ω = {o['lowest_omega']:g} ω*, arrival at "
                         f"{100 * o['arrival_threshold']:g} % of A [d_max ω*]",
                         f"≈ {c}: “the classical velocity deduced from static moduli”",
                         _ms(o[f"tof_{p}_lowest_omega"])])
    rows += [["energy velocity drop, S [ω*]", "≈ 1/4", _n(o["energy_drop_S"])],
             ["energy velocity drop, P [ω*]", "≈ 1", _n(o["energy_drop_P"])]]
    out.append(_tbl(["quantity", "seed (Buklakov, Roux, Grekova 2023)", "this study"], rows))
    out.append("</body></html>")
    return "\n".join(out)
