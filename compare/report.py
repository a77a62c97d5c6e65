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
from powderwaves.cli import dumps, write_text_atomic
from powderwaves.style import figure_style, savefig

MODULI_KEYS = ("C11", "C22", "C12", "G", "B", "alpha", "alpha_affine", "omega0", "rho", "J", "Cp", "Cs")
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
COST_ORDER = ("classical", "cosserat-static", "cosserat-fit")  # cheapest first


def _mean_std(vals):
    v = np.array([x for x in vals if x is not None and np.isfinite(x)], float)
    if not len(v):
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "n": int(len(v))}


def _observe(run, o) -> dict:
    frac = obs.energy_fraction_near_wall(run, o.near_wall)
    fin = frac[np.isfinite(frac)]
    return {"tof_velocity": obs.tof_velocity(run, rel=o.rel, skip=o.skip),
            "energy_velocity": obs.energy_velocity(run, rel_energy=o.rel_energy, skip=o.skip),
            "first_signal_velocity": obs.first_signal_velocity(run, rel=o.rel, skip=o.skip),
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


# the study's continuum run that stands for each model level of compare.select
LEVEL_RUN = {"classical": "classical", "cosserat": "cosserat-static", "fem1d": "cosserat-static",
             "fem2d": "cosserat-static", "dem": "dem"}


def model_selection(scene, material, checked: dict) -> list[dict]:
    """For each question of the scene (polarization × ω × observable of ``[observables] which``
    that compare.select answers), the cheapest model level whose estimated error is within the
    scene's tolerance, and why (:func:`compare.select.choose` on ``material``, the reduced
    Cosserat medium of the first sample's static moduli, with the chart that ships with the
    package); ``[study] force_model`` forces the level of that model. ``checked`` (the
    post-run comparison of this report): the measured error against the DEM of the study's run
    that stands for the chosen level (:data:`LEVEL_RUN`), and whether it is within tolerance."""
    from . import select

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
                if select.ALIASES.get(n, n) not in select.OBSERVABLES:
                    continue  # first_signal_velocity: no model level estimates it
                q = select.Question(p, w, n, threshold=o.rel, width=o.near_wall)
                c = select.choose(q, material, o.tolerance, force=force, chart=chart)
                run = LEVEL_RUN[c.model]
                chk = checked.get(f"{p}|{w:g}", {}).get(n, {})
                meas = 0.0 if run == "dem" else (chk.get("relative_error") or {}).get(run)
                out.append({"polarization": p, "omega": w, "observable": n, "level": c.model, "reason": c.reason,
                            "estimated_error": c.estimate.get("error"), "run": run, "measured_error": meas,
                            "within_tolerance": None if meas is None else bool(meas <= o.tolerance)})
    return out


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
    moduli = {"samples": {str(s): {k: mods[s].get(k) for k in MODULI_KEYS} for s in seeds},
              **{k: _mean_std([mods[s].get(k) for s in seeds]) for k in MODULI_KEYS}}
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
    materials = {}
    for m in scene.models:
        try:
            materials[m] = continuum_material(m, rec0, fit_file)
        except Exception as e:  # noqa: BLE001 - a model that cannot run is reported, not fatal here
            materials[m] = None
            materials[m + "_error"] = str(e)
    mat_static = materials.get("cosserat-static")

    # ---- dispersion
    dispersion = {}
    if pl.dispersion:
        import pickle

        from cosserat.dispersion import band_gap

        for s, e in pl.dispersion.items():
            with open(e.path("dispersion.pkl"), "rb") as f:
                d = pickle.load(f)
            dispersion[str(s)] = {"k": d.k.tolist(), **{p: {"omega": d.omega[p].tolist(), "width": d.width[p].tolist(),
                                                           "velocity": d.velocity[p].tolist()} for p in ("L", "T", "R")},
                                  "omega0_shoulder": getattr(d, "omega0_shoulder", None), "method": d.method,
                                  "direction": d.direction}
            if s == seeds[0]:
                with figure_style() as plt:
                    ax = d.plot(material=mat_static or materials.get("classical"))
                    figs["dispersion_map"] = _save(ax[0].figure, figdir, "dispersion_map", fmts)
                    plt.close(ax[0].figure)
        if mat_static is not None:
            g = band_gap(mat_static)
            dispersion["band_gap_cosserat_static"] = list(g) if g else None

    # ---- waves: observables of every run
    models = ["dem"] + scene.models
    table = {m: {} for m in models}  # model -> "pol|omega" -> {seed: observables}
    for (s, p, w), e in pl.waves.items():
        table["dem"].setdefault(f"{p}|{w:g}", {})[str(s)] = _observe(_read(e), o)
    for (m, s, p, w), e in pl.continuum.items():
        table[m].setdefault(f"{p}|{w:g}", {})[str(s)] = _observe(_read(e), o)
    names = ("tof_velocity", "energy_velocity", "first_signal_velocity", "energy_fraction_near_wall")
    summary = {m: {k: {n: _mean_std([v[n] for v in per.values()]) for n in names} for k, per in t.items()}
               for m, t in table.items()}

    # ---- model choice: the cheapest continuum within the tolerance of the DEM, per observable
    choices = {}
    for p in ex.polarizations:
        for w in ex.omegas:
            k = f"{p}|{w:g}"
            for n in o.which:
                ref = summary["dem"][k][n]["mean"]
                errs = {}
                for m in [m for m in COST_ORDER if m in scene.models]:
                    v = summary[m][k][n]["mean"]
                    errs[m] = (abs(v - ref) / abs(ref)) if (v is not None and ref not in (None, 0)) else None
                ok = [m for m, er in errs.items() if er is not None and er <= o.tolerance]
                choices.setdefault(k, {})[n] = {
                    "dem": ref, "relative_error": errs, "choice": ok[0] if ok else "dem",
                    "why": (f"{ok[0]} is the cheapest model within {o.tolerance:g} of the DEM" if ok else
                            f"no continuum within {o.tolerance:g} of the DEM: the DEM is needed")
                    if ref is not None else "the DEM measured nothing here"}

    # ---- the model each question needs, chosen before the runs (compare.select), and checked
    # against the DEM by the runs of the study
    selection = model_selection(scene, mat_static, choices)

    # ---- energy velocity drop (DEM)
    drops = {}
    for p in ex.polarizations:
        ws = sorted(ex.omegas)
        drops[p] = energy_drop(ws, [summary["dem"][f"{p}|{w:g}"]["energy_velocity"]["mean"] for w in ws])

    # ---- wave figures (first sample): fields at the lowest and highest ω, DEM and continuum
    s0 = seeds[0]
    cmodel = "cosserat-static" if "cosserat-static" in scene.models else scene.models[0]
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
        styles = {"dem": ("k", "o-"), "classical": ("tab:blue", "s--"), "cosserat-static": ("tab:red", "^--"),
                  "cosserat-fit": ("tab:green", "v--")}
        ws = sorted(ex.omegas)
        for row, p in zip(ax, ex.polarizations):
            for a, n, lab in zip(row, ("tof_velocity", "energy_velocity", "energy_fraction_near_wall"),
                                 ("time of flight [$d_{\\max}\\omega^*$]", "energy front [$d_{\\max}\\omega^*$]",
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

    # ---- timings (compute time of every entry, from the cache) and versions
    timings = {}
    for st in ("packing", "moduli", "waves", "dispersion", "fit", "continuum", "contrast"):
        timings[st] = float(sum(e.seconds() for e in pl.entries(st)))
    versions = {"powderwaves": package_version(), "python": platform.python_version(),
                "code": {st: code_version(st) for st in ("packing", "moduli", "waves", "dispersion", "fit", "continuum",
                                                        "contrast", "report")}}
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
    ours = {"phi": packing["phi"], "z": packing["z"], **{k: moduli[k] for k in ("C11", "G", "alpha", "omega0", "Cp", "Cs")},
            "alpha_fit": alpha_fit, "tof_P_lowest_omega": tof_lo["P"], "tof_S_lowest_omega": tof_lo["S"],
            "lowest_omega": w_lo, "arrival_threshold": o.rel,
            "energy_drop_S": drops.get("S"), "energy_drop_P": drops.get("P")}
    results = {"title": scene.report.title, "note": seed_note(packing), "scene": scene.as_dict(), "versions": versions,
               "packing": packing, "moduli": moduli, "materials": {m: (v.to_dict() if hasattr(v, "to_dict") else v)
                                                                   for m, v in materials.items()},
               "dispersion": dispersion, "waves": {"per_sample": table, "summary": summary},
               "energy_velocity_drop": drops, "model_choice": choices, "model_selection": selection, "fit": fit, "contrast": contrast, "seed_paper": SEED, "ours": ours,
               "timings": timings, "figures": {k: os.path.basename(v) for k, v in figs.items()},
               "units": {"moduli": "K_N", "velocity": "d_max omega*", "omega": "omega*", "length": "d_max",
                         "time": "t0", "rho": "m/d_max^2", "J": "m"}}
    write_text_atomic(os.path.join(outdir, "results.json"), dumps(results) + "\n")
    write_text_atomic(os.path.join(outdir, "report.html"), _html(results, figs))
    return {"files": ["report.html", "results.json", "figures"], "figures": sorted(results["figures"].values())}


# ------------------------------------------------------------------------------ HTML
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
               f"P* ladder {sc['assembly']['pressures']}, samples (seeds) {ex['samples']}, polarizations "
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

    out.append(_tbl(["seed", "N", "Φ", "z", "z (non-rattlers)", "rattlers", "P*", "|σ<sub>xy</sub>|/P",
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
    out.append(_tbl(["seed"] + list(MODULI_KEYS),
                    [[s] + [_n(d[k], 4) for k in MODULI_KEYS] for s, d in md["samples"].items()]
                    + [["mean ± sd"] + [_ms(md[k], 4) for k in MODULI_KEYS]]))
    mats = {m: x for m, x in r["materials"].items() if isinstance(x, dict)}
    if mats:
        out.append(_tbl(["continuum model", "C11", "G", "α", "ρ", "J", "ω0 [ω*]", "band gap [ω*]"],
                        [[m, _n(x["C11"]), _n(x["G"]), _n(x["alpha"]), _n(x["rho"]), _n(x["J"]), _n(x["omega0"]),
                          f"{_n(x['band_gap'][0])} – {_n(x['band_gap'][1])}"] for m, x in mats.items()]))

    out.append("<h2 id='dispersion'>Dispersion</h2>")
    if "dispersion_map" in figs:
        out.append(_img(figs["dispersion_map"], "Spectral functions S_L, S_T, S_R of the first sample's linear "
                                                "network, with the reduced Cosserat branches and band gap"))
        bg = r["dispersion"].get("band_gap_cosserat_static")
        if bg:
            out.append(f"<p>Band gap of the cosserat-static continuum: {bg[0]:.3g} – {bg[1]:.3g} ω*.</p>")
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
    out.append(_img(figs["velocities"], "Time-of-flight and energy-front velocities and the final near-wall energy "
                                        "fraction against ω, DEM and each continuum (seed Figs. 14, 15); "
                                        "× at zero: not measured"))
    summ = r["waves"]["summary"]
    rows = []
    for key in summ["dem"]:
        p, w = key.split("|")
        for m in summ:
            d = summ[m].get(key, {})
            rows.append([f"{p}", w, m] + [_ms(d.get(n)) for n in ("tof_velocity", "energy_velocity",
                                                                  "first_signal_velocity", "energy_fraction_near_wall")])
    out.append(_tbl(["pol.", "ω/ω*", "model", "time of flight", "energy front", "first signal", "final near-wall fraction"],
                    rows))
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
    ct = r.get("contrast") or {}
    if ct:
        out.append("<h2 id='contrast'>Contrast: the DEM waves against the continua on the DEM's durations</h2>"
                   "<p>compare.contrast: rms over the runs of the relative error of each velocity, and the rms "
                   "difference of the near-wall energy fraction against time.</p>")
        rows = []
        for s_, per in ct.items():
            for m, bypol in per.items():
                for pol, d in bypol.items():
                    rows.append([s_, m, pol] + [_n((d.get(q) or {}).get("rms_relative_error"), 2)
                                                for q in ("arrival_0.01", "first_signal", "energy_velocity")]
                                + [_n((d.get("energy_fraction") or {}).get("rms_l2"), 2)])
        out.append(_tbl(["seed", "model", "pol.", "arrival 1 %", "first signal", "energy front",
                         "energy fraction (rms)"], rows))
        for k in sorted(figs):
            if k.startswith("contrast_"):
                out.append(_img(figs[k], f"compare.contrast: {k[len('contrast_'):].replace('_', ' ')}"))
    out.append("<h2 id='choices'>Model choices</h2><p>Per observable: the cheapest continuum (classical, then "
               "reduced Cosserat with the static moduli) whose value is within the scene's tolerance of the DEM.</p>")
    rows = []
    for key, per in r["model_choice"].items():
        p, w = key.split("|")
        for n, c in per.items():
            errs = ", ".join(f"{m}: {_n(e, 2)}" for m, e in c["relative_error"].items())
            rows.append([p, w, n, _n(c["dem"]), errs, html.escape(c["choice"]), html.escape(c["why"])])
    out.append(_tbl(["pol.", "ω/ω*", "observable", "DEM", "relative error", "choice", "why"], rows))
    sel = r.get("model_selection") or []
    if sel:
        ok = [x for x in sel if x["within_tolerance"] is not None and x["run"] != "dem"]
        out.append("<p>Chosen before the runs (compare.select: the cheapest level — classical elasticity, "
                   "analytic reduced Cosserat, 1D FE, 2D FE, DEM — whose estimated error is within the "
                   "tolerance, from the medium's band gap and the measured cost/error chart), then checked "
                   f"against the DEM by the study's run of that level: {sum(x['within_tolerance'] for x in ok)} "
                   f"of the {len(ok)} choices of a continuum level within "
                   f"{r['scene']['observables']['tolerance']:g} (where the DEM is chosen it is the reference).</p>")
        out.append(_tbl(["pol.", "ω/ω*", "observable", "level chosen", "estimated error", "run checked",
                         "measured error vs DEM", "within", "why"],
                        [[x["polarization"], _n(x["omega"]), x["observable"], x["level"], _n(x["estimated_error"], 2),
                          x["run"], _n(x["measured_error"], 2), _n(x["within_tolerance"]),
                          f"<details class='why'><summary>{html.escape(x['reason'].split(':')[0])}</summary>"
                          f"{html.escape(x['reason'])}</details>"]
                         for x in sel]))
    out.append("<h2 id='timings'>Timings</h2>")
    out.append(_tbl(["stage", "compute time [s]"], [[k, f"{x:.1f}"] for k, x in r["timings"].items()]))

    out.append("<h2 id='seed'>The seed's numbers and ours</h2>"
               f"<p class='note'>{html.escape(r['note'])}</p>")
    s, o = r["seed_paper"], r["ours"]
    rows = [["Φ", "0.80", _ms(o["phi"], 4)], ["z", "3.5", _ms(o["z"], 4)],
            ["C11 [K_N]", "0.46 ± 0.02", _ms(o["C11"])], ["μ = G [K_N]", "≈ 0.16", _ms(o["G"])],
            ["α [K_N]", "0.158", _ms(o["alpha"])], ["ω0 [ω*]", "4.7", _ms(o["omega0"])],
            ["C_p [d_max ω*]", "0.640", _ms(o["Cp"])], ["C_s [d_max ω*]", "0.385", _ms(o["Cs"])]]
    if o.get("alpha_fit"):
        rows.append(["α fitted to the DEM dispersion [K_N]", "—", _ms(o["alpha_fit"])])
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
