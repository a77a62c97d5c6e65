"""``python -m dem dispersion PACK.h5 --out DIR``: the spectral functions S_L, S_T, S_R(k, ω) of a
packing's linear network (:mod:`dem.dispersion`) into DIR/dispersion.json; ``python -m compare
dispersion`` computes the same and draws it, with the continuum's branches."""
from __future__ import annotations


def add_arguments(p, draws: bool = False):
    """The options of ``dem dispersion``; ``draws``: those of ``compare dispersion``, which also
    draws the map with the continuum's branches (``--omega-plot``, and the figures in --out)."""
    p.add_argument("packing", help="packing HDF5 file (dem pack)")
    p.add_argument("--direction", choices=("x", "y"), default="x", help="wave vector direction (default x)")
    p.add_argument("--kmax", type=float, default=2.0, help="largest wave number [1/d_max] (default 2)")
    p.add_argument("--method", choices=("modes", "time"), default="modes",
                   help="modes: eigenmodes projected on plane waves; time: standing waves integrated in time")
    p.add_argument("--broadening", type=float, default=0.02,
                   help="Lorentzian half width eta_k = broadening * k [d_max omega*] (default 0.02)")
    p.add_argument("--network", choices=("contacts", "backbone"), default="contacts",
                   help="grains with a contact (default) or the peeled backbone only")
    p.add_argument("--omega-window", type=float, default=None,
                   help="modes method above 3000 grains: eigenpairs up to this omega [omega*] (default 1.6 c k_max)")
    p.add_argument("--moduli", help="moduli record (dem moduli --out) or the dem moduli --json line: "
                                    + ("draw the reduced Cosserat branches, compare phase velocities with C_p, C_s"
                                       if draws else "compare the phase velocities with its C_p, C_s (departure_5pct)"))
    if draws:
        p.add_argument("--omega-plot", type=float, default=None, help="top of the map's omega axis [omega*] (default: all)")
    p.add_argument("--out", required=True, help="output folder: dispersion.json" + (", dispersion_map.png/.pdf" if draws else "")
                   + " (created if missing; its parent must exist)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _velocities(path) -> tuple[float, float]:
    """(C_p, C_s) [d_max ω*] of a moduli record or of the ``dem moduli --json`` line."""
    from powderwaves.errors import InputError
    from powderwaves.moduli import read_moduli

    rec = read_moduli(path)
    c = (rec.Cp, rec.Cs) if hasattr(rec, "Cp") else (rec.get("Cp"), rec.get("Cs"))
    if not all(isinstance(v, (int, float)) and v > 0 for v in c):
        raise InputError(f"--moduli {path}: no positive Cp, Cs")
    return float(c[0]), float(c[1])


def run(args):
    import os

    from dem.dispersion import POLS, Dispersion
    from dem.io import read_packing
    from powderwaves.cli import emit_json
    from powderwaves.files import check_out, make_folder, write_json
    from powderwaves.inputs import expect

    check_out(args.out, folder=True)
    expect(args.packing, "packing")
    speeds = None
    if args.moduli:
        expect(args.moduli, "moduli-json", option="--moduli")
        speeds = _velocities(args.moduli)
    d = Dispersion(direction=args.direction, kmax=args.kmax, method=args.method, broadening=args.broadening,
                   network=args.network, omega_window=args.omega_window).compute(read_packing(args.packing))
    res = d.as_dict()
    res["packing"] = os.path.abspath(args.packing)
    if speeds is not None:
        res["departure_5pct"] = d.departure(*speeds, 0.05)
    make_folder(args.out)
    path = write_json(args.out, "dispersion.json", res)
    summary = {"k": d.k.tolist(), **{p: {"omega": d.omega[p].tolist(), "width": d.width[p].tolist(),
                                          "velocity": d.velocity[p].tolist()} for p in POLS},
               "method": d.method, "direction": d.direction, "wall_time": d.wall_time, "out": path,
               "omega0_shoulder": res.get("omega0_shoulder"), "departure_5pct": res.get("departure_5pct")}
    if args.json:
        emit_json(summary)
    else:
        for i, k in enumerate(d.k):
            print(f"k={k:.4g}  " + "  ".join(f"{p}: {d.omega[p][i]:.4g}±{d.width[p][i]:.2g}" for p in POLS))
        print(f"wrote {path}")
    return 0
