"""``python -m dem pack``: a cohesive packing by ballistic aggregation and a pressure ladder.

The parameter options (``--n``, ``--Kn``, ...) and their help come from the fields of
dem.params (ContactParams, SizeParams, AssemblyParams): a field with a ``cli`` flag."""
from __future__ import annotations


def add_arguments(p):
    from dem.params import add_arguments as add_param_options

    p.add_argument("--out", required=True, help="output packing file (HDF5)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")
    p.add_argument("--resume", action="store_true", help="continue from <out>.ckpt.h5")
    p.add_argument("--config", default=None, help="TOML scene: [contact], [sizes], [assembly] tables")
    p.add_argument("--threads", type=int, default=None,
                   help="numba threads (default: all; the result is bitwise the same for any number; "
                        "below 1000 grains the step runs plain loops; extra threads need idle cores)")
    add_param_options(p)
    from powderwaves.cli import add_accept_unconverged

    add_accept_unconverged(p)


def build_params(args):
    """(ContactParams, SizeParams, AssemblyParams) from the scene ``--config`` (if any) with the
    command-line options on top; InputError naming an unknown table or key."""
    from powderwaves.files import load_toml
    from powderwaves.errors import InputError
    from dem.params import SECTIONS, from_table, given_options

    scene = load_toml(args.config) if args.config else {}
    for k in scene:
        if k not in SECTIONS:
            raise InputError(f"{args.config}: unknown table [{k}] (expected {', '.join(SECTIONS)})")
    tables = {s: dict(scene.get(s, {})) for s in SECTIONS}
    for s, given in given_options(args).items():
        tables[s].update(given)
    cp, sp, ap = (from_table(cls, tables[s], args.config or "", s) for s, cls in SECTIONS.items())
    if sp.d_max != 1.0:
        raise InputError("d_max is the length unit and must be 1")
    return cp, sp, ap


def run(args):
    import sys

    import numba

    from powderwaves.cli import check_converged, emit_json, interrupt_hint, resume_hint
    from powderwaves.files import check_out
    from powderwaves.errors import positive

    check_out(args.out)
    cp, sp, ap = build_params(args)
    interrupt_hint(resume_hint(f"{args.out}.ckpt.h5", "python -m dem"))
    threads = args.threads if args.threads is not None else numba.config.NUMBA_NUM_THREADS
    positive("--threads", threads)
    numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    from dem.packing import contactless_warning, pack

    summary = pack(ap, cp, sp, out=args.out, resume=args.resume)
    warning = contactless_warning(summary, cp)
    if warning:
        print(f"warning: {warning}", file=sys.stderr)
    if args.json:
        emit_json(summary)
    else:
        print(f"{args.out}: n={summary['n']} phi={summary['phi']:.4f} z={summary['z']:.3f} "
              f"P*={summary['pressure']:.4g} |sxy|/P={summary['shear_stress_ratio'] or 0:.1e} "
              f"max|F|={summary['max_force_imbalance']:.2e} "
              f"steps={summary['steps']} {summary['seconds']:.1f}s converged={summary['converged']}", file=sys.stdout)
    agg_ok = summary["aggregation_one_cluster"] and summary["aggregation_static"]
    check_converged((["aggregation (not one static cluster)"] if not agg_ok else [])
                    + [f"rung {k} (P*={p:g})" for k, (p, c) in enumerate(zip(ap.ladder, summary["rungs_converged"]))
                       if not c], args.accept_unconverged, f"dem pack {args.out}")
    return 0
