"""powderwaves: the shared base of the DEM (:mod:`dem`) and the continuum (:mod:`cosserat`).

What both models and the comparison (:mod:`compare`) need and nothing model-specific:

- :mod:`powderwaves.errors`: :class:`~powderwaves.errors.InputError` and the validators;
- :mod:`powderwaves.cli`: one-line errors and exit codes, ``--json`` output, atomic writes,
  progress bars, TOML and HDF5 reading with one-line errors;
- :mod:`powderwaves.wavefile`: the waves HDF5 layout written by both models;
- :mod:`powderwaves.observables`: the wave observables measured identically on both;
- :mod:`powderwaves.style`: the figure style.

It imports none of ``dem``, ``cosserat``, ``compare`` (an import-linter contract in
``pyproject.toml``). Reduced units: d_max = 1, mass of a d_max disk = 1, F0 = 1,
t0 = 1/ω* with ω* = √(K_n/m).
"""
