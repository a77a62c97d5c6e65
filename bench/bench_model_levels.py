"""Cost against error of the model levels (compare.select), with the DEM as the reference.

    python bench/bench_model_levels.py PACK.h5 MODULI.json [--out DIR] [--omega 0.05,0.1,...]
                                       [--scheduler local|ADDRESS] [--workers N]

PACK.h5 a packing (``python -m dem pack``), MODULI.json its moduli record (``python -m dem
moduli PACK.h5 --out MODULI.json``). For both polarizations and each ω it runs the DEM (linear,
``dem waves``' engine), the 1D and 2D FE continuum on the packing's sample (L = L_x − 2 wall
widths, height L_y) with the record's moduli, and evaluates the analytic classical (C_p, C_s)
and reduced Cosserat (group velocity at ω) predictions. All runs of a polarization last as
long as its classical front (C_p or C_s) takes to cross the sample (at least 1.2 drive periods). Observables (powderwaves.observables, measured identically on every run):

* arrival velocity at 30 % and 1 % of the drive amplitude (``tof_velocity``, rel = 0.3 / 0.01),
  error = |v − v_DEM| / v_DEM; the analytic levels predict C (classical) or the group velocity;
* energy velocity (1 % energy threshold), same error;
* the energy fraction within 10 d_max of the driven wall against time, error = rms of the
  difference on the DEM's times (no analytic prediction).

Two runs that both find no arrival agree (error 0); one that finds none against one that does
is an error of inf (null in the JSON). Cost = wall seconds of the run (the DEM's wall/network
setup, shared by all its runs, reported apart). Writes DIR/model_levels.json (the chart that
:func:`compare.select.choose` reads with ``chart=``), DIR/model_levels.png/.pdf, and prints the
table. Runs are serial by default so that the costs are not measured under contention.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

LEVEL_ORDER = ("classical", "cosserat", "fem1d", "fem2d", "dem")
KEYS = ("velocity_0.3", "velocity_0.01", "energy_velocity", "energy_fraction")
WALL = 2.0
NEAR = 10.0

_CACHE = {}


def _inputs(pack, moduli):
    key = (pack, moduli)
    if key not in _CACHE:
        from cosserat.waves import sample_size
        from cosserat.material import material_from_record
        from dem.io import read_packing
        from dem.waves import WaveSetup
        from powderwaves.moduli import read_moduli

        rec = read_moduli(moduli)
        mat = material_from_record(rec, moduli)
        t = time.perf_counter()
        setup = WaveSetup(read_packing(pack), wall_width=WALL)
        setup_s = time.perf_counter() - t
        L, H, _ = sample_size(rec, None, None, WALL)
        _CACHE[key] = (mat, setup, setup_s, L, H)
    return _CACHE[key]


def observe(run) -> dict:
    from powderwaves import observables as ob

    return {"velocity_0.3": ob.tof_velocity(run, rel=0.3), "velocity_0.01": ob.tof_velocity(run, rel=0.01),
            "energy_velocity": ob.energy_velocity(run), "time": np.asarray(run.time, float),
            "energy_fraction": ob.energy_fraction_near_wall(run, NEAR)}


_WARM = set()


def measure(item) -> dict:
    """One (level, polarization, ω) of the chart: its observables and its wall time. The first
    item of each level in a process is run twice and the first timing dropped (imports, Numba
    cache loads and first assemblies are not the level's cost)."""
    if item[0] not in _WARM:
        _WARM.add(item[0])
        _measure(item)
    return _measure(item)


def _measure(item) -> dict:
    from compare.select import classical_velocity

    level, pol, omega, pack, moduli = item
    mat, setup, setup_s, L, H = _inputs(pack, moduli)
    # until the classical front of the drive's polarization reaches the fixed wall
    t_end = setup.default_t_end(omega, mat.Cp, mat.Cs, pol)
    t = time.perf_counter()
    if level in ("classical", "cosserat"):
        from compare.select import cosserat_velocity

        v = classical_velocity(mat, pol) if level == "classical" else cosserat_velocity(mat, pol, omega)
        cost = time.perf_counter() - t
        obs = {"velocity_0.3": v, "velocity_0.01": v, "energy_velocity": v, "time": None, "energy_fraction": None}
        info = {}
    elif level == "dem":
        from dem.waves import run_wave

        run = run_wave(setup, pol, omega, t_end=t_end)
        cost = time.perf_counter() - t
        obs, info = observe(run), {"setup_s": setup_s, "steps": run.extra["steps"]}
    else:
        from cosserat.waves import default_resolution, run_waves

        nps = default_resolution(mat, omega, 1)
        if level == "fem1d":
            from cosserat.fem1d import Model1D

            model = Model1D(mat, L, order=1, n_per_slice=nps, height=H)
        else:
            from cosserat.fem2d import Model2D

            model = Model2D(mat, L, H, order=1, n_per_slice=min(nps, 8))
        run, rinfo = run_waves(model, pol, omega, t_end=t_end)
        cost = time.perf_counter() - t
        obs, info = observe(run), {"n_per_slice": model.n_per_slice if hasattr(model, "n_per_slice") else nps,
                                   "steps": rinfo.get("steps")}
    return {"model": level, "polarization": pol, "omega": omega, "cost_s": cost, "obs": obs, "info": info}


def rel_error(v, ref) -> float:
    if not math.isfinite(v) and not math.isfinite(ref):
        return 0.0
    if not (math.isfinite(v) and math.isfinite(ref)) or ref == 0:
        return math.inf
    return abs(v - ref) / abs(ref)


def errors(obs, ref) -> dict:
    out = {k: rel_error(obs[k], ref[k]) for k in KEYS[:3]}
    if obs["energy_fraction"] is None:
        out["energy_fraction"] = math.inf
    else:
        f = np.interp(ref["time"], obs["time"], obs["energy_fraction"])
        d = f - ref["energy_fraction"]
        d = d[np.isfinite(d)]
        out["energy_fraction"] = float(np.sqrt(np.mean(d * d))) if d.size else math.inf
    return out


def fmt(e) -> str:
    if e is None or not math.isfinite(e):
        return "   n/a"
    return f"{100 * e:6.1f}" if e < 10 else f"{100 * e:6.0f}"


def figure(rows, outdir):
    """Cost against error per observable; hollow markers at the right edge: the level gives no
    answer (or finds no arrival where the DEM finds one); at the left edge: both find no arrival
    (error 0); the grey band: the DEM's own cost (min to max over ω)."""
    from matplotlib.lines import Line2D

    from powderwaves.style import figure_style, savefig

    with figure_style() as plt:
        fig, axes = plt.subplots(1, 3, figsize=(11, 4.0), sharey=True)
        titles = {"velocity_0.3": "arrival velocity, 30 %", "velocity_0.01": "arrival velocity, 1 %",
                  "energy_fraction": "near-wall energy fraction"}
        markers = {"P": "o", "S": "s"}
        colors = dict(zip(LEVEL_ORDER, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
        finite = [r["errors"][k] for r in rows for k in titles if r["model"] != "dem"
                  and r["errors"][k] is not None and math.isfinite(r["errors"][k]) and r["errors"][k] > 0]
        lo = max(min(finite) / 3 if finite else 1e-4, 1e-6)
        hi = max(finite) * 3 if finite else 10
        dem_cost = [r["cost_s"] for r in rows if r["model"] == "dem"]
        costs = [max(r["cost_s"], 1e-7) for r in rows]
        for ax, (key, title) in zip(axes, titles.items()):
            if dem_cost:
                ax.axhspan(min(dem_cost), max(dem_cost), color="0.85", zorder=0)
            for r in rows:
                if r["model"] == "dem":
                    continue
                e = r["errors"][key]
                missing = e is None or not math.isfinite(e)
                x = hi if missing else (lo if e == 0 else e)
                ax.scatter([x], [max(r["cost_s"], 1e-7)], marker=markers[r["polarization"]],
                           facecolors="none" if missing else colors[r["model"]], edgecolors=colors[r["model"]],
                           s=14 + 14 * math.log2(r["omega"] / 0.05 + 1), zorder=3)
            for xe, text, ha in ((hi, "no answer ", "right"), (lo, " no arrival in either", "left")):
                ax.axvline(xe, color="0.6", lw=0.8, ls=":")
                ax.text(xe, max(costs) * 2, text, rotation=90, va="top", ha=ha, fontsize=7, color="0.4")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlim(lo / 2, hi * 2)
            ax.set_ylim(min(costs) / 3, max(costs) * 3)
            ax.set_title(title)
            ax.set_xlabel("rms difference from the DEM" if key == "energy_fraction"
                          else r"error $|v-v_\mathrm{DEM}|/v_\mathrm{DEM}$")
        axes[0].set_ylabel("cost (wall time) [s]")
        present = {r["model"] for r in rows}
        handles = [Line2D([], [], ls="", marker="o", color=colors[m], label=m) for m in LEVEL_ORDER[:4] if m in present]
        handles += [Line2D([], [], ls="", marker=markers[p], mfc="none", color="0.3", label=f"{p} wave") for p in "PS"]
        handles.append(plt.Rectangle((0, 0), 1, 1, color="0.85", label="DEM cost"))
        fig.legend(handles=handles, loc="lower center", ncol=7, frameon=False, bbox_to_anchor=(0.5, 0.0))
        fig.suptitle(r"Model levels against the DEM (marker size grows with $\omega/\omega^*$)", fontsize=9)
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        for ext in ("png", "pdf"):
            savefig(fig, os.path.join(outdir, f"model_levels.{ext}"))
        plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pack")
    ap.add_argument("moduli")
    ap.add_argument("--out", default="runs/model_levels")
    ap.add_argument("--omega", default="0.05,0.1,0.25,0.5,1,2")
    ap.add_argument("--levels", default=",".join(LEVEL_ORDER))
    from compare import sweep
    from compare.select import gap_edge

    ap.add_argument("--replot", action="store_true", help="redraw the figure of DIR/model_levels.json, run nothing")
    sweep.add_arguments(ap)
    args = ap.parse_args(argv)
    if args.replot:
        with open(os.path.join(args.out, "model_levels.json"), encoding="utf-8") as f:
            figure(json.load(f)["rows"], args.out)
        return 0
    omegas = [float(w) for w in args.omega.split(",")]
    levels = [lv for lv in args.levels.split(",") if lv]
    if "dem" not in levels:
        levels.append("dem")
    os.makedirs(args.out, exist_ok=True)
    pack, moduli = os.path.abspath(args.pack), os.path.abspath(args.moduli)
    items = [(lv, p, w, pack, moduli) for p in ("P", "S") for w in omegas for lv in levels]
    t0 = time.perf_counter()
    res = sweep.run_items(measure, items, desc="model levels", **sweep.options(args))
    wall = time.perf_counter() - t0
    mat = _inputs(pack, moduli)[0]
    ref = {(r["polarization"], r["omega"]): r["obs"] for r in res if r["model"] == "dem"}
    rows = []
    for r in res:
        e = errors(r["obs"], ref[(r["polarization"], r["omega"])])
        vals = {k: (None if not isinstance(v, (float, int)) or not math.isfinite(v) else float(v))
                for k, v in r["obs"].items() if k in KEYS[:3]}
        rows.append({"model": r["model"], "polarization": r["polarization"], "omega": r["omega"],
                     "cost_s": r["cost_s"], "errors": {k: (None if not math.isfinite(v) else v) for k, v in e.items()},
                     "values": vals, "info": r["info"]})
    gap = gap_edge(mat)
    chart = {"format": "powderwaves-model-levels", "pack": pack, "moduli": moduli, "gap_edge": gap,
             "omega0": mat.omega0, "Cp": mat.Cp, "Cs": mat.Cs, "near_wall": NEAR, "wall_width": WALL,
             "dem_setup_s": _inputs(pack, moduli)[2], "wall_s": wall, "rows": rows,
             "units": {"omega": "omega*", "cost_s": "s", "velocity": "d_max omega*", "errors": "relative (energy_fraction: rms of the fraction)"}}
    from powderwaves.files import write_text_atomic

    write_text_atomic(os.path.join(args.out, "model_levels.json"), json.dumps(chart, indent=1) + "\n")
    print(f"material: C_p = {mat.Cp:.4g}, C_s = {mat.Cs:.4g} d_max omega*, band gap from {gap:.4g} to "
          f"{mat.omega0:.4g} omega*; DEM setup {chart['dem_setup_s']:.2f} s; total {wall:.1f} s")
    print("errors in %, energy fraction as rms x 100; cost in s")
    print(f"{'pol':>3} {'omega':>6} {'model':>9} {'cost_s':>9} {'v30%':>6} {'v1%':>6} {'v_E':>6} {'frac':>6}   v30%_value")
    for r in sorted(rows, key=lambda r: (r["polarization"], r["omega"], LEVEL_ORDER.index(r["model"]))):
        e = r["errors"]
        v = r["values"].get("velocity_0.3")
        print(f"{r['polarization']:>3} {r['omega']:6.3g} {r['model']:>9} {r['cost_s']:9.3g} " +
              " ".join(fmt(e[k]) for k in KEYS) + f"   {v if v is None else round(v, 4)}")
    figure(rows, args.out)
    print(f"wrote {args.out}/model_levels.json, .png, .pdf")
    return 0


if __name__ == "__main__":
    sys.exit(main())
