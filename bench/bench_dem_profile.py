"""Where the time of one nonlinear step goes, one thread, on the dense bench state
(bench/dem_states.py, N ≈ 6400): the whole step (Sim.step), the kick + drift pass, the
force scatter (integrate.scatter_forces, history update on) and the zeroing of the force
arrays, in ns per particle; the scatter also per listed pair. Then a probe of Numba's
auto-vectoriser: a minimal pair loop out[k] = sqrt((x_j - x_i)^2 + (y_j - y_i)^2) over a pair
list, and whether its machine code holds gathers or packed square roots (SIMD over pairs).

    python bench/bench_dem_profile.py [--n 6400] [--steps 2000]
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
    ap.add_argument("--n", type=int, default=6400)
    ap.add_argument("--steps", type=int, default=2000)
    a = ap.parse_args()
    import numba
    import numpy as np
    from numba import njit

    from dem import integrate
    from dem.state import Sim
    from dem_states import state

    numba.set_num_threads(1)
    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S %Z')} load {os.getloadavg()} cpus {os.cpu_count()} "
          f"numba {numba.__version__}")
    pk = state(a.n)
    pk.velocity = np.random.default_rng(0).normal(scale=1e-6, size=(pk.n, 2))
    s = Sim.from_packing(pk, damping=0.5)
    s.drag = 0.005
    s.serial = True
    s.step(20)
    n, S = pk.n, a.steps

    def timed(f):
        f()
        t = time.perf_counter()
        for _ in range(S):
            f()
        return (time.perf_counter() - t) / S / n * 1e9

    def kd():
        integrate.kick_drift(s.pos, s.vel, s.omega, s.theta, s.force, s.torque, s.minv, s.iinv, s.dt, s.drag,
                             1.0, 1.0, 0.0, s.pos_ref, 1.0, 1.0, 0.0, s.disp2, True, True)

    def zero():
        s.force[:] = 0.0
        s.torque[:] = 0.0

    def sc():
        zero()
        integrate.scatter_forces(s.pos, s.vel, s.omega, s.radius, s.L, s.edot, s.start, s.nbr, s.shx, s.shy, s.act,
                                 s.xi, s.psi, s.cm, s.par, s.dt, True, s.sstart, s.srows, s.nstripes, s.force,
                                 s.torque, s.srow, s.stress, True)

    t = time.perf_counter()
    s.step(S)  # one call: no per-step Python overhead
    step = (time.perf_counter() - t) / S / n * 1e9
    t_kd, t_z, t_sc = timed(kd), timed(zero), timed(sc)
    pairs = len(s.nbr) / n
    print(f"N={n} pairs/grain={pairs:.2f} contacts/grain={np.count_nonzero(s.act) / n:.2f}")
    print(f"step {step:.1f} ns/particle; kick+drift {t_kd:.2f}; scatter {t_sc - t_z:.1f} "
          f"({(t_sc - t_z) / pairs:.1f} ns per listed pair); zeroing {t_z:.2f}")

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
