"""Dense benchmark states: a random gas compressed by the barostat to P* ≈ 1 (not fully
equilibrated, z ≈ 3), tiled periodically for large N. Cached under $PW_BENCH_CACHE (default runs/pw-bench)."""
from __future__ import annotations

import math
import os

import numpy as np

from dem import contact
from dem.gas import make_gas
from dem.io import Packing, read_packing, write_packing
from dem.params import AssemblyParams, ContactParams, SizeParams
from dem.state import Sim

CACHE = os.environ.get("PW_BENCH_CACHE", os.path.join("runs", "pw-bench"))


def dense_base(n, seed=0, steps=40000):
    path = f"{CACHE}/base_{n}_{seed}.h5"
    if os.path.exists(path):
        return read_packing(path)
    os.makedirs(CACHE, exist_ok=True)
    ap = AssemblyParams(n=n, phi_gas=0.45, v0=0.0, seed=seed)
    gas = make_gas(ap, SizeParams(), ContactParams(), np.random.default_rng(seed))
    sim = Sim.from_packing(gas)
    sim.par[contact.CN] = 0.5
    sim.drag = 0.005
    sim.set_barostat(1.0, inertial_number=0.03)
    sim.step(steps)
    pk = sim.to_packing()
    write_packing(path, pk)
    return pk


def tile(pk: Packing, kx: int, ky: int) -> Packing:
    """Periodic kx × ky copies of a packing (contacts from the geometry, zero springs)."""
    from dem.lammps import fill_contacts

    L = pk.lengths
    pos = np.concatenate([pk.position + [i * L[0], j * L[1]] for i in range(kx) for j in range(ky)])
    rad = np.tile(pk.radius, kx * ky)
    # grains numbered by x, as dem.gas.make_gas numbers them (a relabelling)
    order = np.argsort(np.mod(pos[:, 0], kx * L[0]), kind="stable")
    out = Packing(lengths=[kx * L[0], ky * L[1]], position=pos[order], radius=rad[order], params=dict(pk.params))
    return fill_contacts(out)


BASE = os.environ.get("PW_BENCH_BASE", os.path.join("runs", "pw", "n1600_s1.h5"))


def state(n_target):
    """Dense states. If the packing ``$PW_BENCH_BASE`` (default runs/pw/n1600_s1.h5, an
    equilibrated N = 1600 packing at P* = 1 from bench/run_dem_packs.sh) exists, it is tiled
    k × k with k = round(sqrt(n_target/1600)) (1600, 6400, 102400 grains). Otherwise:
    N = 1000 (a base of its own), 6300 (2 × 2 tiles of 1575), 100800 (8 × 8 tiles) of
    barostat-compressed gases (less dense, z ≈ 2)."""
    if os.path.exists(BASE):
        base = read_packing(BASE)
        k = max(1, int(round(math.sqrt(n_target / base.n))))
        return tile(base, k, k)
    if n_target == 1000:
        return fill(dense_base(1000))
    base = dense_base(1575)
    k = 2 if n_target < 50000 else 8
    return tile(base, k, k)


def fill(pk):
    from dem.lammps import fill_contacts

    return fill_contacts(pk)
