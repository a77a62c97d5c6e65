"""The report's section on the field medium (``cosserat-field``): the seed's hypothesis tested.

The seed attributes the DEM's energy localization near the driven wall and the incoherent
rotations of its longitudinal waves to "heterogeneously oriented and distributed foci of local
anisotropy". The field medium puts the packing's own heterogeneity and anisotropy (its moduli
fields on windows of w d_max, :mod:`dem.fields`) into the reduced Cosserat medium; this section
sets it beside the DEM and its homogeneous mean (``cosserat-static``, the same origin of α):

* per (polarization, ω, w), mean ± sd over the samples: the share of the DEM's localization
  (area between the near-wall curves) and of its largest incoherent rotation the field medium
  recovers (:func:`compare.field.recovery`), the ratio of incoherent to coherent rotation, the
  final near-wall fraction, the energy velocity and the 30 % arrival of DEM, homogeneous and
  field media;
* the cost of each level (mean compute time of one run, from the cache) beside its error
  (rms of f_model − f_DEM, relative error of the energy velocity);
* the near-wall energy fraction against time (seed Fig. 13), DEM, homogeneous, each w;
* the moduli fields' spread and correlation length per w.

:func:`field_results` builds the JSON part from the plan, :func:`field_html` the HTML.
"""
from __future__ import annotations

import html
import json
import math

import numpy as np

from .media import color, field_label, field_window

HOM = "cosserat-static"


def _ms(vals):
    v = np.array([x for x in vals if x is not None and math.isfinite(x)], float)
    if v.size == 0:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0, "n": int(v.size)}


def field_results(scene, pl, figdir: str, formats) -> tuple[dict | None, dict]:
    """(results["field"], {figure key: png path}) of the study planned as ``pl``; (None, {})
    when the field medium did not run or there is no contrast."""
    if not pl.field or not pl.contrast:
        return None, {}
    seeds = list(pl.contrast)
    windows = list(scene.field_windows)
    rows = {}  # seed -> [contrast rows with a field part]
    for s in seeds:
        with open(pl.contrast[s].path("contrast.json")) as f:
            rows[s] = [r for r in json.load(f)["runs"] if "field" in r]

    def mean_seconds(entries):
        return _ms([e.seconds() for e in entries if e.done])

    table, cost = [], []
    for pol, w in scene.field_runs():
        for win in windows:
            lab = field_label(win)
            per = [r for s in seeds for r in rows[s] if r["polarization"] == pol and r["omega"] == w
                   and lab in r["field"]]
            if not per:
                continue
            fr = [r["field"][lab] for r in per]

            def obs(name, key, rs=per):
                return _ms([(r["dem"] if name == "dem" else r["models"].get(name, {})).get(key) for r in rs])

            def arrival(name, rs=per):
                return _ms([(r["dem"] if name == "dem" else r["models"].get(name, {})).get("arrival", {}).get("0.3")
                            for r in rs])

            table.append({
                "polarization": pol, "omega": w, "window": win, "n_samples": len(per),
                "localization_recovered": _ms([x["localization"] for x in fr]),
                "area_dem": _ms([x["area_dem"] for x in fr]),
                "incoherent_recovered": _ms([x["incoherent"] for x in fr]),
                "coherent_recovered": _ms([x["coherent"] for x in fr]),
                "incoherent_over_coherent_dem": _ms([x["incoherent_over_coherent_dem"] for x in fr]),
                "incoherent_over_coherent_field": _ms([x["incoherent_over_coherent"] for x in fr]),
                "final_fraction": {k: _ms([x["final_fraction"][k] for x in fr]) for k in ("dem", "homogeneous", "field")},
                "energy_velocity": {"dem": obs("dem", "energy_velocity"), "homogeneous": obs(HOM, "energy_velocity"),
                                    "field": obs(lab, "energy_velocity")},
                "arrival_30": {"dem": arrival("dem"), "homogeneous": arrival(HOM), "field": arrival(lab)}})
            # cost beside error: every level on this question
            levels = [("DEM", "dem", [pl.waves[(s, pol, w)] for s in seeds])]
            levels += [(f"{m} ({scene.continuum.dim}D FE)", m, [pl.continuum[(m, s, pol, w)] for s in seeds])
                       for m in scene.models if m == HOM]
            if win == windows[0]:
                for lv, name, es in levels:
                    cost.append(_cost_row(lv, name, pol, w, es, per))
            cost.append(_cost_row(f"{lab} (2D FE)", lab, pol, w, [pl.field[(lab, s, pol, w)] for s in seeds], per,
                                  dofs=[pl.field[(lab, s, pol, w)].load().get("solver", {}).get("dofs") for s in seeds
                                        if pl.field[(lab, s, pol, w)].done]))
    grids = []
    for (s, win), e in pl.grid.items():
        g = e.load()
        grids.append({"sample": s, "window": win, "n_windows": g["layout"]["n_windows"], "width": g["layout"]["width"],
                      "mean_deviation_tensor": g["mean_deviation_tensor"], "mean_deviation_alpha": g["mean_deviation_alpha"],
                      **{f"{k}_std_over_mean": g["stats"][k]["std_over_mean"] for k in ("Cxxxx", "Cxyxy", "alpha", "anisotropy")},
                      "anisotropy_mean": g["stats"]["anisotropy"]["mean"],
                      "corr_length_C11": [g["stats"]["C11"]["corr_length_x"], g["stats"]["C11"]["corr_length_y"]]})
    figs = _figures(scene, rows, seeds, windows, figdir, formats)
    res = {"windows": windows, "runs": [list(k) for k in scene.field_runs()], "samples": seeds, "table": table,
           "cost": cost, "grids": grids,
           "what_runs": (f"the field medium at w = {', '.join(f'{x:g}' for x in windows)} d_max on "
                         f"{len(seeds)} sample(s), {', '.join(f'{p} ω = {w:g} ω*' for p, w in scene.field_runs())}; "
                         f"elements per d_max: {scene.continuum.field_per_slice or 'from the drive (default resolution)'}"),
           "definitions": {
               "localization_recovered": "∫(f_field − f_hom) dt / ∫(f_DEM − f_hom) dt on the DEM's times, f the energy "
                                         "fraction within near_wall of the driven wall, hom = cosserat-static",
               "incoherent_recovered": "max_t θ_inc(field) / max_t θ_inc(DEM); θ_inc = rms over slices of the "
                                       "mass-weighted within-slice spread of θ",
               "incoherent_over_coherent": "max_t θ_inc / max_t θ_coh, θ_coh = rms over slices of the slice-mean θ"}}
    return res, figs


def _cost_row(level, name, pol, w, entries, rows, dofs=None):
    ef = [r["errors"].get(name, {}).get("energy_fraction") for r in rows] if name != "dem" else []
    ev = [r["errors"].get(name, {}).get("energy_velocity") for r in rows] if name != "dem" else []
    secs = [e.seconds() for e in entries if e.done]
    out = {"level": level, "polarization": pol, "omega": w, "seconds_per_run": _ms(secs),
           "energy_fraction_rms": _ms(ef), "energy_velocity_error": _ms([abs(x) if x is not None else None for x in ev])}
    if dofs:
        out["dofs"] = int(np.mean([d for d in dofs if d]))
    return out


def _figures(scene, rows, seeds, windows, figdir, formats) -> dict:
    from powderwaves.style import figure_style, save_formats

    runs = scene.field_runs()
    if not runs:
        return {}
    out = {}
    nw = scene.observables.near_wall
    with figure_style() as plt:
        fig, axs = plt.subplots(len(seeds), len(runs), figsize=(3.8 * len(runs), 3.0 * len(seeds)), squeeze=False,
                                constrained_layout=True)
        for i, s in enumerate(seeds):
            for j, (pol, w) in enumerate(runs):
                a = axs[i, j]
                r = next((r for r in rows[s] if r["polarization"] == pol and r["omega"] == w), None)
                if r is None:
                    a.axis("off")
                    continue
                a.plot(r["dem"]["fraction_time"], r["dem"]["fraction"], "k-", lw=2, label="DEM")
                if HOM in r["models"]:
                    o = r["models"][HOM]
                    a.plot(o["fraction_time"], o["fraction"], color=color(HOM), ls="--", lw=1.2, label=HOM)
                for win in windows:
                    lab = field_label(win)
                    if lab in r["models"]:
                        o = r["models"][lab]
                        rec = r["field"][lab]["localization"]
                        a.plot(o["fraction_time"], o["fraction"], color=color(lab), lw=1.4,
                               label=f"field w = {win:g} (recovers {100 * rec:.0f} %)" if math.isfinite(rec) else lab)
                a.set_ylim(-0.02, 1.02)
                a.set_xlabel(r"$t$ [$t_0$]")
                a.set_ylabel(rf"$E(x < {nw:g}\,d_{{\max}})/E$")
                a.set_title(rf"sample {s}: {pol}, $\omega = {w:g}\,\omega^*$", fontsize=9)
                a.legend(fontsize=6)
        files = save_formats(fig, figdir, "field_energy_fraction", formats)
        plt.close(fig)
    out["field_energy_fraction"] = next(f for f in files if f.endswith(".png"))
    return out


def _n(v, digits=3):
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}g}"


def _m(d, digits=3, pct=False):
    if not d or d.get("mean") is None:
        return "—"
    if pct:
        s = f"{100 * d['mean']:.1f}"
        return s + (f" ± {100 * d['std']:.1f}" if d.get("n", 0) > 1 else "") + " %"
    s = f"{d['mean']:.{digits}g}"
    return s + (f" ± {d['std']:.2g}" if d.get("n", 0) > 1 else "")


def _tbl(head, rows):
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in head)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def field_html(res: dict | None, figs: dict, img) -> str:
    """The section's HTML; ``img(path, alt)`` embeds a figure (the report's)."""
    if not res:
        return ""
    out = ["<h2 id='field'>The seed's hypothesis: the moduli fields of the packing as a heterogeneous, "
           "anisotropic reduced Cosserat medium</h2>",
           "<p>The field medium (cosserat-field) takes, per element of the 2D sample, the stiffness tensor, static α, "
           "ρ and J of its window of w d<sub>max</sub> of the packing (dem.fields), about the homogeneous "
           "cosserat-static medium (the same origin of α, their mean). Run: " + html.escape(res["what_runs"]) + ". "
           "Recovered localization = ∫(f<sub>field</sub> − f<sub>hom</sub>) dt / ∫(f<sub>DEM</sub> − f<sub>hom</sub>) dt; "
           "recovered incoherent rotation = max θ<sub>inc</sub>(field) / max θ<sub>inc</sub>(DEM). Mean ± sd over "
           "the samples.</p>"]
    rows = []
    for t in res["table"]:
        rows.append([t["polarization"], _n(t["omega"]), _n(t["window"]), _m(t["localization_recovered"], 2, True),
                     _m(t["incoherent_recovered"], 2, True),
                     _m(t["incoherent_over_coherent_dem"], 3), _m(t["incoherent_over_coherent_field"], 3),
                     " / ".join(_m(t["final_fraction"][k], 2) for k in ("dem", "homogeneous", "field")),
                     " / ".join(_m(t["energy_velocity"][k], 3) for k in ("dem", "homogeneous", "field")),
                     " / ".join(_m(t["arrival_30"][k], 3) for k in ("dem", "homogeneous", "field"))])
    for pol, w in res["runs"]:
        ts = [t for t in res["table"] if t["polarization"] == pol and t["omega"] == w
              and t["localization_recovered"]["mean"] is not None]
        if ts:
            best = max(ts, key=lambda t: t["localization_recovered"]["mean"])
            out.append(f"<p>{pol}, ω = {_n(w)} ω*: the field medium recovers "
                       f"{_m(best['localization_recovered'], 2, True)} of the DEM's localization at best (w = "
                       f"{_n(best['window'])} d<sub>max</sub>) and {_m(best['incoherent_recovered'], 2, True)} of its "
                       "incoherent rotation there.</p>")
    out.append(_tbl(["pol.", "ω [ω*]", "w [d_max]", "localization recovered", "incoherent θ recovered",
                     "θ_inc/θ_coh DEM", "θ_inc/θ_coh field", "final near-wall fraction DEM / hom / field",
                     "energy velocity DEM / hom / field [d_max ω*]", "30 % arrival DEM / hom / field [d_max ω*]"], rows))
    out.append("<p>Cost of each level beside its error (compute time of one run from the cache; error against the "
               "DEM: rms of f<sub>model</sub> − f<sub>DEM</sub>, |relative error| of the energy velocity).</p>")
    out.append(_tbl(["level", "pol.", "ω [ω*]", "s per run", "dofs", "near-wall fraction rms", "energy velocity error"],
                    [[html.escape(c["level"]), c["polarization"], _n(c["omega"]), _m(c["seconds_per_run"], 3),
                      str(c.get("dofs", "—")), _m(c["energy_fraction_rms"], 2), _m(c["energy_velocity_error"], 2, True)]
                     for c in res["cost"]]))
    out.append(_tbl(["sample", "w [d_max]", "windows", "C_xxxx sd/mean", "C_xyxy sd/mean", "α sd/mean",
                     "anisotropy (mean)", "corr. length of C11 x/y [d_max]", "mean − sample (tensor, α)"],
                    [[str(g["sample"]), _n(g["window"]), f"{g['n_windows'][0]} × {g['n_windows'][1]}",
                      _n(g["Cxxxx_std_over_mean"], 2), _n(g["Cxyxy_std_over_mean"], 2), _n(g["alpha_std_over_mean"], 2),
                      _n(g["anisotropy_mean"], 2), f"{_n(g['corr_length_C11'][0], 2)} / {_n(g['corr_length_C11'][1], 2)}",
                      f"{_n(g['mean_deviation_tensor'], 1)}, {_n(g['mean_deviation_alpha'], 1)}"] for g in res["grids"]]))
    if "field_energy_fraction" in figs:
        out.append(img(figs["field_energy_fraction"], "near-wall energy fraction against time (seed Fig. 13): DEM, "
                                                     "the homogeneous medium and the field medium at each w"))
    return "\n".join(out)


__all__ = ["field_results", "field_html", "field_window"]
