"""The wall-driven experiment of the seed on the continuum (1D or 2D), recorded on slices.

Drive (the DEM's, :func:`powderwaves.drive.sine_drive`): the wall at x = 0 is displaced by
u(t) = A sin(ωt) for 0 ≤ t < 2π/ω and held at 0 afterwards, along x (P) or y (S); the other wall
component is 0, and the wall at x = L is fixed. Recorded: slice means of u_x, u_y, θ and
slice kinetic and elastic energies, in :mod:`powderwaves.wavefile`'s layout (one
:class:`~powderwaves.wavefile.WaveRun` per frequency), so that :mod:`powderwaves.observables`
measures DEM and continuum identically.

Defaults (documented choices, each overridable):

* duration t_end (:func:`default_t_end`, the rule of :func:`powderwaves.drive.run_length`
  shared with ``dem waves``): the static C_p (P) or C_s (S) front crosses the length L (the
  seed "restricts attention to times for which the wave front has not reached the fixed
  right wall"), and at least a quarter of a drive period after the drive ends so that the
  energy after the drive exists;
* mesh (:func:`default_resolution`): the element size from the shortest wavelength the
  drive carries, at the upper edge of the band that holds 90 % of its energy (2.42 ω for
  the one-period drive), with the fewest elements per wavelength that keep the FE
  dispersion (lumped mass) within 1 % of the analytic one there; at least four elements
  per slice (d_max: the arrival thresholds see the drive's front), at most 32 (a 1D P drive,
  exact at Courant 1: no floor);
* dofs the drive cannot reach held at zero (:func:`inert_dofs`); explicit step h/C_p for one
  classical wave on the 1D P1 mesh (:func:`courant_step`), else 0.9 Δt_c (exact in 1D; in 2D 0.9 × the safe Gershgorin bound (cfl_bound) unless a
  larger step is requested, which is then checked against the exact limit); Newmark step = min(explicit default, T/40);
* output every dt_out = min(0.5, T/40) t0 (at most 4000 frames).
"""
from __future__ import annotations

import functools
import math
import time

import numpy as np

from .material import Material
from .timestep import Drive, aligned_step, central_difference, cfl_bound, cfl_limit, newmark


@functools.lru_cache(maxsize=1024)
def shortest_wavelength(mat: Material, omega: float, propagating: bool = True) -> float:
    """Shortest length scale 2π/|k| [d_max] at ω: of the propagating waves (real k), or
    with ``propagating=False`` of the evanescent ones (2π/Im k); inf if there is none."""
    from .dispersion import wavenumbers

    ks = wavenumbers(mat, omega)
    sel = np.abs(ks.imag) == 0 if propagating else np.abs(ks.imag) > 0
    vals = np.abs(ks.real[sel]) if propagating else np.abs(ks.imag[sel])
    kmax = float(np.max(vals)) if vals.size else 0.0
    return 2 * math.pi / kmax if kmax > 0 else math.inf


#: declared resolution knobs: the drive's band holds this fraction of the energy it puts
#: into the medium, and the FE dispersion (lumped mass) is within ACCURACY of the analytic
#: one at the shortest wavelength of that band
ENERGY_FRACTION = 0.9
ACCURACY = 0.01


def drive_band(omega: float, fraction: float = ENERGY_FRACTION, cycles: float = 1.0) -> float:
    """Upper edge Ω [ω*] of the band holding ``fraction`` of the energy that the wall drive
    A sin(ωt), 0 ≤ t < cycles·2π/ω, radiates: the energy flux into a medium of impedance Z is
    Z ∫ |V(Ω)|² dΩ/π with V the spectrum of the wall velocity Aω cos(ωt) on the drive. The
    velocity jumps at both ends (±Aω) give |V|² ~ 1/Ω² and a long tail: for one cycle 80 %
    lies below 1.53 ω, 90 % below 2.42 ω, 95 % below 4.35 ω, 99 % below 20.4 ω. Ω/ω depends
    on ``cycles`` and ``fraction`` only."""
    if not 0 < fraction < 1:
        raise ValueError("the energy fraction must lie in (0, 1)")
    return float(omega) * _band_ratio(float(fraction), float(cycles))


@functools.lru_cache(maxsize=64)
def _band_ratio(fraction: float, cycles: float) -> float:
    T = 2 * math.pi * cycles
    W = np.linspace(1e-6, 400.0, 800001) + 0.5e-3 / 3  # never exactly 1 (removable singularity)
    # ∫_0^T cos t e^{-iWt} dt = ½[(e^{i(1−W)T} − 1)/(i(1−W)) + (e^{−i(1+W)T} − 1)/(−i(1+W))]
    a, b = 1 - W, 1 + W
    V = 0.5 * ((np.exp(1j * a * T) - 1) / (1j * a) - (np.exp(-1j * b * T) - 1) / (1j * b))
    P = np.abs(V) ** 2
    c = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(W))])
    tot = math.pi * T / 2  # Parseval: ∫_0^∞ |V|² dΩ = π ∫_0^T cos² t dt
    return float(W[np.searchsorted(c / tot, fraction)])


def dispersion_error(mat: Material, k: float, h, order: int) -> np.ndarray:
    """Largest relative error |ω_h/ω − 1| of the acoustic branches (L, T acoustic) of the FE
    Bloch dispersion (lumped mass, :func:`cosserat.fem1d.bloch_dispersion`) at wavenumber
    ``k`` [1/d_max] on meshes of size ``h`` [d_max] (scalar or array), against
    :func:`cosserat.dispersion.branches`."""
    from .dispersion import branches
    from .fem1d import bloch_dispersion

    h = np.atleast_1d(np.asarray(h, float))
    ks = np.full(h.shape, float(k))
    fe = bloch_dispersion(mat, ks, order=order, h=h, mass="lumped")
    an = branches(mat, ks)
    return np.max([np.abs(fe[b] / an[b] - 1) for b in ("L", "T_acoustic")], axis=0)


#: candidate elements per wavelength, 1 to 64 in steps of 2^(1/8)
_EPW = 2.0 ** (np.arange(49) / 8)


@functools.lru_cache(maxsize=256)
def elements_per_wavelength(mat: Material, order: int, k: float, accuracy: float = ACCURACY) -> float:
    """Fewest elements per wavelength 2π/k (of 1 to 64, 2^(1/8) apart) for which
    :func:`dispersion_error` ≤ ``accuracy`` (the error falls as (kh)^{2p}); 64 if none."""
    err = dispersion_error(mat, k, 2 * math.pi / k / _EPW, order)
    ok = np.where(err <= accuracy)[0]
    # the smallest count from which on every finer candidate also meets the accuracy
    bad = np.where(err > accuracy)[0]
    first = (bad[-1] + 1) if bad.size else 0
    return float(_EPW[first]) if first < _EPW.size and ok.size else float(_EPW[-1])


def courant_exact(mat: Material, polarization: str | None, dim: int, order: int) -> bool:
    """Whether a run is one classical wave stepped at Courant 1, hence exact on any uniform
    mesh (:func:`courant_step`): a P drive (u_x decouples from u_y and θ when β = 0) on the 1D
    P1 model with the discontinuous P0 θ (γ = 0)."""
    return (polarization is not None and polarization.upper() == "P" and int(dim) == 1 and int(order) == 1
            and mat.beta == 0 and mat.gamma == 0)


@functools.lru_cache(maxsize=1024)
def default_resolution(mat: Material, omega: float, order: int, per_wavelength: float | None = None,
                       lo: int = 4, hi: int = 32, accuracy: float = ACCURACY,
                       fraction: float = ENERGY_FRACTION, polarization: str | None = None, dim: int = 1) -> int:
    """Elements per slice (d_max) for a drive at ω, from the physics: the shortest
    wavelength λ the drive carries (propagating, at the upper edge Ω of the band holding
    ``fraction`` of its energy, :func:`drive_band`, and at ω itself; and the evanescent decay
    length 2π/Im k at ω, inside a band gap), and on it ``per_wavelength`` elements, by default
    the fewest for which the FE dispersion is within ``accuracy`` of the analytic one
    (:func:`elements_per_wavelength`). Clamped to [``lo``, ``hi``]: at least four elements per
    slice (d_max), at most 32. The floor is the arrival thresholds', not the dispersion's: the
    30–50 % arrivals see the drive's front (its velocity jump), which the element size sets
    whatever the band. Measured (P1, seed material): at one element per d_max the front's
    overshoot crosses a 10 % threshold ahead of the pulse (the 10 % arrival of a 0.05 ω* P
    drive on 30 d_max at 0.185 against 0.671); at two the 30 % P arrival is 1.3 % fast and the
    50 % S arrivals of the reduced and the classical medium at 0.05 ω* (physically equal to
    < 0.1 %) differ by 1.4 %; at four both are within 1 %.

    With ``polarization`` "P" on the 1D P1 model (β = γ = 0, :func:`courant_exact`) the run is
    d'Alembert's solution on the grid: every arrival is exact at any element size and the floor
    goes (``lo`` = 1). The dispersion rule is kept: at Courant 1 (Δt = h/C_p) it also bounds
    the error of the recorded, centred velocity, sinc(ΩΔt) (measured on a 6300-grain packing's
    medium, peak kinetic energy against a P2 reference: −0.9, −1.3, −1.6, −1.9 % at 0.05, 0.1,
    0.25, 0.5 ω* on 1, 2, 4, 8 elements per d_max, where this rule asks 1, 2, 3, 7; −25 % at
    0.5 ω* on one)."""
    if courant_exact(mat, polarization, dim, order):
        lo = 1
    W = drive_band(omega, fraction)
    cands = [(shortest_wavelength(mat, W), W), (shortest_wavelength(mat, omega), omega),
             (shortest_wavelength(mat, omega, propagating=False), None)]
    lam, _ = min(cands, key=lambda c: c[0])
    if not math.isfinite(lam):
        return lo
    pw = per_wavelength if per_wavelength is not None else elements_per_wavelength(mat, int(order), 2 * math.pi / lam,
                                                                                   float(accuracy))
    n = int(math.ceil(pw / lam - 1e-9))
    return int(min(max(n, lo), hi))


def default_t_end(mat: Material, length: float, omega: float, polarization: str = "P") -> float:
    """How long a run lasts [t0]: :func:`powderwaves.drive.run_length` (the rule of ``dem waves``)
    over ``length`` with the medium's static C_p for a P drive and C_s for an S drive, so that
    the transverse energy, which travels at about C_s, has left the wall region before the run
    ends. A faster discontinuity front (√((μ+α)/ρ) > C_s for S, the front speed with β > 0 for
    P) may then reflect at the far wall before the end; the observables time first arrivals,
    which come before it."""
    from powderwaves.drive import driven_velocity, run_length

    return run_length(length, driven_velocity(polarization, mat.Cp, mat.Cs), omega)


def inert_dofs(K, drive_dofs, fixed_dofs) -> np.ndarray:
    """Free dofs that the drive cannot reach: those whose connected component in the graph of
    K (restricted to the free and the driven dofs; a prescribed-zero dof transmits nothing)
    holds no driven dof. Starting from rest they stay exactly zero at every step of either
    scheme, so they are held at zero instead of stepped (e.g. u_y and θ of a 1D P drive when
    β = 0: K has no entry coupling them to u_x). Their frequencies then do not limit the step."""
    from scipy.sparse.csgraph import connected_components

    N = K.shape[0]
    keep = np.ones(N, bool)
    keep[np.asarray(fixed_dofs, int)] = False
    idx = np.where(keep)[0]
    A = K.tocsr()[idx][:, idx]
    A = A != 0  # explicit zeros transmit nothing
    _, lab = connected_components(A, directed=False)
    pos = np.full(N, -1)
    pos[idx] = np.arange(idx.size)
    driven = np.unique(lab[pos[np.asarray(drive_dofs, int)]])
    out = idx[~np.isin(lab, driven)]
    return np.setdiff1d(out, np.asarray(drive_dofs, int))


def run_waves(model, polarization: str, omega: float, amplitude: float = 1e-3, scheme: str = "explicit",
              dt: float | None = None, t_end: float | None = None, dt_out: float | None = None,
              force: bool = False, cycles: float = 1.0, ramp_cycles: float = 0.0, cfl_safety: float = 0.9,
              frames=None, mass: str | None = None):
    """Run one drive on ``model`` (:class:`cosserat.fem1d.Model1D` or
    :class:`cosserat.fem2d.Model2D`); returns (WaveRun, info dict).

    ``mass``: "lumped" (default for explicit, the only choice there) or "consistent"
    (default for Newmark). ``info`` holds dt, dt_crit, steps, wall time, blow-up report (a forced unstable
    explicit run stops and has ``blew_up`` True). ``frames`` (optional callable
    ``(t, u_full)``) receives every recorded full state (for XDMF export).

    Dofs the drive cannot reach (:func:`inert_dofs`) are held at zero. The default explicit
    step is ``cfl_safety`` × the CFL limit, or, when what is stepped is one classical wave
    (:func:`courant_step`), exactly its Courant-1 step, at which the scheme is exact."""
    from powderwaves.errors import InputError

    pol = polarization.upper()
    if pol not in ("P", "S"):
        raise InputError(f"polarization must be P or S, got {polarization!r}")
    if scheme not in ("explicit", "newmark"):
        raise InputError(f"scheme must be explicit or newmark, got {scheme!r}")
    if mass is None:
        mass = "lumped" if scheme == "explicit" else "consistent"
    if scheme == "explicit" and mass != "lumped":
        raise InputError("the explicit scheme needs the lumped mass")
    mat = model.mat
    drive = Drive(omega=omega, amplitude=amplitude, cycles=cycles, ramp_cycles=ramp_cycles)
    if t_end is None:
        t_end = default_t_end(mat, model.length, omega, pol) if cycles == 1 else model.length / mat.front_speed
    Tdrive = drive.duration / cycles
    dd, fixed, free = _memo(model, ("dofs", pol), lambda: _dofs(model, pol))
    t_setup = time.perf_counter()
    dt, info = _time_step(model, pol, scheme, free, drive, dt, force, cfl_safety, Tdrive)
    if dt_out is None:
        dt_out = max(min(0.5, Tdrive / 40), t_end / 4000)
    every = max(1, int(round(dt_out / dt)))
    info.update(mass=mass, stepped_dofs=int(free.size))
    rec = _memo(model, ("recorder", mass), lambda: model.recorder(lumped=(mass == "lumped")))
    info["setup_s"] = time.perf_counter() - t_setup
    res, a = _integrate(model, scheme, mass, dd, fixed, drive, dt, t_end, rec, every, info, force, frames, pol,
                        omega)
    info.update(steps=res.steps, integrate_s=res.wall_s, blew_up=res.blew_up, blowup_time=res.blowup_time,
                integrate_cpu_s=res.cpu_s, t_end=t_end, dt_out=every * dt, dofs=int(model.N),
                ns_per_dof_step=1e9 * res.wall_s / max(1, res.steps * model.N))
    from powderwaves.wavefile import WaveRun

    dt_crit = info["dt_crit"]
    run = WaveRun(polarization=pol, omega=float(omega), amplitude=float(amplitude), x=model.slice_x,
                  time=a["time"], ux=a["ux"], uy=a["uy"], theta=a["theta"], kinetic=a["kinetic"],
                  elastic=a["elastic"], wall_x=0.0, length=model.length, slice_width=1.0, total=a["total"],
                  extra={"scheme": scheme, "dt": dt, "dt_crit": dt_crit if dt_crit is not None else float("nan"),
                         "dt_crit_bound": info["dt_crit_bound"], "cycles": float(cycles)})
    return run, info


def _memo(model, key, make):
    """``make()``, kept on ``model`` under ``key``: a model run at several ω and polarizations
    (a study, the bench) sets its dof split, CFL limits and recorder up once. The model's
    matrices are never changed after it is built."""
    cache = model.__dict__.setdefault("_run_cache", {})
    if key not in cache:
        cache[key] = make()
    return cache[key]


def _dofs(model, pol):
    """(driven, held at zero, stepped) dofs of a ``pol`` drive: the other wall component and
    the far wall are held, and so are the dofs the drive cannot reach (:func:`inert_dofs`)."""
    dd = model.drive_dofs[pol]
    fixed = np.concatenate([model.drive_dofs["S" if pol == "P" else "P"], model.fixed_dofs])
    fixed = np.concatenate([fixed, inert_dofs(model.K, dd, fixed)])
    return dd, fixed, np.setdiff1d(np.arange(model.N), np.concatenate([dd, fixed]))


def courant_step(model, free) -> float | None:
    """The Courant-1 step h/c [t0] when the stepped dofs ``free`` are one classical wave on a
    uniform P1 mesh with diagonal mass (a 1D model whose stepped dofs are all u_x, a P drive
    with β = 0, or all u_y): there u^{n+1}_j = u^n_{j+1} + u^n_{j−1} − u^{n−1}_j, d'Alembert's
    solution sampled on the grid, exact at any h (no dispersion, whatever the drive's band).
    None otherwise. The last, shorter element column has its mass raised to the interior's
    frequency (:func:`cosserat.timestep.short_column_mass`) so that this step is stable."""
    if getattr(model, "dim", None) != 1 or model.order != 1 or not model.A.theta_dg:
        return None
    nu = model.A.bu.N
    for name, c2 in (("ux", model.mat.C11), ("uy", model.mat.G + model.mat.alpha)):
        lo = model.A.off[name]
        if np.all((free >= lo) & (free < lo + nu)):
            return float(model.h / math.sqrt(c2 / model.mat.rho))
    return None


def _time_step(model, pol, scheme, free, drive, dt, force, cfl_safety, Tdrive):
    """(dt, info) of a run: the CFL limit (exact in 1D; in 2D the safe Gershgorin bound, and
    the exact ARPACK limit only when a requested explicit step exceeds it), the refusal of an
    explicit step above it (unless ``force``), the default step and its alignment with the
    end of the drive."""
    from powderwaves.errors import InputError

    key = (pol, free.size, hash(free.tobytes()))
    dt_bound = _memo(model, ("cfl_bound",) + key, lambda: cfl_bound(model.K, model.M_lumped_inv, free))
    need_exact = model.dim == 1 or (dt is not None and scheme == "explicit" and dt > dt_bound)
    dt_crit = _memo(model, ("cfl",) + key, lambda: cfl_limit(model.K, model.M_lumped_inv, free)) if need_exact else None
    info = {"scheme": scheme, "dt_crit": dt_crit, "dt_crit_bound": dt_bound, "cfl_safety": cfl_safety,
            "courant_exact": False}
    limit = dt_crit if dt_crit is not None else dt_bound
    dt_req = dt
    if dt is None:
        dc = courant_step(model, free) if scheme == "explicit" else None
        if dc is not None and dc <= limit:
            # exact at Courant 1 whatever the wall's sampling: not realigned to the drive's end
            info.update(dt=dc, dt_requested=None, courant_exact=True)
            return dc, info
        dt = cfl_safety * limit
        if scheme == "newmark":
            dt = min(dt, Tdrive / 40)
        dt_req = dt
    if scheme == "explicit" and dt_crit is not None and dt_req > dt_crit:
        if not force:
            raise InputError(f"explicit step dt = {dt_req:.6g} t0 exceeds the CFL limit dt_crit = {dt_crit:.6g} t0 "
                             "(use the newmark scheme, a smaller step, or --force)")
        # forced: keep the requested (unstable) step exactly, do not align it to the drive
    else:
        dt = aligned_step(dt, drive)
    info.update(dt=dt, dt_requested=dt_req)
    return dt, info


def _integrate(model, scheme, mass, dd, fixed, drive, dt, t_end, rec, every, info, force, frames, pol, omega):
    """Step the run (compiled central differences or Newmark) → (RunResult, recorded arrays)."""
    from powderwaves.progress import progress

    from .slices import FrameBuffer

    dt_crit = info["dt_crit"] if info["dt_crit"] is not None else info["dt_crit_bound"]
    with progress(total=int(math.ceil(t_end / dt - 1e-9)), desc=f"{scheme} {pol} omega={omega:g}") as bar:
        if scheme == "explicit":
            res, recd = central_difference(model.K, model.M_lumped_inv, dd, fixed, drive, dt, t_end, rec,
                                           record_every=every, dt_crit=dt_crit, force=force, progress=bar,
                                           frames=frames)
            return res, recd.arrays()
        buf = FrameBuffer(rec)

        def record(t, u, v):
            buf(t, u, v)
            if frames is not None:
                frames(t, u)

        res = newmark(model.K, model.M_lumped if mass == "lumped" else model.M, dd, fixed, drive, dt, t_end,
                      record, record_every=every, progress=bar)
        return res, buf.arrays()


def sample_size(record, length=None, height=None, wall_width: float = 2.0):
    """(length, height, what sized it) of the continuum sample [d_max].

    With a moduli record (:class:`powderwaves.moduli.ModuliRecord`) the sample is the
    packing's: the DEM wave experiment (``dem waves``) drives the grains of a ``wall_width``
    [d_max] strip at each end of the cell of length L_x, so the medium between the walls is
    L = L_x − 2 wall_width long, the ``length`` that ``dem waves`` writes; the height is L_y.
    ``length`` / ``height`` (``--length`` / ``--height``) override. Without a record: the seed's
    6300-grain sample (:func:`cosserat.material.seed_sample_size`, length rounded: 85)."""
    from powderwaves.errors import InputError, positive

    from .material import seed_sample_size

    if record is not None:
        L, H, by = record.L_x - 2 * wall_width, record.L_y, "moduli record (L_x - 2 wall_width, L_y)"
        if length is None and L < 2:
            raise InputError(f"the record's L_x = {record.L_x:.4g} d_max leaves {L:.4g} d_max between walls of "
                             f"width {wall_width:g}; give --length")
    else:
        Lx, H = seed_sample_size()
        L, by = float(round(Lx)), "seed sample (6300 grains)"
    if length is not None:
        L, by = positive("--length", length), "--length"
    if height is not None:
        H = positive("--height", height)
    if L < 2:
        raise InputError("--length must be at least 2 d_max")
    return float(L), float(H), by


#: element height [d_max] of a 2D mesh on a uniform medium: the slices' width
UNIFORM_HY = 1.0


def default_ny(height: float, n_per_slice: int, grid=None) -> int:
    """Elements across a 2D sample's ``height`` [d_max]. A moduli field (``grid``) varies along
    y as along x: square elements, h_y = h_x = 1/``n_per_slice``. A uniform medium under the
    uniform wall drive carries no y-dependence at all (the 2D fields equal the 1D ones to
    round-off, tested), so y is resolved at the slices' width, h_y = max(h_x, UNIFORM_HY):
    waves along y down to a few d_max stay representable and the mesh holds n_per_slice
    times fewer elements than a square one, with the same result."""
    hy = 1.0 / n_per_slice if grid is not None else max(1.0 / n_per_slice, UNIFORM_HY)
    return max(1, int(math.ceil(height / hy - 1e-9)))


def build_model(mat: Material, length: float, height: float, omega: float, dim: int = 1, order: int = 1,
                n_per_slice: int | None = None, ny: int | None = None, grid: dict | None = None,
                shape: str | None = None, accuracy: float | None = None, fraction: float | None = None,
                polarization: str | None = None):
    """The finite-element sample of the wall-driven experiment at ω [ω*]: a
    :class:`cosserat.fem1d.Model1D` (``dim`` 1) or :class:`cosserat.fem2d.Model2D` (``dim`` 2)
    of ``length`` × ``height`` [d_max], elements of ``order`` 1 or 2.

    ``n_per_slice``: elements per d_max (default :func:`default_resolution` at ω); 2D only:
    ``ny`` elements across the height (default :func:`default_ny`: square elements on a moduli
    field, h_y = 1 d_max on a uniform medium), ``grid``
    a moduli grid (:func:`cosserat.fem2d.load_moduli_grid`), ``shape`` the mesh's cells
    ("tri" or "quad", default Model2D's); ``accuracy`` and ``fraction``: the resolution's knobs
    (:func:`default_resolution`, defaults ACCURACY and ENERGY_FRACTION); ``polarization`` (P or
    S, optional) lets the resolution use the exact Courant-1 step of a 1D P drive. A 1D sample
    the material cannot have is an InputError."""
    nps = n_per_slice or default_resolution(mat, omega, order, accuracy=ACCURACY if accuracy is None else accuracy,
                                            fraction=ENERGY_FRACTION if fraction is None else fraction,
                                            polarization=polarization, dim=dim)
    if dim == 1:
        from .fem1d import Model1D

        try:
            return Model1D(mat, length, order=order, n_per_slice=nps, height=height)
        except ValueError as e:
            from powderwaves.errors import InputError

            raise InputError(str(e))
    from .fem2d import Model2D

    ny = ny or default_ny(height, nps, grid)
    kw = {} if shape is None else {"shape": shape}
    return Model2D(mat, length, height, order=order, n_per_slice=nps, ny=ny, grid=grid, **kw)
