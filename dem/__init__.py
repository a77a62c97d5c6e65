"""dem: 2D DEM of weakly cohesive polydisperse disks (Numba).

Reduced units throughout: d_max = 1, mass of a d_max disk = 1 (2D density 4/π), F0 = 1,
time t0 = 1/ω* with ω* = √(K_n/m). Stiffnesses in F0/d_max, moduli in K_N, velocities
in d_max ω*.

The Python API (loaded on first use, so that ``python -m dem --help`` stays instant):

- ``read_packing(path, rung=None)``, ``write_packing(path, pk, ladder=None)``, ``Packing``
  (dem.io): the packing file;
- ``read_lammps_data(path, params=None)``, ``write_lammps_data(path, pk)``,
  ``fill_contacts(pk)`` (dem.lammps): LAMMPS data files, contacts from the geometry;
- ``run(pk, n_steps, ...)``, ``evaluate(pk)`` (dem.simulate): the nonlinear dynamics and the
  forces of a state;
- ``assemble(ap, cp, sp)`` (dem.assemble): a packing by the assembly protocol;
- ``pack(ap, cp, sp, out)`` (dem.packing): the assembly written to a packing file, with the
  summary ``dem pack`` reports;
- ``ContactParams``, ``SizeParams``, ``AssemblyParams`` (dem.params): every parameter, with
  its default, unit and help.
"""
_API = {
    "read_packing": "dem.io", "write_packing": "dem.io", "Packing": "dem.io",
    "read_lammps_data": "dem.lammps", "write_lammps_data": "dem.lammps", "fill_contacts": "dem.lammps",
    "run": "dem.simulate", "evaluate": "dem.simulate", "RunResult": "dem.simulate", "Forces": "dem.simulate",
    "assemble": "dem.assemble", "pack": "dem.packing",
    "ContactParams": "dem.params", "SizeParams": "dem.params", "AssemblyParams": "dem.params",
}

__all__ = sorted(_API)


def __getattr__(name):
    if name in _API:
        import importlib

        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'dem' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))
