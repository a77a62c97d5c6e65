"""Benchmark: the linear wave step (CSR mat-vec fused with the leapfrog update, dem.waves).

Prints ns per grain per time step at N = 6300 and N = 10^6 (synthetic disordered networks:
jittered polydisperse triangular arrangements with geometric contacts, z ≈ 3.6), for the serial
and the prange kernel, against the memory-traffic bound of the step:

    bytes/step = 12 nnz (CSR values + int32 column) + 8 (3N+1) (int64 row pointers)
                 + 3N × 40 (q read, q_new write, v read+write, 1/m read)

divided by the bandwidth measured in the same run with a numba STREAM triad (a = b + s c,
24 bytes per element, arrays of 2^25 doubles, same thread count). The x-gather q[col] is
counted once (neighbouring grains are close in memory). Usage:

    python bench/bench_linear_step.py [--big N] [--steps S]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def network(n_target, rng, spacing=0.88):
    from dem import linear

    ny = int(np.sqrt(n_target / 2) / 2) * 2
    nx = int(round(n_target / ny))
    pk = linear.disordered_test_packing(nx, ny, rng, spacing=spacing, jitter=0.06)
    return pk


def best_time(fn, reps):
    best = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def bandwidth(threads_label):
    from dem.waves import triad

    n = 1 << 25
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    triad(a, b, c, 3.0)
    t = best_time(lambda: triad(a, b, c, 3.0), 5)
    return 24 * n / t


def bench(n_target, steps, rng, label):
    import numba

    from dem import linear, waves

    t0 = time.perf_counter()
    pk = network(n_target, rng)
    net = linear.network_from_packing(pk)
    K = linear.stiffness(net)
    sysm = waves.LinearSystem(K, net.mass_diag())
    build = time.perf_counter() - t0
    n = sysm.n
    dt = 0.5 * 2 / waves.omega_max_gershgorin(sysm.K, sysm.mdiag)
    nbytes = 12 * sysm.K.nnz + 8 * (n + 1) + 40 * n
    out = {"label": label, "N": net.n, "z": 2 * net.n_contacts / net.n, "nnz": int(sysm.K.nnz),
           "build_s": build, "bytes_per_step": nbytes}
    for par in (False, True):
        sysm._parallel = par
        q = rng.normal(size=n) * 1e-6
        qn = np.zeros(n)
        v = np.zeros(n)
        q, qn = sysm.step(q, qn, v, dt, 2)
        holder = [q, qn]

        def run():
            holder[0], holder[1] = sysm.step(holder[0], holder[1], v, dt, steps)

        t = best_time(run, 3) / steps
        out["ns_per_grain_step_" + ("parallel" if par else "serial")] = 1e9 * t / net.n
        out["s_per_step_" + ("parallel" if par else "serial")] = t
    out["threads"] = numba.get_num_threads()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", type=int, default=1_000_000, help="size of the large system (default 10^6)")
    ap.add_argument("--steps", type=int, default=20, help="steps per timing (default 20)")
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    bw = bandwidth("all")
    print(f"uptime: {os.popen('uptime').read().strip()}")
    print(f"triad bandwidth: {bw / 1e9:.2f} GB/s")
    for n, label in ((6300, "N=6300"), (args.big, f"N={args.big}")):
        r = bench(n, args.steps if n > 10000 else 50 * args.steps, rng, label)
        bound = r["bytes_per_step"] / bw
        print(f"{label}: N={r['N']} z={r['z']:.2f} nnz={r['nnz']} build {r['build_s']:.1f} s, "
              f"{r['bytes_per_step'] / r['N']:.0f} B/grain/step, threads={r['threads']}")
        for kind in ("serial", "parallel"):
            t = r["s_per_step_" + kind]
            print(f"  {kind:8s}: {r['ns_per_grain_step_' + kind]:8.1f} ns/grain/step   "
                  f"bandwidth bound {1e9 * bound / r['N']:.1f} ns/grain/step   ratio {t / bound:.2f}x")


if __name__ == "__main__":
    main()
