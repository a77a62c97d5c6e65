"""LAMMPS data files (``atom_style sphere``) to and from the packing schema.

Reading: ids, type, diameter, density, x, y (z ignored), box. Masses follow the project's
convention, not the file's density: m = 4 R² (2D density 4/π), I = m R²/2. Grains are
sorted by atom id; positions are wrapped into the periodic box [lo, hi) and shifted so the
cell starts at 0. Contacts are found from the geometry with the contact law: every pair
with overlap h ≥ −D0 − tol (tol = 1e-9 d_max, so that a pair exactly at touching or at the
end of the attraction range, as written with finite precision, counts as in contact) gets
normal n (i → j, minimum image), overlap h, N from the contact law
(dem.contact.normal_force) and tangential force and spring 0 (a data file has no history).

Writing: a data file for ``atom_style sphere`` with ``dimension 2`` (z = 0, thin z box);
density = 4/π per unit area (use ``set group all density/disc 1.2732395447351628`` in
the input script so that LAMMPS masses equal m = 4 R²).
"""
from __future__ import annotations

import numpy as np

from powderwaves.errors import InputError
from dem.contact import normal_force
from dem.io import Packing
from dem.params import ContactParams, from_table

TOUCH_TOL = 1e-9


def read_lammps_data(path, params: dict | None = None) -> Packing:
    """Read a LAMMPS ``atom_style sphere`` data file into a Packing (see module docstring);
    ``params``: contact-law parameters (dem.params.ContactParams fields; the rest default)."""
    p = from_table(ContactParams, dict(params or {}), str(path))
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text LAMMPS data file")
    natoms = None
    box = {}
    atoms_at = None
    for k, raw in enumerate(lines[1:], start=1):
        s = raw.strip()
        if s.startswith("Atoms"):
            style = s.split("#")[1].strip() if "#" in s else "sphere"
            if style != "sphere":
                raise InputError(f"{path}: atom style {style!r}, expected sphere")
            atoms_at = k
            break
        toks = s.split("#")[0].split()
        try:
            if len(toks) == 2 and toks[1] == "atoms":
                natoms = int(toks[0])
            elif len(toks) == 4 and toks[2].endswith("lo") and toks[3].endswith("hi"):
                box[toks[2][0]] = (float(toks[0]), float(toks[1]))
            elif len(toks) == 6 and toks[3:] == ["xy", "xz", "yz"]:
                box["tilt"] = float(toks[0])
                if float(toks[1]) != 0.0 or float(toks[2]) != 0.0:
                    raise InputError(f"{path}: tilts xz, yz of a 3D box (2D packings tilt in xy only)")
        except ValueError:
            raise InputError(f"{path}: malformed header line {s!r}")
    if natoms is None or atoms_at is None or "x" not in box or "y" not in box:
        raise InputError(f"{path}: not a LAMMPS data file with atoms, box and an Atoms section")
    rows = []
    for raw in lines[atoms_at + 1:]:
        line = raw.split("#")[0].strip()
        if not line:
            if rows:
                break
            continue
        if line[0].isalpha():
            break
        rows.append(line.split())
        if len(rows) == natoms:
            break
    if len(rows) != natoms:
        raise InputError(f"{path}: expected {natoms} atoms, found {len(rows)}")
    try:
        a = np.array([[float(t) for t in r[:7]] for r in rows])
    except (ValueError, IndexError):
        raise InputError(f"{path}: malformed Atoms line (expected id type diameter density x y z)")
    if a.shape[1] < 7:
        raise InputError(f"{path}: malformed Atoms line (expected id type diameter density x y z)")
    a = a[np.argsort(a[:, 0])]
    radius = 0.5 * a[:, 2]
    if natoms < 2:
        raise InputError(f"{path}: need at least 2 grains")
    if np.any(radius <= 0):
        raise InputError(f"{path}: non-positive diameter")
    lo = np.array([box["x"][0], box["y"][0]])
    L = np.array([box["x"][1] - box["x"][0], box["y"][1] - box["y"][0]])
    if np.any(L <= 0):
        raise InputError(f"{path}: empty box")
    from dem.neighbors import wrap_positions

    xy = float(box.get("tilt", 0.0))
    pos = np.ascontiguousarray(a[:, 4:6] - lo)
    wrap_positions(pos, L, xy)
    pk = Packing(lengths=L, position=pos, radius=radius, params=p.as_dict(), tilt=xy)
    fill_contacts(pk, tol=TOUCH_TOL)
    pk.config = {"source": str(path), "format": "lammps-data"}
    return pk


def fill_contacts(pk: Packing, tol: float = TOUCH_TOL) -> Packing:
    """Contacts of ``pk`` from the geometry: pairs with h ≥ −D0 − tol (zero tangential history)."""
    from dem.neighbors import build, wrap_positions

    p = ContactParams.from_dict(pk.params, "packing")
    pos = np.ascontiguousarray(pk.position, float).copy()
    L = np.asarray(pk.lengths, float)
    xy = float(pk.tilt)
    wrap_positions(pos, L, xy)
    extra = p.D0 + tol
    start, nbr, shx, shy = build(pos, pk.radius, L, extra, 2 * pk.radius.max() + extra, xy)
    ci = np.repeat(np.arange(pk.n), np.diff(start))
    cj = nbr
    d = pos[cj] - pos[ci] + np.stack([shx, shy], 1) * L
    d[:, 0] += shy * xy
    r = np.sqrt((d**2).sum(1))
    h = pk.radius[ci] + pk.radius[cj] - r
    nrm = d / r[:, None]
    N = normal_force(h, p.Kn, p.F0, p.D0)
    pk.position = pos
    pk.ci, pk.cj, pk.normal, pk.overlap, pk.normal_force = ci.astype(np.int64), cj.astype(np.int64), nrm, h, N
    pk.tangential_force = np.zeros(len(ci))
    pk.tangential_spring = np.zeros(len(ci))
    return pk


def write_lammps_data(path, pk: Packing, title: str = "powderwaves packing") -> None:
    """Write ``pk`` as a LAMMPS atom_style sphere data file (2D: z = 0, box z in [-0.5, 0.5])."""
    from powderwaves.files import atomic_path

    dens = 4.0 / np.pi
    with atomic_path(path, suffix=".data") as tmp:
        with open(tmp, "w") as f:
            f.write(f"{title} (atom_style sphere; 2D density 4/pi: mass = 4 R^2)\n\n")
            f.write(f"{pk.n} atoms\n1 atom types\n\n")
            f.write(f"0.0 {float(pk.lengths[0])!r} xlo xhi\n0.0 {float(pk.lengths[1])!r} ylo yhi\n-0.5 0.5 zlo zhi\n")
            if pk.tilt != 0.0:  # a triclinic box (LAMMPS remaps the atoms into it on reading)
                f.write(f"{float(pk.tilt)!r} 0.0 0.0 xy xz yz\n")
            f.write("\n")
            f.write("Atoms # sphere\n\n")
            for i in range(pk.n):
                f.write(f"{i + 1} 1 {float(2 * pk.radius[i])!r} {dens!r} {float(pk.position[i, 0])!r} {float(pk.position[i, 1])!r} 0.0\n")
            if pk.velocity is not None and np.any(pk.velocity):
                f.write("\nVelocities\n\n")
                for i in range(pk.n):
                    f.write(f"{i + 1} {float(pk.velocity[i, 0])!r} {float(pk.velocity[i, 1])!r} 0.0 0.0 0.0 "
                            f"{float(pk.angular_velocity[i])!r}\n")
