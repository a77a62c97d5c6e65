"""``python -m dem``: packings, import, plots, moduli, waves and dispersion.

Each subcommand lives in ``dem/commands/<name>.py`` with two functions:
``add_arguments(parser)`` (argparse only, imports nothing heavy) and ``run(args)``
(imports numba kernels lazily), so ``--help`` is instant.
"""
from __future__ import annotations

import argparse
import importlib

from powderwaves.cli import plain

COMMANDS = {
    "pack": ("pack", "prepare a cohesive packing: gas, ballistic aggregation, pressure ladder"),
    "import": ("import_", "import a LAMMPS data file (atom_style sphere) into the packing schema"),
    "plot": ("plot", "draw the force network of a packing (seed Fig. 1)"),
    "moduli": ("moduli", "linearized moduli C11, G, alpha, omega0 of a packing"),
    "waves": ("waves", "wall-driven linear elastic waves in a packing"),
    "dispersion": ("dispersion", "spectral functions S_L, S_T, S_R(k, omega) of a packing's linear network"),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m dem", description=plain(__doc__.splitlines()[0]))
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (mod, help_) in COMMANDS.items():
        sp = sub.add_parser(name, help=help_, description=help_)
        m = importlib.import_module(f"dem.commands.{mod}")
        m.add_arguments(sp)
        sp.set_defaults(_module=m)
    return p


def main(argv=None) -> int:
    import sys

    if (sys.argv[1:] if argv is None else argv)[:1] == ["plot-waves"]:
        from powderwaves.errors import InputError

        raise InputError("the waves figures are drawn by: python -m compare plot-waves WAVES.h5 --out DIR")
    args = build_parser().parse_args(argv)
    return args._module.run(args) or 0
