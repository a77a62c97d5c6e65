"""The waves HDF5 layout, written identically by the DEM (``dem waves``) and the continuum
(``cosserat waves``) so that one observables code (:mod:`powderwaves.observables`) measures both.

Layout (units in each dataset's ``unit`` attribute: lengths in d_max, time in
t0 = 1/ω*, energies in K_N d_max²)::

    /                       attrs: format="powderwaves-waves", format_version, model
                                   ("dem-linear", "cosserat-1d", "cosserat-2d", ...),
                                   config (JSON text of the resolved configuration),
                                   units (JSON text), source (input file, informative)
    /runs/<k>               one group per drive (k = 0, 1, ...), attrs:
                                   polarization ("P" along x, "S" along y), omega [ω*],
                                   amplitude [d_max], drive_duration [t0] (= 2π/ω),
                                   wall_x [d_max] (x of the driven wall), length [d_max]
        slices/x            (n_slices,) slice centres [d_max]; slice width in attr ``width``
        time                (n_t,) [t0]
        fields/ux, uy       (n_t, n_slices) mass-averaged displacement per slice [d_max]
        fields/theta        (n_t, n_slices) mass-averaged rotation per slice [rad]
        fields/theta_rms    (n_t, n_slices) optional: mass-weighted std of grain rotations
                            about the slice mean (incoherent part) [rad]
        energy/kinetic      (n_t, n_slices) kinetic energy per slice [K_N d_max²]
        energy/elastic      (n_t, n_slices) elastic energy per slice [K_N d_max²]
        energy/total        (n_t,) optional: total energy of the sample [K_N d_max²]

Energies are in units of K_N d_max² (ω* = 1 makes m ω*² d_max² = K_N d_max²); time in t0.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import drive, units
from .files import atomic_path, open_h5_read

from .errors import InputError

FORMAT = "powderwaves-waves"
FORMAT_VERSION = 1

UNITS = units.WAVES


@dataclass
class WaveRun:
    """One driven run recorded on slices. Arrays are (n_t, n_slices) unless noted."""

    polarization: str  # "P" (drive along x) or "S" (drive along y)
    omega: float  # [ω*]
    amplitude: float  # [d_max]
    x: np.ndarray  # (n_slices,) slice centres [d_max]
    time: np.ndarray  # (n_t,) [t0]
    ux: np.ndarray
    uy: np.ndarray
    theta: np.ndarray
    kinetic: np.ndarray
    elastic: np.ndarray
    wall_x: float = 0.0  # [d_max]
    length: float = float("nan")  # [d_max]
    slice_width: float = 1.0  # [d_max]
    theta_rms: np.ndarray | None = None
    total: np.ndarray | None = None  # (n_t,)
    extra: dict = field(default_factory=dict)  # extra scalar attributes

    @property
    def drive_duration(self) -> float:
        """Duration of the one-period drive, 2π/ω [t0] (:func:`powderwaves.drive.duration`)."""
        return drive.duration(self.omega)

    @property
    def energy(self) -> np.ndarray:
        """Kinetic + elastic energy per slice, (n_t, n_slices) [K_N d_max²]."""
        return self.kinetic + self.elastic

    @property
    def total_energy(self) -> np.ndarray:
        """Total energy of the sample against time [K_N d_max²]."""
        return self.total if self.total is not None else self.energy.sum(axis=1)


def _ds(g, name, data, unit):
    d = g.create_dataset(name, data=np.asarray(data, dtype=float))
    d.attrs["unit"] = unit
    return d


def write_waves(path, runs: list[WaveRun], model: str, config: dict, source: str = "") -> None:
    """Write runs atomically to ``path`` in the layout of this module."""
    import h5py

    with atomic_path(path, suffix=".h5") as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["model"] = model
            f.attrs["config"] = json.dumps(config, default=str)
            f.attrs["units"] = json.dumps(UNITS)
            f.attrs["source"] = str(source)
            runs_g = f.create_group("runs")
            for k, r in enumerate(runs):
                g = runs_g.create_group(str(k))
                g.attrs["polarization"] = r.polarization
                g.attrs["omega"] = float(r.omega)
                g.attrs["omega_unit"] = UNITS["omega"]
                g.attrs["amplitude"] = float(r.amplitude)
                g.attrs["drive_duration"] = r.drive_duration
                g.attrs["wall_x"] = float(r.wall_x)
                g.attrs["length"] = float(r.length)
                for key, val in r.extra.items():
                    g.attrs[key] = val
                xs = _ds(g, "slices/x", r.x, UNITS["x"])
                xs.attrs["width"] = float(r.slice_width)
                _ds(g, "time", r.time, UNITS["time"])
                for name in ("ux", "uy", "theta"):
                    _ds(g, f"fields/{name}", getattr(r, name), UNITS[name])
                if r.theta_rms is not None:
                    _ds(g, "fields/theta_rms", r.theta_rms, UNITS["theta_rms"])
                _ds(g, "energy/kinetic", r.kinetic, UNITS["kinetic"])
                _ds(g, "energy/elastic", r.elastic, UNITS["elastic"])
                if r.total is not None:
                    _ds(g, "energy/total", r.total, UNITS["total"])


def read_waves(path) -> tuple[dict, list[WaveRun]]:
    """Read a waves file; returns (root attributes, runs). One-line InputError on a wrong schema."""
    with open_h5_read(path) as f:
        if f.attrs.get("format") != FORMAT:
            from .inputs import MADE_BY, sniff

            raise InputError(f"{path}: this is {sniff(path).describe()}, not a waves file "
                             f"(format {FORMAT!r}; {MADE_BY['waves']})")
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        for key in ("config", "units"):
            try:
                attrs[key] = json.loads(attrs[key])
            except (KeyError, ValueError, TypeError):
                pass
        runs = []
        try:
            for k in sorted(f["runs"].keys(), key=int):
                g = f["runs"][k]
                ga = dict(g.attrs)
                known = {"polarization", "omega", "omega_unit", "amplitude", "drive_duration", "wall_x", "length"}
                runs.append(
                    WaveRun(
                        polarization=str(ga["polarization"]),
                        omega=float(ga["omega"]),
                        amplitude=float(ga["amplitude"]),
                        x=g["slices/x"][()],
                        slice_width=float(g["slices/x"].attrs.get("width", 1.0)),
                        time=g["time"][()],
                        ux=g["fields/ux"][()],
                        uy=g["fields/uy"][()],
                        theta=g["fields/theta"][()],
                        theta_rms=g["fields/theta_rms"][()] if "fields/theta_rms" in g else None,
                        kinetic=g["energy/kinetic"][()],
                        elastic=g["energy/elastic"][()],
                        total=g["energy/total"][()] if "energy/total" in g else None,
                        wall_x=float(ga.get("wall_x", 0.0)),
                        length=float(ga.get("length", np.nan)),
                        extra={a: v for a, v in ga.items() if a not in known},
                    )
                )
        except KeyError as e:
            raise InputError(f"{path}: wrong waves schema (missing {e})")
    return attrs, runs
