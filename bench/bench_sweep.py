"""Serial against dask.distributed LocalCluster for a small sweep (compare.sweep).

    python bench/bench_sweep.py [--workers 2] [--omega 0.25,0.5,1,2] [--length 40]

Items: 1D FE continuum wave runs (cosserat.waves.run_waves, seed material, P and S at each ω,
a sample of ``--length`` d_max). Prints the serial time (after one warm-up item), the LocalCluster start, its task time on fresh
workers (each imports and loads its Numba cache) and again on warm workers, and checks that all
results are bitwise equal.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def wave_run(item):
    from cosserat.fem1d import Model1D
    from cosserat.material import seed_material
    from cosserat.waves import default_resolution, run_waves

    pol, omega, length = item
    mat = seed_material()
    model = Model1D(mat, length, order=1, n_per_slice=default_resolution(mat, omega, 1), height=1.0)
    run, _ = run_waves(model, pol, omega)
    return np.stack([run.ux, run.uy, run.theta])


def main(argv=None) -> int:
    from compare import sweep

    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--omega", default="0.25,0.5,1,2")
    ap.add_argument("--length", type=float, default=85.0)
    a = ap.parse_args(argv)
    items = [(p, float(w), a.length) for p in "PS" for w in a.omega.split(",")]
    wave_run(items[0])  # imports and first assembly out of the serial timing
    t = time.perf_counter()
    ser = sweep.run_items(wave_run, items, progress=False)
    t_ser = time.perf_counter() - t
    t = time.perf_counter()
    with sweep.local_cluster(workers=a.workers, threads_per_worker=1) as client:
        t_start = time.perf_counter() - t
        t1 = time.perf_counter()
        par = sweep.run_on_client(client, wave_run, items, threads_per_worker=1, progress=False)
        t_run = time.perf_counter() - t1
        t1 = time.perf_counter()  # again, on workers that have imported and compiled everything
        par2 = sweep.run_on_client(client, wave_run, items, threads_per_worker=1, progress=False)
        t_warm = time.perf_counter() - t1
    t_all = time.perf_counter() - t
    same = all(np.array_equal(x, y) and np.array_equal(x, z) for x, y, z in zip(ser, par, par2))
    print(f"{len(items)} items on {sweep.cores()} cores (load average {os.getloadavg()[0]:.1f}): serial {t_ser:.2f} s; "
          f"LocalCluster {a.workers} workers: start {t_start:.2f} s, tasks {t_run:.2f} s (first, workers importing), "
          f"{t_warm:.2f} s (again, warm workers); "
          f"bitwise equal: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
