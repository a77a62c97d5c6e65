"""The wall-clock figures the test suite used to assert (they flake on a loaded machine):

    python bench/bench_wallclock.py [--no-study]

* ``python -m cosserat --help`` [s] (lazy imports: target < 5 s; the suite asserts instead that
  no numerical package is imported, tests/cosserat/test_cli.py);
* a 200-point FE Bloch curve of the seed material, order 2, 20 elements per wavelength [s]
  (target < 2 s, after one warm-up call);
* a tiny study (100 grains, one ω, P and S) run cold and rerun from its cache [s], and the
  ratio (target ≥ 10; the suite asserts the rerun is all cache hits, tests/compare/test_study.py).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

with open(os.path.join(ROOT, "scenes", "tiny.toml")) as _f:
    TINY = _f.read()  # the tests' tiny study (scenes/tiny.toml)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-study", action="store_true", help="skip the study run (minutes)")
    a = ap.parse_args()
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosserat", "--help"], capture_output=True, check=True, env=env)
    print(f"cosserat --help: {time.perf_counter() - t:.2f} s (target < 5)")

    from cosserat.fem1d import bloch_dispersion
    from cosserat.material import seed_material

    k = np.linspace(0.05, 20, 200)
    bloch_dispersion(seed_material(), k[:2], order=2, elements_per_wavelength=20)
    t = time.perf_counter()
    bloch_dispersion(seed_material(), k, order=2, elements_per_wavelength=20)
    print(f"200-point Bloch curve: {time.perf_counter() - t:.2f} s (target < 2)")

    if not a.no_study:
        from compare.scene import load_scene
        from compare.study import run_study

        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "tiny.toml")
            with open(p, "w") as f:
                f.write(TINY)
            scene = load_scene(p)
            t = time.perf_counter()
            run_study(scene, os.path.join(d, "out"), progress_disable=True)
            first = time.perf_counter() - t
            t = time.perf_counter()
            run_study(scene, os.path.join(d, "out"), progress_disable=True)
            again = time.perf_counter() - t
        print(f"tiny study: first {first:.1f} s, rerun {again:.2f} s, ratio {first / again:.0f} (target >= 10)")


if __name__ == "__main__":
    main()
