"""``python -m dem plot FILE.h5 --out fig.png``: the force network (seed Fig. 1)."""
from __future__ import annotations


def add_arguments(p):
    p.add_argument("file", help="packing file (HDF5)")
    p.add_argument("--out", required=True, help="figure file (png, pdf, svg)")
    p.add_argument("--rung", type=int, default=None, help="ladder rung to draw (default: final state)")
    p.add_argument("--no-grains", action="store_true", help="draw only the force network")


def run(args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from powderwaves.cli import atomic_path
    from dem.io import read_packing
    from dem.plot import force_network

    from powderwaves.cli import check_out
    from powderwaves.inputs import expect

    check_out(args.out)
    expect(args.file, "packing")
    pk = read_packing(args.file, rung=args.rung)
    ax = force_network(pk, show_grains=not args.no_grains)
    ext = "." + args.out.rsplit(".", 1)[-1] if "." in args.out else ".png"
    with atomic_path(args.out, suffix=ext) as tmp:
        ax.figure.savefig(tmp, dpi=150, bbox_inches="tight")
    plt.close(ax.figure)
    print(args.out)
    return 0
