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
    _add_dispersion(sub)
    from .study import add_arguments as add_study

    add_study(sub.add_parser("study", help="a whole study from a scene: packing, moduli, DEM waves, continuum, "
                                           "dispersion, report (cached; a rerun reuses what is done)"))
    return p


def _add_dispersion(sub) -> None:
    d = sub.add_parser("dispersion", help="spectral functions S_L, S_T, S_R(k, omega) of a packing's linear network")
    d.add_argument("packing", help="packing HDF5 file (dem pack)")
    d.add_argument("--direction", choices=("x", "y"), default="x", help="wave vector direction (default x)")
    d.add_argument("--kmax", type=float, default=2.0, help="largest wave number [1/d_max] (default 2)")
    d.add_argument("--method", choices=("modes", "time"), default="modes",
                   help="modes: eigenmodes projected on plane waves; time: standing waves integrated in time")
    d.add_argument("--broadening", type=float, default=0.02,
                   help="Lorentzian half width eta_k = broadening * k [d_max omega*] (default 0.02)")
    d.add_argument("--network", choices=("contacts", "backbone"), default="contacts",
                   help="grains with a contact (default) or the peeled backbone only")
    d.add_argument("--omega-window", type=float, default=None,
                   help="modes method above 3000 grains: eigenpairs up to this omega [omega*] (default 1.6 c k_max)")
    d.add_argument("--moduli", help="moduli record (dem moduli --out) or the dem moduli --json line: draw the reduced Cosserat branches, "
                                    "compare phase velocities with C_p, C_s")
    d.add_argument("--omega-plot", type=float, default=None, help="top of the map's omega axis [omega*] (default: all)")
    d.add_argument("--out", required=True, help="output folder: dispersion.json, dispersion_map.png/.pdf "
                                                "(created if missing; its parent must exist)")
    d.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _dispersion(args) -> int:
    import os

    from dem.io import read_packing
    from powderwaves.cli import dumps, emit_json, write_text_atomic
    from powderwaves.style import figure_style, savefig

    from .dispersion import POLS, Dispersion

    from powderwaves.cli import check_out
    from powderwaves.inputs import expect

    check_out(args.out, folder=True)
    expect(args.packing, "packing")
    mat = None
    if args.moduli:
        from cosserat.material import material_from_moduli

        expect(args.moduli, "moduli-json", option="--moduli")
        mat = material_from_moduli(args.moduli)
    pk = read_packing(args.packing)
    d = Dispersion(direction=args.direction, kmax=args.kmax, method=args.method,
                   broadening=args.broadening, network=args.network,
                   omega_window=args.omega_window).compute(pk)
    res = d.as_dict()
    res["packing"] = os.path.abspath(args.packing)
    if mat is not None:
        res["material"] = mat.to_dict()
        res["departure_5pct"] = d.departure(mat.Cp, mat.Cs, 0.05)
    os.makedirs(args.out, exist_ok=True)
    write_text_atomic(os.path.join(args.out, "dispersion.json"), dumps(res) + "\n")
    figs = []
    with figure_style():
        ax = d.plot(material=mat, omega_lim=args.omega_plot)
        for ext in ("png", "pdf"):
            f = os.path.join(args.out, f"dispersion_map.{ext}")
            savefig(ax[0].figure, f)
            figs.append(f)
        if d.method == "modes":
            ax = d.plot_dos()
            for ext in ("png", "pdf"):
                f = os.path.join(args.out, f"dispersion_dos.{ext}")
                savefig(ax.figure, f)
                figs.append(f)
    summary = {"k": d.k.tolist(), **{p: {"omega": d.omega[p].tolist(), "width": d.width[p].tolist(),
                                          "velocity": d.velocity[p].tolist()} for p in POLS},
               "method": d.method, "direction": d.direction, "wall_time": d.wall_time, "figures": figs,
               "omega0_shoulder": res.get("omega0_shoulder"), "departure_5pct": res.get("departure_5pct")}
    if args.json:
        emit_json(summary)
    else:
        for i, k in enumerate(d.k):
            print(f"k={k:.4g}  " + "  ".join(f"{p}: {d.omega[p][i]:.4g}±{d.width[p][i]:.2g}" for p in POLS))
    return 0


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
    from powderwaves.cli import check_out, emit_json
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


def _study(args) -> int:
    from .study import run

    return run(args)


COMMANDS = {"observables": _observables, "plot-waves": _plot_waves, "dispersion": _dispersion, "study": _study}


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return COMMANDS[args.command](args)
