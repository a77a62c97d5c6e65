"""Entry point: ``python -m cosserat`` (see :mod:`cosserat.cli`)."""
import sys

from powderwaves.cli import run_cli

from .cli import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
