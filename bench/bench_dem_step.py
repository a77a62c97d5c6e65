"""ns per particle per time step of the nonlinear DEM step (dem.state.Sim.step) on dense
states at N ≈ 1000, 6300, 100000 (with ``$PW_BENCH_BASE``: 1600, 6400, 102400, tiles of an
equilibrated packing; see bench/dem_states.py), assembly kernel (normal damping 0.5, drag,
history, neighbour-list rebuilds included), cell fixed.

For each N: 1 thread (plain loops) and 2 threads (the stripe-parallel kernel, forced also
below dem.state.SERIAL_BELOW, where Sim uses plain loops by default); the trajectory is
bitwise the same. Best of 3 repeats, both
thread counts in the same run, so compare them as a ratio. Two threads need a second idle
core: numba's OpenMP workers spin at the barriers between the three stripe colours, and on
an oversubscribed core that costs orders of magnitude.

    python bench/bench_dem_step.py [--sizes 1000,6300,100000] [--steps 400]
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
    ap.add_argument("--steps", type=int, default=400)
    a = ap.parse_args()
    import numba
    import numpy as np

    from dem.state import Sim
    from dem_states import state

    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S %Z')} load {os.getloadavg()} cpus {os.cpu_count()} "
          f"numba {numba.__version__} layer {numba.config.THREADING_LAYER}")
    maxth = numba.config.NUMBA_NUM_THREADS
    for n in [int(x) for x in a.sizes.split(",")]:
        pk = state(n)
        rng = np.random.default_rng(0)
        pk.velocity = rng.normal(scale=1e-6, size=(pk.n, 2))  # small agitation (contacts kept)
        steps = a.steps if pk.n < 50000 else max(a.steps // 4, 50)
        res = {}
        for label, th in (("1 thread", 1), ("2 threads", 2)):  # 2 threads: the parallel kernel, forced
            if th > maxth:
                continue
            numba.set_num_threads(th)
            sim = Sim.from_packing(pk, damping=0.5)
            sim.drag = 0.005
            sim.serial = th == 1
            sim.step(20)  # compile / warm up
            best = float("inf")
            for _ in range(3):
                r0 = sim.rebuilds
                t = time.perf_counter()
                sim.step(steps)
                best = min(best, (time.perf_counter() - t) / steps / pk.n * 1e9)
            res[label] = best
            z = 2 * np.count_nonzero(sim.act) / pk.n
            print(f"N={pk.n:7d} {label:10s} ns/particle-step={best:7.1f}  (z={z:.2f}, "
                  f"pairs/grain={len(sim.nbr) / pk.n:.2f}, rebuilds/{steps} steps={sim.rebuilds - r0})", flush=True)
        numba.set_num_threads(maxth)
        if "2 threads" in res:
            print(f"N={pk.n}: speed-up with 2 threads = {res['1 thread'] / res['2 threads']:.2f}x "
                  f"(stripes: {sim.nstripes})", flush=True)


if __name__ == "__main__":
    main()
