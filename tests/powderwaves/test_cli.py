"""Shared plumbing: atomic writes keep old files on failure; CLI errors are one line, exit 2."""
import os
import subprocess
import sys

import numpy as np
import pytest

from powderwaves.cli import atomic_path, dumps

from powderwaves.errors import InputError


def test_atomic_path_keeps_old_file_on_failure(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(p) as tmp:
            with open(tmp, "w") as f:
                f.write("new")
            raise RuntimeError("boom")
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.txt"]
    with atomic_path(p) as tmp:
        with open(tmp, "w") as f:
            f.write("new")
    assert p.read_text() == "new"


def test_dumps_strict_json():
    s = dumps({"a": np.float64(np.nan), "b": np.arange(2), "c": float("inf")})
    assert s == '{"a": null, "b": [0, 1], "c": null}'


def test_waves_file_wrong_schema_one_line(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    r = subprocess.run([sys.executable, "-m", "compare", "observables", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
