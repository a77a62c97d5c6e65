"""Where the time step of the nonlinear DEM fails: undamped energy conservation of a real
packing against the safety factor s of dt = s sqrt(m_min/K_n).

The packing (argument, or an N = 400 default pack made here) is taken at its equilibrium,
given small random velocities and spins (rms ``--v`` d_max/t0, zero total momentum), and
integrated without damping for the same physical time ``--time`` t0 at every s. The friction
coefficient is raised to 10 in the copy so that no contact slides (sliding dissipates, which
would hide the integrator's error); contacts may still open and close. Printed per s: steps,
the fluctuation of the total energy (max − min) relative to the initial kinetic energy, its
drift (last − first, same unit), and the contacts at the end. Velocity Verlet is stable for
ω_max dt < 2: the fluctuation grows as (ω dt)² and then the run explodes. With normal
viscous damping ζ (fraction of critical; the assembly uses 1 while aggregating, 0.01 and 0.5
while compressing) the explicit scheme's limit is lower, ω dt < 2 (sqrt(1 + ζ²) − ζ) for a
single damped pair: the last columns run the same perturbation with ζ = ``--dampings`` and
report the largest kinetic energy over the run relative to the initial one (≤ 1: stable,
the damping dissipates; ≫ 1: unstable).

    python bench/bench_dem_timestep.py [PACK.h5] [--time 200] [--v 1e-6]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pack", nargs="?")
    ap.add_argument("--time", type=float, default=200.0, help="physical time per run [t0]")
    ap.add_argument("--v", type=float, default=1e-6, help="rms velocity of the perturbation [d_max/t0] (1e-6: ~1e-2 bond energies per grain)")
    ap.add_argument("--safety", default="0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8")
    ap.add_argument("--dampings", default="0.5,1.0")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)

    import numba

    from dem.simulate import run
    from dem.io import read_packing

    numba.set_num_threads(1)
    if a.pack:
        pk = read_packing(a.pack)
    else:
        from dem.assemble import assemble
        from dem.params import AssemblyParams

        pk = assemble(AssemblyParams(n=400, seed=1))[0]
    pk.params = dict(pk.params, mu=10.0)
    rng = np.random.default_rng(a.seed)
    v = rng.normal(scale=a.v, size=(pk.n, 2))
    v -= (pk.mass[:, None] * v).sum(0) / pk.mass.sum()
    pk.velocity = v
    pk.angular_velocity = rng.normal(scale=a.v, size=pk.n) / pk.radius
    pk.engine_force = None
    m_min = float(pk.mass.min())
    print(f"# N = {pk.n}, contacts {pk.n_contacts}, P* = {pk.pressure:.3g}, perturbation rms {a.v:g} d_max/t0, "
          f"{a.time:g} t0 per run, one thread")
    zetas = [float(x) for x in a.dampings.split(",") if x.strip()]
    print(f"{'s':>5} {'dt[t0]':>8} {'steps':>7} {'dE_ptp/K0':>10} {'drift/K0':>10} {'contacts':>8} {'s wall':>7}"
          + "".join(f" {'Kmax/K0 z=' + format(z, 'g'):>14}" for z in zetas))
    for s in (float(x) for x in a.safety.split(",")):
        dt = s * math.sqrt(m_min)
        n = int(round(a.time / dt))
        t0 = time.perf_counter()
        with np.errstate(all="ignore"):
            res = run(pk, n, dt=dt, damping=0.0, record_every=max(1, n // 200))
        e = res.record["kinetic"] + res.record["elastic"]
        k0 = res.record["kinetic"][0]
        ok = np.all(np.isfinite(e))
        ptp = float(np.ptp(e)) / k0 if ok else float("inf")
        drift = float(e[-1] - e[0]) / k0 if ok else float("inf")
        wall = time.perf_counter() - t0
        damped = []
        for z in zetas:
            with np.errstate(all="ignore"):
                rz = run(pk, n, dt=dt, damping=z, record_every=max(1, n // 200))
            kz = rz.record["kinetic"]
            damped.append(float(np.max(kz)) / kz[0] if np.all(np.isfinite(kz)) else float("inf"))
        print(f"{s:5.2f} {dt:8.4f} {n:7d} {ptp:10.2e} {drift:10.2e} {res.packing.n_contacts:8d} {wall:7.1f}"
              + "".join(f" {d:14.2e}" for d in damped), flush=True)


if __name__ == "__main__":
    main()
