import sys

from compare.common import run_cli
from dem.cli import main

sys.exit(run_cli(main))
