"""Clusters of the contact network and their free flight (stage 2 of dem.assemble, the
ballistic aggregation).

Aggregation runs in the fixed cell with dissipative, sticky collisions (normal viscous
damping ``damping_agg`` × critical, tangential ``damping_t_agg``) and a cluster-internal
damping ``agg_internal_damping`` (velocities relative to each cluster's centre of mass, and
spins, relaxed every ``check_every`` steps: the momentum of every cluster is conserved),
until all grains form one cluster (union-find over the contacts, every ``agg_check_every``
steps) and the kinetic energy per grain is below ``agg_static`` × the bond energy
F0²/(2K_n) + F0 D0/2 ("static"), or ``agg_max_steps`` (reported: ``one_cluster``,
``static``, ``capped`` in the stage's history entry). With ``agg_free_flight``, at a cluster
count with several clusters whose internal motion is static, the clusters' free flight is
jumped to just before their next contact (:func:`free_flight`; ``flights``, ``flight_time``
in the history).

Velocities and times here are in engine units, d_max/t0 and t0 (dem.state).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from dem.measure import live_metrics
from dem.params import bond_energy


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
    """Free flight of rigid clusters: the earliest time [t0] at which two grains of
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


def aggregation_check(a, progress=None, log=None) -> bool:
    """One convergence check of the aggregation (stage 2) on the assembly ``a``
    (dem.assemble.Assembly), after its ``check_every`` steps: internal damping, every
    ``agg_check_every`` steps the cluster count (and a free-flight jump when the clusters are
    static), the end test. Finished: the history entry is recorded and ``a`` moves on to the
    ladder (``a.next_stage()``). Returns True when the stage ended."""
    ap, sim, agg = a.ap, a.sim, a.agg
    e_bond = bond_energy(a.cp)
    if ap.agg_internal_damping > 0:
        c = sim.contact_arrays()
        damp_internal(sim, cluster_labels(len(sim.radius), c["i"], c["j"]),
                      math.exp(-ap.agg_internal_damping * ap.check_every * sim.dt))
    m = live_metrics(sim)
    finished = False
    capped = a.stage_steps >= ap.agg_max_steps
    if a.stage_steps % ap.agg_check_every == 0 or capped:
        finished = _count_clusters(a, m, e_bond, capped)
    if progress is not None:
        progress.set_postfix_str(f"aggregation phi={m['phi']:.3f} z={m['z']:.2f} ke={m['ke']:.1e}"
                                 + (f" clusters={m['clusters']}" if "clusters" in m else ""))
        progress.update(ap.check_every)
    if not finished:
        return False
    static = bool(m["ke"] < ap.agg_static * e_bond)
    m.update(stage="aggregate", steps=a.stage_steps, one_cluster=bool(m["clusters"] == 1),
             static=static, bond_energy=e_bond, ke0=agg["ke0"],
             one_cluster_steps=agg.get("one_cluster_steps"), one_cluster_ke=agg.get("one_cluster_ke"),
             flights=agg.get("flights", 0), flight_time=agg.get("flight_time", 0.0),
             integrated_time=a.stage_steps * sim.dt,
             capped=bool(capped and not (m["clusters"] == 1 and static)))
    a.history.append(m)
    if log:
        log(m)
    a.next_stage()
    return True


def _count_clusters(a, m, e_bond, capped) -> bool:
    """The cluster count of an aggregation check (into ``m``), the switch to settling at one
    cluster, the free-flight jump of static clusters; returns whether the stage is finished."""
    ap, sim, agg = a.ap, a.sim, a.agg
    c = sim.contact_arrays()
    lab = cluster_labels(len(sim.radius), c["i"], c["j"])
    ncl = int(np.count_nonzero(lab == np.arange(len(lab))))
    m["clusters"] = ncl
    m["largest_cluster_fraction"] = float(np.bincount(lab).max() / len(lab))
    if ncl == 1 and "one_cluster_steps" not in agg:
        agg["one_cluster_steps"] = a.stage_steps
        agg["one_cluster_ke"] = m["ke"]
    if ncl == 1 and not a.settling:
        # one cluster: its residual agitation keeps being dissipated by the internal damping
        # (a grain that breaks off keeps its momentum and can come back); optional drag
        a.settling = True
        sim.drag = ap.drag_settle
    static = m["ke"] < ap.agg_static * e_bond
    finished = (ncl == 1 and static) or capped
    if (ncl > 1 and not finished and ap.agg_free_flight
            and internal_kinetic_energy(sim, lab) < ap.agg_static * e_bond):
        # at most agg_check_every steps of approach left to the dynamics
        jump = free_flight(sim, lab, ap.agg_flight_margin, ap.agg_flight_max, min_left=ap.agg_check_every * sim.dt)
        if jump > 0:
            agg["flights"] = agg.get("flights", 0) + 1
            agg["flight_time"] = agg.get("flight_time", 0.0) + jump
    return finished
