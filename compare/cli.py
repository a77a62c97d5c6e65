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
    _add_fit_contrast(sub)
    _add_study_arguments(sub.add_parser("study", help="a whole study from a scene: packing, moduli, DEM waves, continuum, "
                                           "dispersion, report (cached; a rerun reuses what is done)"))
    return p


def _add_dispersion(sub) -> None:
    d = sub.add_parser("dispersion", help="spectral functions S_L, S_T, S_R(k, omega) of a packing's linear network")
    # the same options as ``dem dispersion`` (one definition), with the figure's
    from dem.commands.dispersion import add_arguments

    add_arguments(d, draws=True)


def _dispersion(args) -> int:
    import os

    from dem.io import read_packing
    from powderwaves.cli import emit_json
    from powderwaves.files import check_out, make_folder, write_json
    from powderwaves.inputs import expect
    from powderwaves.style import figure_style, save_formats

    from .dispersion import POLS, Dispersion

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
    make_folder(args.out)
    write_json(args.out, "dispersion.json", res)
    figs = []
    with figure_style():
        ax = d.plot(material=mat, omega_lim=args.omega_plot)
        figs += save_formats(ax[0].figure, args.out, "dispersion_map")
        if d.method == "modes":
            ax = d.plot_dos()
            figs += save_formats(ax.figure, args.out, "dispersion_dos")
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


def _add_fit_contrast(sub):
    f = sub.add_parser("fit", help="fit the reduced Cosserat medium (alpha, J, beta) to DEM dispersions")
    f.add_argument("dispersions", nargs="+", help="dispersion JSON files (compare dispersion --json), one per sample")
    f.add_argument("--moduli", required=True, help="moduli JSON of the packing (dem moduli --json / --out)")
    f.add_argument("--free", default="alpha,J,beta", help="fitted parameters among C11,G,alpha,J,beta,gamma "
                   "(default alpha,J,beta; the others held at the moduli's values)")
    f.add_argument("--branches", default="L,T,R", help="DEM branches fitted (default L,T,R)")
    f.add_argument("--floor", type=float, default=0.01, help="relative floor of the weights' sigma (default 0.01)")
    f.add_argument("--kmax", type=float, default=None, help="fit only k <= KMAX [1/d_max]")
    f.add_argument("--n-boot", type=int, default=200, help="bootstrap refits (default 200, 0 = none)")
    f.add_argument("--seed", type=int, default=0, help="bootstrap random seed (default 0)")
    f.add_argument("--waves", default=None, help="DEM waves HDF5: also fit alpha to its wave observables "
                   "(compare.fit_waves; J, C11, G from the moduli)")
    f.add_argument("--waves-pol", default="S", help="polarizations of that fit (default S: with beta = 0 the "
                   "continuum's P wave does not depend on alpha)")
    f.add_argument("--out", required=True, help="output folder (fit.json, fit.png, fit.pdf; created if missing, its parent must exist)")
    f.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    c = sub.add_parser("contrast", help="DEM waves against the classical, cosserat-static, cosserat-omega0 and cosserat-fit continua")
    c.add_argument("waves", help="DEM waves HDF5 (dem waves)")
    c.add_argument("--moduli", required=True, help="moduli JSON of the packing (dem moduli --json / --out)")
    c.add_argument("--fit", default=None, help="fit.json of compare fit (adds the fitted medium)")
    c.add_argument("--thresholds", default="0.01,0.02,0.05,0.1,0.3,0.5",
                   help="arrival thresholds, fractions of the drive amplitude (default 0.01,0.02,0.05,0.1,0.3,0.5)")
    c.add_argument("--width", type=float, default=10.0, help="near-wall width [d_max] (default 10)")
    c.add_argument("--field", action="append", default=[], metavar="W=GRID",
                   help="add the field medium cosserat-field-wW on the moduli grid GRID (dem moduli PACK --grid W "
                        "--out GRID), solved in 2D on the packing's sample; repeatable")
    c.add_argument("--out", required=True, help="output folder (contrast.json, figures PNG + PDF; created if missing, its parent must exist)")
    c.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _fit(args) -> int:
    from powderwaves.cli import emit_json
    from powderwaves.files import check_out, make_folder, write_json
    from powderwaves.inputs import expect
    from powderwaves.style import figure_style, save_formats

    from .fit import CosseratFit

    check_out(args.out, folder=True)
    for f in args.dispersions:
        expect(f, "dispersion-json")
    expect(args.moduli, "moduli-json", option="--moduli")
    if args.waves:
        expect(args.waves, "waves", option="--waves")
    fit = CosseratFit(free=[s.strip() for s in args.free.split(",") if s.strip()],
                      branches=[s.strip().upper() for s in args.branches.split(",") if s.strip()],
                      floor=args.floor, n_boot=args.n_boot, seed=args.seed, kmax=args.kmax)
    fit.compute(list(args.dispersions), args.moduli)
    make_folder(args.out)
    figs = []
    with figure_style() as plt:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        fit.plot(ax)
        figs += save_formats(fig, args.out, "fit")
        plt.close(fig)
    out = fit.as_dict()
    if args.waves:
        from .fit_waves import WaveObservableFit

        wf = WaveObservableFit(polarizations=[s.strip() for s in args.waves_pol.split(",") if s.strip()])
        wf.compute(args.waves, args.moduli)
        out["wave_observables"] = wf.as_dict()
        with figure_style() as plt:
            fig, ax = plt.subplots(figsize=(4.5, 3.5))
            wf.plot(ax)
            figs += save_formats(fig, args.out, "fit_waves")
            plt.close(fig)
    out.update(dispersions=list(args.dispersions), moduli=args.moduli, figures=figs)
    path = write_json(args.out, "fit.json", out)
    out["out"] = path
    if args.json:
        emit_json(out)
    else:
        for q in fit.free:
            print(f"{q} = {fit.params[q]:.5g} +- {fit.stderr[q]:.2g} (bootstrap "
                  f"{fit.bootstrap.get('std', {}).get(q, float('nan')):.2g})")
        if "wave_observables" in out:
            print(f"alpha from the wave observables = {out['wave_observables']['alpha']:.4g}")
        if not fit.success:
            print("warning: the least-squares fit did not converge (a degenerate direction? see stderr)")
        print(f"chi2_red = {fit.chi2_red:.3g} ({fit.n_points} points); wrote {path}")
    return 0


def _contrast(args) -> int:
    from powderwaves.cli import emit_json
    from powderwaves.files import check_out, make_folder, write_json
    from powderwaves.errors import float_list
    from powderwaves.inputs import expect

    from .contrast import Contrast

    check_out(args.out, folder=True)
    expect(args.waves, "waves")
    expect(args.moduli, "moduli-json", option="--moduli")
    if args.fit:
        expect(args.fit, "text", option="--fit")
    from powderwaves.errors import InputError

    grids = {}
    for f in args.field:
        w, sep, g = f.partition("=")
        try:
            wv = float(w)
        except ValueError:
            wv = float("nan")
        if not sep or not g or not wv > 0:
            raise InputError(f"--field must be W=GRID with a positive window width W [d_max], got {f!r}")
        expect(g, "moduli-grid", option="--field")
        grids[wv] = g
    con = Contrast(thresholds=float_list(args.thresholds, "--thresholds"), width=args.width)
    con.compute(args.waves, args.moduli, fit=args.fit, grids=grids)
    make_folder(args.out)
    figs = con.save_figures(args.out)
    out = con.as_dict()
    out.update(waves=args.waves, moduli=args.moduli, fit=args.fit, figures=figs)
    path = write_json(args.out, "contrast.json", out)
    out["out"] = path
    if args.json:
        emit_json(out)
    else:
        print(con.table_text())
        print(f"wrote {path}")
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
    from powderwaves.cli import emit_json
    from powderwaves.files import check_out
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


# ------------------------------------------------------------------------- compare study
def _add_study_arguments(p) -> None:
    from .scene import MODELS

    p.add_argument("scene", help="study scene (TOML: [contact] [sizes] [assembly] of dem.params, [experiment], "
                                 "[continuum], [observables], [dispersion], [fit], [contrast], [moduli], [study], [report])")
    p.add_argument("--out", required=True, help="study folder: report.html, results.json, figures/, cache/ "
                                                "(created if missing; its parent must exist)")
    p.add_argument("--json", action="store_true", help="print one JSON object (stages, cache hits) as the last line")
    p.add_argument("--dry-run", action="store_true", help="print the stages and their cache hits/misses, run nothing")
    p.add_argument("--force-model", choices=MODELS, default=None, help="run only this continuum model")
    p.add_argument("--n", type=int, default=None, help="override [assembly] n (grains per sample)")
    p.add_argument("--seeds", default=None, help="override [experiment] samples (comma-separated seeds)")
    p.add_argument("--omega", default=None, help="override [experiment] omegas (comma-separated) [omega*]")
    p.add_argument("--polarization", default=None, help="override [experiment] polarizations (P, S or P,S)")
    p.add_argument("--dim", type=int, choices=(1, 2), default=None, help="override [continuum] dim")
    p.add_argument("--accept-unconverged", action="store_true",
                   help="use packings that ended unconverged at the step cap (warned; [study] accept_unconverged)")
    sweep = _sweep_module()
    if sweep is not None:
        sweep.add_arguments(p)


def _sweep_module():
    """compare.sweep (the sweep items on dask.distributed), where this version has it."""
    try:
        from . import sweep
    except ImportError:
        return None
    return sweep


def _runner(args):
    """The sweep runner of the command line: compare.sweep's with its options, else serial."""
    sweep = _sweep_module()
    if sweep is None:
        return None
    opts = {k: v for k, v in sweep.options(args).items() if v is not None}
    if not opts:
        return None
    import functools

    return functools.partial(sweep.run_items, **opts)


def _run_study(args) -> int:
    import os
    import sys

    from powderwaves.cli import emit_json, interrupt_hint
    from powderwaves.files import check_out

    from .scene import load_scene, overrides_from_args
    from .study import run_study

    check_out(args.out, folder=True)
    scene = load_scene(args.scene, overrides_from_args(args))
    import shlex

    cmd = "python -m compare " + shlex.join(sys.argv[1:])
    interrupt_hint(f"finished stages and sweep items are kept in {os.path.join(args.out, 'cache')}; "
                   f"resume with: {cmd}")
    res = run_study(scene, args.out, runner=_runner(args), dry_run=args.dry_run)
    if args.json:
        emit_json(res)
    else:
        for s, v in res["stages"].items():
            t = f"  {v['seconds']:.1f} s" if "seconds" in v else ""
            print(f"{s:<11} {v['entries']:>4} entries  {v['hits']:>4} cached  {v['misses']:>4} to compute{t}")
        if not args.dry_run:
            print(f"wrote {res['report']} and {res['results']}")
    return 0


def _study(args) -> int:
    return _run_study(args)


COMMANDS = {"observables": _observables, "plot-waves": _plot_waves, "dispersion": _dispersion, "fit": _fit,
            "contrast": _contrast, "study": _study}


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return COMMANDS[args.command](args)
