"""The sample every paired script starts from, and its wall-driven runs (seed §2.1, §2.3).

A script takes the path of a packing file (``python -m dem pack``); without one it makes a
small one here once (200 grains at P* = 1 by a two-rung ladder P* = 0.1, 1, in a cell started
at aspect 4 so that the waves have some length to travel: about 27 × 4 d_max, the cell shape
following the stress; some 20 s) and keeps it in the temporary folder for the next script.
The seed's sample is ``python -m dem pack --n 6300``: pass that file to reproduce its figures
at full size.

    from sample import load, waves
    pk = load()                                  # or load("pack.h5")
    runs, info = waves(pk, "S", [0.05, 8.0])     # WaveRun per ω, and C_p, C_s, L_free

Units (reduced, everywhere): d_max = 1, t0 = 1/ω*, velocities in d_max ω*, energies in
K_N d_max².
"""
from __future__ import annotations

import os
import tempfile

N_DEFAULT, SEED_DEFAULT, ASPECT_DEFAULT = 200, 2, 4.0
LADDER = (0.1, 1.0)  # P*: two rungs suffice for a small sample (the default ladder has five)


def default_path(n: int = N_DEFAULT, seed: int = SEED_DEFAULT, aspect: float = ASPECT_DEFAULT) -> str:
    return os.path.join(tempfile.gettempdir(), f"powderwaves_example_n{n}_s{seed}_a{aspect:g}.h5")


def make(path: str, n: int = N_DEFAULT, seed: int = SEED_DEFAULT, aspect: float = ASPECT_DEFAULT):
    """Assemble a packing by the default protocol (gas, ballistic aggregation, pressure ladder
    up to P* = 1; dem.assemble) and write it to ``path``. Returns the Packing."""
    # from the submodule: once dem.assemble is imported (dem pack, compare study), the package
    # attribute dem.assemble is that submodule, not the function
    from dem import AssemblyParams, write_packing
    from dem.assemble import assemble

    pk, ladder, _ = assemble(AssemblyParams(n=n, seed=seed, aspect=aspect, pressures=list(LADDER)))
    write_packing(path, pk, ladder)
    return pk


def load(path: str | None = None, **kw):
    """The packing at ``path``; None: the small default one (made on first use, keyword
    arguments n, seed, aspect passed to :func:`make`)."""
    from dem import read_packing

    if path is None:
        path = default_path(**kw)
        if not os.path.exists(path):
            return make(path, **kw)
    return read_packing(path)


def velocities(pk) -> dict:
    """Static moduli of the periodic packing: C11, G [K_N], ρ, C_p, C_s [d_max ω*]
    (dem.moduli.compute_moduli, without the free-rotation run)."""
    from dem.moduli import compute_moduli

    m = compute_moduli(pk, with_omega0=False)
    return {k: m[k] for k in ("C11", "G", "rho", "Cp", "Cs")}


def waves(pk, polarization: str, omegas, amplitude: float = 1e-6, t_end: float | None = None,
          n_records: int = 200, setup=None):
    """One-period sine drives of the left wall along x (P) or y (S) at each ω [ω*] on the
    packing with two walls (dem.waves); the default run time lasts until the front of the
    driven polarization (C_p or C_s) reaches the far wall. Returns (runs, info) with info the
    static velocities, the free length L_free [d_max] and the WaveSetup (reusable)."""
    from dem.waves import WaveSetup, run_wave

    info = velocities(pk)
    setup = setup or WaveSetup(pk)
    runs = [run_wave(setup, polarization, w, amplitude=amplitude, t_end=t_end, cp=info["Cp"], cs=info["Cs"],
                     n_records=n_records) for w in omegas]
    info.update(L_free=float(setup.Lx - 2 * setup.wall_width), setup=setup)
    return runs, info
