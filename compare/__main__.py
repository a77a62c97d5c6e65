import sys

from compare.cli import main
from compare.common import run_cli

sys.exit(run_cli(main))
