"""``python -m dem waves FILE.h5 --polarization P|S --omega W[,W...] --out WAVES.h5 [--json]``."""
from __future__ import annotations


def add_arguments(p):
    p.add_argument("packing", help="packing file (HDF5)")
    p.add_argument("--polarization", required=True,
                   help="P (left wall driven along x) or S (along y); 'P,S' runs both")
    p.add_argument("--omega", required=True, help="drive frequencies [omega*], comma separated")
    p.add_argument("--out", required=True, help="output waves file (HDF5, powderwaves.wavefile layout)")
    p.add_argument("--amplitude", type=float, default=1e-6, help="drive amplitude A [d_max] (default 1e-6)")
    p.add_argument("--t-end", type=float, default=None,
                   help="run time [t0] (default: max(L_free/C, 1.25 x 2pi/omega), C = static C_p for P, C_s for S: powderwaves.drive.run_length)")
    p.add_argument("--dt", type=float, default=None, help="time step [t0] (default: safety x 2/omega_max)")
    p.add_argument("--safety", type=float, default=None, help="time step as a fraction of the stable limit 2/omega_max [1] (default 0.5)")
    p.add_argument("--force-dt", action="store_true",
                   help="accept a --dt above the stable limit (the run blows up; for tests)")
    p.add_argument("--wall-width", type=float, default=2.0, help="wall strip width [d_max] (default 2)")
    p.add_argument("--records", type=int, default=200, help="number of recorded times (default 200)")
    p.add_argument("--geometric", action="store_true", help="include the geometric (prestress) stiffness term")
    p.add_argument("--near-wall", type=float, default=10.0, help="near-wall width for the energy fraction [d_max] (default 10)")
    p.add_argument("--resume", action="store_true",
                   help="reuse the runs already in OUT.partial.h5 (written after every run) with the same settings")
    p.add_argument("--json", action="store_true", help="print one JSON object as the last line")


def _checked_sweep(args):
    """(polarizations, frequencies [ω*]) of the options, every numeric option checked."""
    import numpy as np

    from powderwaves.errors import InputError, float_list, positive

    pols = [s.strip().upper() for s in str(args.polarization).split(",") if s.strip()]
    for p in pols:
        if p not in ("P", "S"):
            raise InputError(f"unknown polarization {p!r} (use P or S)")
    omegas = float_list(args.omega, "--omega")
    for w in omegas:
        if not (np.isfinite(w) and w > 0):
            raise InputError(f"--omega must be positive, got {w}")
    positive("--amplitude", abs(args.amplitude))
    if args.t_end is not None:
        positive("--t-end", args.t_end)
    positive("--near-wall", args.near_wall)
    if args.records < 2:
        raise InputError("--records must be at least 2")
    return pols, omegas


def _summary(r, near_wall: float) -> dict:
    """The JSON entry of one run: the shared observables, the run's step data, the first-signal
    velocity and the largest coherent and incoherent rotations [rad]."""
    import numpy as np

    from powderwaves.observables import first_signal_velocity, rotation_parts, summarize

    s = summarize(r, width=near_wall)
    coh, inc = rotation_parts(r)
    s.update({k: r.extra[k] for k in ("dt", "dt_stable", "steps", "t_end", "blew_up",
                                      "shadow_energy_drift", "ns_per_grain_step")})
    s["first_signal_velocity"] = first_signal_velocity(r)
    s["rotation_coherent_max"] = float(np.max(coh)) if len(coh) else float("nan")
    s["rotation_incoherent_max"] = float(np.max(inc)) if inc is not None and len(inc) else float("nan")
    return s


def _settings(args, safety: float) -> dict:
    """What a run of the sweep depends on: a partial file is resumed only with the same."""
    import os

    return {"packing": os.path.abspath(str(args.packing)), "amplitude": args.amplitude, "t_end": args.t_end,
            "dt": args.dt, "safety": safety, "wall_width": args.wall_width, "records": args.records,
            "geometric": bool(args.geometric)}


def _resumed(args, partial: str, settings: dict) -> dict:
    """(polarization, ω) → run of the partial file, with --resume and the same settings; else {}."""
    import os

    from powderwaves.wavefile import read_waves

    if not (args.resume and os.path.exists(partial)):
        return {}
    pattrs, pruns = read_waves(partial)
    if pattrs.get("config", {}).get("settings") != settings:
        return {}
    return {(r.polarization, float(r.omega)): r for r in pruns}


def _config(args, pols, omegas, safety, setup, mod, settings) -> dict:
    """The resolved configuration written into the waves file."""
    return {
        "packing": str(args.packing), "polarizations": pols, "omegas": omegas, "amplitude": args.amplitude,
        "t_end": args.t_end, "dt": args.dt, "safety": safety, "force_dt": bool(args.force_dt),
        "wall_width": args.wall_width, "records": args.records, "geometric": bool(args.geometric),
        "slice_width": setup.slice_width, "Cp_static": mod["Cp"], "Cs_static": mod["Cs"], "C11": mod["C11"],
        "G": mod["G"], "rho": mod["rho"], "Kn": setup.net.Kn, "Kt": setup.net.Kt, "n_grains": setup.net.n,
        "n_contacts_cut_seam": setup.net.info.get("n_cut_seam", 0), "floppy": setup.floppy,
        "integrator": "leapfrog (velocity Verlet), undamped, linear", "settings": settings,
    }


def run(args):
    import os
    import sys
    import time

    from dem import waves
    from dem.io import read_packing
    from dem.moduli import compute_moduli
    from powderwaves import units
    from powderwaves.cli import emit_json, interrupt_hint, resume_hint
    from powderwaves.files import check_out
    from powderwaves.inputs import expect
    from powderwaves.progress import progress
    from powderwaves.wavefile import write_waves

    check_out(args.out)
    expect(args.packing, "packing")
    interrupt_hint(resume_hint(f"{args.out}.partial.h5", "python -m dem"))  # the runs done so far
    pols, omegas = _checked_sweep(args)
    safety = waves.SAFETY if args.safety is None else args.safety
    pk = read_packing(args.packing)
    setup = waves.WaveSetup(pk, wall_width=args.wall_width, geometric=args.geometric)
    # C_p for the default run time (and reported): static moduli of the periodic packing
    mod = compute_moduli(pk, geometric=args.geometric, with_omega0=False)
    cp = mod["Cp"]
    runs, results = [], []
    t0 = time.perf_counter()
    partial = str(args.out) + ".partial.h5"
    settings = _settings(args, safety)
    done = _resumed(args, partial, settings)
    bar = progress(total=len(pols) * len(omegas), desc="waves")
    for p in pols:
        sysm = setup.system(p)
        sysm.resolve_dt(args.dt, safety, args.force_dt)  # refuse an unstable step before any run
        for w in omegas:
            r = done.get((p, float(w)))
            if r is None:
                r = waves.run_wave(setup, p, w, amplitude=args.amplitude, t_end=args.t_end, cp=cp, dt=args.dt,
                                   safety=safety, force=args.force_dt, n_records=args.records,
                                   cs=mod["Cs"])
            runs.append(r)
            write_waves(partial, runs, model="dem-linear", config={"settings": settings}, source=str(args.packing))
            results.append(_summary(r, args.near_wall))
            bar.set_postfix_str(f"{p} omega={w:g}")
            bar.update(1)
    bar.close()
    config = _config(args, pols, omegas, safety, setup, mod, settings)
    write_waves(args.out, runs, model="dem-linear", config=config, source=str(args.packing))
    if os.path.exists(partial):
        os.remove(partial)
    wall = time.perf_counter() - t0
    out = {"model": "dem-linear", "out": str(args.out), "Cp_static": cp, "Cs_static": mod["Cs"],
           "wall_seconds": wall, "results": results,
           "units": units.DEM_WAVES}
    if any(r["blew_up"] for r in results):
        print("warning: a run blew up (time step above the stable limit)", file=sys.stderr)
    if args.json:
        emit_json(out)
    else:
        for r in results:
            print(f"{r['polarization']} omega={r['omega']:.4g}  tof={r['tof_velocity']:.4g}  "
                  f"energy_velocity={r['energy_velocity']:.4g}  drift={r['energy_drift']:.2e}  "
                  f"steps={r['steps']} blew_up={r['blew_up']}")
        print(f"static Cp={cp:.4g} Cs={mod['Cs']:.4g} [d_max omega*]; wrote {args.out} ({wall:.1f} s)")
    return 0
