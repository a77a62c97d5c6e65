"""powderwaves: the shared base of the DEM (:mod:`dem`) and the continuum (:mod:`cosserat`).

What both models and the comparison (:mod:`compare`) need and nothing model-specific:

- :mod:`powderwaves.errors`: :class:`~powderwaves.errors.InputError` and the validators;
- :mod:`powderwaves.files`: strict JSON, atomic writes, TOML and HDF5 reading with one-line
  errors;
- :mod:`powderwaves.progress`: progress bars, warnings, the check for a swallowed Ctrl-C;
- :mod:`powderwaves.cli`: the command lines' one-line errors and exit codes, ``--json``
  output, Ctrl-C (imported by command-line modules only);
- :mod:`powderwaves.wavefile`: the waves HDF5 layout written by both models;
- :mod:`powderwaves.observables`: the wave observables measured identically on both;
- :mod:`powderwaves.style`: the figure style.

It imports none of ``dem``, ``cosserat``, ``compare`` (an import-linter contract in
``pyproject.toml``). Reduced units: d_max = 1, mass of a d_max disk = 1, F0 = 1,
t0 = 1/ω* with ω* = √(K_n/m).
"""
