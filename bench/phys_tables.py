"""Tables of the three-sample finding (docs/compare-fit-contrast.md) from the outputs of
`dem moduli`, `compare dispersion`, `compare fit` and `compare contrast`.

Layout read (BASE, samples S): BASE/sS/moduli.json (+ moduli.log, the --json line),
BASE/sS/d{x,y}/dispersion.json, BASE/sS/fit[_x|_y]/fit.json, BASE/sS/contrast/contrast.json,
BASE/pool<S..>/<name>/fit.json (pooled fits). Units: moduli K_N, ω ω*, k 1/d_max, velocities
÷ the static C_p, C_s; rotations rad per d_max of drive amplitude (1e-6 d_max).

    python bench/phys_tables.py BASE 1,2,3 [--section moduli|phase|width|fits|contrast]
"""
import argparse
import json
import os
import sys

import numpy as np

_ap = argparse.ArgumentParser()
_ap.add_argument("base")
_ap.add_argument("samples")
_ap.add_argument("--section", default="all")
_a = _ap.parse_args()
B = _a.base
SAMPLES = _a.samples.split(",")


def _want(name):
    return _a.section in ("all", name)


if _want("moduli") or _want("phase") or _want("width"):
    S = SAMPLES
    def last(path):
        return json.loads(open(path).read().strip().splitlines()[-1])
    print("## moduli")
    print("| sample | z | φ | C11 | G | α_static | α_affine | J | ω0 | J ω0²/4 | C_p | C_s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    mods = {}
    for s in S:
        m = json.load(open(f"{B}/s{s}/moduli.json")); m.update(last(f"{B}/s{s}/moduli.log")); mods[s] = m
        print(f"| s{s} | {m['z']:.3f} | {m['phi']:.4f} | {m['C11']:.4f} | {m['G']:.4f} | {m['alpha']:.4f} | {m['alpha_affine']:.3f} | {m['J']:.4f} | {m['omega0']:.2f} | {m['J']*m['omega0']**2/4:.3f} | {m['Cp']:.4f} | {m['Cs']:.4f} |")
    print("\n## phase velocity: v/C at selected k and first k where |v/C - 1| > tol")
    print("| sample | dir | branch | v/C at k1 (k1) | k≈0.5 | k≈1 | k≈2 | first k >2 % | >5 % | >10 % |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for s in S:
        for dr in "xy":
            f = f"{B}/s{s}/d{dr}/dispersion.json"
            if not os.path.exists(f): continue
            d = json.load(open(f)); k = np.array(d["k"]); m = mods[s]
            for p, C in (("L", m["Cp"]), ("T", m["Cs"])):
                v = np.array(d[p]["velocity"]) / C
                def at(kk): i = int(np.argmin(abs(k - kk))); return f"{v[i]:.3f}"
                def first(tol):
                    bad = np.nonzero(abs(v - 1) > tol)[0]; return f"{k[bad[0]]:.2f}" if len(bad) else "—"
                print(f"| s{s} | {dr} | {p} | {v[0]:.3f} ({k[0]:.3f}) | {at(0.5)} | {at(1)} | {at(2)} | {first(.02)} | {first(.05)} | {first(.1)} |")
            R = np.array(d["R"]["omega"]); print(f"<!-- s{s} {dr} R omega k1 {R[0]:.3f} k2 {R[-1]:.3f} min {R.min():.3f} max {R.max():.3f}; wall {d['wall_time']:.1f} s nk {len(k)} -->")
    print("\n## widths: (HWHM - eta)/omega at selected k, and the L, T group velocity (slope of the peak omega over k in [0.4, 2]) / C")
    print("| sample | dir | branch | k≈0.15 | k≈0.3 | k≈0.5 | k≈1 | k≈2 | slope k∈[0.4,2] / C | R peak ω range | R HWHM |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for s in S:
        for dr in "xy":
            f = f"{B}/s{s}/d{dr}/dispersion.json"
            if not os.path.exists(f): continue
            d = json.load(open(f)); k = np.array(d["k"]); m = mods[s]
            for p, C in (("L", m["Cp"]), ("T", m["Cs"])):
                om, wd, eta = np.array(d[p]["omega"]), np.array(d[p]["width"]), np.array(d["eta"][p])
                r = (wd - eta) / om
                def at(kk): i = int(np.argmin(abs(k - kk))); return f"{r[i]:.2f}"
                sel = (k >= 0.4)
                sl = np.polyfit(k[sel], om[sel], 1)[0] / C
                Rw = np.array(d["R"]["omega"]); Rh = np.array(d["R"]["width"])
                extra = f"{Rw.min():.2f}–{Rw.max():.2f} | {Rh.min():.2f}–{Rh.max():.2f}" if p == "L" else " | "
                print(f"| s{s} | {dr} | {p} | {at(.15)} | {at(.3)} | {at(.5)} | {at(1)} | {at(2)} | {sl:.2f} | {extra} |")
if _want("fits"):
    S = SAMPLES; tag = "".join(S)
    def ld(p): return json.load(open(p)) if os.path.exists(p) else None
    print("## alpha per sample (own moduli, x+y dispersions, J, C11, G held; bootstrap over the two directions)")
    print("| sample | α fitted ± cov. | boot (x,y) | χ²_red | points | ω0 fitted | ω0 measured | α static | α affine | J ω0²/4 | x only | y only |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in S:
        f = ld(f"{B}/s{s}/fit/fit.json")
        if f is None: continue
        a = f["alphas"]["project (m = 4 alpha <theta>)"]
        fx = ld(f"{B}/s{s}/fit_x/fit.json"); fy = ld(f"{B}/s{s}/fit_y/fit.json")
        xo = f"{fx['params']['alpha']:.3f}" if fx else "—"; yo = f"{fy['params']['alpha']:.3f}" if fy else "—"
        print(f"| s{s} | {f['params']['alpha']:.3f} ± {f['stderr']['alpha']:.3f} | {f['bootstrap']['std']['alpha']:.3f} | {f['chi2_red']:.2f} | {f['n_points']} | {f['omega0']:.2f} | {f['alphas']['omega0_measured']:.2f} | {a['static']:.4f} | {a['affine']:.3f} | {a['from_omega0']:.3f} | {xo} | {yo} |")
    print(f"\n## pooled fits over samples {S} (mean moduli record)")
    print("| fit | free | files | α ± cov. | bootstrap std (mean) over files | other params | χ²_red | at bound | ω0 fitted |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in ("x", "y", "xy", "xy_ab", "x_ab", "xy_aJ", "xy_LT"):
        f = ld(f"{B}/pool{tag}/{name}/fit.json")
        if f is None: continue
        oth = ", ".join(f"{q} = {f['params'][q]:.4g} ± {f['stderr'][q]:.2g}" for q in f["free"] if q != "alpha")
        bs = f["bootstrap"]
        bstd = ", ".join(f"{bs['std'][q]:.3g} ({bs['mean'][q]:.3g})" for q in f["free"]) if "std" in bs else "—"
        print(f"| {name} | {','.join(f['free'])} | {len(f['dispersions'])} | {f['params']['alpha']:.3f} ± {f['stderr']['alpha']:.3f} | {bstd} | {oth} | {f['chi2_red']:.2f} | {f['at_bound']} | {f['omega0']:.2f} |")
    f = ld(f"{B}/pool{tag}/xy/fit.json")
    if f:
        print("\n## α in both conventions (pooled x+y fit, mean moduli)")
        print("| convention | fitted | static | affine | J ω0²/4 (ω0 measured) |")
        print("|---|---|---|---|---|")
        for c, a in f["alphas"].items():
            if isinstance(a, dict):
                print(f"| {c} | {a['fitted']:.3f} ± {a['fitted_stderr']:.3f} | {a['static']:.4f} | {a['affine']:.3f} | {a['from_omega0']:.3f} |")
if _want("contrast"):
    S = SAMPLES
    TH = ["0.01", "0.02", "0.05", "0.1", "0.3", "0.5"]
    MOD = ["classical", "static", "fitted"]
    cs = {s: json.load(open(f"{B}/s{s}/contrast/contrast.json")) for s in S if os.path.exists(f"{B}/s{s}/contrast/contrast.json")}
    S = list(cs)
    def fmt(x): return "—" if x is None or not np.isfinite(x) else f"{x:.2f}"
    def mean_sd(vals):
        v = np.array([x for x in vals if x is not None and np.isfinite(x)])
        if len(v) == 0: return "—"
        if len(v) == 1: return f"{v[0]:.2f}"
        return f"{v.mean():.2f}±{v.std(ddof=1):.2f}" + ("" if len(v) == len(vals) else f" ({len(v)}/{len(vals)})")
    print("## DEM arrival velocity / C (mean ± sd over samples) against the threshold; last cols first-signal, energy velocity")
    print("| pol | ω | " + " | ".join(f"{float(t)*100:g} %" for t in TH) + " | first signal | energy vel. |")
    print("|---|---|" + "---|" * (len(TH) + 2))
    runs0 = cs[S[0]]["runs"]
    for i, r in enumerate(runs0):
        row = []
        for t in TH:
            row.append(mean_sd([cs[s]["runs"][i]["dem"]["arrival"][t] / cs[s]["runs"][i]["C"] if cs[s]["runs"][i]["dem"]["arrival"][t] is not None else np.nan for s in S]))
        row.append(mean_sd([(cs[s]["runs"][i]["dem"]["first_signal"] or np.nan) / cs[s]["runs"][i]["C"] for s in S]))
        row.append(mean_sd([(cs[s]["runs"][i]["dem"]["energy_velocity"] or np.nan) / cs[s]["runs"][i]["C"] for s in S]))
        print(f"| {r['polarization']} | {r['omega']:g} | " + " | ".join(row) + " |")
    for mname in MOD:
        print(f"\n### {mname}: arrival / C at 1 % / 30 %, first signal / C, (mean over samples)")
        print("| pol | ω | 1 % | 5 % | 30 % | 50 % | first signal |")
        print("|---|---|---|---|---|---|---|")
        for i, r in enumerate(runs0):
            row = [mean_sd([(cs[s]["runs"][i]["models"][mname]["arrival"][t] or np.nan) / cs[s]["runs"][i]["C"] for s in S]) for t in ("0.01", "0.05", "0.3", "0.5")]
            row.append(mean_sd([(cs[s]["runs"][i]["models"][mname]["first_signal"] or np.nan) / cs[s]["runs"][i]["C"] for s in S]))
            print(f"| {r['polarization']} | {r['omega']:g} | " + " | ".join(row) + " |")
    print("\n## error metrics per model and observable (rms relative error v_model/v_DEM - 1 over runs; energy fraction rms l2), per sample s" + ",".join(S))
    obs = [f"arrival_{t}" for t in TH] + ["first_signal", "energy_velocity", "energy_fraction"]
    print("| model | pol | " + " | ".join(o.replace("arrival_", "arr ") for o in obs) + " |")
    print("|---|---|" + "---|" * len(obs))
    for mname in MOD:
        for pol in ("P", "S"):
            row = []
            for o in obs:
                vals = []
                for s in S:
                    e = cs[s]["errors"][mname][pol][o]
                    vals.append(e.get("rms_relative_error", e.get("rms_l2")))
                row.append("/".join(fmt(v) for v in vals))
            print(f"| {mname} | {pol} | " + " | ".join(row) + " |")
    print("\n## near-wall energy fraction at the end of the run: DEM / classical / static / fitted (mean over samples)")
    print("| pol | ω | DEM | classical | static | fitted |")
    print("|---|---|---|---|---|---|")
    for i, r in enumerate(runs0):
        row = [mean_sd([cs[s]["runs"][i]["dem"]["fraction"][-1] for s in S])] if "fraction" in cs[S[0]]["runs"][i]["dem"] else ["?"]
        for mname in MOD:
            mm = cs[S[0]]["runs"][i]["models"][mname]
            row.append(mean_sd([cs[s]["runs"][i]["models"][mname]["fraction"][-1] for s in S]) if "fraction" in mm else "?")
        print(f"| {r['polarization']} | {r['omega']:g} | " + " | ".join(row) + " |")
    print("\n## rotations: max coherent and incoherent rotation, ÷ (drive amplitude 1e-6 d_max) [rad/d_max], DEM against fitted (mean over samples)")
    print("| pol | ω | DEM coherent | DEM incoherent | DEM incoh./coh. | fitted coherent | static coherent |")
    print("|---|---|---|---|---|---|---|")
    for i, r in enumerate(runs0):
        g = lambda who, key, m=None: [ (cs[s]["runs"][i]["dem"] if m is None else cs[s]["runs"][i]["models"][m])[key] / 1e-6 for s in S]
        ratio = [cs[s]["runs"][i]["dem"]["rotation_incoherent_max"] / cs[s]["runs"][i]["dem"]["rotation_coherent_max"] for s in S]
        print(f"| {r['polarization']} | {r['omega']:g} | {mean_sd(g('dem','rotation_coherent_max'))} | {mean_sd(g('dem','rotation_incoherent_max'))} | {mean_sd(ratio)} | {mean_sd(g('m','rotation_coherent_max','fitted'))} | {mean_sd(g('m','rotation_coherent_max','static'))} |")
