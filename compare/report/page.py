"""The HTML page of a study's report, ``report.html``: self-contained (figures embedded as
base64 PNG), built from ``results.json``'s numbers and the figures' paths only, one
function per section: the scene and versions; the packings (force network, Φ, z); the moduli
with their spread over the samples and how well the static α is posed; the dispersion map
with the continuum branches and band gaps; the seed's wave figures; velocities and near-wall
energy fractions against ω; the fit; the contrast; the model choices (cost against
accuracy); timings; the seed's published numbers beside ours.
"""
from __future__ import annotations

import base64
import html
import json
import math

from .results import MODULI_KEYS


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




def page(r, figs) -> str:
    """The report page of the results ``r`` (``results.json``) with the figures ``figs`` (name →
    PNG path)."""
    title = html.escape(r['title'])
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{title}</title>"
           f"<style>{CSS}</style></head><body><h1>{title}</h1>",
           f"<p class='note'>{html.escape(r['note'])}</p>"]
    for section in (_scene, _packing, _moduli, _dispersion, _waves, _velocities, _fits, _contrast):
        out += section(r, figs)
    from ..report_field import field_html

    out.append(field_html(r.get("field"), figs, _img))
    out.append(_choices_html(r, figs))
    out.append("<h2 id='timings'>Timings</h2>")
    out.append(_tbl(["stage", "compute time [s]"], [[k, f"{x:.1f}"] for k, x in r["timings"].items()]))
    out += _seed(r, figs)
    out.append("</body></html>")
    return "\n".join(out)


def _scene(r, figs) -> list[str]:
    """The scene, the versions of the code and the resolved configuration."""
    sc = r["scene"]
    ex = sc["experiment"]
    out = []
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
    return out


def _dev(d):
    """(σxx − σyy)/2P of a packing summary, None where not measured."""
    if d.get("stress_xx") is None or not d.get("pressure"):
        return None
    return 0.5 * (d["stress_xx"] - d["stress_yy"]) / d["pressure"]


def _packing(r, figs) -> list[str]:
    """Each sample's packing and the force network."""
    out = []
    out.append("<h2 id='packing'>Packings</h2>")
    pk = r["packing"]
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
    return out


def _moduli(r, figs) -> list[str]:
    """The moduli, how well the static α is posed, the continuum media built."""
    out = []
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
        from ..media import ORIGIN

        out.append(_tbl(["continuum medium", "where α comes from", "C11", "G", "α", "ρ", "J", "ω0 [ω*]",
                         "band gap [ω*]"],
                        [[m, html.escape(ORIGIN.get(m, "")), _n(x["C11"]), _n(x["G"]), _n(x["alpha"]), _n(x["rho"]),
                          _n(x["J"]), _n(x["omega0"]),
                          (f"{_n(x['band_gap'][0])} – {_n(x['band_gap'][1])}" if x["band_gap"][1] > x["band_gap"][0]
                           and m != "classical" else "none")] for m, x in mats.items()]
                        + [[m, html.escape(e), "", "", "", "", "", "", "not built"]
                           for m, e in r.get("material_errors", {}).items()]))
    return out


def _dispersion(r, figs) -> list[str]:
    """The dispersion map and the media's band gaps."""
    out = []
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
    return out


def _waves(r, figs) -> list[str]:
    """The seed's wave figures."""
    out = []
    out.append("<h2 id='waves'>Waves</h2>")
    for k in sorted(figs):
        if k.startswith("fields_"):
            out.append(_img(figs[k], f"Displacement along the drive and rotations against x at five times, "
                                     f"{k.split('_')[1]} wave, ω = {k.split('_w')[1]} ω* (seed Figs. 3, 4, 6, 7)"))
    for k in sorted(figs):
        if k.startswith("energy_fraction_"):
            out.append(_img(figs[k], f"Fraction of the energy near the driven wall against time, {k[-1]} waves "
                                     "(seed Fig. 13); dashed: continuum"))
    return out


def _velocities(r, figs) -> list[str]:
    """Velocities and energy fractions against ω, figure and table."""
    out = []
    out.append("<h2 id='velocities'>Velocities and energy fractions against ω</h2>")
    ob = r["scene"]["observables"]
    out.append(_img(figs["velocities"], f"Time of flight (arrival at {100 * ob['rel']:g} % of A: the bulk of the "
                                        "pulse) with the DEM's precursors, energy-front velocity and the final "
                                        "near-wall energy fraction against ω, DEM and each continuum (seed Figs. "
                                        "14, 15); × on the lower edge: not measured"))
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
    return out


def _fits(r, figs) -> list[str]:
    """The fitted Cosserat medium and whether the fit identifies it."""
    out = []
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
    return out


def _contrast(r, figs) -> list[str]:
    """The contrast stage's errors and figures."""
    out = []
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
    return out


def _seed(r, figs) -> list[str]:
    """The seed's published numbers beside ours."""
    out = []
    out.append("<h2 id='seed'>The seed's numbers and ours</h2>"
               f"<p class='note'>{html.escape(r['note'])}</p>")
    o = r["ours"]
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
    return out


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
