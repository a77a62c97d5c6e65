"""Physics study of the linear layer over several packings, against the seed.

For each packing file: the moduli (``dem moduli``: C11, G, B, α, α_affine, ω0, ρ, J, C_p,
C_s) and, with ``--sweep``, the two-polarization frequency sweep (``dem waves``), timed. Prints
a table with mean ± standard deviation over the samples and the seed's values.

Packings: files given on the command line (``dem pack`` outputs, the seed's protocol), or,
with ``--quick N --seeds S``, packings made here by a FALLBACK protocol that is NOT the seed's
(no ballistic aggregation stage: an RSA gas at φ = 0.42 compressed directly by the
barostat at P* = 1 with normal damping 0.5 × critical and inertial number 0.05, until the
largest net force is below 1e-3 F0 and the stress within 1 % of P*). It exists for quick
studies: the seed's protocol (dem pack) takes 8–12 min for N = 6300 on the 2-core machine.

    python bench/bench_linear_physics.py PACK.h5 [PACK2.h5 ...] [--sweep] [--out DIR]
    python bench/bench_linear_physics.py --quick 2000 --seeds 1,2,3 --sweep --out runs/lin_phys
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

SEED = {"C11": 0.46, "G": 0.16, "alpha": 0.158, "omega0": 4.7, "Cp": 0.640, "Cs": 0.385, "phi": 0.80, "z": 3.5}
OMEGAS = "0.05,0.1,0.25,0.5,1,2,4,4.7,6,8"


def quick_pack(n, seed, out, pressure=1.0, inertial_number=0.05, force_tol=1e-3, max_steps=400_000):
    from dem.gas import make_gas
    from dem.measure import live_metrics
    from dem.io import write_packing
    from dem.params import AssemblyParams, ContactParams, SizeParams
    from dem.state import Sim

    rng = np.random.default_rng(seed)
    ap = AssemblyParams(n=n, seed=seed, phi_gas=0.42, v0=0.0)
    cp = ContactParams()
    gas = make_gas(ap, SizeParams(), cp, rng)
    sim = Sim.from_packing(gas, damping=0.5)
    sim.set_barostat(pressure, cell_mass=1.0, damping_rate=0.01, inertial_number=inertial_number)
    t0 = time.perf_counter()
    steps = 0
    while steps < max_steps:
        sim.step(2000)
        steps += 2000
        m = live_metrics(sim, target=pressure)
        if m["max_force"] < force_tol and m["max_torque_R"] < force_tol and m["stress_err"] < 1e-2:
            break
    pk = sim.to_packing()
    pk.pressure = sim.pressure()
    pk.pressure_target = pressure
    pk.seed = seed
    pk.config = {"protocol": "bench_linear_physics.quick_pack (fallback, not the seed's)", "n": n, "seed": seed,
                 "phi_gas": 0.42, "damping": 0.5, "inertial_number": inertial_number, "force_tol": force_tol,
                 "steps": steps, "metrics": m}
    write_packing(out, pk)
    return {"file": out, "steps": steps, "seconds": time.perf_counter() - t0, **m}


def dem(*args):
    r = subprocess.run([sys.executable, "-m", "dem", *map(str, args)], capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(r.stderr)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packings", nargs="*")
    ap.add_argument("--quick", type=int, default=0, help="make fallback packings of this size")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--sweep", action="store_true", help="also run the P and S sweeps (10 frequencies)")
    ap.add_argument("--omegas", default=OMEGAS)
    ap.add_argument("--out", default="runs/lin_phys")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    files = list(args.packings)
    if args.quick:
        for s in [int(x) for x in args.seeds.split(",")]:
            f = os.path.join(args.out, f"quick_n{args.quick}_s{s}.h5")
            if not os.path.exists(f):
                info = quick_pack(args.quick, s, f)
                print("packed", json.dumps(info))
            files.append(f)
    print(f"uptime: {os.popen('uptime').read().strip()}")
    rows = []
    for f in files:
        m = dem("moduli", f, "--json")
        m["file"] = f
        if args.sweep:
            t = time.perf_counter()
            w = dem("waves", f, "--polarization", "P,S", "--omega", args.omegas,
                    "--out", os.path.join(args.out, os.path.basename(f).replace(".h5", "_waves.h5")), "--json")
            m["sweep_seconds"] = time.perf_counter() - t
            m["sweep"] = [{k: r[k] for k in ("polarization", "omega", "tof_velocity", "energy_velocity", "energy_drift")}
                          for r in w["results"]]
        rows.append(m)
        print(json.dumps({k: m.get(k) for k in ("file", "n_grains", "phi", "z", "pressure", "C11", "G", "B", "alpha",
                                                 "alpha_affine", "omega0", "omega0_from_alpha", "omega0_from_alpha_affine",
                                                 "rho", "J", "Cp", "Cs", "n_rattlers", "n_removed", "n_floppy_backbone",
                                                 "anisotropy", "sweep_seconds")}))
        if args.sweep:
            for r in m["sweep"]:
                print("   ", json.dumps(r))
    keys = ("phi", "z", "C11", "G", "B", "alpha", "alpha_affine", "omega0", "omega0_from_alpha",
            "omega0_from_alpha_affine", "rho", "J", "Cp", "Cs", "anisotropy")
    print(f"\nover {len(rows)} samples (mean ± std) | seed")
    for k in keys:
        v = np.array([r[k] for r in rows], float)
        print(f"  {k:26s} {v.mean():.4g} ± {v.std(ddof=1) if len(v) > 1 else 0:.2g}   {SEED.get(k, '')}")
    with open(os.path.join(args.out, "summary.json"), "w") as fh:
        json.dump(rows, fh, default=float)


if __name__ == "__main__":
    main()
