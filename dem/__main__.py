import sys

from powderwaves.cli import run_cli
from dem.cli import main

sys.exit(run_cli(main))
