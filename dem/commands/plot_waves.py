"""``python -m dem plot-waves WAVES.h5 --out DIR``: the seed's figures of a waves file."""
from __future__ import annotations


def add_arguments(p):
    p.add_argument("waves", help="waves file (HDF5, dem waves or cosserat waves)")
    p.add_argument("--out", required=True, help="output folder for the PNG figures")
    p.add_argument("--json", action="store_true", help="print one JSON object (the figure list) as the last line")


def run(args):
    from compare.common import emit_json
    from dem.plot_waves import plot_file

    files = plot_file(args.waves, args.out)
    if args.json:
        emit_json({"figures": files})
    else:
        for f in files:
            print(f)
    return 0
