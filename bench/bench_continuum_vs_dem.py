"""The continuum levels against the DEM they reduce: one sample, the same drives, one run.

    python bench/bench_continuum_vs_dem.py PACK.h5 MODULI.json [--omega 0.05,0.1,0.25,0.5]
                                           [--omega-2d 0.25] [--elements-2d N] [--out DIR] [--threads 2]

PACK.h5 a packing (``python -m dem pack``), MODULI.json its moduli record (``python -m dem
moduli PACK.h5 --out MODULI.json``). For both polarizations and each ω: the DEM (linear,
``dem waves``' engine), the analytic levels (classical C_p, C_s; the reduced Cosserat group
velocity at ω), the 1D FE and (at ``--omega-2d``) the 2D FE on the packing's sample with the
record's moduli, each at its default resolution (``cosserat.waves.default_resolution``,
order ``--order``). Every run of a polarization lasts as long as its classical front takes to
cross the sample (as ``bench/bench_model_levels.py``). Per run: wall seconds of the level
(model building included), solver seconds (the stepping alone: ``step_seconds`` of the DEM,
``integrate_s`` of the FE), steps, dofs (DEM: 3 per free grain), ns per dof-step, and the
errors of the arrival velocities (30 %, 1 %), the energy velocity and the near-wall energy
fraction against the DEM, and of the 30 % arrival against the analytic velocity of the
uniform medium (C_p for P, C_s for S). The 2D FE runs on its default mesh (``fem2d``: on this
uniform medium elements 1 d_max high, ``cosserat.waves.default_ny``) and on square elements
(``fem2d_square``, the mesh a moduli field needs; not in the chart). Writes
DIR/continuum_vs_dem.json, DIR/model_levels.json
(the chart of :func:`compare.select.choose`, bench/bench_model_levels.py's format) and its
figure, and prints the table. Serial, so that no two runs share the cores.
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
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))

import bench_model_levels as bml  # noqa: E402


def run_level(level, pol, omega, pack, moduli, order, n2d=None):
    from compare.select import classical_velocity, cosserat_velocity

    mat, setup, setup_s, L, H = bml._inputs(pack, moduli)
    t_end = setup.default_t_end(omega, classical_velocity(mat, pol))
    t = time.perf_counter()
    info = {}
    if level in ("classical", "cosserat"):
        v = classical_velocity(mat, pol) if level == "classical" else cosserat_velocity(mat, pol, omega)
        wall = time.perf_counter() - t
        obs = {"velocity_0.3": v, "velocity_0.01": v, "energy_velocity": v, "time": None, "energy_fraction": None}
        info = {"solver_s": wall}
    elif level == "dem":
        from dem.waves import run_wave

        run = run_wave(setup, pol, omega, t_end=t_end)
        wall = time.perf_counter() - t
        ex = run.extra
        dofs = 3 * int(setup.free.sum())
        info = {"solver_s": ex["step_seconds"], "steps": ex["steps"], "dofs": dofs,
                "ns_per_dof_step": 1e9 * ex["step_seconds"] / max(1, ex["steps"] * dofs), "setup_s": setup_s}
        obs = bml.observe(run)
    else:
        from cosserat.waves import build_model, default_resolution, run_waves

        dim = 1 if level == "fem1d" else 2
        nps = default_resolution(mat, omega, order, polarization=pol, dim=dim) if dim == 1 or not n2d else n2d
        # fem2d: the default mesh (uniform medium: h_y = 1 d_max); fem2d_square: h_y = h_x,
        # the mesh a moduli field needs, on the same medium
        ny = int(math.ceil(H * nps - 1e-9)) if level == "fem2d_square" else None
        model = build_model(mat, L, H, omega, dim=dim, order=order, n_per_slice=nps, ny=ny, polarization=pol)
        build = time.perf_counter() - t
        run, ri = run_waves(model, pol, omega, t_end=t_end)
        wall = time.perf_counter() - t
        info = {"solver_s": ri["integrate_s"], "steps": ri["steps"], "dofs": int(model.N),
                "stepped_dofs": ri["stepped_dofs"], "ns_per_dof_step": ri["ns_per_dof_step"], "build_s": build,
                "setup_s": ri["setup_s"], "order": order, "n_per_slice": nps, "dt": ri["dt"],
                "courant_exact": ri["courant_exact"], "integrate_cpu_s": ri["integrate_cpu_s"]}
        if dim == 2:
            info["ny"] = model.ny
            info["max_rss_mb"] = _max_rss_mb()
        obs = bml.observe(run)
    return {"model": level, "polarization": pol, "omega": omega, "cost_s": wall, "obs": obs, "info": info}


def _max_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pack")
    ap.add_argument("moduli")
    ap.add_argument("--out", default="runs/continuum_vs_dem")
    ap.add_argument("--omega", default="0.05,0.1,0.25,0.5")
    ap.add_argument("--omega-2d", default="0.25")
    ap.add_argument("--order", type=int, default=1, choices=[1, 2])
    ap.add_argument("--elements-2d", type=int, default=None,
                    help="elements per d_max of the 2D FE (default: cosserat.waves.default_resolution)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: all)")
    args = ap.parse_args(argv)
    if args.threads:
        import numba

        numba.set_num_threads(args.threads)
    omegas = [float(w) for w in args.omega.split(",")]
    om2 = [float(w) for w in args.omega_2d.split(",") if w]
    os.makedirs(args.out, exist_ok=True)
    pack, moduli = os.path.abspath(args.pack), os.path.abspath(args.moduli)
    mat = bml._inputs(pack, moduli)[0]
    # warm-up: compile / load every kernel before anything is timed
    for lv in ("dem", "fem1d"):
        run_level(lv, "S", 1.0, pack, moduli, args.order)
    t0 = time.perf_counter()
    res = []
    for pol in ("P", "S"):
        for w in omegas:
            levels = ["classical", "cosserat", "fem1d"] + (["fem2d", "fem2d_square"] if w in om2 else []) + ["dem"]
            for lv in levels:
                r = run_level(lv, pol, w, pack, moduli, args.order, args.elements_2d)
                res.append(r)
                print(f"  {pol} {w:g} {lv}: {r['cost_s']:.3g} s", flush=True)
    wall = time.perf_counter() - t0
    ref = {(r["polarization"], r["omega"]): r["obs"] for r in res if r["model"] == "dem"}
    rows = []
    for r in res:
        e = bml.errors(r["obs"], ref[(r["polarization"], r["omega"])])
        vals = {k: (None if not isinstance(v, (float, int)) or not math.isfinite(v) else float(v))
                for k, v in r["obs"].items() if k in bml.KEYS[:3]}
        c = mat.Cp if r["polarization"] == "P" else mat.Cs
        v30 = r["obs"]["velocity_0.3"]
        info = dict(r["info"], error_vs_uniform_C=(abs(v30 / c - 1) if v30 is not None and math.isfinite(v30)
                                                   else None))
        rows.append({"model": r["model"], "polarization": r["polarization"], "omega": r["omega"],
                     "cost_s": r["cost_s"], "errors": {k: (None if not math.isfinite(v) else v) for k, v in e.items()},
                     "values": vals, "info": info})
    from compare.select import gap_edge
    from powderwaves.files import write_text_atomic

    import numba

    chart = {"format": "powderwaves-model-levels", "pack": os.path.basename(pack),
             "moduli": os.path.basename(moduli), "gap_edge": gap_edge(mat), "omega0": mat.omega0, "Cp": mat.Cp,
             "Cs": mat.Cs, "near_wall": bml.NEAR, "wall_width": bml.WALL, "dem_setup_s": bml._inputs(pack, moduli)[2],
             "wall_s": wall, "threads": numba.get_num_threads(), "rows": rows,
             "units": {"omega": "omega*", "cost_s": "s", "velocity": "d_max omega*",
                       "errors": "relative (energy_fraction: rms of the fraction)"}}
    write_text_atomic(os.path.join(args.out, "continuum_vs_dem.json"), json.dumps(chart, indent=1) + "\n")
    # the chart of compare.select holds its levels only (fem2d_square is this bench's comparison)
    chart = dict(chart, rows=[r for r in rows if r["model"] in bml.LEVEL_ORDER])
    write_text_atomic(os.path.join(args.out, "model_levels.json"), json.dumps(chart, indent=1) + "\n")
    print(f"material: C_p = {mat.Cp:.4g}, C_s = {mat.Cs:.4g} d_max omega*, omega0 = {mat.omega0:.4g}; "
          f"{numba.get_num_threads()} threads; total {wall:.1f} s")
    print("errors in % against the DEM (energy fraction: rms x 100); 'vs C': 30 % arrival against C_p or C_s")
    print(f"{'pol':>3} {'omega':>5} {'model':>12} {'wall_s':>8} {'solver_s':>9} {'steps':>6} {'dofs':>8} "
          f"{'ns/dof-st':>9} {'DEM/lvl':>8} {'v30%':>6} {'v1%':>6} {'v_E':>6} {'frac':>6} {'vs C':>6}")
    dem = {(r["polarization"], r["omega"]): r for r in rows if r["model"] == "dem"}
    order = list(bml.LEVEL_ORDER)
    order.insert(order.index("fem2d") + 1, "fem2d_square")
    for r in sorted(rows, key=lambda r: (r["polarization"], r["omega"], order.index(r["model"]))):
        i, e = r["info"], r["errors"]
        d = dem[(r["polarization"], r["omega"])]["info"]["solver_s"]
        ratio = d / i["solver_s"] if i.get("solver_s") else math.inf
        print(f"{r['polarization']:>3} {r['omega']:5.3g} {r['model']:>12} {r['cost_s']:8.3g} {i.get('solver_s', 0):9.3g} "
              f"{i.get('steps', ''):>6} {i.get('dofs', ''):>8} "
              f"{(format(i['ns_per_dof_step'], '9.1f') if 'ns_per_dof_step' in i else ''):>9} {ratio:8.3g} "
              + " ".join(bml.fmt(e[k]) for k in bml.KEYS) + f" {bml.fmt(i['error_vs_uniform_C'])}")
    bml.figure(chart["rows"], args.out)
    print(f"wrote {args.out}/continuum_vs_dem.json, model_levels.json, model_levels.png/.pdf")
    return 0


if __name__ == "__main__":
    sys.exit(main())
