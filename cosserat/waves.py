"""The wall-driven experiment of the seed on the continuum (1D or 2D), recorded on slices.

Drive (the DEM's, :func:`powderwaves.drive.sine_drive`): the wall at x = 0 is displaced by
u(t) = A sin(ωt) for 0 ≤ t < 2π/ω and held at 0 afterwards, along x (P) or y (S); the other wall
component is 0, and the wall at x = L is fixed. Recorded: slice means of u_x, u_y, θ and
slice kinetic and elastic energies, in :mod:`powderwaves.wavefile`'s layout (one
:class:`~powderwaves.wavefile.WaveRun` per frequency), so that :mod:`powderwaves.observables`
measures DEM and continuum identically.

Defaults (documented choices, each overridable):

* duration t_end = L / c_front: the fastest characteristic (discontinuity) speed of the
  medium reaches the fixed wall at t_end, so nothing reflected is recorded (the seed
  "restricts attention to times for which the wave front has not reached the fixed
  right wall"); at least 1.25 drive periods so that the energy after the drive exists;
* mesh: ``n_per_slice`` elements per d_max chosen so that the shortest propagating
  wavelength at 2ω (the one-period pulse's spectrum extends to ~2ω) has at least
  ``per_wavelength`` elements (16 for P1, 8 for P2), between 4 and 32 per slice;
* explicit step 0.9 Δt_c (exact in 1D; in 2D 0.9 × the safe Gershgorin bound (cfl_bound) unless a
  larger step is requested, which is then checked against the exact limit); Newmark step = min(explicit default, T/40);
* output every dt_out = min(0.5, T/40) t0 (at most 4000 frames).
"""
from __future__ import annotations

import math
import time

import numpy as np

from .material import Material
from .timestep import Drive, aligned_step, central_difference, cfl_bound, cfl_limit, newmark


def shortest_wavelength(mat: Material, omega: float, propagating: bool = True) -> float:
    """Shortest length scale 2π/|k| [d_max] at ω: of the propagating waves (real k), or
    with ``propagating=False`` of the evanescent ones (2π/Im k); inf if there is none."""
    from .dispersion import wavenumbers

    ks = wavenumbers(mat, omega)
    sel = np.abs(ks.imag) == 0 if propagating else np.abs(ks.imag) > 0
    vals = np.abs(ks.real[sel]) if propagating else np.abs(ks.imag[sel])
    kmax = float(np.max(vals)) if vals.size else 0.0
    return 2 * math.pi / kmax if kmax > 0 else math.inf


def default_resolution(mat: Material, omega: float, order: int, per_wavelength: float | None = None,
                       lo: int = 4, hi: int = 32) -> int:
    """Elements per slice (d_max) for a drive at ω: ``per_wavelength`` elements (16 for
    P1, 8 for P2) on the shortest propagating wavelength at 2ω (the one-period pulse's
    spectrum extends to ~2ω) and on the evanescent decay length 2π/Im k at ω, clamped
    to [4, 32] (the continuum at wavelengths below d_max is outside its validity anyway)."""
    pw = per_wavelength if per_wavelength is not None else (16 if order == 1 else 8)
    lam = min(shortest_wavelength(mat, 2 * omega), shortest_wavelength(mat, omega),
              shortest_wavelength(mat, omega, propagating=False))
    n = int(math.ceil(pw / lam)) if math.isfinite(lam) else lo
    return int(min(max(n, lo), hi))


def default_t_end(mat: Material, length: float, omega: float, polarization: str = "P") -> float:
    """max(L/c, 1.25 × 2π/ω) [t0]: c the fastest front (``front_speed``, C_p for β = 0) for a
    P drive, the static C_s for an S drive (as ``dem waves``), so that the transverse energy,
    which travels at about C_s, has left the wall region before the run ends. The transverse
    discontinuity front, at √((μ+α)/ρ) > C_s, then reflects at the far wall before the end;
    the observables time first arrivals, which come before it."""
    c = mat.Cs if str(polarization).upper() == "S" and mat.Cs > 0 else mat.front_speed
    return max(length / c, 1.25 * 2 * math.pi / omega)


def run_waves(model, polarization: str, omega: float, amplitude: float = 1e-3, scheme: str = "explicit",
              dt: float | None = None, t_end: float | None = None, dt_out: float | None = None,
              force: bool = False, cycles: float = 1.0, ramp_cycles: float = 0.0, cfl_safety: float = 0.9,
              frames=None, mass: str | None = None):
    """Run one drive on ``model`` (:class:`cosserat.fem1d.Model1D` or
    :class:`cosserat.fem2d.Model2D`); returns (WaveRun, info dict).

    ``mass``: "lumped" (default for explicit, the only choice there) or "consistent"
    (default for Newmark). ``info`` holds dt, dt_crit, steps, wall time, blow-up report (a forced unstable
    explicit run stops and has ``blew_up`` True). ``frames`` (optional callable
    ``(t, u_full)``) receives every recorded full state (for XDMF export)."""
    from powderwaves.wavefile import WaveRun

    from .slices import FrameBuffer

    pol = polarization.upper()
    if pol not in ("P", "S"):
        from powderwaves.errors import InputError

        raise InputError(f"polarization must be P or S, got {polarization!r}")
    mat = model.mat
    drive = Drive(omega=omega, amplitude=amplitude, cycles=cycles, ramp_cycles=ramp_cycles)
    if t_end is None:
        t_end = default_t_end(mat, model.length, omega, pol) if cycles == 1 else model.length / mat.front_speed
    Tdrive = drive.duration / cycles
    if dt_out is None:
        dt_out = min(0.5, Tdrive / 40)
        dt_out = max(dt_out, t_end / 4000)
    dd = model.drive_dofs[pol]
    fixed = np.concatenate([model.drive_dofs["S" if pol == "P" else "P"], model.fixed_dofs])
    pres = np.concatenate([dd, fixed])
    free = np.setdiff1d(np.arange(model.N), pres)
    t_setup = time.perf_counter()
    # The exact CFL limit (ARPACK) is cheap in 1D; in 2D it is computed only when a
    # requested explicit step exceeds the safe (Gershgorin) bound of cfl_bound.
    dt_bound = cfl_bound(model.K, model.M_lumped_inv, free)
    need_exact = model.dim == 1 or (dt is not None and scheme == "explicit" and dt > dt_bound)
    dt_crit = cfl_limit(model.K, model.M_lumped_inv, free) if need_exact else None
    info = {"scheme": scheme, "dt_crit": dt_crit, "dt_crit_bound": dt_bound, "cfl_safety": cfl_safety}
    if dt is None:
        dt = cfl_safety * (dt_crit if dt_crit is not None else dt_bound)
        if scheme == "newmark":
            dt = min(dt, Tdrive / 40)
    dt_req = dt
    if scheme == "explicit" and dt_crit is not None and dt_req > dt_crit:
        if not force:
            from powderwaves.errors import InputError

            raise InputError(f"explicit step dt = {dt_req:.6g} t0 exceeds the CFL limit dt_crit = {dt_crit:.6g} t0 "
                             "(use the newmark scheme, a smaller step, or --force)")
        # forced: keep the requested (unstable) step exactly, do not align it to the drive
    else:
        dt = aligned_step(dt, drive)
    info.update(dt=dt, dt_requested=dt_req)
    every = max(1, int(round(dt_out / dt)))
    if mass is None:
        mass = "lumped" if scheme == "explicit" else "consistent"
    if scheme == "explicit" and mass != "lumped":
        from powderwaves.errors import InputError

        raise InputError("the explicit scheme needs the lumped mass")
    info["mass"] = mass
    rec = model.recorder(lumped=(mass == "lumped"))
    info["setup_s"] = time.perf_counter() - t_setup
    from powderwaves.cli import progress
    from powderwaves.errors import InputError

    if scheme not in ("explicit", "newmark"):
        raise InputError(f"scheme must be explicit or newmark, got {scheme!r}")
    with progress(total=int(math.ceil(t_end / dt - 1e-9)), desc=f"{scheme} {pol} omega={omega:g}") as bar:
        if scheme == "explicit":
            res, recd = central_difference(model.K, model.M_lumped_inv, dd, fixed, drive, dt, t_end, rec,
                                           record_every=every, dt_crit=dt_crit if dt_crit is not None else dt_bound,
                                           force=force, progress=bar, frames=frames)
            a = recd.arrays()
        else:
            buf = FrameBuffer(rec)

            def record(t, u, v):
                buf(t, u, v)
                if frames is not None:
                    frames(t, u)

            res = newmark(model.K, model.M_lumped if mass == "lumped" else model.M, dd, fixed, drive, dt, t_end,
                          record, record_every=every, progress=bar)
            a = buf.arrays()
    info.update(steps=res.steps, integrate_s=res.wall_s, blew_up=res.blew_up, blowup_time=res.blowup_time,
                t_end=t_end, dt_out=every * dt, dofs=int(model.N),
                ns_per_dof_step=1e9 * res.wall_s / max(1, res.steps * model.N))
    run = WaveRun(polarization=pol, omega=float(omega), amplitude=float(amplitude), x=model.slice_x,
                  time=a["time"], ux=a["ux"], uy=a["uy"], theta=a["theta"], kinetic=a["kinetic"],
                  elastic=a["elastic"], wall_x=0.0, length=model.length, slice_width=1.0, total=a["total"],
                  extra={"scheme": scheme, "dt": dt, "dt_crit": dt_crit if dt_crit is not None else float("nan"),
                         "dt_crit_bound": dt_bound, "cycles": float(cycles)})
    return run, info
