"""ns per dof-step of the compiled explicit 2D step (cosserat.kernels), by thread count.

    python bench/bench_cosserat_kernel.py [--n-per-slice 4] [--length 82.75] [--height 43.4]
                                          [--t-end 100] [--threads 1,2]

Seed material, P1 triangles, an S drive at 0.25 omega*, explicit at 0.9 of the Gershgorin step.
For each thread count: the stepping with the recorder every step and with (almost) no
recording; wall and process CPU time (all threads) per dof-step. On a shared machine the CPU
time per dof-step is the steadier figure; the wall figure of two threads needs two idle cores.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-per-slice", type=int, default=4)
    ap.add_argument("--length", type=float, default=82.75)
    ap.add_argument("--height", type=float, default=43.4)
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--threads", default="1,2")
    args = ap.parse_args(argv)
    import numba
    import numpy as np

    from cosserat.fem2d import Model2D
    from cosserat.material import seed_material
    from cosserat.timestep import Drive, central_difference, cfl_bound

    m = Model2D(seed_material(), args.length, args.height, n_per_slice=args.n_per_slice)
    dd = m.drive_dofs["S"]
    fixed = np.concatenate([m.drive_dofs["P"], m.fixed_dofs])
    free = np.setdiff1d(np.arange(m.N), np.concatenate([dd, fixed]))
    dtc = cfl_bound(m.K, m.M_lumped_inv, free)
    rec = m.recorder(True)
    print(f"{m.N} dofs, {free.size} free, h = {m.h:g} d_max, dt = {0.9 * dtc:.4g} t0, "
          f"G nnz/row = {m.K.nnz / m.N:.1f}, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'threads':>7} {'record':>7} {'steps':>6} {'wall ns/dof-step':>17} {'cpu ns/dof-step':>16}")
    for nt in (int(x) for x in args.threads.split(",")):
        numba.set_num_threads(nt)
        for every in (1, 10**9):
            for rep in range(2):  # the first call loads the kernels
                r, _ = central_difference(m.K, m.M_lumped_inv, dd, fixed, Drive(0.25, 1e-6), 0.9 * dtc, args.t_end,
                                          rec, record_every=every, dt_crit=dtc, parallel=nt > 1)
            ds = r.steps * m.N
            print(f"{nt:7d} {('every' if every == 1 else 'none'):>7} {r.steps:6d} {1e9 * r.wall_s / ds:17.1f} "
                  f"{1e9 * r.cpu_s / ds:16.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
