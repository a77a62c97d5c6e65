"""``python -m dem moduli FILE.h5 [--out moduli.json] [--json]``: linear moduli, α, ω0 of a packing
(dem.moduli); ``--out`` writes them with the sample's size as a moduli record
(:class:`powderwaves.moduli.ModuliRecord`, read by ``cosserat … --from-moduli``)."""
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
    p.add_argument("--out", default=None,
                   help="also write the moduli record (JSON: moduli, rho, J and the cell L_x, L_y, n_grains, phi) "
                        "that 'cosserat --from-moduli' reads")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run(args):
    from powderwaves.cli import emit_json
    from powderwaves.errors import positive
    from powderwaves.moduli import ModuliRecord
    from dem.io import read_packing
    from dem.moduli import compute_moduli

    positive("--omega0-duration", args.omega0_duration)
    from powderwaves.files import check_out
    from powderwaves.inputs import expect

    check_out(args.out)
    expect(args.packing, "packing")
    pk = read_packing(args.packing, rung=args.rung)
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
