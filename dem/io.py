"""The packing file (HDF5): schema, atomic writes, reading with validation.

Schema (format ``powderwaves-packing``, version 1). Units: lengths d_max, masses m (d_max
disk), forces F0, stiffness F0/d_max, time t0 = 1/ω*.

Root attributes
    format, format_version, Kn, Kt, mu, F0, D0, pressure (P* = P d_max/F0 of the
    state, the measured value), pressure_target, seed, n_grains, phi (solid fraction),
    z (2 N_c / N, all contacts), time [t0], steps, config (JSON text of the resolved
    configuration: every parameter of the run), units (JSON text).
``cell/lengths`` (2,)            periodic cell L_x, L_y [d_max]
``cell/velocity`` (2,)           barostat rates dL/dt [d_max/t0] (resume)
``cell/tilt`` ()                 tilt xy [d_max]: the cell is spanned by (L_x, 0) and (xy, L_y)
                                 (dem.neighbors); 0 (a rectangle) when absent
``cell/tilt_rate`` ()            shear rate γ̇ of the cell [1/t0] (resume); 0 when absent
``grains/position`` (N, 2)       centres in the cell, 0 <= y < L_y, 0 <= x < L_x [d_max]
``grains/radius`` (N,)           [d_max]
``grains/mass`` (N,)             [m] = (4/π) π R² = 4 R²
``grains/inertia`` (N,)          m R²/2 [m d_max²]
``grains/rotation`` (N,)         accumulated rotation [rad]
``grains/velocity`` (N, 2)       [d_max/t0] (resume)
``grains/angular_velocity`` (N,) [rad/t0] (resume)
``contacts/i``, ``contacts/j``   (N_c,) int, i < j
``contacts/normal`` (N_c, 2)     unit vector from i to j (nearest image)
``contacts/overlap`` (N_c,)      h = R_i + R_j − |r_j − r_i| [d_max] (negative in a gap < D0)
``contacts/normal_force``        N [F0], positive repulsive, adhesion included (K_n h − F0)
``contacts/tangential_force``    T [F0] along t = ẑ × n; force on i from j = −N n + T t,
                                 torque on i = R_i T, on j = R_j T
``contacts/tangential_spring``   (N_c,) elastic tangential displacement ξ [d_max] (history, resume)
``contacts/rolling_spring``      (N_c,) optional rolling history [rad]
``engine/{force,torque,stress,strain_rate}`` and attribute ``engine/dt``: optional engine
                                 state (engine units, see dem.state) for a bitwise continuation
``ladder/<k>/...``               the equilibrium state at each rung of the pressure ladder,
                                 with the same attributes and groups as the root.

Loading restores the state exactly (float64 everywhere).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from powderwaves.files import atomic_path, open_h5_read

from powderwaves.errors import InputError

FORMAT = "powderwaves-packing"
FORMAT_VERSION = 1

UNITS = {
    "length": "d_max",
    "mass": "m (mass of a d_max disk)",
    "force": "F0",
    "stiffness": "F0/d_max",
    "time": "t0 = 1/omega* = sqrt(m/Kn)",
    "pressure": "P* = P d_max / F0",
    "rotation": "rad",
}

PARAM_ATTRS = ("Kn", "Kt", "mu", "F0", "D0")


class GrainsInCell:
    """Counts and cell area of a set of grains with contacts (``radius``, ``ci``, ``lengths``),
    shared by the packing and the linear network (dem.linear.Network)."""

    @property
    def n(self) -> int:
        return len(self.radius)

    @property
    def n_contacts(self) -> int:
        return len(self.ci)

    @property
    def area(self) -> float:
        return float(self.lengths[0] * self.lengths[1])


@dataclass
class Packing(GrainsInCell):
    """A packing state (see module docstring for units)."""

    lengths: np.ndarray
    position: np.ndarray
    radius: np.ndarray
    params: dict  # Kn, Kt, mu, F0, D0 (+ anything else of the contact law)
    rotation: np.ndarray | None = None
    velocity: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    cell_velocity: np.ndarray | None = None
    tilt: float = 0.0  # xy [d_max]: a_2 = (xy, L_y)
    tilt_rate: float = 0.0  # γ̇ [1/t0]
    mass: np.ndarray | None = None
    inertia: np.ndarray | None = None
    ci: np.ndarray | None = None
    cj: np.ndarray | None = None
    normal: np.ndarray | None = None
    overlap: np.ndarray | None = None
    normal_force: np.ndarray | None = None
    tangential_force: np.ndarray | None = None
    tangential_spring: np.ndarray | None = None
    rolling_spring: np.ndarray | None = None
    pressure: float = float("nan")  # measured P*
    pressure_target: float = float("nan")
    seed: int = -1
    time: float = 0.0
    steps: int = 0
    config: dict = field(default_factory=dict)
    # engine state for an exact (bitwise) continuation, in engine units (dem.state):
    engine_force: np.ndarray | None = None  # (N, 2) [K_n d_max]
    engine_torque: np.ndarray | None = None  # (N,) [K_n d_max^2]
    engine_stress: np.ndarray | None = None  # (4,) xx, yy, xy, yx [K_n]
    engine_strain_rate: np.ndarray | None = None  # (2,) dln L/dt [1/t0]
    engine_dt: float | None = None  # [t0]
    # the grains are stored in the engine's order (dem.integrate.sort_grains: list-cell order
    # at its last re-sort); grain_id[k] is the index grain k had in the state the run started
    # from (None: that order, 0 .. N-1)
    grain_id: np.ndarray | None = None  # (N,) int64

    def __post_init__(self):
        self.lengths = np.asarray(self.lengths, float).reshape(2)
        self.tilt = float(self.tilt)
        self.tilt_rate = float(self.tilt_rate)
        if not np.isfinite(self.tilt) or abs(self.tilt) >= 0.5 * self.lengths[0]:
            raise InputError(f"cell tilt {self.tilt} outside (-L_x/2, L_x/2)")
        self.position = np.asarray(self.position, float).reshape(-1, 2)
        self.radius = np.asarray(self.radius, float).reshape(-1)
        n = len(self.radius)
        if self.mass is None:
            self.mass = 4.0 * self.radius**2
        if self.inertia is None:
            self.inertia = 0.5 * self.mass * self.radius**2
        z = np.zeros(n)
        for name in ("rotation", "angular_velocity"):
            if getattr(self, name) is None:
                setattr(self, name, z.copy())
        if self.velocity is None:
            self.velocity = np.zeros((n, 2))
        if self.cell_velocity is None:
            self.cell_velocity = np.zeros(2)
        if self.ci is None:
            self.ci = np.zeros(0, np.int64)
            self.cj = np.zeros(0, np.int64)
            self.normal = np.zeros((0, 2))
            for name in ("overlap", "normal_force", "tangential_force", "tangential_spring"):
                setattr(self, name, np.zeros(0))

    @property
    def phi(self) -> float:
        """Solid fraction Σ π R² / (L_x L_y)."""
        return float(np.pi * np.sum(self.radius**2) / self.area)

    @property
    def z(self) -> float:
        """Coordination number 2 N_c / N (all contacts)."""
        return 2.0 * self.n_contacts / max(self.n, 1)


def _ds(g, name, data, unit, dtype=float):
    d = g.create_dataset(name, data=np.asarray(data, dtype=dtype))
    d.attrs["unit"] = unit
    return d


def write_group(g, pk: Packing) -> None:
    """Write one packing state into an open HDF5 group (root or ladder rung)."""
    g.attrs["format"] = FORMAT
    g.attrs["format_version"] = FORMAT_VERSION
    for k in PARAM_ATTRS:
        if k not in pk.params:
            raise InputError(f"packing to write lacks the contact parameter {k}")
        g.attrs[k] = float(pk.params[k])
    g.attrs["pressure"] = float(pk.pressure)
    g.attrs["pressure_target"] = float(pk.pressure_target)
    g.attrs["seed"] = int(pk.seed)
    g.attrs["n_grains"] = int(pk.n)
    g.attrs["phi"] = pk.phi
    g.attrs["z"] = pk.z
    g.attrs["time"] = float(pk.time)
    g.attrs["steps"] = int(pk.steps)
    g.attrs["config"] = json.dumps(pk.config, default=str)
    g.attrs["params"] = json.dumps(pk.params, default=str)
    g.attrs["units"] = json.dumps(UNITS)
    _ds(g, "cell/lengths", pk.lengths, "d_max")
    _ds(g, "cell/velocity", pk.cell_velocity, "d_max/t0")
    if pk.tilt != 0.0 or pk.tilt_rate != 0.0:
        _ds(g, "cell/tilt", pk.tilt, "d_max (a_2 = (xy, L_y))")
        _ds(g, "cell/tilt_rate", pk.tilt_rate, "1/t0")
    _ds(g, "grains/position", pk.position, "d_max")
    _ds(g, "grains/radius", pk.radius, "d_max")
    _ds(g, "grains/mass", pk.mass, "m")
    _ds(g, "grains/inertia", pk.inertia, "m d_max^2")
    _ds(g, "grains/rotation", pk.rotation, "rad")
    _ds(g, "grains/velocity", pk.velocity, "d_max/t0")
    _ds(g, "grains/angular_velocity", pk.angular_velocity, "rad/t0")
    if pk.grain_id is not None:
        _ds(g, "grains/id", pk.grain_id, "index in the run's initial state", dtype=np.int64)
    _ds(g, "contacts/i", pk.ci, "index", dtype=np.int64)
    _ds(g, "contacts/j", pk.cj, "index", dtype=np.int64)
    _ds(g, "contacts/normal", pk.normal, "1 (unit vector from i to j)")
    _ds(g, "contacts/overlap", pk.overlap, "d_max")
    _ds(g, "contacts/normal_force", pk.normal_force, "F0 (positive repulsive)")
    _ds(g, "contacts/tangential_force", pk.tangential_force, "F0 (along t = z x n)")
    _ds(g, "contacts/tangential_spring", pk.tangential_spring, "d_max")
    if pk.rolling_spring is not None:
        _ds(g, "contacts/rolling_spring", pk.rolling_spring, "rad")
    if pk.engine_force is not None:
        _ds(g, "engine/force", pk.engine_force, "K_n d_max")
        _ds(g, "engine/torque", pk.engine_torque, "K_n d_max^2")
        _ds(g, "engine/stress", pk.engine_stress, "K_n (xx, yy, xy, yx)")
        _ds(g, "engine/strain_rate", pk.engine_strain_rate, "1/t0")
        g["engine"].attrs["dt"] = float(pk.engine_dt or 0.0)


def write_states(path, pk: Packing, ladder: list[Packing] | None = None, attrs: dict | None = None) -> None:
    """Write ``pk`` at the root of ``path`` (atomically), the ladder states under ``ladder/k``
    and the extra root attributes ``attrs``."""
    import h5py

    with atomic_path(path, suffix=".h5") as tmp:
        with h5py.File(tmp, "w") as f:
            write_group(f, pk)
            for k, v in (attrs or {}).items():
                f.attrs[k] = v
            if ladder:
                lg = f.create_group("ladder")
                for k, st in enumerate(ladder):
                    write_group(lg.create_group(str(k)), st)


def write_packing(path, pk: Packing, ladder: list[Packing] | None = None) -> None:
    """Write ``pk`` at the root of ``path`` (atomically), with the ladder states under ``ladder/k``."""
    write_states(path, pk, ladder)


def read_group(g, where: str = "") -> Packing:
    """Read one packing state from an open HDF5 group; InputError on a wrong schema."""
    if g.attrs.get("format") != FORMAT:
        found = g.attrs.get("format")
        what = "format attribute missing" if found is None else f"format attribute {found!r}"
        raise InputError(f"{where}: not a powderwaves packing file ({what}, expected {FORMAT!r})")
    params = json.loads(g.attrs["params"]) if "params" in g.attrs else {}
    for k in PARAM_ATTRS:
        if k not in g.attrs:
            raise InputError(f"{where}: wrong packing schema (missing attribute {k})")
        params[k] = float(g.attrs[k])
    try:

        def opt(name):
            return g[name][()] if name in g else None

        pk = Packing(
            lengths=g["cell/lengths"][()],
            position=g["grains/position"][()],
            radius=g["grains/radius"][()],
            params=params,
            rotation=g["grains/rotation"][()],
            velocity=opt("grains/velocity"),
            angular_velocity=opt("grains/angular_velocity"),
            cell_velocity=opt("cell/velocity"),
            tilt=float(opt("cell/tilt") or 0.0),
            tilt_rate=float(opt("cell/tilt_rate") or 0.0),
            mass=g["grains/mass"][()],
            inertia=g["grains/inertia"][()],
            ci=g["contacts/i"][()].astype(np.int64),
            cj=g["contacts/j"][()].astype(np.int64),
            normal=g["contacts/normal"][()].reshape(-1, 2),
            overlap=g["contacts/overlap"][()],
            normal_force=g["contacts/normal_force"][()],
            tangential_force=g["contacts/tangential_force"][()],
            tangential_spring=opt("contacts/tangential_spring"),
            rolling_spring=opt("contacts/rolling_spring"),
            pressure=float(g.attrs.get("pressure", np.nan)),
            pressure_target=float(g.attrs.get("pressure_target", np.nan)),
            seed=int(g.attrs.get("seed", -1)),
            time=float(g.attrs.get("time", 0.0)),
            steps=int(g.attrs.get("steps", 0)),
            config=json.loads(g.attrs.get("config", "{}")),
            grain_id=opt("grains/id"),
        )
    except KeyError as e:
        raise InputError(f"{where}: wrong packing schema (missing {e})")
    if "engine/force" in g:
        pk.engine_force = g["engine/force"][()]
        pk.engine_torque = g["engine/torque"][()]
        pk.engine_stress = g["engine/stress"][()]
        pk.engine_strain_rate = g["engine/strain_rate"][()]
        pk.engine_dt = float(g["engine"].attrs.get("dt", 0.0)) or None
    if pk.tangential_spring is None:
        pk.tangential_spring = pk.tangential_force / params["Kt"]
    n = pk.n
    if pk.position.shape != (n, 2) or pk.mass.shape != (n,) or n < 1:
        raise InputError(f"{where}: inconsistent grain arrays")
    if pk.grain_id is not None and (pk.grain_id.shape != (n,) or pk.grain_id.dtype.kind != "i"):
        raise InputError(f"{where}: inconsistent grain ids")
    nc = len(pk.ci)
    if not all(len(a) == nc for a in (pk.cj, pk.normal, pk.overlap, pk.normal_force, pk.tangential_force)):
        raise InputError(f"{where}: inconsistent contact arrays")
    return pk


def read_packing(path, rung: int | None = None) -> Packing:
    """Read the final state (root) of a packing file, or ladder rung ``rung``."""
    with open_h5_read(path) as f:
        if rung is None:
            return read_group(f, str(path))
        if "ladder" not in f or str(rung) not in f["ladder"]:
            raise InputError(f"{path}: no ladder rung {rung}")
        return read_group(f["ladder"][str(rung)], f"{path}:ladder/{rung}")


def read_ladder(path) -> list[Packing]:
    """All ladder states of a packing file, in order."""
    with open_h5_read(path) as f:
        return _ladder(f, path)


def _ladder(f, path) -> list[Packing]:
    if "ladder" not in f:
        return []
    return [read_group(f["ladder"][k], f"{path}:ladder/{k}") for k in sorted(f["ladder"].keys(), key=int)]


# ---- checkpoints of the assembly (dem.assemble): a packing file with the stage's bookkeeping

def checkpoint_path(out) -> str:
    """The checkpoint of the assembly writing the packing ``out``."""
    return str(out) + ".ckpt.h5"


def write_checkpoint(path, pk: Packing, ladder: list[Packing], info: dict) -> None:
    """The live state ``pk``, the ladder so far and the assembly's bookkeeping ``info`` (JSON)."""
    write_states(path, pk, ladder, {"assembly_state": json.dumps(info)})


def read_checkpoint(path) -> tuple[Packing, list[Packing], dict]:
    """(state, ladder, info) of a checkpoint written by :func:`write_checkpoint`."""
    with open_h5_read(path) as f:
        if "assembly_state" not in f.attrs:
            raise InputError(f"{path}: not a pack checkpoint")
        info = json.loads(f.attrs["assembly_state"])
        return read_group(f, str(path)), _ladder(f, path), info
