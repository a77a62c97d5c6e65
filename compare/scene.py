"""A study scene: one TOML file that describes a whole DEM-against-continuum study.

It extends the packing scenes of ``scenes/*.toml`` (tables ``[contact]``, ``[sizes]``,
``[assembly]``, whose keys, defaults and units are those of :mod:`dem.params`) with

``[experiment]``  the wall-driven waves (seed §2.3): ``polarizations`` ("P", "S"), ``omegas``
                  [ω*], ``amplitude`` [d_max], ``samples`` (the packing seeds; one packing per
                  seed, the moduli spreads are over them), ``wall_width`` [d_max], ``records``,
                  ``safety``, ``t_end`` [t0] (0: the default run time of ``dem waves``);
``[continuum]``   the continuum media compared with the DEM (``models``: "classical",
                  "cosserat-static", "cosserat-omega0", "cosserat-fit", "cosserat-field":
                  compare.media), ``dim`` (1 | 2), ``order`` (1 | 2), ``length`` [d_max] (0: the
                  packing's, L_x − 2 wall_width); the field medium (always 2D, beside
                  "cosserat-static", its homogeneous mean): ``field_window`` [d_max] (a width or a
                  list: one level per width), ``field_omegas`` and ``field_polarizations`` (the
                  runs it makes, a subset of the experiment's: 2D runs are dear; [] = all),
                  ``field_per_slice`` (elements per d_max, 0: cosserat.waves.default_resolution);
``[observables]`` ``which`` are compared, their ``tolerance`` (relative), the arrival threshold
                  ``rel`` (× A) of the time of flight (30 %: the bulk of the pulse), the thresholds
                  of the DEM's precursors ``front_rel`` (× A: the earliest front) and
                  ``first_rel`` (× each slice's own maximum: the first signal), ``rel_energy`` (×
                  the largest slice energy), ``skip`` [d_max] (slices nearer the wall are not
                  fitted), ``near_wall`` [d_max], ``branches`` (the dispersion branches asked:
                  ω and width of L, T, R) at ``branch_k`` sampled wave numbers;
``[dispersion]``  ``enabled``, ``direction`` ("x" | "y"), ``kmax`` [1/d_max], ``method``
                  ("modes" | "time"), ``broadening`` [d_max ω*], ``samples`` ("first" | "all");
``[fit]``         ``enabled``, ``free`` (the fitted parameters), ``n_boot`` (compare.fit.CosseratFit);
``[contrast]``    ``enabled`` (compare.contrast: the DEM waves against the continua);
``[moduli]``      ``omega0_duration`` [t0] of the free-rotation run;
``[study]``       ``accept_unconverged`` (an unconverged packing is used, with a warning),
                  ``force_model`` (one of the models: the only continuum run);
``[report]``      ``title``, ``force_network`` (draw the packing's forces), ``formats``.

Every table and key is optional (defaults below); an unknown table or key, or a bad value, is
refused with one :class:`~powderwaves.errors.InputError` line naming it (exit status 2).
:func:`load_scene` reads a file and :func:`from_dict` validates its tables, with the
command-line overrides (:func:`overrides_from_args`) on top; :meth:`Scene.as_dict` is the
resolved configuration stored in every output.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

from powderwaves.errors import InputError

from .media import FIELD  # noqa: E402 - the field medium (moduli fields of the packing)
from .media import MEDIA as MODELS  # noqa: E402 - the continuum media, named by the origin of alpha

OBSERVABLES = ("tof_velocity", "energy_velocity", "energy_fraction_near_wall", "front_velocity",
               "first_signal_velocity")
BRANCHES = ("L", "T", "R")


def _f(default, help: str, unit: str = "1"):
    meta = {"help": help, "unit": unit}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def _pos(where: str, v, zero_ok: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise InputError(f"{where} must be a {'non-negative' if zero_ok else 'positive'} number, got {v!r}")
    return float(v)


def _int(where: str, v, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise InputError(f"{where} must be an integer >= {lo}, got {v!r}")
    return int(v)


def _choice(where: str, v, choices) -> str:
    if v not in choices:
        raise InputError(f"{where} must be one of {', '.join(map(repr, choices))}, got {v!r}")
    return v


def _list(where: str, v) -> list:
    if not isinstance(v, list) or not v:
        raise InputError(f"{where} must be a non-empty list, got {v!r}")
    return v


def _bool(where: str, v) -> bool:
    if not isinstance(v, bool):
        raise InputError(f"{where} must be true or false, got {v!r}")
    return v


@dataclass
class Experiment:
    polarizations: list = _f(["P", "S"], "drive along x (P) and/or y (S)")
    omegas: list = _f([0.1, 1.0], "drive frequencies", "omega*")
    amplitude: float = _f(1e-6, "drive amplitude A (the model is linear)", "d_max")
    samples: list = _f([1], "packing seeds, one packing (sample) per seed")
    wall_width: float = _f(2.0, "width of each wall strip", "d_max")
    records: int = _f(200, "recorded times per run")
    safety: float = _f(0.5, "time step as a fraction of the stable limit 2/omega_max")
    t_end: float = _f(0.0, "run time (0: powderwaves.drive.run_length, max(L_free/C, 1.25 x 2pi/omega), C = C_p for P, C_s for S)", "t0")

    def check(self, w="experiment"):
        self.polarizations = [_choice(f"[{w}] polarizations", str(p).upper() if isinstance(p, str) else p, ("P", "S"))
                              for p in _list(f"[{w}] polarizations", self.polarizations)]
        if len(set(self.polarizations)) != len(self.polarizations):
            raise InputError(f"[{w}] polarizations has a repeated entry: {self.polarizations}")
        self.omegas = [_pos(f"[{w}] omegas", o) for o in _list(f"[{w}] omegas", self.omegas)]
        self.amplitude = _pos(f"[{w}] amplitude", self.amplitude)
        self.samples = [_int(f"[{w}] samples", s, 0) for s in _list(f"[{w}] samples", self.samples)]
        if len(set(self.samples)) != len(self.samples):
            raise InputError(f"[{w}] samples has a repeated seed: {self.samples}")
        self.wall_width = _pos(f"[{w}] wall_width", self.wall_width)
        self.records = _int(f"[{w}] records", self.records, 2)
        self.safety = _pos(f"[{w}] safety", self.safety)
        if self.safety >= 1:
            raise InputError(f"[{w}] safety must be below 1 (the stable limit), got {self.safety!r}")
        self.t_end = _pos(f"[{w}] t_end", self.t_end, zero_ok=True)


@dataclass
class Continuum:
    models: list = _f(["classical", "cosserat-static"], "continuum models compared with the DEM")
    dim: int = _f(1, "1: fields uniform across the height; 2: a 2D sample")
    order: int = _f(1, "Lagrange order of u")
    length: float = _f(0.0, "sample length (0: the packing's, L_x - 2 wall_width)", "d_max")
    field_window: list = _f([8.0], "window widths of the cosserat-field medium's moduli grids (dem moduli --grid)", "d_max")
    field_omegas: list = _f([], "the drive frequencies the field medium runs ([]: every one of [experiment])", "omega*")
    field_polarizations: list = _f([], "the polarizations the field medium runs ([]: every one of [experiment])")
    field_per_slice: int = _f(0, "elements per d_max of the field medium (0: from the drive, as the other media)")

    def check(self, w="continuum"):
        self.models = [_choice(f"[{w}] models", m, MODELS) for m in _list(f"[{w}] models", self.models)]
        if len(set(self.models)) != len(self.models):
            raise InputError(f"[{w}] models has a repeated entry: {self.models}")
        fw = self.field_window if isinstance(self.field_window, list) else [self.field_window]
        self.field_window = [_pos(f"[{w}] field_window", x) for x in _list(f"[{w}] field_window", fw)]
        if len(set(self.field_window)) != len(self.field_window):
            raise InputError(f"[{w}] field_window has a repeated width: {self.field_window}")
        if not isinstance(self.field_omegas, list):
            raise InputError(f"[{w}] field_omegas must be a list, got {self.field_omegas!r}")
        self.field_omegas = [_pos(f"[{w}] field_omegas", o) for o in self.field_omegas]
        if not isinstance(self.field_polarizations, list):
            raise InputError(f"[{w}] field_polarizations must be a list, got {self.field_polarizations!r}")
        self.field_polarizations = [_choice(f"[{w}] field_polarizations", str(p).upper() if isinstance(p, str) else p,
                                            ("P", "S")) for p in self.field_polarizations]
        self.field_per_slice = _int(f"[{w}] field_per_slice", self.field_per_slice, 0)
        self.dim = int(_choice(f"[{w}] dim", self.dim, (1, 2)))
        self.order = int(_choice(f"[{w}] order", self.order, (1, 2)))
        self.length = _pos(f"[{w}] length", self.length, zero_ok=True)
        if 0 < self.length < 2:
            raise InputError(f"[{w}] length must be at least 2 d_max, got {self.length!r}")


@dataclass
class Observables:
    which: list = _f(["tof_velocity", "energy_velocity", "energy_fraction_near_wall"], "observables compared")
    tolerance: float = _f(0.1, "relative tolerance of a continuum against the DEM")
    rel: float = _f(0.3, "arrival threshold of the time of flight (x A): the bulk of the pulse")
    front_rel: float = _f(0.01, "arrival threshold of the DEM's earliest front, a precursor (x A)")
    first_rel: float = _f(0.01, "threshold of the first signal (x each slice's own maximum), a precursor")
    rel_energy: float = _f(0.01, "arrival threshold of the energy (x the largest slice energy)")
    skip: float = _f(5.0, "slices nearer the wall than this are not fitted", "d_max")
    near_wall: float = _f(10.0, "width of the near-wall strip of the energy fraction", "d_max")
    branches: list = _f(["L", "T", "R"], "dispersion branches asked (frequency and width at sampled k)")
    branch_k: int = _f(4, "wave numbers sampled per branch (evenly over the computed k)")

    def check(self, w="observables"):
        self.which = [_choice(f"[{w}] which", o, OBSERVABLES) for o in _list(f"[{w}] which", self.which)]
        self.tolerance = _pos(f"[{w}] tolerance", self.tolerance)
        for k in ("rel", "front_rel", "first_rel", "rel_energy"):
            v = _pos(f"[{w}] {k}", getattr(self, k))
            if v >= 1:
                raise InputError(f"[{w}] {k} must be below 1, got {v!r}")
            setattr(self, k, v)
        self.skip = _pos(f"[{w}] skip", self.skip, zero_ok=True)
        self.near_wall = _pos(f"[{w}] near_wall", self.near_wall)
        if not isinstance(self.branches, list):
            raise InputError(f"[{w}] branches must be a list, got {self.branches!r}")
        self.branches = [_choice(f"[{w}] branches", b, BRANCHES) for b in self.branches]
        self.branch_k = _int(f"[{w}] branch_k", self.branch_k, 1)


@dataclass
class DispersionScene:
    enabled: bool = _f(True, "compute the dispersion of the packing's linear network")
    direction: str = _f("x", "wave vector direction")
    kmax: float = _f(2.0, "largest wave number", "1/d_max")
    method: str = _f("modes", "modes (eigenmodes) or time (standing waves)")
    broadening: float = _f(0.02, "Lorentzian half width eta_k = broadening k", "d_max omega*")
    samples: str = _f("first", "first: the first sample only; all: every sample")

    def check(self, w="dispersion"):
        self.enabled = _bool(f"[{w}] enabled", self.enabled)
        self.direction = _choice(f"[{w}] direction", self.direction, ("x", "y"))
        self.kmax = _pos(f"[{w}] kmax", self.kmax)
        self.method = _choice(f"[{w}] method", self.method, ("modes", "time"))
        self.broadening = _pos(f"[{w}] broadening", self.broadening)
        self.samples = _choice(f"[{w}] samples", self.samples, ("first", "all"))


@dataclass
class FitScene:
    enabled: bool = _f(True, "fit the reduced Cosserat medium to the DEM dispersions (needs [dispersion])")
    free: list = _f(["alpha", "J", "beta"], "fitted parameters (C11, G, alpha, J, beta, gamma)")
    n_boot: int = _f(50, "bootstrap refits of the uncertainty (0: none)")

    def check(self, w="fit"):
        self.enabled = _bool(f"[{w}] enabled", self.enabled)
        self.free = [_choice(f"[{w}] free", p, ("C11", "G", "alpha", "J", "beta", "gamma"))
                     for p in _list(f"[{w}] free", self.free)]
        self.n_boot = _int(f"[{w}] n_boot", self.n_boot, 0)


@dataclass
class ContrastScene:
    enabled: bool = _f(True, "the DEM waves against the continua on the DEM's own durations (compare.contrast)")

    def check(self, w="contrast"):
        self.enabled = _bool(f"[{w}] enabled", self.enabled)


@dataclass
class ModuliScene:
    omega0_duration: float = _f(100.0, "duration of the free-rotation run that measures omega0", "t0")

    def check(self, w="moduli"):
        self.omega0_duration = _pos(f"[{w}] omega0_duration", self.omega0_duration)


@dataclass
class StudyScene:
    accept_unconverged: bool = _f(False, "use a packing that ended unconverged (warned, recorded)")
    force_model: str = _f("", "run only this continuum medium ('' : all of [continuum] models)")

    def check(self, w="study"):
        self.accept_unconverged = _bool(f"[{w}] accept_unconverged", self.accept_unconverged)
        if self.force_model:
            _choice(f"[{w}] force_model", self.force_model, MODELS)


@dataclass
class Report:
    title: str = _f("powderwaves study", "title of the report")
    force_network: bool = _f(True, "draw the force network of the first packing")
    formats: list = _f(["png", "pdf"], "formats of DIR/figures")

    def check(self, w="report"):
        if not isinstance(self.title, str):
            raise InputError(f"[{w}] title must be text, got {self.title!r}")
        self.force_network = _bool(f"[{w}] force_network", self.force_network)
        self.formats = [_choice(f"[{w}] formats", x, ("png", "pdf", "svg")) for x in _list(f"[{w}] formats", self.formats)]
        if "png" not in self.formats:
            raise InputError(f"[{w}] formats must include 'png' (the report embeds it), got {self.formats!r}")


STUDY_TABLES = {"experiment": Experiment, "continuum": Continuum, "observables": Observables,
                "dispersion": DispersionScene, "fit": FitScene, "contrast": ContrastScene, "moduli": ModuliScene, "study": StudyScene, "report": Report}


@dataclass
class Scene:
    """A validated scene: the packing parameters (dem.params) and the study tables."""

    contact: object
    sizes: object
    assembly: object
    experiment: Experiment
    continuum: Continuum
    observables: Observables
    dispersion: DispersionScene
    fit: FitScene
    contrast: ContrastScene
    moduli: ModuliScene
    study: StudyScene
    report: Report
    source: str = ""

    @property
    def models(self) -> list:
        """The homogeneous continuum models that run at ``[continuum] dim``: the forced one, or
        those of ``[continuum] models``; the field medium (:attr:`field_windows`) apart, beside
        its homogeneous mean "cosserat-static"."""
        if self.study.force_model:
            return ["cosserat-static"] if self.study.force_model == FIELD else [self.study.force_model]
        return [m for m in self.continuum.models if m != FIELD]

    @property
    def field_windows(self) -> list:
        """The window widths [d_max] of the field medium's levels ([] when it does not run)."""
        on = (self.study.force_model == FIELD) or (not self.study.force_model and FIELD in self.continuum.models)
        return list(self.continuum.field_window) if on else []

    def field_runs(self) -> list:
        """The (polarization, ω) the field medium runs: the experiment's, restricted by
        ``[continuum] field_polarizations`` and ``field_omegas``."""
        ex, co = self.experiment, self.continuum
        return [(p, w) for p in ex.polarizations if not co.field_polarizations or p in co.field_polarizations
                for w in ex.omegas if not co.field_omegas or w in co.field_omegas]

    def packing_params(self, seed: int):
        """(ContactParams, SizeParams, AssemblyParams) of the sample of ``seed``."""
        from dataclasses import replace

        return self.contact, self.sizes, replace(self.assembly, seed=int(seed))

    def as_dict(self) -> dict:
        """The resolved configuration (JSON-ready), stored in every output of a study."""
        import json

        d = {k: asdict(getattr(self, k)) for k in ("contact", "sizes", "assembly", *STUDY_TABLES)}
        d["assembly"].pop("seed", None)  # the seeds are [experiment] samples
        d["source"] = self.source
        return json.loads(json.dumps(d, default=str))


def _table(cls, table, name: str, where: str):
    if not isinstance(table, dict):
        raise InputError(f"{where}: [{name}] must be a table, got {table!r}")
    names = [f.name for f in fields(cls)]
    for k in table:
        if k not in names:
            raise InputError(f"{where}: unknown key {k!r} in [{name}] (known: {', '.join(names)})")
    obj = cls(**table)
    try:
        obj.check()
    except InputError as e:
        raise InputError(f"{where}: {e}")
    return obj


def from_dict(scene: dict, where: str = "scene", overrides: dict | None = None) -> Scene:
    """A validated :class:`Scene` from the tables of a TOML file with ``overrides``
    ({table: {key: value}}, the command line) on top."""
    from dem.params import SECTIONS, from_table

    known = list(SECTIONS) + list(STUDY_TABLES)
    for k in scene:
        if k not in known:
            raise InputError(f"{where}: unknown table [{k}] (known: {', '.join(known)})")
    for k in known:
        if not isinstance(scene.get(k, {}), dict):
            raise InputError(f"{where}: [{k}] must be a table, got {scene[k]!r}")
    tables = {k: dict(scene.get(k, {})) for k in known}
    for t, kv in (overrides or {}).items():
        tables[t].update({k: v for k, v in kv.items() if v is not None})
    if "seed" in tables["assembly"]:  # a packing scene's one seed is the study's one sample
        seed = tables["assembly"].pop("seed")
        if "samples" in tables["experiment"]:
            raise InputError(f"{where}: [assembly] seed and [experiment] samples both given (keep samples)")
        tables["experiment"]["samples"] = [seed]
    try:
        cp, sp, ap = (from_table(cls, tables[s], where, s) for s, cls in SECTIONS.items())
    except InputError as e:
        msg = str(e)
        raise InputError(msg if msg.startswith(where) else f"{where}: {msg}")
    if sp.d_max != 1.0:
        raise InputError(f"{where}: [sizes] d_max is the length unit and must be 1")
    study = {k: _table(cls, tables[k], k, where) for k, cls in STUDY_TABLES.items()}
    sc = Scene(cp, sp, ap, **study, source=where)
    co = sc.continuum
    missing = [w for w in co.field_omegas if w not in sc.experiment.omegas]
    if missing:
        raise InputError(f"{where}: [continuum] field_omegas {missing} are not among [experiment] omegas "
                         f"{sc.experiment.omegas}")
    missing = [p for p in co.field_polarizations if p not in sc.experiment.polarizations]
    if missing:
        raise InputError(f"{where}: [continuum] field_polarizations {missing} are not among [experiment] "
                         f"polarizations {sc.experiment.polarizations}")
    if sc.field_windows and "cosserat-static" not in sc.models:
        raise InputError(f"{where}: [continuum] models 'cosserat-field' needs 'cosserat-static' beside it "
                         "(its homogeneous mean, the baseline of what the field recovers)")
    if "cosserat-fit" in sc.models and not (sc.dispersion.enabled and sc.fit.enabled):
        raise InputError(f"{where}: [continuum] models 'cosserat-fit' needs [dispersion] enabled = true and "
                         "[fit] enabled = true")
    return sc


def load_scene(path, overrides: dict | None = None) -> Scene:
    """Read and validate a scene file (one-line InputError: not TOML, unknown key, bad value)."""
    from powderwaves.files import load_toml

    return from_dict(load_toml(path), where=str(path), overrides=overrides)


def overrides_from_args(args) -> dict:
    """The command-line overrides of ``compare study`` as {table: {key: value}}."""
    from powderwaves.errors import float_list

    o: dict = {"assembly": {}, "experiment": {}, "continuum": {}, "study": {}}
    if getattr(args, "n", None) is not None:
        o["assembly"]["n"] = args.n
    if getattr(args, "seeds", None) is not None:
        try:
            o["experiment"]["samples"] = [int(s) for s in str(args.seeds).split(",") if s.strip()]
        except ValueError:
            raise InputError(f"--seeds: cannot parse {args.seeds!r} as comma-separated integers")
    if getattr(args, "omega", None) is not None:
        o["experiment"]["omegas"] = float_list(args.omega, "--omega")
    if getattr(args, "polarization", None) is not None:
        o["experiment"]["polarizations"] = [s.strip() for s in str(args.polarization).split(",") if s.strip()]
    if getattr(args, "dim", None) is not None:
        o["continuum"]["dim"] = args.dim
    if getattr(args, "force_model", None) is not None:
        o["study"]["force_model"] = args.force_model
    if getattr(args, "accept_unconverged", False):
        o["study"]["accept_unconverged"] = True
    return o
