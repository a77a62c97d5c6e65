"""ns per particle per time step of the nonlinear DEM step (dem.state.Sim.step), on dense
states at N = 1000, 6300, 100800 (tiled), 1 and 2 threads, assembly kernel (normal damping
0.5, drag, history, neighbour-list rebuilds included) with the cell fixed.

    python bench/bench_dem_step.py [--sizes 1000,6300,100800] [--steps 400]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1000,6300,100000")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--steps", type=int, default=400)
    a = ap.parse_args()
    import numba
    import numpy as np

    from dem.state import Sim
    from dem_states import state

    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S %Z')} load {os.getloadavg()} cpus {os.cpu_count()} "
          f"numba {numba.__version__} layer {numba.config.THREADING_LAYER}")
    rows = []
    for n in [int(x) for x in a.sizes.split(",")]:
        pk = state(n)
        rng = np.random.default_rng(0)
        pk.velocity = rng.normal(scale=1e-6, size=(pk.n, 2))  # small agitation (contacts kept)
        for th in [int(x) for x in a.threads.split(",")]:
            if th > numba.config.NUMBA_NUM_THREADS:
                continue
            numba.set_num_threads(th)
            sim = Sim.from_packing(pk, damping=0.5)
            sim.drag = 0.005
            sim.step(20)  # compile / warm up
            steps = a.steps if n < 50000 else max(a.steps // 4, 50)
            best = float("inf")
            for _ in range(3):
                r0 = sim.rebuilds
                t = time.perf_counter()
                sim.step(steps)
                dt = time.perf_counter() - t
                best = min(best, dt / steps / pk.n * 1e9)
            z = 2 * np.count_nonzero(sim.act) / pk.n
            rows.append((n, th, best))
            print(f"N={pk.n:7d} threads={th} ns/particle-step={best:7.1f}  (z={z:.2f}, "
                  f"pairs/grain={len(sim.nbr) / pk.n:.2f}, rebuilds/{steps} steps={sim.rebuilds - r0})", flush=True)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    for n in sorted({r[0] for r in rows}):
        t = {r[1]: r[2] for r in rows if r[0] == n}
        if 1 in t and 2 in t:
            print(f"N={n}: speed-up with 2 threads = {t[1] / t[2]:.2f}")


if __name__ == "__main__":
    main()
