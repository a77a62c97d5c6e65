"""``python -m dem import FILE --format lammps-data --out FILE.h5``."""
from __future__ import annotations


def add_arguments(p):
    from dem.params import add_arguments as add_param_options

    p.add_argument("file", help="LAMMPS data file (atom_style sphere)")
    p.add_argument("--format", default="lammps-data", choices=["lammps-data"], help="input format")
    p.add_argument("--out", required=True, help="output packing file (HDF5)")
    add_param_options(p, ("contact",))  # the contact law (dem.params.ContactParams)
    p.add_argument("--json", action="store_true", help="print a JSON summary as the last line")


def run(args):
    import os

    from powderwaves.cli import emit_json

    from powderwaves.errors import InputError
    from dem.io import write_packing
    from dem.lammps import read_lammps_data
    from dem import measure
    from dem.params import given_options

    if not os.path.exists(args.file):
        raise InputError(f"file not found: {args.file}")
    from powderwaves.files import check_out
    from powderwaves.inputs import expect

    check_out(args.out)
    expect(args.file, "text", name="a LAMMPS data file", made_by="text, atom_style sphere")
    params = given_options(args, ("contact",))["contact"]
    pk = read_lammps_data(args.file, params)
    summary = measure.summary(pk)
    pk.pressure = summary["pressure"]
    write_packing(args.out, pk)
    if args.json:
        emit_json(summary)
    else:
        print(f"{args.out}: {pk.n} grains, {pk.n_contacts} contacts, phi={pk.phi:.4f}, z={pk.z:.3f}")
    return 0
