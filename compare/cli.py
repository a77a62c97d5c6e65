"""``python -m compare``: observables of waves files (later: fits, studies, reports)."""
from __future__ import annotations

import argparse


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m compare", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    o = sub.add_parser("observables", help="measure a waves file (DEM or continuum) with the shared observables")
    o.add_argument("waves", help="waves HDF5 file")
    o.add_argument("--width", type=float, default=10.0, help="near-wall width [d_max] (default 10)")
    o.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "observables":
        from .common import emit_json
        from .observables import summarize
        from .wavefile import read_waves

        attrs, runs = read_waves(args.waves)
        results = [summarize(r, width=args.width) for r in runs]
        if args.json:
            emit_json({"model": attrs.get("model"), "results": results})
        else:
            for r in results:
                print(f"{r['polarization']} omega={r['omega']:.4g}  tof={r['tof_velocity']:.4g}  "
                      f"energy_velocity={r['energy_velocity']:.4g}  drift={r['energy_drift']:.2e}")
    return 0
