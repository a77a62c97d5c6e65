"""The moduli record: the linear moduli of a packing with the size of the sample they come
from, written by ``python -m dem moduli PACK.h5 --out moduli.json`` and read by
``python -m cosserat … --from-moduli moduli.json``.

The record carries what the continuum needs to stand for the same sample as the packing:
the moduli and inertia densities (the material) and the periodic cell L_x × L_y with the
grain count and the solid fraction (the sample). Units (:data:`powderwaves.units.MODULI`):
moduli in K_N, ρ in m/d_max², J in m, ω0 in ω*, velocities in d_max ω*, lengths in d_max.

File: one JSON object on one line (so it is also the last JSON line a reader of
``dem moduli --json`` looks for)::

    {"format": "powderwaves-moduli", "format_version": 1, "C11": …, …, "L_x": …, "L_y": …,
     "n_grains": …, "phi": …, "source": "PACK.h5", "extra": {…}, "units": {…}}

``extra`` holds the rest of ``dem moduli``'s report (anisotropy, rattlers, the full tensor, …).
:meth:`ModuliRecord.read` refuses, in one line, a file that is not a record: an HDF5 file (a
packing given where its moduli are expected), text that is not JSON, a missing key, a value
of the wrong type, a unit that differs from this module's.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field, fields

from . import units
from .files import dumps, write_text_atomic
from .errors import InputError

FORMAT = "powderwaves-moduli"
FORMAT_VERSION = 1
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"

# Quantities that may be unmeasured (null in the file): ω0 with ``dem moduli --no-omega0``,
# α when the packing has no backbone that carries a moment.
OPTIONAL = ("alpha", "alpha_affine", "omega0")
UNITS = units.MODULI


@dataclass(frozen=True)
class ModuliRecord:
    """Moduli of a packing and the sample they belong to (units in :data:`UNITS`)."""

    C11: float  # ½(C_xxxx + C_yyyy), the seed's λ + 2μ [K_N]
    C22: float  # C_yyyy [K_N]
    C12: float  # C_xxyy [K_N]
    G: float  # orientation-averaged shear modulus μ [K_N]
    B: float  # bulk modulus [K_N]
    alpha: float | None  # couple modulus, m = 4α⟨θ⟩ [K_N]
    alpha_affine: float | None  # couple modulus of a uniform rotation at fixed centres [K_N]
    omega0: float | None  # free-rotation frequency [ω*]
    rho: float  # areal mass density [m/d_max²]
    J: float  # areal rotational inertia density [m]
    Cp: float  # √(C11/ρ) [d_max ω*]
    Cs: float  # √(G/ρ) [d_max ω*]
    L_x: float  # periodic cell length along x [d_max]
    L_y: float  # periodic cell length along y [d_max]
    n_grains: int
    phi: float  # solid fraction
    source: str = ""  # the packing file
    extra: dict = field(default_factory=dict)

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def from_moduli(cls, moduli: dict, lengths, source: str = "") -> "ModuliRecord":
        """The record of ``dem.moduli.compute_moduli``'s dict and the cell ``lengths`` [d_max]."""
        names = [f.name for f in fields(cls) if f.name not in ("L_x", "L_y", "source", "extra")]
        vals = {k: moduli.get(k) for k in names}
        vals["n_grains"] = int(vals["n_grains"])
        for k in OPTIONAL:  # not measured, or not finite (no backbone carries a moment)
            if vals[k] is not None and not math.isfinite(vals[k]):
                vals[k] = None
        extra = {k: v for k, v in moduli.items() if k not in names and k not in ("units", "source")}
        extra = json.loads(dumps(extra))  # as the file holds it: plain lists, non-finite as null
        rec = cls(**vals, L_x=float(lengths[0]), L_y=float(lengths[1]), source=str(source), extra=extra)
        return rec._checked("moduli")

    @property
    def area(self) -> float:
        """Cell area L_x L_y [d_max²]."""
        return self.L_x * self.L_y

    def to_dict(self) -> dict:
        d = {"format": FORMAT, "format_version": FORMAT_VERSION}
        d.update(asdict(self))
        d["units"] = dict(UNITS)
        return d

    # ---- files --------------------------------------------------------------------------
    def write(self, path) -> None:
        """Write the record atomically to ``path`` (one JSON line, module doc)."""
        write_text_atomic(path, dumps(self.to_dict()) + "\n")

    @classmethod
    def read(cls, path) -> "ModuliRecord":
        """Read a record; one-line InputError for anything that is not one (module doc)."""
        obj = read_json_object(path)
        if obj.get("format") != FORMAT:
            raise InputError(f"{os.fspath(path)}: not a moduli record (no format {FORMAT!r}; "
                             "write one with 'python -m dem moduli PACK.h5 --out moduli.json')")
        return cls.from_dict(obj, where=os.fspath(path))

    @classmethod
    def from_dict(cls, obj: dict, where: str = "moduli record") -> "ModuliRecord":
        version = obj.get("format_version")
        if version != FORMAT_VERSION:
            raise InputError(f"{where}: moduli record format_version {version!r}, this code reads {FORMAT_VERSION}")
        vals = {}
        for f in fields(cls):
            if f.name == "extra":
                vals["extra"] = obj.get("extra") or {}
                if not isinstance(vals["extra"], dict):
                    raise InputError(f"{where}: moduli record key 'extra' must be an object")
                continue
            if f.name == "source":
                vals["source"] = str(obj.get("source") or "")
                continue
            if f.name not in obj:
                raise InputError(f"{where}: moduli record lacks {f.name!r}")
            vals[f.name] = obj[f.name]
        file_units = obj.get("units") or {}
        if not isinstance(file_units, dict):
            raise InputError(f"{where}: moduli record key 'units' must be an object")
        for k, u in file_units.items():
            if k in UNITS and u != UNITS[k]:
                raise InputError(f"{where}: {k!r} is in {u!r}, expected {UNITS[k]!r}")
        return cls(**vals)._checked(where)

    def _checked(self, where: str) -> "ModuliRecord":
        """Self, after checking every value's type and sign (one-line InputError)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("source", "extra"):
                continue
            if f.name == "n_grains":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise InputError(f"{where}: 'n_grains' must be a positive integer, got {v!r}")
                continue
            if v is None and f.name in OPTIONAL:
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{where}: {f.name!r} must be a finite number, got {v!r}")
        for name in ("rho", "J", "L_x", "L_y", "phi"):
            if not getattr(self, name) > 0:
                raise InputError(f"{where}: {name!r} must be positive, got {getattr(self, name)!r}")
        return self


def last_json_object(text: str) -> "dict | None":
    """The JSON object of a text: the last line that is one (a ``--json`` command's stdout),
    else the whole text (a pretty-printed object); None when there is none."""
    for line in reversed([ln.strip() for ln in text.splitlines() if ln.strip()]):
        if line.startswith("{"):
            try:
                obj = json.loads(line)
            except ValueError:
                continue
            if isinstance(obj, dict):
                return obj
    try:
        obj = json.loads(text)
    except ValueError:
        return None
    return obj if isinstance(obj, dict) else None


def read_json_object(path) -> dict:
    """The JSON object of a file: the whole file, or its last line that is a JSON object
    (the last line of a ``--json`` command's stdout). One-line InputError otherwise."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"moduli file not found: {path}")
    with open(path, "rb") as f:
        raw = f.read()
    if raw.startswith(HDF5_SIGNATURE):
        raise InputError(f"{path}: an HDF5 file, expected a moduli JSON file "
                         "(write one with 'python -m dem moduli PACK.h5 --out moduli.json')")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file, expected a moduli JSON file")
    obj = last_json_object(text)
    if obj is not None:
        return obj
    raise InputError(f"{path}: no JSON object found (expected a moduli record or the last line of "
                     "'python -m dem moduli PACK.h5 --json')")


def read_moduli(path) -> "ModuliRecord | dict":
    """A moduli record, or, for a file that is not one, the plain moduli object of
    ``dem moduli --json`` (its last line; no sample size). One-line InputError otherwise."""
    obj = read_json_object(path)
    if obj.get("format") == FORMAT:
        return ModuliRecord.from_dict(obj, where=os.fspath(path))
    if "format" in obj:
        raise InputError(f"{os.fspath(path)}: format {obj['format']!r} is not a moduli record")
    return obj
