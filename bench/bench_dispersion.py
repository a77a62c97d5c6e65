"""Cost against agreement of the two dispersion estimators of ``dem.dispersion``.

For one packing and one direction, runs the ``modes`` estimator (dense eigh, N ≤ ``--modes-max``
network grains) at each Lorentzian broadening b (η_k = b·k) and the ``time`` estimator at each
(b, decay) pair (T_k = decay/η_k: its cost grows as decay/b), and prints per run the wall time,
the CPU time of the process (user + system, all threads) and the agreement

    worst |ω_run − ω_ref| / max(width_run, width_ref)   over k and the branches L, T, R,

against two references: ``same_b`` = the modes estimator at the same broadening (the time
estimator's exact target, so this is the time estimator's convergence in decay) and ``fine``
= the modes estimator at the finest broadening of the list (the most resolved peak; for the
modes runs this measures the bias of the broadening itself). Above ``--modes-max`` (dense
eigh too costly) the reference is the time estimator at the largest decay and the finest b.

Units: ω, width in ω*; k in 1/d_max; times in s. Numba kernels are compiled (or loaded from
their cache) by a small warm-up run that is not timed.

    python bench/bench_dispersion.py PACK.h5 [--direction x] [--kmax 2] [--broadening 0.01,0.02,0.04]
        [--n-decay 4 | --decay 2,3,5,8] [--out DIR]

With ``--out``: DIR/bench_dispersion.json (every run, its k, ω and widths) and the chart
DIR/bench_dispersion.png/.pdf (CPU time against agreement, the shared style).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

import numpy as np

POLS = ("L", "T", "R")


def cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


_EIG = {}


def run_one(packing, method, direction, kmax, broadening, decay):
    """One estimator run, timed. The modes estimator's eigenpairs do not depend on the
    broadening: they are computed once per packing and reused, and each later modes run is
    charged the measured cost of that first decomposition (so every modes row is the cost
    of a run from scratch)."""
    from dem.dispersion import Dispersion

    d = Dispersion(direction=direction, kmax=kmax, method=method, broadening=broadening, decay=decay)
    extra_wall = extra_cpu = 0.0
    if method == "modes":
        key = id(packing)
        if key in _EIG:
            pairs, extra_wall, extra_cpu = _EIG[key]
            d._eigenpairs = lambda: (d.info.__setitem__("eigen", "dense"), pairs)[1]
        else:
            orig = d._eigenpairs

            def timed():
                w, c = time.perf_counter(), cpu_seconds()
                out = orig()
                _EIG[key] = (out, time.perf_counter() - w, cpu_seconds() - c)
                return out
            d._eigenpairs = timed
    w0, c0 = time.perf_counter(), cpu_seconds()
    d.compute(packing)
    wall, cpu = time.perf_counter() - w0 + extra_wall, cpu_seconds() - c0 + extra_cpu
    rec = {"method": method, "broadening": broadening, "decay": decay if method == "time" else None,
           "wall_s": wall, "cpu_s": cpu, "n_network": d.info["n_network"], "k": d.k.tolist(),
           "steps_total": d.info.get("steps_total")}
    for p in POLS:
        rec[p] = {"omega": d.omega[p].tolist(), "width": d.width[p].tolist()}
    if method == "modes":
        rec["mode_omega"] = d.mode_omega.tolist()
        rec["participation"] = d.participation.tolist()
        rec["rot_share"] = d.rot_share.tolist()
        rec["omega0_shoulder"] = d.omega0_shoulder
    return rec


def localization_table(rec, bands=(0, 0.1, 0.25, 0.5, 1, 2, 3, 4, 5, 6, 8)):
    """Participation ratio P (1: extended, ~1/N: one grain) and rotational share of the modes per ω band."""
    w, P, r = (np.array(rec[x]) for x in ("mode_omega", "participation", "rot_share"))
    print(f"\nmodes of the network ({len(w)} non-zero), participation ratio per band (omega0 shoulder "
          f"{rec['omega0_shoulder']:.2f}):")
    print("| ω band [ω*] | modes | median P | 10 % quantile P | N·P (median grains) | mean rotational share |")
    print("|---|---|---|---|---|---|")
    for lo, hi in zip(bands[:-1], bands[1:]):
        s = (w >= lo) & (w < hi)
        if s.sum() == 0:
            continue
        print(f"| {lo:g}–{hi:g} | {int(s.sum())} | {np.median(P[s]):.3f} | {np.quantile(P[s], 0.1):.3f} | "
              f"{np.median(P[s]) * rec['n_network']:.0f} | {r[s].mean():.2f} |")


def agreement(run, ref) -> dict:
    """Worst and median |Δω|/max(width) over k and branches, and the worst per branch."""
    out, allr = {}, []
    for p in POLS:
        oa, ob = np.array(run[p]["omega"]), np.array(ref[p]["omega"])
        wa, wb = np.array(run[p]["width"]), np.array(ref[p]["width"])
        r = np.abs(oa - ob) / np.maximum(wa, wb)
        out[p] = float(r.max())
        allr.append(r)
    allr = np.concatenate(allr)
    out["worst"], out["median"] = float(allr.max()), float(np.median(allr))
    return out


def floats(s: str, name: str) -> list[float]:
    try:
        v = [float(x) for x in s.split(",") if x.strip()]
    except ValueError:
        sys.exit(f"bench_dispersion: {name} must be a comma-separated list of numbers, got {s!r}")
    if not v or any(not (x > 0) for x in v):
        sys.exit(f"bench_dispersion: {name} must be positive numbers, got {s!r}")
    return v


def chart(runs, path_base, title):
    """CPU time against agreement: worst (left) and median (right) |Δω|/width over k and
    L, T, R; time runs against the modes at the same b, modes runs against the finest b."""
    from matplotlib.ticker import FuncFormatter

    from powderwaves.style import figure_style, savefig

    with figure_style() as plt:
        fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.8), sharex=True)
        bs = sorted({r["broadening"] for r in runs})
        colors = dict(zip(bs, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
        for ax, stat in zip(axes, ("worst", "median")):
            for b in bs:
                t = sorted([r for r in runs if r["method"] == "time" and r["broadening"] == b], key=lambda r: r["decay"])
                if t:
                    y = [max(r["agree_same_b"][stat], 1e-7) for r in t]
                    ax.plot([r["cpu_s"] for r in t], y, "o-", color=colors[b], label=f"time, b = {b:g} (vs modes, same b)")
                    for r, yy in zip(t, y):
                        ax.annotate(f"{r['decay']:g}", (r["cpu_s"], yy), textcoords="offset points", xytext=(4, 3),
                                    fontsize=7, color=colors[b])
                for r in [r for r in runs if r["method"] == "modes" and r["broadening"] == b]:
                    y = r["agree_fine"][stat]
                    if y > 0:
                        ax.plot([r["cpu_s"]], [y], "s", color=colors[b], mfc="none", ms=8,
                                label=f"modes, b = {b:g} (vs modes, finest b)")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
            ax.set_xlabel("CPU time [s] (user + system)")
            ax.set_ylabel(rf"{stat} $|\Delta\omega|$ / width over $k$ and L, T, R")
        axes[1].legend(fontsize=6.5, loc="lower left")
        fig.suptitle(title + " (labels: decay)", fontsize=9)
        fig.tight_layout()
        savefig(fig, path_base + ".png")
        savefig(fig, path_base + ".pdf")
        plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("packing")
    ap.add_argument("--direction", choices=("x", "y"), default="x")
    ap.add_argument("--kmax", type=float, default=2.0)
    ap.add_argument("--broadening", default="0.01,0.02,0.04", help="broadenings b [d_max omega*] (eta_k = b k)")
    ap.add_argument("--n-decay", type=int, default=4, help="number of decay values, log-spaced over 2..10 (default 4)")
    ap.add_argument("--decay", default=None, help="explicit decay list (overrides --n-decay)")
    ap.add_argument("--modes-max", type=int, default=3000, help="largest network for the dense modes reference")
    ap.add_argument("--out", default=None)
    ap.add_argument("--replot", action="store_true", help="redraw the chart from PACKING = a saved bench_dispersion.json")
    a = ap.parse_args(argv)
    if a.replot:
        res = json.load(open(a.packing))
        base = os.path.join(a.out or os.path.dirname(a.packing), "bench_dispersion")
        chart(res["runs"], base, f"{os.path.basename(res['packing'])}, {res['n_network']} grains, k ∥ "
              f"{res['direction']} ≤ {res['kmax']:g}; reference: {res['reference']}")
        return
    if not os.path.isfile(a.packing):
        sys.exit(f"bench_dispersion: no packing file {a.packing!r}")
    bs = floats(a.broadening, "--broadening")
    if a.decay is not None:
        decays = floats(a.decay, "--decay")
    else:
        if a.n_decay < 1:
            sys.exit("bench_dispersion: --n-decay must be at least 1")
        decays = [float(x) for x in np.round(np.geomspace(2, 10, a.n_decay), 2)]
    from dem.io import read_packing

    pk = read_packing(a.packing)
    # warm-up (compile or load the Numba caches), not timed
    from powderwaves.errors import InputError

    try:
        n_net = run_one(pk, "time", a.direction, min(a.kmax, 0.4), 0.05, 0.5)["n_network"]
    except InputError:  # a small cell: its lowest k is above 0.4
        n_net = run_one(pk, "time", a.direction, a.kmax, 0.05, 0.5)["n_network"]
    use_modes = n_net <= a.modes_max
    load0 = os.getloadavg()
    print(f"packing {a.packing}: network {n_net} grains, direction {a.direction}, kmax {a.kmax}; "
          f"load average {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}; modes reference: {use_modes}", flush=True)
    runs = []
    if use_modes:
        for b in bs:
            runs.append(run_one(pk, "modes", a.direction, a.kmax, b, 5.0))
            print(f"  modes b={b:g}: wall {runs[-1]['wall_s']:.1f} s cpu {runs[-1]['cpu_s']:.1f} s", flush=True)
    for b in bs:
        for dec in decays:
            runs.append(run_one(pk, "time", a.direction, a.kmax, b, dec))
            print(f"  time  b={b:g} decay={dec:g}: wall {runs[-1]['wall_s']:.1f} s cpu {runs[-1]['cpu_s']:.1f} s "
                  f"steps {runs[-1]['steps_total']}", flush=True)
    bfine = min(bs)
    if use_modes:
        ref = {b: next(r for r in runs if r["method"] == "modes" and r["broadening"] == b) for b in bs}
    else:
        dmax = max(decays)
        ref = {b: next(r for r in runs if r["method"] == "time" and r["broadening"] == b and r["decay"] == dmax)
               for b in bs}
    for r in runs:
        r["agree_same_b"] = agreement(r, ref[r["broadening"]])
        r["agree_fine"] = agreement(r, ref[bfine])
    if use_modes:
        localization_table(next(r for r in runs if r["method"] == "modes" and r["broadening"] == 0.02)
                           if any(r["method"] == "modes" and r["broadening"] == 0.02 for r in runs)
                           else next(r for r in runs if r["method"] == "modes"))
    load1 = os.getloadavg()
    print(f"load average at the end {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f}")
    refname = "modes" if use_modes else f"time decay {max(decays):g}"
    print(f"\n| method | b | decay | wall [s] | CPU [s] | worst / median abs(Δω)/width vs {refname}, same b | worst vs {refname} b={bfine:g} | worst L / T / R (same b) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in runs:
        s, f = r["agree_same_b"], r["agree_fine"]
        print(f"| {r['method']} | {r['broadening']:g} | {'' if r['decay'] is None else format(r['decay'], 'g')} | "
              f"{r['wall_s']:.1f} | {r['cpu_s']:.1f} | {s['worst']:.3g} / {s['median']:.2g} | {f['worst']:.3g} | "
              f"{s['L']:.2g} / {s['T']:.2g} / {s['R']:.2g} |")
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        res = {"packing": os.path.abspath(a.packing), "direction": a.direction, "kmax": a.kmax, "n_network": n_net,
               "reference": refname, "load_start": load0, "load_end": load1, "runs": runs}
        tmp = os.path.join(a.out, "bench_dispersion.json.tmp")
        with open(tmp, "w") as fh:
            json.dump(res, fh)
        os.replace(tmp, os.path.join(a.out, "bench_dispersion.json"))
        chart(runs, os.path.join(a.out, "bench_dispersion"),
              f"{os.path.basename(a.packing)}, {n_net} grains, k ∥ {a.direction} ≤ {a.kmax:g}; reference: {refname}")


if __name__ == "__main__":
    main()
