import sys

from compare.cli import main
from powderwaves.cli import run_cli

sys.exit(run_cli(main))
