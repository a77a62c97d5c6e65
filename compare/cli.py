"""``python -m compare``: measure and draw the waves files of both models side by side."""
from __future__ import annotations

import argparse

from powderwaves.cli import plain


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m compare", description=plain(__doc__))
    sub = p.add_subparsers(dest="command", required=True)
    o = sub.add_parser("observables", help="measure a waves file (DEM or continuum) with the shared observables")
    o.add_argument("waves", help="waves HDF5 file")
    o.add_argument("--width", type=float, default=10.0, help="near-wall width [d_max] (default 10)")
    o.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    w = sub.add_parser("plot-waves", help="figures of a waves file, DEM or continuum (seed Figs. 3-15)")
    w.add_argument("waves", help="waves file (HDF5, written by dem waves or cosserat waves)")
    w.add_argument("--out", required=True, help="output folder for the PNG figures (created if missing; its parent must exist)")
    w.add_argument("--json", action="store_true", help="print one JSON object (the figure list) as the last line")
    return p


def _observables(args) -> int:
    from powderwaves.cli import emit_json
    from powderwaves.observables import summarize
    from powderwaves.wavefile import read_waves

    from powderwaves.errors import positive
    from powderwaves.inputs import expect

    positive("--width", args.width)
    expect(args.waves, "waves")
    attrs, runs = read_waves(args.waves)
    results = [summarize(r, width=args.width) for r in runs]
    if args.json:
        emit_json({"model": attrs.get("model"), "results": results})
    else:
        for r in results:
            print(f"{r['polarization']} omega={r['omega']:.4g}  tof={r['tof_velocity']:.4g}  "
                  f"energy_velocity={r['energy_velocity']:.4g}  drift={r['energy_drift']:.2e}")
    return 0


def _plot_waves(args) -> int:
    from powderwaves.cli import emit_json

    from powderwaves.cli import check_out
    from powderwaves.inputs import expect

    from .plot_waves import plot_file

    check_out(args.out, folder=True)
    expect(args.waves, "waves")
    files = plot_file(args.waves, args.out)
    if args.json:
        emit_json({"figures": files})
    else:
        for f in files:
            print(f)
    return 0


COMMANDS = {"observables": _observables, "plot-waves": _plot_waves}


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return COMMANDS[args.command](args)
