"""Every parameter and default of the DEM: the contact law, the sizes, the assembly protocol.

Each parameter is a dataclass field whose metadata carries its help text, its unit, its
validation and (for the few exposed on ``dem pack``) its command-line flag: the CLI options,
their help texts and the TOML keys of a scene (tables ``[contact]``, ``[sizes]``,
``[assembly]``) are all made from these fields (:func:`cli_fields`, :func:`from_table`), so
they cannot disagree.

Units (reduced): lengths d_max, masses m (mass of a d_max disk), forces F0, stiffnesses
F0/d_max, time t0 = 1/ω* = sqrt(m/K_n). This module imports nothing heavy (the CLI's
``--help`` reads it).
"""
from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, field, fields

from powderwaves.errors import InputError

KN_DEFAULT = 1e5  # the seed's normal stiffness [F0/d_max]; K_t defaults to K_n
DT_SAFETY = 0.2  # default time step of a run: DT_SAFETY sqrt(m_min/K_n) (dem.state.default_dt)

MAX_GRAINS = 10_000_000  # beyond this the gas alone needs gigabytes; a bound, so a typo fails in one line


def _integer(v) -> int:
    """An integer from an int, an integral float or its text; ValueError otherwise (1.5 is no seed)."""
    if isinstance(v, bool):
        raise ValueError(v)
    if isinstance(v, str):
        v = float(v) if any(c in v for c in ".eE") else int(v)
    if isinstance(v, float) and not (math.isfinite(v) and v.is_integer()):
        raise ValueError(v)
    return int(v)


# how a field is checked and converted: (conversion, test, what the error says it must be)
_CHECKS = {
    "stiffness": (float, lambda v: math.isfinite(v) and v > 0, "a positive stiffness"),
    "number": (float, lambda v: math.isfinite(v) and v >= 0, "a non-negative number"),
    "size": (float, lambda v: math.isfinite(v) and v > 0, "a positive size"),
    "positive": (float, lambda v: math.isfinite(v) and v > 0, "positive"),
    "nonneg": (float, lambda v: math.isfinite(v) and v >= 0, "non-negative"),
    "count": (_integer, lambda v: v > 0, "a positive integer"),
    "int": (_integer, lambda v: True, "an integer"),
    "seed": (_integer, lambda v: 0 <= v < 2**63, "a non-negative integer"),
    "grains": (_integer, lambda v: 2 <= v <= MAX_GRAINS, f"an integer from 2 to {MAX_GRAINS}"),
    "bool": (bool, lambda v: True, "true or false"),
    "opt_number": (lambda v: None if v is None else float(v), lambda v: v is None or (math.isfinite(v) and v >= 0),
                   "a non-negative number"),
    "pressure_list": (lambda v: [float(x) for x in v],
                      lambda v: all(math.isfinite(x) and x > 0 for x in v), "a list of positive pressures"),
    "any": (lambda v: v, lambda v: True, ""),
}


def param(default, help: str, unit: str = "1", check: str = "nonneg", cli: str | None = None,
          choices: tuple | None = None, default_text: str | None = None):
    """A parameter field: ``help`` [``unit``], validated by ``check`` (a key of _CHECKS) or
    ``choices``; ``cli``: its ``dem pack`` flag (None: TOML only); ``default_text``: how the
    help shows the default when it is not the value itself (e.g. "Kn")."""
    meta = {"help": help, "unit": unit, "check": check, "cli": cli, "choices": choices,
            "default_text": default_text}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def _validate(obj) -> None:
    """Convert and check every field of ``obj`` by its metadata (InputError naming the field)."""
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.metadata.get("choices"):
            if v not in f.metadata["choices"]:
                alts = " or ".join(repr(c) for c in f.metadata["choices"])
                raise InputError(f"{f.name} must be {alts}, got {v!r}")
            continue
        conv, ok, what = _CHECKS[f.metadata["check"]]
        try:
            c = conv(v)
        except (TypeError, ValueError):
            raise InputError(f"{f.name} must be {what}, got {v!r}")
        if not ok(c):
            raise InputError(f"{f.name} must be {what}, got {v!r}")
        setattr(obj, f.name, c)


@dataclass
class ContactParams:
    """The contact law (seed §2.1; Gilabert, Roux & Castellanos PRE 75 011303, 2007).

    N_e = K_n h for overlap h > 0, N = K_n h − F0 while in contact; for −D0 ≤ h < 0 the
    attraction decays linearly, N = −F0 (1 + h/D0); a contact is created at touching (h ≥ 0)
    and broken when the gap exceeds D0 (h < −D0); D0 = 0: broken as soon as h < 0, the
    tensile strength is F0. T = K_t ξ (incremental spring), |T| ≤ μ N_e (on the elastic part,
    as in the seed). Damping as a fraction of the critical damping of the pair,
    2 sqrt(m_ij K) with m_ij = m_i m_j/(m_i + m_j). ``Kt`` not given: K_t = K_n.
    """

    Kn: float = param(KN_DEFAULT, "normal stiffness", "F0/d_max", "stiffness", cli="--Kn")
    Kt: float | None = param(None, "tangential stiffness of the incremental spring", "F0/d_max", "stiffness",
                             cli="--Kt", default_text="Kn")
    mu: float = param(0.3, "Coulomb friction coefficient on the elastic normal force", "1", "number", cli="--mu")
    F0: float = param(1.0, "adhesion force (the force unit)", "F0", "number")
    D0: float = param(0.0, "attraction range", "d_max", "number", cli="--D0")
    damping: float = param(0.0, "viscous normal damping (fraction of critical; 0 for waves)", "1", "number")
    damping_t: float = param(0.0, "viscous tangential damping (fraction of critical)", "1", "number")
    Kr: float = param(0.0, "rolling stiffness (rolling resistance off when 0)", "F0 d_max", "number")
    mu_r: float = param(0.0, "rolling threshold |M| <= mu_r N_e", "d_max", "number")

    def __post_init__(self):
        if self.Kt is None:  # the seed's choice: K_t = K_n unless given
            self.Kt = self.Kn
        _validate(self)

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict | None, where: str = "") -> "ContactParams":
        """From the parameter dict of a packing (unknown keys ignored: a packing may carry more
        than the law); a missing ``Kn`` is refused with an InputError naming it."""
        d = dict(d or {})
        if "Kn" not in d:
            raise InputError(f"{where + ': ' if where else ''}contact parameters lack Kn (normal stiffness)")
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})


@dataclass
class SizeParams:
    """Disk diameters uniform by number in [d_min, d_max] (d_max = 1 is the length unit)."""

    d_min: float = param(0.5, "smallest diameter", "d_max", "size", cli="--d-min")
    d_max: float = param(1.0, "largest diameter (1, the unit)", "d_max", "size", cli="--d-max")

    def __post_init__(self):
        _validate(self)
        if self.d_min > self.d_max:
            raise InputError(f"d_min ({self.d_min}) must not exceed d_max ({self.d_max})")

    def sample(self, n: int, rng):
        """Radii of n disks [d_max], diameters uniform by number in [d_min, d_max]."""
        return 0.5 * rng.uniform(self.d_min, self.d_max, size=n)


@dataclass
class AssemblyParams:
    """The assembly protocol (dem.assemble: gas, ballistic aggregation, pressure ladder);
    why each choice: docs/dem-packing.md, "Assembly"."""

    n: int = param(400, "number of grains", "1", "grains", cli="--n")
    pressures: list = param([0.01, 0.03, 0.1, 0.3, 1.0], "P* ladder, comma separated, last = final state",
                            "F0/d_max", "any", cli="--pressure")
    seed: int = param(1, "random seed (numpy Generator)", "1", "seed", cli="--seed")
    aspect: float = param(2.0, "cell aspect ratio L_x/L_y", "1", "positive", cli="--aspect")
    phi_gas: float = param(0.35, "solid fraction of the initial gas (below 0.6)", "1", "positive", cli="--phi-gas")
    v0: float = param(1e-2, "rms initial velocity per component", "d_max/t0", cli="--v0")
    damping_agg: float = param(1.0, "normal damping during aggregation (fraction of critical)")
    damping: float = param(0.01, "normal damping during compression (fraction of critical)")
    damping_t: float = param(0.0, "tangential damping during compression (fraction of critical)")
    damping_t_agg: float = param(1.0, "tangential damping during aggregation (fraction of critical)")
    drag_agg: float = param(0.0, "background drag rate during aggregation", "1/t0")
    drag_settle: float = param(0.0, "extra drag once all grains are in one cluster", "1/t0")
    agg_internal_damping: float = param(0.01, "damping rate of the motion relative to each cluster's centre "
                                              "of mass", "1/t0")
    agg_static: float = param(1.0, "aggregate static: kinetic energy per grain < agg_static bond energies")
    agg_check_every: int = param(5000, "steps between cluster counts during aggregation", "steps", "count")
    agg_free_flight: bool = param(True, "static aggregate of several clusters: jump their free flight to the "
                                        "next contact", "1", "bool")
    agg_flight_margin: float = param(0.01, "gap left at the first contact of a free-flight jump", "d_max",
                                     "positive")
    agg_flight_max: float = param(2.0, "largest relative displacement of two clusters in one jump", "d_max",
                                  "positive")
    drag: float = param(0.0005, "background drag rate during compression", "1/t0")
    relax_switch: float = param(1e-3, "relative stress error below which a rung switches to the relaxation "
                                      "damping (3x: back)", "1", "positive")
    damping_relax: float = param(0.5, "normal damping once the stress is near its target (relaxation)")
    drag_relax: float = param(0.005, "drag once the stress is near its target", "1/t0")
    relax_patience: int = param(100000, "steps of relaxation without the static force imbalance halving: "
                                        "creep, back to densifying", "steps", "count")
    drag_spares_free: bool = param(True, "the ladder's drag (drag, drag_relax) acts only on grains that touch "
                                          "something: a grain that loses its last contact flies on "
                                          "(dem.integrate.network_drag)", "1", "bool")
    local_damping: float = param(0.0, "local (Cundall) damping on the ladder: each component of a grain's net "
                                      "force reduced by this fraction of its magnitude against the grain's "
                                      "velocity (dem.integrate.local_damping; below 1)")
    fire: bool = param(False, "FIRE velocity rule on the ladder's grains that touch something (contactless "
                              "grains fly on; dem.integrate.fire_step)", "1", "bool")
    fire_alpha0: float = param(0.0, "FIRE: mixing coefficient after a reset (0: velocity reset only)", "1", "nonneg")
    fire_f_alpha: float = param(0.99, "FIRE: factor on the mixing coefficient per uphill-free step", "1", "positive")
    fire_n_min: int = param(5, "FIRE: uphill-free steps before the mixing coefficient shrinks", "steps", "count")
    barostat: str = param("pr", "pr: Parrinello-Rahman-like (Sim.set_barostat); adaptive: first order",
                          choices=("pr", "adaptive"))
    cell_shape: str = param("free", "free: each normal stress driven to P, the aspect drifts; aspect: L_x/L_y "
                                    "held, the mean stress driven to P; release: held until the last rung is in "
                                    "equilibrium, then each normal stress driven to P (isotropic final stress, "
                                    "the aspect moves by the elastic strain)", cli="--cell-shape",
                            choices=("free", "aspect", "release"))
    cell_shear: str = param("off", "the cell's tilt as a degree of freedom, driven by the shear stress to "
                                   "sigma_xy = 0 (Sim.set_barostat): freed once the last rung is in equilibrium "
                                   "(release) or on every rung (all); |sigma_xy| < stress_tol P then joins the "
                                   "rung's equilibrium", cli="--cell-shear", choices=("off", "release", "all"))
    mu_compress: float | None = param(None, "Coulomb friction of the contacts on the loading rungs (up to the "
                                            "highest P*): at that rung's equilibrium the contact law's mu is "
                                            "restored and the rung goes on to equilibrium with it; not given: mu "
                                            "throughout", "1", "opt_number", cli="--mu-compress", default_text="mu")
    preconsolidation: float = param(0.0, "preconsolidation P*_max: after the ladder reaches its last P*, "
                                         "compression to P*_max and unloading through `unloading` back to the "
                                         "last P* of `pressures` (0: none)", "F0/d_max", "number",
                                    cli="--preconsolidation")
    unloading: list = param([], "intermediate P* of the unloading from preconsolidation to the final P*, "
                                "falling, comma separated (empty: straight back)", "F0/d_max", "pressure_list",
                            cli="--unloading", default_text="none")
    shear_max: float = param(0.01, "bound on the cell's shear strain |xy|/L_y with cell_shear", "1", "positive")
    cell_mass: float = param(0.5, "barostat cell mass factor (Sim.set_barostat); x4 on a detected Nyquist "
                                  "oscillation", "1", "positive")
    cell_damping: float = param(0.5, "barostat cell damping rate", "1/t0", "positive")
    final_rung_max_steps: int = param(2000000, "step cap of the last rung", "steps", "count")
    barostat_rate: float = param(0.02, "adaptive barostat: target relaxation rate of the stress error", "1/t0",
                                 "positive")
    stiffness_min: float = param(1e-4, "adaptive barostat: lower bound of the secant stiffness", "K_n",
                                 "positive")
    stiffness_max: float = param(1.0, "adaptive barostat: upper bound of the secant stiffness", "K_n",
                                 "positive")
    inertial_number: float = param(0.03, "cap on |dln L/dt| sqrt(m/P)", "1", "positive")
    force_tol: float = param(1e-4, "equilibrium: largest net force and torque/R", "F0", "positive")
    stress_tol: float = param(1e-3, "equilibrium: relative stress error", "1", "positive")
    ke_tol: float = param(1e-10, "equilibrium: kinetic energy per grain", "F0 d_max", "positive")
    check_every: int = param(500, "steps between convergence checks", "steps", "count")
    checkpoint_steps: int = param(50000, "steps between checkpoints (a multiple of check_every)", "steps", "count")
    agg_max_steps: int = param(500000, "step cap of the aggregation", "steps", "count")
    rung_max_steps: int = param(2000000, "step cap of a rung but the last", "steps", "count")
    dt_safety: float = param(0.2, "aggregation time step: dt_safety sqrt(m_min/K_n) (critical damping: limit "
                                  "~0.3)", "1", "positive")
    dt_safety_compress: float = param(0.3, "ladder time step: dt_safety_compress sqrt(m_min/K_n) (damping <= "
                                           "0.5: limit ~0.5; bench/bench_dem_timestep.py)", "1", "positive")

    def __post_init__(self):
        try:
            self.pressures = [float(p) for p in self.pressures]
        except (TypeError, ValueError):
            raise InputError(f"pressures must be a list of numbers, got {self.pressures!r}")
        if not self.pressures or any(not (math.isfinite(p) and p > 0) for p in self.pressures):
            raise InputError(f"pressures must be positive, got {self.pressures}")
        _validate(self)
        if self.preconsolidation > 0:
            if self.preconsolidation <= max(self.pressures):
                raise InputError(f"preconsolidation ({self.preconsolidation:g}) must exceed every P* of the ladder "
                                 f"({max(self.pressures):g})")
            path = [self.preconsolidation] + self.unloading + [self.pressures[-1]]
            if any(b >= a for a, b in zip(path, path[1:])):
                raise InputError(f"unloading must fall from preconsolidation ({self.preconsolidation:g}) to the final "
                                 f"P* ({self.pressures[-1]:g}), got {self.unloading}")
        elif self.unloading:
            raise InputError("unloading needs preconsolidation > 0")
        if self.local_damping >= 1.0:
            raise InputError(f"local_damping must be below 1, got {self.local_damping}")
        if self.n < 2:
            raise InputError(f"n must be at least 2, got {self.n}")
        if self.phi_gas >= 0.6:
            raise InputError(f"phi_gas must be below 0.6 (random addition), got {self.phi_gas}")
        if self.checkpoint_steps % self.check_every:
            self.checkpoint_steps = (self.checkpoint_steps // self.check_every + 1) * self.check_every
        if self.agg_check_every % self.check_every:
            self.agg_check_every = (self.agg_check_every // self.check_every + 1) * self.check_every


    @property
    def ladder(self) -> list:
        """The rungs run [P*]: ``pressures``, then with ``preconsolidation`` the rung at P*_max,
        the ``unloading`` rungs and the final P* (the last of ``pressures``) again."""
        if self.preconsolidation > 0:
            return self.pressures + [self.preconsolidation] + self.unloading + [self.pressures[-1]]
        return list(self.pressures)

    @property
    def top_rung(self) -> int:
        """Index in :attr:`ladder` of the last loading rung (the highest P*, the first time it
        is reached): ``mu_compress`` acts up to its equilibrium."""
        lad = self.ladder
        return lad.index(max(lad))


SECTIONS = {"contact": ContactParams, "sizes": SizeParams, "assembly": AssemblyParams}


def from_table(cls, table: dict, where: str = "", section: str = ""):
    """``cls(**table)`` with every key checked against the fields (InputError naming an
    unknown key)."""
    names = [f.name for f in fields(cls)]
    for k in table:
        if k not in names:
            raise InputError(f"{where + ': ' if where else ''}unknown key {k!r}"
                             + (f" in [{section}]" if section else "") + f" (known: {', '.join(names)})")
    return cls(**table)


def cli_fields():
    """(section, field) of every parameter with a ``dem pack`` flag, in declaration order."""
    return [(s, f) for s, cls in SECTIONS.items() for f in fields(cls) if f.metadata.get("cli")]


_TYPES = {"count": int, "int": int, "seed": int, "grains": int}


def add_arguments(parser, sections=tuple(SECTIONS)) -> None:
    """The command-line options of the fields of ``sections`` that have a ``cli`` flag (dest =
    the field name, default None: not given). A list field (the ladder) stays text, parsed by
    :func:`given_options`."""
    for section, f in cli_fields():
        if section not in sections:
            continue
        kw = {"dest": f.name, "default": None, "help": help_text(f)}
        if f.metadata.get("choices"):
            kw["choices"] = f.metadata["choices"]
        elif f.default is not MISSING:
            kw["type"] = _TYPES.get(f.metadata["check"], float)
        parser.add_argument(f.metadata["cli"], **kw)


def given_options(args, sections=tuple(SECTIONS)) -> dict:
    """{section: {field: value}} of the options of :func:`add_arguments` given on the command line."""
    from powderwaves.errors import float_list

    out = {s: {} for s in sections}
    for section, f in cli_fields():
        v = getattr(args, f.name, None) if section in sections else None
        if v is not None:
            is_list = f.default is MISSING  # the list fields (ladder, unloading) have a default factory
            out[section][f.name] = float_list(v, f.metadata["cli"]) if is_list else v
    return out


def _fmt(v) -> str:
    if isinstance(v, list):
        return ",".join(_fmt(x) for x in v)
    if isinstance(v, float) and v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3) and float(f"{v:.0e}") == v:
        m, e = f"{v:.0e}".split("e")
        return f"{m}e{int(e)}"
    return f"{v:g}" if isinstance(v, float) else str(v)


def help_text(f) -> str:
    """The help of a field: text [unit] (default ...)."""
    unit = f.metadata["unit"]
    d = f.metadata.get("default_text")
    if d is None:
        d = _fmt(f.default if f.default is not MISSING else f.default_factory())
    return f"{f.metadata['help']}" + (f" [{unit}]" if unit != "1" else "") + f" (default {d})"


def mass_of_radius(radius):
    """m = (4/π) π R² = 4 R² [m]: 2D density 4/π, so a d_max disk has mass 1."""
    return 4.0 * radius * radius


def inertia_of_radius(radius):
    """I = m R²/2 [m d_max²]."""
    return 0.5 * mass_of_radius(radius) * radius * radius


def bond_energy(cp: ContactParams) -> float:
    """Depth of the adhesive well of one contact [F0 d_max]: F0²/(2 K_n) (from the
    equilibrium overlap F0/K_n to touching) plus F0 D0/2 (the linear attraction range)."""
    return cp.F0**2 / (2.0 * cp.Kn) + 0.5 * cp.F0 * cp.D0
