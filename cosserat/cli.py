"""``python -m cosserat``: reduced Cosserat continuum — dispersion, wall-driven waves, plots.

Subcommands (heavy imports happen inside each ``run_*`` so ``--help`` is instant):

* ``dispersion``: analytic or finite-element (Bloch) branches ω(k), cut-off, band gap,
  complex k in the gap;
* ``waves``: the seed's wall-driven experiment (1D or 2D), written in the shared waves
  HDF5 layout, JSON measured with :func:`powderwaves.observables.summarize`; from a moduli
  record (``--from-moduli``, :mod:`powderwaves.moduli`) on the sample of the packing;
* ``plot``: dispersion curves with the band gap shaded (PNG).
"""
from __future__ import annotations

import argparse

from powderwaves.cli import plain

DOC = __doc__


def _material_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("material (reduced units: moduli in K_N, rho in m/d_max^2, J in m)")
    g.add_argument("--from-moduli", metavar="MODULI.json",
                   help="moduli record of a packing ('python -m dem moduli PACK.h5 --out MODULI.json'; "
                        "the last line of 'dem moduli --json' is read too, without the sample size)")
    g.add_argument("--C11", type=float, help="longitudinal modulus lambda + 2 mu [K_N]")
    g.add_argument("--G", type=float, help="shear modulus mu [K_N]")
    g.add_argument("--alpha", type=float, help="Cosserat couple modulus [K_N] (m = 4 alpha theta)")
    g.add_argument("--rho", type=float, help="areal mass density [m/d_max^2]")
    g.add_argument("--J", type=float, help="areal rotational inertia density [m]")
    g.add_argument("--beta", type=float, default=None, help="volumetric-rotational coupling [K_N] (default 0)")
    g.add_argument("--gamma", type=float, default=None, help="couple-stress modulus [K_N d_max^2] (default 0)")


def material_from_args(args):
    """The material of the command line (the record, if any, with --C11 ... overriding)."""
    return moduli_from_args(args)[0]


def moduli_from_args(args):
    """(Material, the moduli record of --from-moduli or None). A plain ``dem moduli --json``
    object gives the material but no record (it has no sample size)."""
    from powderwaves.errors import InputError
    from powderwaves.moduli import ModuliRecord, read_moduli

    from .material import make_material, material_from_record

    over = {k: getattr(args, k) for k in ("C11", "G", "alpha", "rho", "J", "beta", "gamma")}
    if args.from_moduli:
        from powderwaves.inputs import expect

        expect(args.from_moduli, "moduli-json", option="--from-moduli")
        src = read_moduli(args.from_moduli)
        mat = material_from_record(src, args.from_moduli, **over)
        return mat, (src if isinstance(src, ModuliRecord) else None)
    missing = [k for k in ("C11", "G", "alpha", "rho", "J") if over[k] is None]
    if missing:
        raise InputError(f"give --from-moduli MODULI.json or all of --C11 --G --alpha --rho --J "
                         f"(missing: {', '.join('--' + m for m in missing)})")
    return make_material(**{k: (0.0 if v is None else v) for k, v in over.items()}), None


# ---------------------------------------------------------------------------------------
def add_dispersion(p):
    _material_args(p)
    p.add_argument("--k", help="wavenumbers K[,K...] [1/d_max] (default: 200 points up to --kmax)")
    p.add_argument("--kmax", type=float, default=None, help="largest k of the default grid [1/d_max] (default 3 omega0/Cs)")
    p.add_argument("--n", type=int, default=200, help="points of the default k grid (default 200)")
    p.add_argument("--omega", help="frequencies W[,W...] [omega*]: also report complex k (decay length in the gap)")
    p.add_argument("--method", choices=["analytic", "fem"], default="analytic",
                   help="analytic plane-wave branches, or finite-element Bloch modes of a periodic cell (default analytic)")
    p.add_argument("--elements", type=float, default=20.0,
                   help="fem: elements per wavelength 2 pi/k (default 20); ignored with --h")
    p.add_argument("--h", type=float, default=None, help="fem: fixed element size [d_max]")
    p.add_argument("--order", type=int, choices=[1, 2], default=2, help="fem: Lagrange order of u (default 2)")
    p.add_argument("--mass", choices=["consistent", "lumped"], default="consistent",
                   help="fem: consistent or lumped (diagonal) mass matrix (default consistent)")
    p.add_argument("--theta", choices=["auto", "dg", "cg"], default="auto",
                   help="fem: theta element (auto: discontinuous P(order-1); cg if gamma > 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _k_grid(args, mat):
    import numpy as np

    from powderwaves.errors import InputError, float_list

    if args.k:
        k = np.array(float_list(args.k, "--k"))
        if np.any(k < 0) or not np.all(np.isfinite(k)):
            raise InputError("--k: wavenumbers must be finite and non-negative")
        return k
    if args.n < 2:
        raise InputError("--n must be at least 2")
    kmax = args.kmax if args.kmax is not None else 3 * mat.omega0 / mat.Cs
    if not kmax > 0:
        raise InputError("--kmax must be positive")
    return np.linspace(kmax / args.n, kmax, args.n)


def run_dispersion(args) -> int:
    import time

    import numpy as np

    from powderwaves import units
    from powderwaves.cli import emit_json
    from powderwaves.errors import InputError, float_list

    from . import dispersion as an

    mat = material_from_args(args)
    k = _k_grid(args, mat)
    t0 = time.perf_counter()
    if args.method == "analytic":
        br = an.branches(mat, k)
        info = {}
    else:
        from .fem1d import bloch_dispersion

        if args.elements <= 0 or (args.h is not None and args.h <= 0):
            raise InputError("--elements and --h must be positive")
        if np.any(k == 0):
            raise InputError("--k: the fem method needs k > 0")
        try:
            br = bloch_dispersion(mat, k, order=args.order, elements_per_wavelength=args.elements, h=args.h,
                                  theta=args.theta, mass=args.mass)
        except ValueError as e:
            raise InputError(str(e))
        ref = an.branches(mat, k)
        info = {"order": args.order, "mass": args.mass, "theta": args.theta, "elements_per_wavelength":
                None if args.h else args.elements, "h": args.h,
                "max_rel_error": {b: float(np.max(np.abs(br[b] / ref[b] - 1))) for b in an.BRANCHES}}
    wall = time.perf_counter() - t0
    out = an.summary(mat)
    out.update(method=args.method, material=mat.to_dict(), k=k.tolist(),
               **{b: np.asarray(br[b]).tolist() for b in an.BRANCHES}, wall_s=wall, **info)
    out["phase_velocity"] = {b: (np.asarray(br[b]) / k).tolist() for b in an.BRANCHES}
    if args.method == "analytic":
        vg = an.group_velocities(mat, k)["sorted"]
        out["group_velocity_sorted"] = vg.T.tolist()
    if args.omega:
        ws = float_list(args.omega, "--omega")
        rows = []
        for w in ws:
            if not w > 0:
                raise InputError("--omega: frequencies must be positive")
            ks = an.wavenumbers(mat, w)
            kap = an.decay_rate(mat, w)
            rows.append({"omega": w, "k": [[float(z.real), float(z.imag)] for z in ks],
                         "decay_rate": kap, "decay_length": (1 / kap) if kap > 0 else None,
                         "in_gap": bool(out["band_gap"] and out["band_gap"][0] < w < out["band_gap"][1])})
        out["wavenumbers"] = rows
    out["units"] = dict(units.DISPERSION)
    if args.json:
        emit_json(out)
    else:
        gap = out["band_gap"]
        print(f"omega0 = {out['omega0']:.5g} omega*   band gap = {gap}   Cp = {out['Cp']:.5g}  Cs = {out['Cs']:.5g}"
              "  [d_max omega*]")
        print(f"{'k':>10} {'L':>12} {'T_acoustic':>12} {'T_optical':>12}")
        for i in range(len(k)):
            print(f"{k[i]:10.5g} {out['L'][i]:12.6g} {out['T_acoustic'][i]:12.6g} {out['T_optical'][i]:12.6g}")
        for r in out.get("wavenumbers", []):
            print(f"omega = {r['omega']:.5g}: k = {r['k']}  decay length = {r['decay_length']}")
    return 0


# ---------------------------------------------------------------------------------------
def add_waves(p):
    _material_args(p)
    p.add_argument("--polarization", choices=["P", "S", "p", "s"], required=True,
                   help="drive along x (P) or y (S)")
    p.add_argument("--omega", required=True, help="drive frequencies W[,W...] [omega*]")
    p.add_argument("--length", type=float, default=None,
                   help="sample length L between the driven and the fixed wall [d_max] (default: from the "
                        "--from-moduli record, L_x - 2 wall width; without a record the seed's 6300-grain "
                        "sample, cosserat.material.seed_sample_size, rounded: 85)")
    p.add_argument("--height", type=float, default=None,
                   help="sample height [d_max] (default: the record's L_y, else the seed sample's 42.5); "
                        "1D energies are per sample")
    p.add_argument("--wall-width", type=float, default=2.0,
                   help="width of each wall strip of the DEM sample that the record describes [d_max] "
                        "(default 2, as 'dem waves --wall-width'); only sizes the sample from a record")
    p.add_argument("--dim", type=int, choices=[1, 2], default=1,
                   help="1: fields uniform across the height (default); 2: a 2D sample of the given height")
    p.add_argument("--order", type=int, choices=[1, 2], default=1,
                   help="Lagrange order of u (default 1: P2 meets the dispersion accuracy with a quarter of the "
                        "elements per wavelength, but the drive's front (its velocity jump) sets the arrival "
                        "error, and there P1 is cheaper; docs/cosserat.md)")
    p.add_argument("--elements-per-slice", type=int, default=None,
                   help="elements per d_max along x (default: from the shortest wavelength the drive carries, "
                        "cosserat.waves.default_resolution, with --accuracy and --energy-fraction)")
    p.add_argument("--accuracy", type=float, default=0.01,
                   help="largest relative error of the FE dispersion (lumped mass) against the analytic one at "
                        "the shortest wavelength of the drive's band; sets the elements per wavelength (default 0.01)")
    p.add_argument("--energy-fraction", type=float, default=0.9,
                   help="the drive's band holds this fraction of the energy it radiates (default 0.9: up to "
                        "2.42 omega for the one-period drive)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="multiply the sample's length and height by this factor (10: a sample of 100x the "
                        "area, beyond the DEM's reach) (default 1)")
    p.add_argument("--threads", type=int, default=None, help="numba threads of the explicit stepping (default: all)")
    p.add_argument("--ny", type=int, default=None,
                   help="2D: elements along y (default: square on a --moduli-grid, 1 d_max high on a uniform medium)")
    p.add_argument("--mesh", choices=["tri", "quad"], default="tri", help="2D element shape")
    p.add_argument("--moduli-grid", default=None,
                   help="2D: HDF5/NPZ with x, y and C11, G, alpha, rho, J on the grid (nx, ny) [space-varying]; "
                        "or 'dem moduli PACK --grid W' (anisotropic, per element; its x moved by -wall width)")
    p.add_argument("--scheme", choices=["explicit", "newmark"], default="explicit",
                   help="explicit central differences (lumped mass, CFL-limited step) or implicit "
                        "average-acceleration Newmark (unconditionally stable) (default explicit)")
    p.add_argument("--dt", type=float, default=None, help="time step [t0] (default 0.9 of the CFL limit)")
    p.add_argument("--force", "--force-dt", dest="force", action="store_true",
                   help="run an explicit step above the CFL limit anyway (a blow-up is then reported, exit 2)")
    p.add_argument("--t-end", type=float, default=None, help="duration [t0] (default max(L/C, 1.25 x 2pi/omega), C = static C_p for P, C_s for S: powderwaves.drive.run_length)")
    p.add_argument("--dt-out", type=float, default=None, help="recording interval [t0] (default min(0.5, drive period/40), at most 4000 records)")
    p.add_argument("--amplitude", type=float, default=1e-6,
                   help="drive amplitude A [d_max] (default 1e-6, as the DEM's; the model is linear)")
    p.add_argument("--near-wall", type=float, default=10.0,
                   help="near-wall width for the energy fraction [d_max] (default 10)")
    p.add_argument("--out", required=True, help="output waves HDF5")
    p.add_argument("--xdmf", default=None, help="2D: also export fields to this XDMF file (ParaView)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _checked_run_options(args) -> float:
    """Refuse a bad option of ``cosserat waves``' runs before any work (one line each); the
    drive amplitude [d_max]."""
    from powderwaves.errors import InputError, positive

    amp = positive("--amplitude", args.amplitude)
    if args.dt is not None:
        positive("--dt", args.dt)
    if args.t_end is not None:
        positive("--t-end", args.t_end)
    if args.elements_per_slice is not None and args.elements_per_slice < 1:
        raise InputError("--elements-per-slice must be >= 1")
    if args.dt_out is not None:
        positive("--dt-out", args.dt_out)
    positive("--near-wall", args.near_wall)
    if args.ny is not None and args.ny < 1:
        raise InputError("--ny must be >= 1")
    if args.dim == 1 and (args.moduli_grid or args.xdmf):
        raise InputError("--moduli-grid and --xdmf need --dim 2")
    return amp


def _waves_sample(args):
    """(material, record, ω list, wall width, length, height, what sized it, scale) of a waves
    command, every option checked (one-line InputError)."""
    from powderwaves.errors import InputError, float_list, positive

    from .waves import sample_size

    mat, record = moduli_from_args(args)
    omegas = [positive("--omega", w) for w in float_list(args.omega, "--omega")]
    wall_width = positive("--wall-width", args.wall_width)
    length, height, sized_by = sample_size(record, args.length, args.height, wall_width)
    scale = positive("--scale", args.scale)
    if scale != 1:
        length, height, sized_by = length * scale, height * scale, f"{sized_by} x {scale:g}"
    if not 0 < args.accuracy < 1:
        raise InputError("--accuracy must lie in (0, 1)")
    if not 0 < args.energy_fraction < 1:
        raise InputError("--energy-fraction must lie in (0, 1)")
    if args.threads is not None:
        import numba

        if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
            raise InputError(f"--threads must lie in [1, {numba.config.NUMBA_NUM_THREADS}]")
        numba.set_num_threads(args.threads)
    if args.from_moduli and record is None and args.length is None:
        import sys

        print(f"note: {args.from_moduli} is not a moduli record (no sample size): the sample is the seed's; "
              "'python -m dem moduli PACK.h5 --out MODULI.json' writes one", file=sys.stderr)
    return mat, record, omegas, wall_width, length, height, sized_by, scale


def _waves_one(args, mat, length, height, w, wall_width, pol, amp, several):
    """One frequency of a waves command: build the model, run it, export XDMF → (model, run, info)."""
    from powderwaves.errors import InputError

    from .waves import build_model, run_waves as _run

    grid = None
    if args.dim == 2 and args.moduli_grid:
        from .fem2d import load_moduli_grid

        grid = load_moduli_grid(args.moduli_grid, wall_width)
    model = build_model(mat, length, height, w, dim=args.dim, order=args.order, n_per_slice=args.elements_per_slice,
                        ny=args.ny, grid=grid, shape=args.mesh if args.dim == 2 else None, accuracy=args.accuracy,
                        fraction=args.energy_fraction, polarization=pol)
    frames = model.xdmf_collector() if args.dim == 2 and args.xdmf else None
    run, info = _run(model, pol, w, amplitude=amp, scheme=args.scheme, dt=args.dt, t_end=args.t_end,
                     dt_out=args.dt_out, force=args.force, frames=frames)
    if info["blew_up"]:
        raise InputError(f"unstable explicit run at omega={w:g}: blew up at t = {info['blowup_time']:.4g} t0 "
                         f"(dt = {info['dt']:.6g} > dt_crit = {info['dt_crit'] or info['dt_crit_bound']:.6g} t0)")
    if frames is not None:
        base, ext = (args.xdmf.rsplit(".", 1) + ["xdmf"])[:2]
        path = args.xdmf if not several else f"{base}_omega{w:g}.{ext}"
        model.write_xdmf(path, frames)
        info["xdmf"] = path
    info["mesh"] = model.describe()
    return model, run, info


def run_waves(args) -> int:
    import time

    from powderwaves.cli import emit_json
    from powderwaves.files import check_out
    from powderwaves.inputs import expect
    from powderwaves.observables import summarize
    from powderwaves.progress import progress_iter
    from powderwaves.wavefile import write_waves

    check_out(args.out)
    check_out(args.xdmf, option="--xdmf")
    if args.moduli_grid:
        expect(args.moduli_grid, "moduli-grid", option="--moduli-grid")
    mat, record, omegas, wall_width, length, height, sized_by, scale = _waves_sample(args)
    amp = _checked_run_options(args)
    pol = args.polarization.upper()
    runs, results, infos = [], [], []
    t0 = time.perf_counter()
    for w in progress_iter(omegas, desc=f"cosserat waves {pol} omega"):
        model, run, info = _waves_one(args, mat, length, height, w, wall_width, pol, amp, len(omegas) > 1)
        runs.append(run)
        infos.append(info)
        res = summarize(run, width=args.near_wall)
        res["solver"] = {k: v for k, v in info.items() if k != "mesh"}
        res["mesh"] = info["mesh"]
        res["max_rss_mb"] = _max_rss_mb()
        results.append(res)
    config = {"command": "cosserat waves", "material": mat.to_dict(), "polarization": pol, "omega": omegas,
              "length": length, "height": height, "dim": args.dim, "order": args.order, "scheme": args.scheme,
              "dt": args.dt, "t_end": args.t_end, "amplitude": amp, "mesh": [i["mesh"] for i in infos],
              "moduli_grid": args.moduli_grid, "from_moduli": args.from_moduli, "sample_size_from": sized_by,
              "wall_width": wall_width if record is not None and args.length is None else None,
              "scale": scale, "accuracy": args.accuracy, "energy_fraction": args.energy_fraction}
    model_name = f"cosserat-{args.dim}d"
    if args.dim == 2 and args.moduli_grid and model.describe().get("anisotropic"):
        model_name = "cosserat-field"  # the level of a packing's moduli fields (docs/cosserat.md)
    write_waves(args.out, runs, model=model_name, config=config, source=args.from_moduli or "")
    wall = time.perf_counter() - t0
    if args.json:
        emit_json({"model": model_name, "out": args.out, "material": mat.to_dict(), "results": results,
                   "wall_s": wall, "max_rss_mb": _max_rss_mb()})
    else:
        for r in results:
            print(f"{r['polarization']} omega={r['omega']:.4g}  tof={r['tof_velocity']:.4g}  "
                  f"energy_velocity={r['energy_velocity']:.4g}  drift={r['energy_drift']:.2e}  "
                  f"(Cp={mat.Cp:.4g}, Cs={mat.Cs:.4g})")
        print(f"wrote {args.out} in {wall:.2f} s (peak memory {_max_rss_mb():.0f} MB)")
    return 0


def _max_rss_mb() -> float:
    """Peak resident memory of this process so far [MB] (``ru_maxrss``, KiB on Linux)."""
    import resource
    import sys

    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024**2 if sys.platform == "darwin" else r / 1024


# ---------------------------------------------------------------------------------------
def add_plot(p):
    _material_args(p)
    p.add_argument("--out", default="cosserat_dispersion.png", help="PNG path (default cosserat_dispersion.png)")
    p.add_argument("--kmax", type=float, default=None, help="largest k [1/d_max] (default 3 omega0/Cs)")
    p.add_argument("--fem", action="store_true", help="overlay the FE Bloch dispersion")
    p.add_argument("--elements", type=float, default=6.0, help="fem overlay: elements per wavelength (default 6)")
    p.add_argument("--order", type=int, choices=[1, 2], default=1, help="fem overlay: order (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def run_plot(args) -> int:
    from powderwaves.cli import emit_json
    from powderwaves.errors import InputError

    from .plot import plot_dispersion

    from powderwaves.files import check_out

    check_out(args.out)
    mat = material_from_args(args)
    if args.kmax is not None and not args.kmax > 0:
        raise InputError("--kmax must be positive")
    path = plot_dispersion(mat, args.out, kmax=args.kmax, fem=args.fem, elements=args.elements, order=args.order)
    if args.json:
        emit_json({"out": path})
    else:
        print(f"wrote {path}")
    return 0


COMMANDS = {
    "dispersion": (add_dispersion, run_dispersion, "plane-wave branches, cut-off, band gap (analytic or FE Bloch)"),
    "waves": (add_waves, run_waves, "wall-driven waves (1D/2D FE), shared waves HDF5 + observables JSON"),
    "plot": (add_plot, run_plot, "dispersion curves with the band gap shaded (PNG)"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m cosserat", description=plain(DOC.splitlines()[0]))
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (add, run, help_) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        add(sp)
        sp.set_defaults(_run=run)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args._run(args) or 0
