"""``python -m dem plot FILE.h5 --out fig.png``: the force network (seed Fig. 1)."""
from __future__ import annotations


def add_arguments(p):
    p.add_argument("file", help="packing file (HDF5)")
    p.add_argument("--out", required=True, help="figure file (png, pdf, svg)")
    p.add_argument("--rung", type=int, default=None, help="ladder rung to draw (default: final state)")
    p.add_argument("--no-grains", action="store_true", help="draw only the force network")


def run(args):
    from powderwaves.style import figure_style, savefig
    from dem.io import read_packing
    from dem.plot import force_network

    from powderwaves.files import check_out
    from powderwaves.inputs import expect

    check_out(args.out)
    expect(args.file, "packing")
    pk = read_packing(args.file, rung=args.rung)
    with figure_style() as plt:
        ax = force_network(pk, show_grains=not args.no_grains)
        savefig(ax.figure, args.out)
        plt.close(ax.figure)
    print(args.out)
    return 0
