"""Assembly of cohesive packings (seed §2.2; Gilabert, Roux & Castellanos, PRE 75 011303, 2007).

1. Gas: N disks (diameters uniform in [d_min, d_max]) placed at random without overlap
   (random sequential addition) at solid fraction ``phi_gas`` in a periodic cell of aspect
   ratio ``aspect`` (L_x/L_y); random Gaussian velocities of rms ``v0`` [d_max/t0] per
   component, zero total momentum.
2. Ballistic aggregation in the fixed cell with dissipative, sticky collisions (normal
   viscous damping ``damping_agg`` × critical, tangential ``damping_t_agg``) and a
   cluster-internal damping ``agg_internal_damping`` (velocities relative to each cluster's
   centre of mass, and spins, relaxed every ``check_every`` steps: the momentum of every
   cluster is conserved), until all grains form one cluster (union-find over the contacts,
   every ``agg_check_every`` steps) and the kinetic energy per grain is below ``agg_static``
   × the bond energy F0²/(2K_n) + F0 D0/2 ("static"), or ``agg_max_steps`` (reported:
   ``one_cluster``, ``static``, ``capped`` in the stage's history entry). With
   ``agg_free_flight``, at a cluster count with several clusters whose internal motion is
   static, the clusters' free flight is jumped to just before their next contact
   (:func:`free_flight`; ``flights``, ``flight_time`` in the history). Time step
   ``dt_safety`` × sqrt(m_min/K_n).
3. Quasistatic isotropic compression through the ladder of P* = ``pressures``, time step
   ``dt_safety_compress`` × sqrt(m_min/K_n): at each rung
   the barostat (dem.state.Sim.set_barostat; cell mass ×4 for the rest of the rung when the
   cell oscillates at the Nyquist frequency) drives the cell, with normal damping
   ``damping`` × critical, tangential damping ``damping_t`` and background drag ``drag``
   while the packing densifies, ``damping_relax`` and ``drag_relax`` once the stress is
   within ``relax_switch`` of its target (back above 3 × ``relax_switch``, or when the static
   force imbalance has not halved in ``relax_patience`` steps: the packing creeps, and stays
   densifying for at least ``relax_patience`` steps), until: largest
   net force < ``force_tol`` F0, largest torque / R < ``force_tol`` F0,
   |σ_aa − P| < ``stress_tol`` P (a = x, y), kinetic energy per grain < ``ke_tol`` F0 d_max,
   or ``rung_max_steps``. Each rung's equilibrium is kept (ladder/k in the packing file).
   ``cell_shape`` = "free" (default): σ_xx and σ_yy are each driven to P, the aspect ratio
   drifts; "aspect": L_x/L_y is held and the mean stress is driven to P (the stress tolerance
   then applies to the mean; σ_xx − σ_yy is left free and reported).
   Why these choices: docs/dem-packing.md, "Assembly".

Checkpoints: every ``checkpoint_steps`` steps (and at every stage change) the state is
written to ``<out>.ckpt.h5``; a checkpoint is always preceded by a neighbour-list rebuild,
also when no file is written, so that a resumed run follows the uninterrupted trajectory
bitwise.
"""
from __future__ import annotations

import json
import math
import os
import time as _time
from dataclasses import asdict, dataclass, field, fields

import numpy as np
from numba import njit

from powderwaves.errors import InputError
from dem.params import ContactParams, SizeParams


@dataclass
class AssemblyParams:
    n: int = 400
    pressures: list = field(default_factory=lambda: [0.01, 0.03, 0.1, 0.3, 1.0])
    seed: int = 1
    aspect: float = 2.0
    phi_gas: float = 0.35
    v0: float = 1e-2  # rms velocity per component [d_max/t0]
    damping_agg: float = 1.0  # normal damping during aggregation (fraction of critical)
    damping: float = 0.01  # normal damping during compression (see docs/dem-packing.md, Assembly)
    damping_t: float = 0.0
    damping_t_agg: float = 1.0  # tangential damping during aggregation
    drag_agg: float = 0.0  # background drag rate during aggregation [1/t0]
    drag_settle: float = 0.0  # optional extra drag once all grains are in one cluster [1/t0]
    agg_internal_damping: float = 0.01  # damping rate of the motion relative to each cluster's centre of mass [1/t0]
    agg_static: float = 1.0  # "static": kinetic energy per grain < agg_static x bond energy
    agg_check_every: int = 5000  # steps between cluster counts during aggregation
    agg_free_flight: bool = True  # static aggregate, several clusters: jump their free flight to the next contact
    agg_flight_margin: float = 0.01  # gap left at the first contact of a free-flight jump [d_max]
    agg_flight_max: float = 2.0  # largest relative displacement of two clusters in one jump [d_max]
    drag: float = 0.0005  # background drag rate during compression [1/t0]
    relax_switch: float = 1e-3  # relative stress error below which a rung switches to the relaxation damping (3x: back)
    damping_relax: float = 0.5  # normal damping once the stress is near its target (relaxation)
    drag_relax: float = 0.005  # drag once the stress is near its target [1/t0]
    relax_patience: int = 100000  # steps of relaxation without the static force imbalance halving: creep, back to densifying
    barostat: str = "pr"  # "pr": Parrinello-Rahman-like (Sim.set_barostat); "adaptive": first order
    cell_shape: str = "free"  # "free": sigma_xx, sigma_yy each driven to P; "aspect": L_x/L_y held, mean stress to P
    cell_mass: float = 0.5  # PR cell mass factor (Sim.set_barostat); x4 on a detected Nyquist oscillation
    cell_damping: float = 2.0  # PR cell damping rate [1/t0]
    final_rung_max_steps: int = 2000000
    barostat_rate: float = 0.02  # adaptive: target relaxation rate of the stress error [1/t0]
    stiffness_min: float = 1e-4  # bounds of the secant-stiffness estimate [K_n]
    stiffness_max: float = 1.0
    inertial_number: float = 0.03  # cap on |dln L/dt| sqrt(m/P)
    force_tol: float = 1e-4  # [F0]
    stress_tol: float = 1e-3  # relative
    ke_tol: float = 1e-10  # kinetic energy per grain [F0 d_max]
    check_every: int = 500  # steps between convergence checks
    checkpoint_steps: int = 50000
    agg_max_steps: int = 500000
    rung_max_steps: int = 2000000
    dt_safety: float = 0.2  # time step of the aggregation: dt_safety sqrt(m_min/K_n) (critical damping: limit ~0.3)
    dt_safety_compress: float = 0.3  # time step of the compression ladder (ζ <= 0.5: limit ~0.5), bench_dem_timestep.py

    def __post_init__(self):
        if int(self.n) < 2:
            raise InputError(f"n must be at least 2, got {self.n}")
        self.n = int(self.n)
        self.pressures = [float(p) for p in self.pressures]
        if not self.pressures or any(not (math.isfinite(p) and p > 0) for p in self.pressures):
            raise InputError(f"pressures must be positive, got {self.pressures}")
        self.agg_free_flight = bool(self.agg_free_flight)
        for name in ("agg_flight_margin", "agg_flight_max", "aspect", "phi_gas", "cell_mass", "cell_damping", "barostat_rate", "stiffness_min", "stiffness_max", "inertial_number", "force_tol", "stress_tol", "ke_tol", "relax_switch",
                     "dt_safety", "dt_safety_compress"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be positive, got {getattr(self, name)!r}")
            setattr(self, name, v)
        if self.phi_gas >= 0.6:
            raise InputError(f"phi_gas must be below 0.6 (random addition), got {self.phi_gas}")
        for name in ("v0", "damping_agg", "damping", "damping_t", "damping_t_agg", "drag", "drag_agg", "drag_settle",
                     "agg_static", "agg_internal_damping", "damping_relax", "drag_relax"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be non-negative, got {getattr(self, name)!r}")
            setattr(self, name, v)
        if self.barostat not in ("pr", "adaptive"):
            raise InputError(f"barostat must be 'pr' or 'adaptive', got {self.barostat!r}")
        if self.cell_shape not in ("free", "aspect"):
            raise InputError(f"cell_shape must be 'free' or 'aspect', got {self.cell_shape!r}")
        for name in ("check_every", "checkpoint_steps", "agg_max_steps", "rung_max_steps", "final_rung_max_steps",
                     "agg_check_every", "relax_patience"):
            v = int(getattr(self, name))
            if v <= 0:
                raise InputError(f"{name} must be a positive integer")
            setattr(self, name, v)
        if self.checkpoint_steps % self.check_every:
            self.checkpoint_steps = (self.checkpoint_steps // self.check_every + 1) * self.check_every
        if self.agg_check_every % self.check_every:
            self.agg_check_every = (self.agg_check_every // self.check_every + 1) * self.check_every


def bond_energy(cp: ContactParams) -> float:
    """Depth of the adhesive well of one contact [F0 d_max]: F0²/(2 K_n) (from the
    equilibrium overlap F0/K_n to touching) plus F0 D0/2 (the linear attraction range)."""
    return cp.F0**2 / (2.0 * cp.Kn) + 0.5 * cp.F0 * cp.D0


@njit(cache=True)
def _rsa(radius, L, cand, cell_size):
    """Random sequential addition: grain i takes the first candidate point not overlapping
    the grains already placed (grid of cells of size >= d_max). Returns positions, ok."""
    n = radius.shape[0]
    ncx = max(1, int(L[0] / cell_size))
    ncy = max(1, int(L[1] / cell_size))
    cap = 16
    grid = -np.ones((ncx, ncy, cap), np.int64)
    cnt = np.zeros((ncx, ncy), np.int64)
    pos = np.zeros((n, 2))
    c = 0
    for i in range(n):
        placed = False
        while c < cand.shape[0]:
            x = cand[c, 0] * L[0]
            y = cand[c, 1] * L[1]
            c += 1
            cx = min(int(x / L[0] * ncx), ncx - 1)
            cy = min(int(y / L[1] * ncy), ncy - 1)
            ok = True
            for ox in range(-1, 2):
                for oy in range(-1, 2):
                    gx = (cx + ox) % ncx
                    gy = (cy + oy) % ncy
                    for q in range(cnt[gx, gy]):
                        j = grid[gx, gy, q]
                        dx = pos[j, 0] - x
                        dy = pos[j, 1] - y
                        dx -= L[0] * round(dx / L[0])
                        dy -= L[1] * round(dy / L[1])
                        rr = radius[i] + radius[j]
                        if dx * dx + dy * dy < rr * rr:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok and cnt[cx, cy] < cap:
                pos[i, 0] = x
                pos[i, 1] = y
                grid[cx, cy, cnt[cx, cy]] = i
                cnt[cx, cy] += 1
                placed = True
                break
        if not placed:
            return pos, False
    return pos, True


def make_gas(ap: AssemblyParams, sp: SizeParams, cp: ContactParams, rng):
    """The initial granular gas as a Packing (see module docstring)."""
    from dem.io import Packing

    radius = sp.sample(ap.n, rng) / sp.d_max * 1.0 if sp.d_max != 1.0 else sp.sample(ap.n, rng)
    area = float(np.pi * np.sum(radius**2)) / ap.phi_gas
    Ly = math.sqrt(area / ap.aspect)
    Lx = ap.aspect * Ly
    L = np.array([Lx, Ly])
    if L.min() < 2 * (2 * radius.max() + cp.D0) * 1.05:
        raise InputError(f"n = {ap.n} too small for a periodic cell at phi_gas = {ap.phi_gas} "
                         f"(cell {Lx:.2f} x {Ly:.2f} must exceed 2 (d_max + D0))")
    cand = rng.random((200 * ap.n + 1000, 2))
    pos, ok = _rsa(radius, L, cand, float(2 * radius.max()))
    if not ok:
        raise InputError(f"could not place {ap.n} grains at phi_gas = {ap.phi_gas}")
    # number the grains by x (a relabelling, physically nothing): the stripes of the force
    # scatter (dem.integrate.stripes) are then nearly contiguous index ranges and a grain's
    # neighbours are near it in memory; the cohesive assembly moves grains little relative to
    # their neighbours, so the order survives into the packing (5 ns of ~40 per
    # particle-step at N = 6400 against a random numbering, more at large N)
    order = np.argsort(pos[:, 0], kind="stable")
    pos = np.ascontiguousarray(pos[order])
    radius = np.ascontiguousarray(radius[order])
    vel = rng.normal(0.0, ap.v0, size=(ap.n, 2))
    m = 4 * radius**2
    vel -= (m[:, None] * vel).sum(0) / m.sum()
    return Packing(lengths=L, position=pos, radius=radius, params=cp.as_dict(), velocity=vel)


@njit(cache=True)
def _cluster_labels(n, ci, cj):
    """Union-find (path halving, union by smaller root index) over the contact pairs."""
    parent = np.arange(n)
    for k in range(ci.shape[0]):
        a = ci[k]
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        b = cj[k]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a != b:
            if a < b:
                parent[b] = a
            else:
                parent[a] = b
    for i in range(n):
        a = i
        while parent[a] != a:
            a = parent[a]
        parent[i] = a
    return parent


def cluster_labels(n, ci, cj) -> np.ndarray:
    """Cluster label (smallest grain index of the cluster) of each grain of the contact network."""
    return _cluster_labels(int(n), np.ascontiguousarray(ci, np.int64), np.ascontiguousarray(cj, np.int64))


def n_clusters(n, ci, cj) -> int:
    """Number of connected clusters of the contact network (isolated grains count as clusters)."""
    lab = cluster_labels(n, ci, cj)
    return int(np.count_nonzero(lab == np.arange(int(n))))


def damp_internal(sim, labels, factor):
    """Scale the velocities relative to the centre-of-mass velocity of each cluster, and the
    spins, by ``factor``: dissipation of the internal agitation of the clusters that conserves
    the momentum of every cluster (so the ballistic motion of the clusters is untouched)."""
    c = cluster_velocities(sim, labels)
    sim.vel[:, :] = c + factor * (sim.vel - c)
    sim.omega *= factor


def flight_to_contact(pos, radius, L, u, labels, max_shift):
    """Free flight of rigid clusters: the earliest time [engine time] at which two grains of
    different clusters, moving with the constant velocities ``u`` (N,2), touch
    (|r_ij + u_ij t| = R_i + R_j), among the pairs that can meet while no two clusters move
    by more than ``max_shift`` [d_max] relative to each other; with the pair (i, j) and its
    closing speed |u_j − u_i|, and the window ``t_cap`` = max_shift / (2 max |u|): returns
    (t, i, j, speed, t_cap), with t = inf, i = j = -1 when no pair meets within the window.
    Pairs already overlapping (c <= 0) give t = 0."""
    from scipy.spatial import cKDTree

    umax = float(np.sqrt((u**2).sum(1)).max())
    t_cap = max_shift / (2.0 * umax) if umax > 0 else float("inf")
    p = np.mod(pos, L)
    p = np.where(p >= L, p - L, p)
    tree = cKDTree(p, boxsize=L)
    pairs = tree.query_pairs(2.0 * float(radius.max()) + max_shift, output_type="ndarray")
    if len(pairs) == 0:
        return float("inf"), -1, -1, 0.0, t_cap
    i, j = pairs[:, 0], pairs[:, 1]
    keep = labels[i] != labels[j]
    i, j = i[keep], j[keep]
    if len(i) == 0:
        return float("inf"), -1, -1, 0.0, t_cap
    r = p[j] - p[i]
    r -= L * np.round(r / L)
    w = u[j] - u[i]
    sig = radius[i] + radius[j]
    a = (w**2).sum(1)
    b = (r * w).sum(1)
    c = (r**2).sum(1) - sig**2
    disc = b * b - a * c
    t = np.full(len(i), np.inf)
    hit = (b < 0) & (disc >= 0) & (a > 0)
    t[hit] = c[hit] / (-b[hit] + np.sqrt(disc[hit]))  # the smaller root, without cancellation
    t[c <= 0] = 0.0
    k = int(np.argmin(t))
    if not np.isfinite(t[k]) or t[k] > t_cap:
        return float("inf"), -1, -1, 0.0, t_cap
    return float(t[k]), int(i[k]), int(j[k]), float(np.sqrt(a[k])), t_cap


def cluster_velocities(sim, labels):
    """Centre-of-mass velocity of each grain's cluster (N,2) [d_max/t0]."""
    m = sim.mass
    n_lab = len(labels)
    M = np.bincount(labels, weights=m, minlength=n_lab)
    nz = M > 0
    V = np.zeros((n_lab, 2))
    for a in range(2):
        V[nz, a] = np.bincount(labels, weights=m * sim.vel[:, a], minlength=n_lab)[nz] / M[nz]
    return V[labels]


def internal_kinetic_energy(sim, labels) -> float:
    """Kinetic energy of the motion relative to each cluster's centre of mass, spins included,
    per grain [F0 d_max] (the ballistic motion of the clusters taken out)."""
    dv = sim.vel - cluster_velocities(sim, labels)
    ke = 0.5 * float(np.sum(sim.mass * (dv**2).sum(1))) + 0.5 * float(np.sum(sim.inertia * sim.omega**2))
    return ke * sim.params.Kn / len(sim.radius)


def free_flight(sim, labels, margin, max_shift, min_left=float("inf")):
    """Jump the ballistic drift of the clusters of a static aggregate: every grain is moved by
    its cluster's centre-of-mass velocity × Δt, with Δt the time at which the first two
    clusters would touch less the time to close the last ``margin`` [d_max] at their closing
    speed, or less ``min_left`` [t0] if that is shorter (two clusters already within
    ``margin`` of each other and closing slowly), or the window of ``max_shift`` if no two
    clusters meet in it; the clock advances by Δt. Exact for rigid
    clusters in free flight (no contact between clusters, the momentum of each conserved);
    the residual internal motion (called only when its kinetic energy is below agg_static
    bond energies per grain) is frozen during the jump. Returns Δt [t0] (0: no jump)."""
    u = cluster_velocities(sim, labels)
    t, i, j, speed, t_cap = flight_to_contact(sim.pos, sim.radius, sim.L, u, labels, max_shift)
    dt = t - min(margin / speed, min_left) if np.isfinite(t) else t_cap
    if not (np.isfinite(dt) and dt > 0):
        return 0.0
    sim.pos += u * dt
    sim.time += dt
    sim.rebuild()
    sim.compute_forces()
    return float(dt)


def _metrics(sim, target=None, mean_only=False):
    """Equilibrium figures of the live state; with ``target`` the relative stress error (the
    larger of the two normal stresses, or of their mean with ``mean_only``, for the
    aspect-holding cell) and the deviator (σ_xx − σ_yy)/(2 P)."""
    Kn = sim.params.Kn
    f = np.sqrt((sim.force**2).sum(1)) * Kn
    tq = np.abs(sim.torque) / sim.radius * Kn
    ke = sim.kinetic_energy() / len(sim.radius)
    out = {"max_force": float(f.max()), "max_torque_R": float(tq.max()), "ke": ke,
           "P": sim.pressure(), "phi": float(np.pi * np.sum(sim.radius**2) / (sim.L[0] * sim.L[1]))}
    if target is not None:
        s = sim.stress * Kn
        if mean_only:
            out["stress_err"] = float(abs(0.5 * (s[0] + s[1]) - target) / target)
        else:
            out["stress_err"] = float(max(abs(s[0] - target), abs(s[1] - target)) / target)
        out["deviator"] = float(0.5 * (s[0] - s[1]) / target)
    out["z"] = 2.0 * int(np.count_nonzero(sim.act)) / len(sim.radius)
    return out


def _install(sim, ap: AssemblyParams, stage: str, rung: int, settling: bool = False, mass_factor: float = 1.0,
             relaxing: bool = False):
    sim.dt = (ap.dt_safety if stage == "aggregate" else ap.dt_safety_compress) * math.sqrt(float(sim.mass.min()))
    if stage == "aggregate":
        sim.par[5] = ap.damping_agg
        sim.par[6] = ap.damping_t_agg
        sim.drag = ap.drag_settle if settling else ap.drag_agg
        sim.set_barostat(None)
    else:
        sim.par[5] = ap.damping_relax if relaxing else ap.damping
        sim.par[6] = ap.damping_t
        sim.drag = ap.drag_relax if relaxing else ap.drag
        e = sim.edot.copy()
        sim.set_barostat(ap.pressures[rung], cell_mass=ap.cell_mass * mass_factor, damping_rate=ap.cell_damping,
                         inertial_number=ap.inertial_number, keep_aspect=ap.cell_shape == "aspect")
        sim.edot[:] = e


def _creep_state():
    """Relaxation bookkeeping of a rung: best static imbalance [F0] since the switch to the
    relaxation damping and its step, step before which the rung stays densifying, count."""
    return {"best": float("inf"), "best_at": 0, "until": 0, "switches": 0}


def _ckpt_path(out):
    return str(out) + ".ckpt.h5"


def _save_ckpt(path, pk, ladder, info):
    import h5py

    from powderwaves.cli import atomic_path
    from dem.io import write_group

    with atomic_path(path, suffix=".h5") as tmp:
        with h5py.File(tmp, "w") as f:
            write_group(f, pk)
            f.attrs["assembly_state"] = json.dumps(info)
            if ladder:
                lg = f.create_group("ladder")
                for k, st in enumerate(ladder):
                    write_group(lg.create_group(str(k)), st)


def _load_ckpt(path):
    from powderwaves.cli import open_h5_read
    from dem.io import read_group

    with open_h5_read(path) as f:
        if "assembly_state" not in f.attrs:
            raise InputError(f"{path}: not a pack checkpoint")
        info = json.loads(f.attrs["assembly_state"])
        pk = read_group(f, path)
        ladder = []
        if "ladder" in f:
            ladder = [read_group(f["ladder"][k], path) for k in sorted(f["ladder"].keys(), key=int)]
    return pk, ladder, info


def assemble(ap: AssemblyParams, cp: ContactParams | None = None, sp: SizeParams | None = None, out=None,
             resume=False, progress=None, log=None, stop_after_steps=None):
    """Run the whole assembly; returns (final Packing, ladder list, info dict).

    ``out``: the packing path, used for the checkpoint ``<out>.ckpt.h5`` (None: no files).
    ``resume``: continue from that checkpoint. ``stop_after_steps``: stop (after writing a
    checkpoint) once this many steps are done, for tests of resume; returns None then.
    """
    from dem.state import Sim

    cp = cp or ContactParams()
    sp = sp or SizeParams()
    config = {"assembly": asdict(ap), "contact": cp.as_dict(), "sizes": asdict(sp)}
    t_start = _time.perf_counter()
    ckpt = _ckpt_path(out) if out is not None else None
    if resume:
        if ckpt is None or not os.path.exists(ckpt):
            raise InputError(f"--resume: no checkpoint {ckpt}")
        pk, ladder, info = _load_ckpt(ckpt)
        if info.get("config") != json.loads(json.dumps(config, default=str)):
            raise InputError(f"{ckpt}: checkpoint was written with a different configuration")
        sim = Sim.from_packing(pk)
        stage, rung, stage_steps = info["stage"], info["rung"], info["stage_steps"]
        seconds_before = info.get("seconds", 0.0)
        settling = bool(info.get("settling", False))
        mass_factor = float(info.get("mass_factor", 1.0))
        relaxing = bool(info.get("relaxing", False))
        relax_at = info.get("relax_at")
        creep = dict(info.get("creep", _creep_state()))
        history = list(info.get("history", []))
        agg = dict(info.get("agg", {}))
    else:
        rng = np.random.default_rng(ap.seed)
        gas = make_gas(ap, sp, cp, rng)
        sim = Sim.from_packing(gas)
        ladder = []
        stage, rung, stage_steps = "aggregate", 0, 0
        seconds_before = 0.0
        settling = False
        mass_factor = 1.0
        relaxing = False
        relax_at = None
        creep = _creep_state()
        history = []
        agg = {}
    _install(sim, ap, stage, rung, settling, mass_factor, relaxing)  # sets the stage's time step
    e_bond = bond_energy(cp)
    if "ke0" not in agg:
        agg["ke0"] = sim.kinetic_energy() / len(sim.radius)
    # adaptive barostat gain: secant stiffness C_a = |Δσ_aa/Δε_a| over the last check interval
    # (bounded), gain_a = barostat_rate / C_a: ε̇_a = gain_a (σ_aa − P), capped by the inertial
    # number. Stiff (elastic) states get a small gain (stable), collapsing states a large one.
    gs = info.get("gain_state") if resume else None
    if gs is None:
        gs = {"C": [ap.stiffness_max, ap.stiffness_max], "s": [float(sim.stress[0]), float(sim.stress[1])],
              "e": [math.log(sim.L[0]), math.log(sim.L[1])]}

    def update_gain():
        if ap.barostat != "adaptive":
            return
        for a in range(2):
            s_now = float(sim.stress[a])
            e_now = math.log(sim.L[a])
            de = e_now - gs["e"][a]
            if abs(de) > 1e-12:
                c = abs(s_now - gs["s"][a]) / abs(de)
                gs["C"][a] = min(max(c, ap.stiffness_min, 0.25 * gs["C"][a]), ap.stiffness_max)
            gs["s"][a] = s_now
            gs["e"][a] = e_now
        sim.set_gain(ap.barostat_rate / gs["C"][0], ap.barostat_rate / gs["C"][1])

    if stage == "ladder" and ap.barostat == "adaptive":
        sim.set_gain(ap.barostat_rate / gs["C"][0], ap.barostat_rate / gs["C"][1])

    def checkpoint():
        sim.rebuild()
        if ckpt is not None:
            pk = sim.to_packing(seed=ap.seed, config=config)
            pk.pressure_target = ap.pressures[rung] if stage == "ladder" else float("nan")
            info = {"stage": stage, "rung": rung, "stage_steps": stage_steps, "gain_state": gs, "config": json.loads(
                json.dumps(config, default=str)), "seconds": seconds_before + _time.perf_counter() - t_start,
                "settling": settling, "history": history, "agg": agg, "mass_factor": mass_factor,
                "relaxing": relaxing, "relax_at": relax_at, "creep": creep}
            _save_ckpt(ckpt, pk, ladder, info)

    while stage != "done":
        if stage == "ladder" and ap.barostat == "pr" and ap.check_every > 12:
            # the last steps one by one: a cell oscillating at the Nyquist frequency (a cell too
            # light for the stiffness of the packing, ω_c dt ≳ 2) flips the sign of the change of
            # σ_aa at every step; a physical vibration (period ≥ several steps) does not
            nq = 6
            sim.step(ap.check_every - nq)
            ss = [sim.stress[:2].copy()]
            for _ in range(nq):
                sim.step(1)
                ss.append(sim.stress[:2].copy())
            d = np.diff(np.array(ss), axis=0)
            tol = ap.stress_tol * ap.pressures[rung] / cp.Kn
            flip = np.all(d[1:] * d[:-1] < 0, axis=0) & np.all(np.abs(d) > tol, axis=0)
            if np.any(flip):
                mass_factor *= 4.0
                _install(sim, ap, stage, rung, mass_factor=mass_factor, relaxing=relaxing)
        else:
            sim.step(ap.check_every)
        stage_steps += ap.check_every
        if stage == "aggregate":
            if ap.agg_internal_damping > 0:
                c = sim.contact_arrays()
                damp_internal(sim, cluster_labels(len(sim.radius), c["i"], c["j"]),
                              math.exp(-ap.agg_internal_damping * ap.check_every * sim.dt))
            m = _metrics(sim)
            finished = False
            capped = stage_steps >= ap.agg_max_steps
            if stage_steps % ap.agg_check_every == 0 or capped:
                c = sim.contact_arrays()
                lab = cluster_labels(len(sim.radius), c["i"], c["j"])
                ncl = int(np.count_nonzero(lab == np.arange(len(lab))))
                m["clusters"] = ncl
                m["largest_cluster_fraction"] = float(np.bincount(lab).max() / len(lab))
                if ncl == 1 and "one_cluster_steps" not in agg:
                    agg["one_cluster_steps"] = stage_steps
                    agg["one_cluster_ke"] = m["ke"]
                if ncl == 1 and not settling:
                    # one cluster: its residual agitation keeps being dissipated by the internal damping
                    # (a grain that breaks off keeps its momentum and can come back); optional drag
                    settling = True
                    sim.drag = ap.drag_settle
                static = m["ke"] < ap.agg_static * e_bond
                finished = (ncl == 1 and static) or capped
                if (ncl > 1 and not finished and ap.agg_free_flight
                        and internal_kinetic_energy(sim, lab) < ap.agg_static * e_bond):
                    # at most agg_check_every steps of approach left to the dynamics
                    jump = free_flight(sim, lab, ap.agg_flight_margin, ap.agg_flight_max,
                                       min_left=ap.agg_check_every * sim.dt)
                    if jump > 0:
                        agg["flights"] = agg.get("flights", 0) + 1
                        agg["flight_time"] = agg.get("flight_time", 0.0) + jump
            if progress is not None:
                progress.set_postfix_str(f"aggregation phi={m['phi']:.3f} z={m['z']:.2f} ke={m['ke']:.1e}"
                                         + (f" clusters={m['clusters']}" if "clusters" in m else ""))
                progress.update(ap.check_every)
            if finished:
                m.update(stage="aggregate", steps=stage_steps, one_cluster=bool(m["clusters"] == 1),
                         static=bool(m["ke"] < ap.agg_static * e_bond), bond_energy=e_bond, ke0=agg["ke0"],
                         one_cluster_steps=agg.get("one_cluster_steps"), one_cluster_ke=agg.get("one_cluster_ke"),
                         flights=agg.get("flights", 0), flight_time=agg.get("flight_time", 0.0),
                         integrated_time=stage_steps * sim.dt,
                         capped=bool(capped and not (m["clusters"] == 1 and m["ke"] < ap.agg_static * e_bond)))
                history.append(m)
                if log:
                    log(history[-1])
                stage, rung, stage_steps = "ladder", 0, 0
                _install(sim, ap, stage, rung)
                update_gain()
                checkpoint()
                continue
        else:
            P = ap.pressures[rung]
            update_gain()
            m = _metrics(sim, P, mean_only=ap.cell_shape == "aspect")
            cons = None  # conservative forces and torques of this check, when computed
            if not relaxing and m["stress_err"] < ap.relax_switch and stage_steps >= creep["until"]:
                # the cell has (nearly) stopped: the viscous stress of damping under the affine
                # scaling no longer throttles it, so the soft modes are now damped strongly
                relaxing = True
                relax_at = stage_steps
                creep["best"], creep["best_at"] = float("inf"), stage_steps
                _install(sim, ap, stage, rung, mass_factor=mass_factor, relaxing=True)
            elif relaxing and m["stress_err"] > 3.0 * ap.relax_switch:
                # the packing creeps again: back to the low damping that lets it densify
                relaxing = False
                _install(sim, ap, stage, rung, mass_factor=mass_factor, relaxing=False)
            elif relaxing:
                # a packing that yields at this pressure flows slowly with the stress within
                # relax_switch, held by the viscous forces of the strong relaxation damping (its
                # static imbalance then stays put): after relax_patience steps without the static
                # imbalance halving, back to the low damping for at least relax_patience steps
                fs, ts = cons = sim.static_forces()
                f_now = max(float(np.sqrt((fs**2).sum(1)).max()), float((np.abs(ts) / sim.radius).max()))
                if f_now < 0.5 * creep["best"]:
                    creep["best"], creep["best_at"] = f_now, stage_steps
                elif stage_steps - creep["best_at"] >= ap.relax_patience:
                    relaxing = False
                    creep["until"] = stage_steps + ap.relax_patience
                    creep["switches"] += 1
                    _install(sim, ap, stage, rung, mass_factor=mass_factor, relaxing=False)
            if progress is not None:
                progress.set_postfix_str(f"P*={P:g} phi={m['phi']:.4f} z={m['z']:.2f} "
                                         f"dF={m['max_force']:.1e} dP={m['stress_err']:.1e}")
                progress.update(ap.check_every)
            ok = (m["max_force"] < ap.force_tol and m["max_torque_R"] < ap.force_tol
                  and m["stress_err"] < ap.stress_tol and m["ke"] < ap.ke_tol)
            if ok:  # confirm on the conservative forces (no damping), as measure.summary reports
                fs, ts = cons if cons is not None else sim.static_forces()
                m["max_force"] = float(np.sqrt((fs**2).sum(1)).max())
                m["max_torque_R"] = float((np.abs(ts) / sim.radius).max())
                ok = m["max_force"] < ap.force_tol and m["max_torque_R"] < ap.force_tol
            last = rung == len(ap.pressures) - 1
            if ok or stage_steps >= (ap.final_rung_max_steps if last else ap.rung_max_steps):
                m.update(stage="ladder", rung=rung, pressure_target=P, steps=stage_steps, converged=bool(ok),
                         cell_mass_factor=mass_factor, relax_at=relax_at, creep_switches=creep["switches"])
                history.append(m)
                if log:
                    log(m)
                sim.rebuild()
                st = sim.to_packing(seed=ap.seed, config=config)
                st.pressure_target = P
                ladder.append(st)
                rung += 1
                stage_steps = 0
                if rung == len(ap.pressures):
                    stage = "done"
                    break
                mass_factor = 1.0
                relaxing = False
                relax_at = None
                creep = _creep_state()
                _install(sim, ap, stage, rung)
                if ap.barostat == "adaptive":
                    sim.set_gain(ap.barostat_rate / gs["C"][0], ap.barostat_rate / gs["C"][1])
                checkpoint()
                continue
        if stage_steps % ap.checkpoint_steps == 0:
            checkpoint()
            if stop_after_steps is not None and sim.steps >= stop_after_steps:
                return None  # simulated interruption, right after a regular checkpoint
    final = ladder[-1]
    info = {"gain_state": gs, "history": history, "steps": sim.steps, "seconds": seconds_before + _time.perf_counter() - t_start,
            "rebuilds": sim.rebuilds}
    if ckpt is not None and os.path.exists(ckpt):
        os.remove(ckpt)
    return final, ladder, info
