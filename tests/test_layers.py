"""The layers of the house hold: import-linter's contracts (pyproject.toml) are kept."""
import shutil
import subprocess
import sys
import pathlib

import pytest

ROOT = pathlib.Path(__file__).parents[1]


def test_import_contracts_kept():
    exe = shutil.which("lint-imports") or str(pathlib.Path(sys.executable).parent / "lint-imports")
    if not pathlib.Path(exe).exists():
        pytest.fail("lint-imports not installed: pip install '.[test]'")
    r = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:]
    assert "BROKEN" not in r.stdout and "KEPT" in r.stdout
