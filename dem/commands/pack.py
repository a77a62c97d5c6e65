"""``python -m dem pack``: a cohesive packing by ballistic aggregation and a pressure ladder."""
from __future__ import annotations

DEFAULT_LADDER = "0.01,0.03,0.1,0.3,1"


def add_arguments(p):
    p.add_argument("--n", type=int, default=None, help="number of grains (default 400)")
    p.add_argument("--pressure", default=None,
                   help=f"ladder of P* = P d_max/F0, comma separated, last = final state (default {DEFAULT_LADDER})")
    p.add_argument("--seed", type=int, default=None, help="random seed (default 1)")
    p.add_argument("--aspect", type=float, default=None, help="cell aspect ratio L_x/L_y (default 2)")
    p.add_argument("--cell-shape", dest="cell_shape", choices=("free", "aspect"), default=None,
                   help="free: each normal stress driven to P, the aspect drifts (default); "
                        "aspect: L_x/L_y held, the mean stress driven to P")
    p.add_argument("--out", required=True, help="output packing file (HDF5)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.add_argument("--resume", action="store_true", help="continue from <out>.ckpt.h5")
    p.add_argument("--config", default=None, help="TOML scene: [contact], [sizes], [assembly] tables")
    p.add_argument("--threads", type=int, default=None,
                   help="numba threads (default: all; the result is bitwise the same for any number; "
                        "below 1000 grains the step runs plain loops; extra threads need idle cores)")
    from powderwaves.cli import add_accept_unconverged

    add_accept_unconverged(p)
    p.add_argument("--Kn", type=float, default=None, help="normal stiffness [F0/d_max] (default 1e5)")
    p.add_argument("--Kt", type=float, default=None, help="tangential stiffness [F0/d_max] (default Kn)")
    p.add_argument("--mu", type=float, default=None, help="Coulomb friction coefficient [1] (default 0.3)")
    p.add_argument("--D0", type=float, default=None, help="attraction range [d_max] (default 0)")
    p.add_argument("--d-min", dest="d_min", type=float, default=None, help="smallest diameter [d_max] (default 0.5)")
    p.add_argument("--d-max", dest="d_max", type=float, default=None, help="largest diameter [d_max] (must be 1, the length unit)")
    p.add_argument("--phi-gas", dest="phi_gas", type=float, default=None, help="solid fraction of the initial gas [1] (default 0.35, below 0.6)")
    p.add_argument("--v0", type=float, default=None, help="rms initial velocity per component [d_max/t0] (default 0.01)")


def build_params(args):
    from powderwaves.cli import load_toml
    from powderwaves.errors import InputError, float_list
    from dem.assemble import AssemblyParams
    from dem.params import ContactParams, SizeParams

    scene = load_toml(args.config) if args.config else {}
    for k in scene:
        if k not in ("contact", "sizes", "assembly"):
            raise InputError(f"{args.config}: unknown table [{k}] (expected contact, sizes, assembly)")
    c = dict(scene.get("contact", {}))
    s = dict(scene.get("sizes", {}))
    a = dict(scene.get("assembly", {}))
    for name in ("Kn", "Kt", "mu", "D0"):
        if getattr(args, name) is not None:
            c[name] = getattr(args, name)
    if "Kt" not in c and "Kn" in c:
        c["Kt"] = c["Kn"]
    for name in ("d_min", "d_max"):
        if getattr(args, name) is not None:
            s[name] = getattr(args, name)
    if args.n is not None:
        a["n"] = args.n
    if args.seed is not None:
        a["seed"] = args.seed
    if args.aspect is not None:
        a["aspect"] = args.aspect
    if args.phi_gas is not None:
        a["phi_gas"] = args.phi_gas
    if args.cell_shape is not None:
        a["cell_shape"] = args.cell_shape
    if args.v0 is not None:
        a["v0"] = args.v0
    if args.pressure is not None:
        a["pressures"] = float_list(args.pressure, "--pressure")
    elif "pressures" not in a:
        a["pressures"] = float_list(DEFAULT_LADDER)
    try:
        cp = ContactParams(**c)
        sp = SizeParams(**s)
        ap = AssemblyParams(**a)
    except TypeError as e:
        raise InputError(f"unknown parameter: {e}")
    if sp.d_max != 1.0:
        raise InputError("d_max is the length unit and must be 1")
    return cp, sp, ap


def run(args):
    import sys

    from powderwaves.cli import emit_json, progress
    from dem.params import ContactParams  # noqa: F401

    from powderwaves.cli import check_out, interrupt_hint, resume_hint

    check_out(args.out)
    cp, sp, ap = build_params(args)
    interrupt_hint(resume_hint(f"{args.out}.ckpt.h5", "python -m dem"))
    import numba

    from powderwaves.errors import positive

    threads = args.threads if args.threads is not None else numba.config.NUMBA_NUM_THREADS
    positive("--threads", threads)
    numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    from dem import measure
    from dem.assemble import assemble
    from dem.io import write_packing

    from powderwaves.cli import StageProgress

    with StageProgress(["aggregation"] + [f"P*={p:g}" for p in ap.pressures], desc="pack") as bar:
        final, ladder, info = assemble(ap, cp, sp, out=args.out, resume=args.resume, progress=bar,
                                       log=lambda h: bar.stage_done(h.get("rung", -1) + 2))
    summary = measure.summary(final)
    final.config = dict(final.config, history=info["history"], rebuilds=info["rebuilds"])
    write_packing(args.out, final, ladder)
    rungs = [h for h in info["history"] if h.get("stage") == "ladder"]
    agg = next((h for h in info["history"] if h.get("stage") == "aggregate"), {})
    summary.update(steps=int(info["steps"]), seconds=float(info["seconds"]), seed=ap.seed,
                   converged=bool(rungs) and all(h.get("converged", False) for h in rungs),
                   rungs_converged=[bool(h.get("converged", False)) for h in rungs],
                   rung_steps=[int(h["steps"]) for h in rungs],
                   aggregation_one_cluster=bool(agg.get("one_cluster", False)),
                   aggregation_static=bool(agg.get("static", False)),
                   aggregation_clusters=agg.get("clusters"),
                   aggregation_largest_cluster_fraction=agg.get("largest_cluster_fraction"),
                   aggregation_steps=agg.get("steps"), aggregation_flights=agg.get("flights", 0))
    if args.json:
        emit_json(summary)
    else:
        print(f"{args.out}: n={summary['n']} phi={summary['phi']:.4f} z={summary['z']:.3f} "
              f"P*={summary['pressure']:.4g} max|F|={summary['max_force_imbalance']:.2e} "
              f"steps={summary['steps']} {summary['seconds']:.1f}s converged={summary['converged']}", file=sys.stdout)
    from powderwaves.cli import check_converged

    check_converged((["aggregation (not one static cluster)"] if not (agg.get("one_cluster") and agg.get("static")) else [])
                    + [f"rung {k} (P*={p:g})" for k, (p, c) in enumerate(zip(ap.pressures, summary["rungs_converged"]))
                       if not c], args.accept_unconverged, f"dem pack {args.out}")
    return 0
