"""Where the time of one nonlinear step goes, on one thread and on two: the whole step
(Sim.step, fixed cell and compressing), the kick + drift pass, the force scatter
(integrate.scatter_forces, history update on) and the serial stress sum at its end, the zeroing of the force arrays, and one list rebuild (with the re-sort test), in ns per
particle; the scatter also per listed pair. Then a probe of Numba's auto-vectoriser: a
minimal pair loop out[k] = sqrt((x_j - x_i)^2 + (y_j - y_i)^2) over a pair list, and whether
its machine code holds gathers or packed square roots (SIMD over pairs).

    python bench/bench_dem_profile.py [--packing FILE.h5] [--tile K] [--n 6400] [--steps 2000]
        [--threads 1,2]

Default state: bench/dem_states.py (N ≈ ``--n``); ``--packing``: that packing (``--tile K``:
its K × K periodic copies), its grains in a random order (the engine re-sorts them).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--packing", default=None)
    ap.add_argument("--tile", type=int, default=1)
    ap.add_argument("--n", type=int, default=6400)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", default="1,2")
    a = ap.parse_args()
    import numba
    import numpy as np
    from numba import njit

    from dem import contact, integrate
    from dem.state import Sim
    from dem_states import state, tile

    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S %Z')} load {os.getloadavg()} cpus {os.cpu_count()} "
          f"numba {numba.__version__} layer {numba.config.THREADING_LAYER}")
    if a.packing:
        from bench_dem_lammps import reorder
        from dem.io import read_packing

        pk = read_packing(a.packing)
        if a.tile > 1:
            pk = tile(pk, a.tile, a.tile)
        pk = reorder(pk, np.random.default_rng(1).permutation(pk.n))
    else:
        pk = state(a.n)
    n, S = pk.n, a.steps
    for nt in (int(t) for t in a.threads.split(",")):
        numba.set_num_threads(nt)
        serial = nt == 1
        pk.velocity = np.random.default_rng(0).normal(scale=1e-6, size=(pk.n, 2))
        s = Sim.from_packing(pk, damping=0.5)
        s.drag = 0.005
        s.serial = serial
        s.step(20)

        def timed(f, reps=S):
            f()
            t = time.perf_counter()
            for _ in range(reps):
                f()
            return (time.perf_counter() - t) / reps / n * 1e9

        def kd():
            integrate.kick_drift(s.pos, s.vel, s.omega, s.theta, s.force, s.torque, s.minv, s.iinv, s.dt, s.drag,
                                 1.0, 1.0, 0.0, s.pos_ref, 1.0, 1.0, 0.0, s.disp2, True, serial)

        def zero():
            s.force[:] = 0.0
            s.torque[:] = 0.0

        def sc():
            zero()
            integrate.scatter_forces(s.pos, s.vel, s.omega, s.radius, s.L, s.edot, s.start, s.nbr, s.shx, s.shy,
                                     s.act, s.xi, s.psi, s.cm, s.par, s.dt, True, s.sstart, s.srows, s.nstripes,
                                     s.force, s.torque, s.srow, s.stress, serial)

        def ss():
            contact.stress_sum(s.srow, s.L[0] * s.L[1], s.stress)

        def rb():
            s.rebuild()

        t = time.perf_counter()
        s.step(S)  # one call: no per-step Python overhead
        step = (time.perf_counter() - t) / S / n * 1e9
        t_kd, t_z, t_sc, t_ss = timed(kd), timed(zero), timed(sc), timed(ss)
        t_rb = timed(rb, 20)
        s.set_barostat(10 * max(s.pressure(), 1e-3), inertial_number=0.03)
        r0 = s.rebuilds
        t = time.perf_counter()
        s.step(S)
        comp = (time.perf_counter() - t) / S / n * 1e9
        pairs = len(s.nbr) / n
        print(f"N={n} threads={nt} pairs/grain={pairs:.2f} contacts/grain={2 * np.count_nonzero(s.act) / n:.2f} "
              f"stripes={s.nstripes} re-sorts={s.sorts}")
        print(f"  step {step:.1f} ns/particle (fixed cell); compressing {comp:.1f} ({s.rebuilds - r0} rebuilds in "
              f"{S} steps); kick+drift {t_kd:.2f}; scatter {t_sc - t_z:.1f} ({(t_sc - t_z) / pairs:.1f} ns per "
              f"listed pair), of which the serial stress sum {t_ss:.2f}; zeroing {t_z:.2f}; "
              f"one rebuild {t_rb:.1f}", flush=True)

    @njit(cache=False)
    def pair_distance(rowof, nbr, x, y, out):
        for k in range(nbr.shape[0]):
            i = rowof[k]
            j = nbr[k]
            dx = x[j] - x[i]
            dy = y[j] - y[i]
            out[k] = math.sqrt(dx * dx + dy * dy)

    rowof = np.repeat(np.arange(n), np.diff(s.start))
    out = np.empty(len(s.nbr))
    pair_distance(rowof, s.nbr, s.pos[:, 0].copy(), s.pos[:, 1].copy(), out)
    asm = "".join(pair_distance.inspect_asm().values())
    print(f"vectoriser probe (minimal pair loop): vgather {asm.count('vgather')}, vsqrtpd {asm.count('vsqrtpd')}, "
          f"scalar vsqrtsd {asm.count('vsqrtsd')}")


if __name__ == "__main__":
    main()
