"""Side by side: this engine vs LAMMPS (pair_style granular, hooke normal + linear_history
tangential, atom_style sphere, 2D) on the same dense packing, on one core and on two, in three
states measured in the same run:

* ``sorted``: static (fixed cell), grains numbered along x (neighbours close in memory);
* ``random``: the same grains in a random order (what a code gets that never sorts; the memory
  access of the pair loop is then random);
* ``compress``: a compression rung, sorted order: this engine's barostat drives the cell to
  ``--compress-pressure`` × P (inertial-number cap 0.03), and LAMMPS gets ``fix deform`` with
  the same total strain of each axis at a constant rate over the same steps, so that both
  rebuild their neighbour lists many times (the rebuild counts are printed).

Same grains, positions, stiffnesses K_n = K_t = 1e5, μ = 0.3, normal damping 0.5 of
critical, time step 0.1 t0, fixed periodic cell; skin 0.1 d_max for both, and LAMMPS also
at its default lj skin 0.3 (what a researcher gets without tuning). Not representable in
LAMMPS' granular styles: the constant adhesion −F0 (LAMMPS runs hooke without adhesion), so
LAMMPS' forces differ by F0 per contact; the cost per step (neighbour search, pair forces
with history, integration) is what is compared, and the neighbour counts are printed to
show the work is the same. Two cores: powderwaves on 2 numba threads against LAMMPS on 2
MPI ranks (``mpirun``, if installed). Skips cleanly if ``lmp`` is not installed.

    python bench/bench_dem_lammps.py [--packing FILE.h5] [--tile K] [--states sorted,random,compress]
        [--steps 2000] [--repeats 2] [--cores 1,2] [--compress-pressure 10]

``--tile K``: the packing's K × K periodic copies (bench/dem_states.py ``tile``; K = 4 turns a
6300-grain packing into 100 800 grains); ``--states``: a subset of the three, so that a large
N can be measured state by state.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))

LMP_IN = """units lj
dimension 2
atom_style sphere
boundary p p p
comm_modify vel yes
read_data {data}
set group all density/disc 1.2732395447351628
pair_style granular
pair_coeff * * hooke {kn} {eta} tangential linear_history {kt} 0.0 0.3
neighbor {skin} bin
neigh_modify delay 0 every 1 check yes
fix 1 all nve/sphere disc
fix 2 all enforce2d
timestep {dt}
thermo {steps}
run {warm}
{deform}
run {steps}
"""


def mpirun_prefix(nprocs):
    """``mpirun -np N`` with the flags its flavour needs (Open MPI refuses root and more ranks
    than slots without them; MPICH's Hydra, e.g. of the ``mpich`` wheel the ``lammps`` wheel
    uses, knows neither flag)."""
    mpirun = shutil.which("mpirun")
    v = subprocess.run([mpirun, "--version"], capture_output=True, text=True)
    if "Open MPI" in (v.stdout + v.stderr):
        return [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", str(nprocs)]
    return [mpirun, "-np", str(nprocs)]


def run_lammps(lmp, pk, nprocs, skin, steps, eta, Kn, dt, scale=None):
    """ns per particle-step of the timed run, Ave neighs/atom, neighbour list builds of the timed
    run; ``scale``: (s_x, s_y), the cell scaled by fix deform over the timed run (remap x)."""
    from dem.lammps import write_lammps_data

    with tempfile.TemporaryDirectory() as d:
        data = os.path.join(d, "state.data")
        write_lammps_data(data, pk)
        with open(os.path.join(d, "in.bench"), "w") as f:
            deform = "" if scale is None else f"fix 3 all deform 1 x scale {scale[0]!r} y scale {scale[1]!r} remap x"
            f.write(LMP_IN.format(data=data, kn=Kn, kt=Kn, eta=eta, skin=skin, dt=dt, steps=steps, warm=50,
                                  deform=deform))
        cmd = [lmp, "-in", "in.bench", "-log", "log.lammps", "-screen", "none"]
        if nprocs > 1:
            cmd = mpirun_prefix(nprocs) + cmd
        p = subprocess.run(cmd, cwd=d, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
        logf = os.path.join(d, "log.lammps")
        log = open(logf).read() if os.path.exists(logf) else ""
        if p.returncode != 0:
            raise RuntimeError("LAMMPS failed: " + (p.stderr or log)[-2000:])
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    sec, procs, nsteps, atoms = loops[-1]
    aven = re.findall(r"Ave neighs/atom = ([0-9.eE+-]+)", log)
    builds = re.findall(r"Neighbor list builds = (\d+)", log)
    return (float(sec) / int(nsteps) / int(atoms) * 1e9, (aven[-1] if aven else "?"),
            int(builds[-1]) if builds else -1)


def reorder(pk, order):
    """The grains of ``pk`` renumbered by ``order``, contacts refilled from the geometry (zero
    springs), so that every state of the comparison is built the same way."""
    from dem.io import Packing
    from dem.lammps import fill_contacts

    out = Packing(lengths=list(pk.lengths), position=pk.position[order].copy(), radius=pk.radius[order].copy(),
                  params=dict(pk.params))
    return fill_contacts(out)


def time_engine(st, name, nc, sort, skin, dt_t0, a, rep):
    """ns per particle-step of this engine on state ``st`` (its re-sorting on or off), and the
    cell's scale over the timed run (compress state)."""
    from dem.params import ContactParams
    from dem.state import Sim

    sim = Sim(st.lengths, st.position, st.radius, ContactParams.from_dict(dict(st.params, damping=0.5)),
              mass=st.mass, inertia=st.inertia, skin=skin)
    sim.sort = sort  # before the first list build: a decayed order is re-sorted there already
    sim.set_history(st.ci, st.cj, st.tangential_spring)
    sim.compute_forces(update=False)
    sim.dt = dt_t0
    sim.serial = nc == 1
    sim.step(50)
    scale = None
    if name == "compress":
        sim.set_barostat(a.compress_pressure * max(sim.pressure(), 1e-3), inertial_number=0.03)
    L0 = sim.L.copy()
    r0 = sim.rebuilds
    t = time.perf_counter()
    sim.step(a.steps)
    ours = (time.perf_counter() - t) / a.steps / st.n * 1e9
    if name == "compress":
        scale = tuple(float(v) for v in sim.L / L0)
    print(f"[{rep}] {name:8s} {nc} core(s): powderwaves{'' if sort else ' unsorted'} {ours:.1f} ns/particle-step "
          f"({nc} thread(s), {a.steps} steps, rebuilds {sim.rebuilds - r0}, re-sorts {sim.sorts}"
          + (f", strain {1 - scale[0]:.2e} {1 - scale[1]:.2e}" if scale else "")
          + f"; half list {len(sim.nbr) / st.n:.2f} pairs/grain, "
          f"{2 * int((sim.act != 0).sum()) / st.n:.2f} contacts/grain)", flush=True)
    return ours, scale


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--packing", default=None, help="dense packing (default: bench/dem_states.py, N = 6300)")
    ap.add_argument("--tile", type=int, default=1, help="K x K periodic copies of the packing (default 1)")
    ap.add_argument("--states", default="sorted,random,compress", help="states to time (default all three)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--cores", default="1,2", help="core counts to compare (default 1,2)")
    ap.add_argument("--compress-pressure", type=float, default=10.0,
                    help="compress state: target pressure as a multiple of the state's (default 10)")
    ap.add_argument("--unsorted-too", action="store_true",
                    help="also time this engine with its re-sorting off (Sim.sort = False), in the same run")
    ap.add_argument("--no-lammps", action="store_true", help="time this engine only")
    a = ap.parse_args()
    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None and not a.no_lammps:
        print("SKIP: LAMMPS (lmp) not installed")
        return 0
    import numba
    import numpy as np

    from dem.io import read_packing
    if a.packing:
        pk = read_packing(a.packing)
    else:
        from dem_states import state

        pk = state(6300)
    if a.tile > 1:
        from dem_states import tile

        pk = tile(pk, a.tile, a.tile)
    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} load {os.getloadavg()} cpus {os.cpu_count()} N={pk.n} "
          f"z={pk.z:.2f} phi={pk.phi:.3f} LAMMPS {lmp}")
    Kn = 1e5
    t0 = 1.0 / math.sqrt(Kn)  # in LAMMPS lj time units (m = 1, d = 1, F0 = 1)
    dt_t0 = 0.1
    skin = 0.1
    m = float(np.mean(4 * pk.radius**2))
    # normal damping 0.5 of critical for the mean pair: LAMMPS' hooke damping (default
    # mass_velocity model) is F = -eta_n0 m_eff v_n, so eta_n0 = 2 zeta sqrt(Kn / m_eff)
    eta = 0.5 * 2 * math.sqrt(Kn / (m / 2))
    cores = [int(c) for c in a.cores.split(",")]
    if numba.config.NUMBA_NUM_THREADS < 2 or not shutil.which("mpirun"):
        cores = [1]
    x = np.mod(pk.position[:, 0], pk.lengths[0])
    wanted = [w.strip() for w in a.states.split(",") if w.strip()]
    unknown = set(wanted) - {"sorted", "random", "compress"}
    if unknown:
        ap.error(f"unknown state(s) {sorted(unknown)}")
    states = {}
    if "sorted" in wanted or "compress" in wanted:
        srt = reorder(pk, np.argsort(x, kind="stable"))
    for w in wanted:
        states[w] = reorder(pk, np.random.default_rng(1).permutation(pk.n)) if w == "random" else srt
    for rep in range(a.repeats):
        for nc in cores:
            numba.set_num_threads(nc)
            for name, st in states.items():
                for sort in ((True, False) if a.unsorted_too else (True,)):
                    ours, scale = time_engine(st, name, nc, sort, skin, dt_t0, a, rep)
                    for lskin in ((skin, 0.3) if sort and not a.no_lammps else ()):
                        ns, aven, builds = run_lammps(lmp, st, nc, lskin, a.steps, eta, Kn, dt_t0 * t0, scale)
                        print(f"[{rep}] {name:8s} {nc} core(s): LAMMPS skin {lskin}: {ns:.1f} ns/particle-step "
                              f"({nc} MPI rank(s), Ave neighs/atom {aven}, list builds {builds}); "
                              f"LAMMPS / powderwaves = {ns / ours:.2f}", flush=True)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return 0


if __name__ == "__main__":
    sys.exit(main())
