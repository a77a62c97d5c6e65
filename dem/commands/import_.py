"""``python -m dem import FILE --format lammps-data --out FILE.h5``."""
from __future__ import annotations


def add_arguments(p):
    p.add_argument("file", help="LAMMPS data file (atom_style sphere)")
    p.add_argument("--format", default="lammps-data", choices=["lammps-data"], help="input format")
    p.add_argument("--out", required=True, help="output packing file (HDF5)")
    p.add_argument("--Kn", type=float, default=1e5, help="normal stiffness [F0/d_max] (default 1e5)")
    p.add_argument("--Kt", type=float, default=None, help="tangential stiffness [F0/d_max] (default Kn)")
    p.add_argument("--mu", type=float, default=0.3, help="Coulomb friction coefficient [1] (default 0.3)")
    p.add_argument("--D0", type=float, default=0.0, help="attraction range [d_max] (default 0)")
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")


def run(args):
    import os

    from powderwaves.cli import emit_json

    from powderwaves.errors import InputError
    from dem.io import write_packing
    from dem.lammps import read_lammps_data
    from dem import measure

    if not os.path.exists(args.file):
        raise InputError(f"file not found: {args.file}")
    from powderwaves.cli import check_out
    from powderwaves.inputs import expect

    check_out(args.out)
    expect(args.file, "text", name="a LAMMPS data file", made_by="text, atom_style sphere")
    params = {"Kn": args.Kn, "Kt": args.Kt if args.Kt is not None else args.Kn, "mu": args.mu, "D0": args.D0}
    pk = read_lammps_data(args.file, params)
    summary = measure.summary(pk)
    pk.pressure = summary["pressure"]
    write_packing(args.out, pk)
    if args.json:
        emit_json(summary)
    else:
        print(f"{args.out}: {pk.n} grains, {pk.n_contacts} contacts, phi={pk.phi:.4f}, z={pk.z:.3f}")
    return 0
