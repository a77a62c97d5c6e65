"""Shared fixtures and factories of the test suite.

- ``run_cli(package, *args)``: one command of ``python -m dem|cosserat|compare`` in a subprocess;
- ``cli_json(package, *args)``: the same, asserting exit 0 and returning the last stdout line as JSON;
- ``small_packing``: a 160-grain cohesive packing at P* = 1 (seed 3, default protocol), made once
  per test session and shared (read-only) by every test that needs a real disordered packing;
- ``lattice``: a factory for the perfect triangular lattice of equal disks (exact moduli and
  Bloch dispersion are known for it);
- ``one_thread``: kernels on one thread for a module.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

CLI_TIMEOUT = 600


def _run_cli(package: str, *args, env: dict | None = None, timeout: float = CLI_TIMEOUT) -> subprocess.CompletedProcess:
    """Run ``python -m <package> args...``; return the completed process (text mode)."""
    e = dict(os.environ)
    e.setdefault("MPLBACKEND", "Agg")
    if env:
        e.update(env)
    return subprocess.run([sys.executable, "-m", package, *map(str, args)], capture_output=True, text=True,
                          env=e, timeout=timeout)


def _cli_json(package: str, *args, **kw) -> dict:
    """Run a ``--json`` command, assert it succeeded, return its last stdout line parsed."""
    r = _run_cli(package, *args, **kw)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def run_cli():
    """Factory: ``run_cli("dem", "pack", ...)`` → subprocess.CompletedProcess."""
    return _run_cli


@pytest.fixture(scope="session")
def cli_json():
    """Factory: ``cli_json("dem", "moduli", f, "--json")`` → the last stdout line as JSON (exit 0 asserted)."""
    return _cli_json


@pytest.fixture(scope="session")
def small_packing(tmp_path_factory):
    """Path of a 160-grain packing at P* = 1 (``dem pack --n 160 --seed 3``), made once per session."""
    f = tmp_path_factory.mktemp("small_packing") / "n160_s3.h5"
    _cli_json("dem", "pack", "--n", "160", "--seed", "3", "--out", f, "--json")
    return f


@pytest.fixture(scope="session")
def lattice():
    """Factory: ``lattice(nx, ny, d=1.0, Kn=1e5, Kt=1e5)`` → a perfect triangular lattice packing."""
    from dem.linear import triangular_lattice

    return triangular_lattice


@pytest.fixture(scope="module")
def one_thread():
    """Kernels on one thread (the DEM results do not depend on the thread count, see
    tests/dem/test_integrate.py); on a loaded 2-core machine a second thread waiting at
    barriers makes the suite crawl."""
    import numba

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


TWO_THREADS_CHILD = "POWDERWAVES_TEST_TWO_THREADS"


@pytest.fixture
def two_threads(request):
    """For tests that compare one Numba thread with two: the test is run again in a
    subprocess with ``NUMBA_NUM_THREADS=2`` whatever this machine's core count (the thread pool
    is fixed at import, so it cannot be widened here), and its outcome is this test's.

    Returns True inside that subprocess (run the body; two threads are guaranteed) and False
    in the parent once the subprocess passed (the body has run there: return)."""
    import numba

    if os.environ.get(TWO_THREADS_CHILD) == "1":
        assert numba.config.NUMBA_NUM_THREADS == 2, numba.config.NUMBA_NUM_THREADS
        return True
    env = dict(os.environ, NUMBA_NUM_THREADS="2", **{TWO_THREADS_CHILD: "1"})
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m", "",
                        request.node.nodeid], cwd=str(request.config.rootpath), env=env, capture_output=True,
                       text=True, timeout=CLI_TIMEOUT)
    assert r.returncode == 0, f"two-thread run of {request.node.nodeid} failed:\n{r.stdout[-4000:]}\n{r.stderr[-2000:]}"
    assert " passed" in r.stdout and " skipped" not in r.stdout, r.stdout[-2000:]
    return False
