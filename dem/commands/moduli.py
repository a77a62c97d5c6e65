"""``python -m dem moduli FILE.h5 [--out moduli.json] [--json]``: linear moduli, α, ω0 of a packing
(dem.moduli); ``--out`` writes them with the sample's size as a moduli record
(:class:`powderwaves.moduli.ModuliRecord`, read by ``cosserat … --from-moduli``).
``--grid W --out grid.h5``: the moduli fields on windows of W d_max instead (dem.fields), read by
``cosserat waves --dim 2 --moduli-grid grid.h5``."""
from __future__ import annotations


def add_arguments(p):
    p.add_argument("packing", help="packing file (HDF5, dem pack / dem import)")
    p.add_argument("--rung", type=int, default=None, help="use ladder rung k instead of the final state")
    p.add_argument("--geometric", action="store_true",
                   help="include the geometric (prestress) term of the stiffness (off by default, as in the seed)")
    p.add_argument("--lever", choices=["radius", "contact"], default="radius",
                   help="lever arms of the rotations: grain radius (seed Eq. 1, default) or centre-to-overlap distance")
    p.add_argument("--omega0-duration", type=float, default=100.0,
                   help="duration of the free-rotation run that measures omega0 [t0] (default 100)")
    p.add_argument("--no-omega0", action="store_true", help="skip the free-rotation run")
    p.add_argument("--grid", type=float, default=None, metavar="W",
                   help="moduli fields on windows of about W d_max (the cell tiled); --out then writes the grid (HDF5)")
    p.add_argument("--overlap", action="store_true", help="with --grid: windows at half their width apart")
    p.add_argument("--out", default=None,
                   help="also write the moduli record (JSON: moduli, rho, J and the cell L_x, L_y, n_grains, phi) "
                        "that 'cosserat --from-moduli' reads; with --grid, the moduli grid (HDF5)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _run_grid(args, pk):
    import numpy as np

    from powderwaves.cli import emit_json
    from dem.fields import compute_fields, spread, window_means, write_grid

    f = compute_fields(pk, args.grid, overlap=args.overlap, geometric=args.geometric, lever=args.lever,
                       with_omega0=not args.no_omega0, omega0_duration=args.omega0_duration)
    if args.out:
        write_grid(args.out, f, source=str(args.packing))
    meta = f["meta"]
    names = ["Cxxxx", "Cyyyy", "Cxxyy", "Cxyxy", "C11", "G", "anisotropy", "alpha", "alpha_affine", "rho", "J"]
    if "alpha_omega0" in f:
        names.append("alpha_omega0")
    stats = {k: spread(f[k], meta["stride"]) for k in names}
    means = window_means(f)
    s = meta["sample"]
    C = np.array(s["C_tensor"])
    dev = float(np.abs(means["C_tensor"] - C).max() / np.abs(C).max())
    out = {"grid": meta, "stats": stats, "mean_deviation_tensor": dev,
           "mean_deviation_alpha": abs(means["alpha"] / s["alpha"] - 1), "out": args.out,
           "source": str(args.packing)}
    if args.json:
        emit_json(out)
    else:
        print(f"{args.packing}: {meta['n_windows'][0]} x {meta['n_windows'][1]} windows of "
              f"{meta['width'][0]:.3g} x {meta['width'][1]:.3g} d_max (overlap: {meta['overlap']})")
        print(f"  window means vs the sample: tensor {dev:.2g}, alpha (harmonic) {out['mean_deviation_alpha']:.2g} (relative)")
        for k, v in stats.items():
            print(f"  {k:13s} mean={v['mean']:.4g} std/mean={v['std_over_mean']:.3g} "
                  f"corr length x={v['corr_length_x']:.3g} y={v['corr_length_y']:.3g} [d_max]")
    return 0


def run(args):
    from powderwaves.cli import emit_json
    from powderwaves.errors import positive
    from powderwaves.moduli import ModuliRecord
    from dem.io import read_packing
    from dem.moduli import compute_moduli

    positive("--omega0-duration", args.omega0_duration)
    from powderwaves.files import check_out
    from powderwaves.errors import InputError
    from powderwaves.inputs import expect

    if args.grid is not None:
        positive("--grid", args.grid)
    elif args.overlap:
        raise InputError("--overlap needs --grid W")
    check_out(args.out)
    expect(args.packing, "packing")
    pk = read_packing(args.packing, rung=args.rung)
    if args.grid is not None:
        return _run_grid(args, pk)
    r = compute_moduli(pk, geometric=args.geometric, omega0_duration=args.omega0_duration,
                       with_omega0=not args.no_omega0, lever=args.lever)
    r["source"] = str(args.packing)
    if args.out:
        ModuliRecord.from_moduli(r, pk.lengths, source=str(args.packing)).write(args.out)
    if args.json:
        emit_json(r)
    else:
        print(f"{args.packing}: N={r['n_grains']} z={r['z']:.3f} phi={r['phi']:.4f} "
              f"rattlers={r['n_rattlers']} removed={r['n_removed']} floppy(backbone)={r['n_floppy_backbone']}")
        print(f"  C11={r['C11']:.4g} C22={r['C22']:.4g} C12={r['C12']:.4g} G={r['G']:.4g} B={r['B']:.4g} "
              f"anisotropy={r['anisotropy']:.3g} [K_N]")
        print(f"  alpha={r['alpha']:.4g} alpha_affine={r['alpha_affine']:.4g} [K_N]  rho={r['rho']:.4g} J={r['J']:.4g}")
        print(f"  omega0={r.get('omega0', float('nan')):.4g} sqrt(4alpha/J)={r['omega0_from_alpha']:.4g} "
              f"sqrt(4alpha_aff/J)={r['omega0_from_alpha_affine']:.4g} [omega*]  Cp={r['Cp']:.4g} Cs={r['Cs']:.4g} [d_max omega*]")
    return 0
