"""Velocity Verlet for translations and rotations, with a pressure-controlled periodic cell.

Public API (stable, used by issue 3; units of the packing file: d_max, m, F0, t0 = sqrt(m/K_n)):

``run(pk, n_steps, dt=None, damping=0.0, fixed_cell=True, pressure=None, record_every=0,
callback=None, threads=None, drag=0.0) -> RunResult``
    Integrate the full nonlinear contact law (history included) from the state of the
    Packing ``pk`` (not modified) for ``n_steps`` steps of ``dt`` [t0] (default
    ``dem.params.default_dt``: 0.2 sqrt(m_min/m) t0 = 0.1 t0 for d_min = 0.5). ``damping``
    is the normal viscous damping as a fraction of the critical damping of each pair (0: the
    undamped dynamics, energy conserved). ``fixed_cell`` keeps L_x, L_y fixed; otherwise
    the barostat drives them to the isotropic pressure ``pressure`` [P* = P d_max/F0].
    Every ``record_every`` steps (0: never) the time [t0], kinetic and elastic energies
    [F0 d_max] and the pressure [F0/d_max] are recorded, and ``callback(sim)`` is called with
    the live :class:`dem.state.Sim` (``sim.displacement()``, ``sim.velocity_t0()``, ...).
    Returns ``RunResult(packing, record)`` where ``packing`` is the final state (resumable).

``evaluate(pk) -> Forces``: net forces [F0] (N, 2), torques [F0 d_max] (N,), the stress
tensor [F0/d_max] (2, 2), pressure P* and the per-contact table, for the state of ``pk``
with its history frozen (no damping).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from dem import contact, neighbors
from dem.contact import KN, KT


@njit(cache=True, inline="always")
def _kick_drift_one(i, pos, vel, omega, theta, force, torque, minv, iinv, dt, h, keep, sx, sy, pos_ref, rx, ry,
                    disp2, closing):
    vx = vel[i, 0]
    vy = vel[i, 1]
    w = omega[i]
    if closing:
        vx = vx * keep + h * force[i, 0] * minv[i]
        vy = vy * keep + h * force[i, 1] * minv[i]
        w = w * keep + h * torque[i] * iinv[i]
    vx = vx * keep + h * force[i, 0] * minv[i]
    vy = vy * keep + h * force[i, 1] * minv[i]
    w = w * keep + h * torque[i] * iinv[i]
    vel[i, 0] = vx
    vel[i, 1] = vy
    omega[i] = w
    x = pos[i, 0] * sx + vx * dt
    y = pos[i, 1] * sy + vy * dt
    pos[i, 0] = x
    pos[i, 1] = y
    theta[i] += w * dt
    ddx = x - rx * pos_ref[i, 0]
    ddy = y - ry * pos_ref[i, 1]
    disp2[i] = ddx * ddx + ddy * ddy
    force[i, 0] = 0.0
    force[i, 1] = 0.0
    torque[i] = 0.0


@njit(parallel=True, cache=True)
def kick_drift(pos, vel, omega, theta, force, torque, minv, iinv, dt, drag, sx, sy, pos_ref, rx, ry, disp2, closing,
               serial):
    """Half kick with the old forces (two half kicks, the closing one of the previous step
    first, when ``closing``: the same arithmetic as two separate passes), drift (affine cell
    scaling sx, sy included), squared peculiar displacement since the last list build into
    disp2; zeroes force and torque for the scatter that follows. ``serial``: a plain loop
    (no thread launch), same results."""
    h = 0.5 * dt
    keep = 1.0 - h * drag
    if serial:
        for i in range(pos.shape[0]):
            _kick_drift_one(i, pos, vel, omega, theta, force, torque, minv, iinv, dt, h, keep, sx, sy, pos_ref, rx,
                            ry, disp2, closing)
    else:
        for i in prange(pos.shape[0]):
            _kick_drift_one(i, pos, vel, omega, theta, force, torque, minv, iinv, dt, h, keep, sx, sy, pos_ref, rx,
                            ry, disp2, closing)


@njit(cache=True, inline="always")
def _half_kick(i, vel, omega, force, torque, minv, iinv, h, keep):
    vel[i, 0] = vel[i, 0] * keep + h * force[i, 0] * minv[i]
    vel[i, 1] = vel[i, 1] * keep + h * force[i, 1] * minv[i]
    omega[i] = omega[i] * keep + h * torque[i] * iinv[i]


@njit(parallel=True, cache=True)
def kick(force, torque, vel, omega, minv, iinv, dt, drag, serial):
    """Second half kick with the new forces (``serial``: plain loop, same results). The same
    arithmetic is written out in _kick_drift_one, which keeps the velocities in registers
    between its two half kicks and the drift (through _half_kick: 42 instead of 39 ns per
    particle-step, N = 6400, one thread, alternating runs)."""
    h = 0.5 * dt
    keep = 1.0 - h * drag
    if serial:
        for i in range(vel.shape[0]):
            _half_kick(i, vel, omega, force, torque, minv, iinv, h, keep)
    else:
        for i in prange(vel.shape[0]):
            _half_kick(i, vel, omega, force, torque, minv, iinv, h, keep)


@njit(cache=True)
def stripes(pos, L, width):
    """Rows of the half list grouped in stripes along x of width >= ``width`` (the list
    cutoff), for the race-free scatter: ``sstart, srows`` (CSR, rows of stripe s in increasing
    index) and the number of stripes S, a multiple of 3 (or 1 when the cell is narrower than
    3 stripes). A listed pair joins grains of the same or adjacent stripes, so stripes of
    the same colour (s mod 3) write disjoint sets of grains."""
    n = pos.shape[0]
    ns = int(L[0] / width)
    ns = 3 * (ns // 3) if ns >= 3 else 1
    w = L[0] / ns
    key = np.empty(n, np.int64)
    for i in range(n):
        s = int(pos[i, 0] / w)
        key[i] = min(max(s, 0), ns - 1)
    sstart, srows = neighbors._counting_sort(key, ns)
    return sstart, srows, ns


@njit(cache=True, inline="always")
def _scatter_row(i, pos, vel, omega, radius, Lx, Ly, edot, start, nbr, shx, shy, act, xi, psi, cm, par, skn, skt, dt,
                 update, force, torque, srow):
    """Row i of the half list, each pair added to both grains (see scatter_forces)."""
    fxi = force[i, 0]
    fyi = force[i, 1]
    tqa = torque[i]
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    syx = 0.0
    pix = pos[i, 0]
    piy = pos[i, 1]
    for k in range(start[i], start[i + 1]):
        j = nbr[k]
        dx = pos[j, 0] - pix + shx[k] * Lx
        dy = pos[j, 1] - piy + shy[k] * Ly
        c, fx, fy, ti, tj, gx, gy = contact.pair_law(i, j, k, dx, dy, dx * dx + dy * dy, pos, vel,
                                                     omega, radius, cm, edot, act, xi, psi, par,
                                                     skn, skt, dt, update)
        if c:
            fxi += fx
            fyi += fy
            tqa += ti
            force[j, 0] -= fx
            force[j, 1] -= fy
            torque[j] += tj
            sxx -= gx * dx
            syy -= gy * dy
            sxy -= gx * dy
            syx -= gy * dx
    force[i, 0] = fxi
    force[i, 1] = fyi
    torque[i] = tqa
    srow[i, 0] = sxx
    srow[i, 1] = syy
    srow[i, 2] = sxy
    srow[i, 3] = syx


@njit(parallel=True, cache=True, fastmath={"contract"})
def scatter_forces(pos, vel, omega, radius, L, edot, start, nbr, shx, shy, act, xi, psi, cm, par, dt, update,
                   sstart, srows, nstripes, force, torque, srow, stress, serial):
    """Forces, torques and stress of the half list, each pair added to both grains (Newton's
    third law) by the thread that owns the row's stripe; the three colours of stripes run one
    after the other, the stripes of a colour in parallel (no two write the same grain). The
    sum of a grain thus receives its pairs in an order fixed by the geometry at the last list
    build (colour, then stripe, then row index): bitwise the same for any number of threads,
    and for ``serial`` (plain loops in the same order, no thread launch).
    ``force``, ``torque`` must be zero on entry. With ``update`` the history advances by one
    step dt (see contact.pair_law). srow[i] = row sums of f_{i→j} ⊗ r_ij (conservative
    part); stress = Σ_i srow[i] / area, summed in row order."""
    Lx = L[0]
    Ly = L[1]
    skn = math.sqrt(par[KN])
    skt = math.sqrt(par[KT])
    ncol = 3 if nstripes >= 3 else 1
    for col in range(ncol):
        nq = (nstripes - col + ncol - 1) // ncol
        if serial:
            for q in range(nq):
                s = col + ncol * q
                for r in range(sstart[s], sstart[s + 1]):
                    _scatter_row(srows[r], pos, vel, omega, radius, Lx, Ly, edot, start, nbr, shx, shy, act, xi, psi,
                                 cm, par, skn, skt, dt, update, force, torque, srow)
        else:
            for q in prange(nq):
                s = col + ncol * q
                for r in range(sstart[s], sstart[s + 1]):
                    _scatter_row(srows[r], pos, vel, omega, radius, Lx, Ly, edot, start, nbr, shx, shy, act, xi, psi,
                                 cm, par, skn, skt, dt, update, force, torque, srow)
    contact.stress_sum(srow, L[0] * L[1], stress)


@njit(cache=True)
def rebuild(pos, radius, mass, L, extra, cell_size, start, nbr, act, xi, psi):
    """Wrap positions, build a new list, carry the contact history over; stripes for the
    scatter (width cell_size >= the list cutoff) and the pair damping factors."""
    neighbors.wrap_positions(pos, L)
    nstart, nnbr, shx, shy = neighbors.build(pos, radius, L, extra, cell_size)
    p = nnbr.shape[0]
    nact = np.zeros(p, np.int8)
    nxi = np.zeros(p)
    npsi = np.zeros(p)
    neighbors.carry_history(start, nbr, act, xi, psi, nstart, nnbr, nact, nxi, npsi)
    cm = contact.pair_mass_factor(nstart, nnbr, mass)
    sstart, srows, ns = stripes(pos, L, cell_size)
    return nstart, nnbr, shx, shy, nact, nxi, npsi, cm, sstart, srows, ns


@njit(cache=True)
def _baro_half(edot, L, stress, baro, dt, area):
    """Cell strain rates. baro = [mode, P, Mc, gamma, rate_max, gain_x, gain_y, keep_aspect].

    mode 1 (Parrinello–Rahman-like, second order): ε̈_a = (L_b/L_a)(σ_aa − P)/M_c − γ ε̇_a.
    mode 2 (overdamped limit, first order): ε̇_a = gain_a (σ_aa − P).
    In both |ε̇_a| ≤ rate_max. keep_aspect = 1: one rate for both axes, driven by the mean
    stress (σ_xx + σ_yy)/2 − P (mode 1 without the L_b/L_a factor, mode 2 with gain_x)."""
    mode = baro[0]
    if mode == 0.0:
        return
    P = baro[1]
    rmax = baro[4]
    if baro[7] == 1.0:
        sm = 0.5 * (stress[0] + stress[1])
        if mode == 1.0:
            e = edot[0] + 0.5 * dt * ((sm - P) / baro[2] - baro[3] * edot[0])
        else:
            e = baro[5] * (sm - P)
        e = min(max(e, -rmax), rmax)
        edot[0] = e
        edot[1] = e
        return
    for a in range(2):
        b = 1 - a
        if mode == 1.0:
            acc = (L[b] / L[a]) * (stress[a] - P) / baro[2] - baro[3] * edot[a]
            e = edot[a] + 0.5 * dt * acc
        else:
            e = baro[5 + a] * (stress[a] - P)
        if e > rmax:
            e = rmax
        elif e < -rmax:
            e = -rmax
        edot[a] = e


@njit(cache=True)
def advance(nsteps, dt, drag, pos, vel, omega, theta, force, torque, minv, iinv, radius, mass, L, edot, stress,
            baro, par, extra, cell_size, skin, cutmax, pos_ref, L_ref,
            start, nbr, shx, shy, act, xi, psi, cm, sstart, srows, nstripes, srow, disp2, serial):
    """n steps of velocity Verlet (translation, rotation, cell strain rates); rebuilds the
    neighbour list when the largest peculiar displacement since the last build plus the
    affine strain could bring an unlisted pair into contact. Returns the (possibly new)
    list, history and stripe arrays and the number of rebuilds. ``serial``: plain loops,
    no thread launches (for one thread; bitwise the same trajectory)."""
    nreb = 0
    for s in range(nsteps):
        _baro_half(edot, L, stress, baro, dt, L[0] * L[1])
        sx = math.exp(edot[0] * dt)
        sy = math.exp(edot[1] * dt)
        L[0] *= sx
        L[1] *= sy
        rx = L[0] / L_ref[0]
        ry = L[1] / L_ref[1]
        # the closing half kick of the previous step is fused into this pass (it does not
        # depend on the cell update above)
        kick_drift(pos, vel, omega, theta, force, torque, minv, iinv, dt, drag, sx, sy, pos_ref, rx, ry, disp2,
                   s > 0, serial)
        dmax = 0.0
        for i in range(disp2.shape[0]):
            if disp2[i] > dmax:
                dmax = disp2[i]
        strain = max(abs(rx - 1.0), abs(ry - 1.0))
        if 2.0 * math.sqrt(dmax) + strain * cutmax > skin:
            start, nbr, shx, shy, act, xi, psi, cm, sstart, srows, nstripes = rebuild(
                pos, radius, mass, L, extra, cell_size, start, nbr, act, xi, psi)
            pos_ref[:, :] = pos
            L_ref[:] = L
            nreb += 1
        scatter_forces(pos, vel, omega, radius, L, edot, start, nbr, shx, shy, act, xi, psi, cm, par, dt, True,
                       sstart, srows, nstripes, force, torque, srow, stress, serial)
        if s == nsteps - 1:
            kick(force, torque, vel, omega, minv, iinv, dt, drag, serial)
        _baro_half(edot, L, stress, baro, dt, L[0] * L[1])
    return start, nbr, shx, shy, act, xi, psi, cm, sstart, srows, nstripes, nreb


@dataclass
class RunResult:
    packing: object
    record: dict = field(default_factory=dict)


def run(pk, n_steps, dt=None, damping=0.0, fixed_cell=True, pressure=None, record_every=0, callback=None,
        threads=None, drag=0.0):
    """See the module docstring. Returns RunResult(packing, record)."""
    from dem.state import Sim

    if threads is not None:
        import numba

        numba.set_num_threads(int(threads))
    sim = Sim.from_packing(pk, damping=damping)
    if dt is not None:
        sim.dt = float(dt)
    sim.drag = float(drag)
    if fixed_cell:
        sim.set_barostat(None)
    else:
        sim.set_barostat(pk.pressure_target if pressure is None else pressure)
    rec = {"time": [], "kinetic": [], "elastic": [], "pressure": [], "steps": []}

    def _record():
        rec["time"].append(sim.time)
        rec["steps"].append(sim.steps)
        rec["kinetic"].append(sim.kinetic_energy())
        rec["elastic"].append(sim.elastic_energy())
        rec["pressure"].append(sim.pressure())
        if callback is not None:
            callback(sim)

    if record_every and record_every > 0:
        _record()
        done = 0
        while done < n_steps:
            m = min(record_every, n_steps - done)
            sim.step(m)
            done += m
            _record()
    else:
        sim.step(int(n_steps))
    return RunResult(sim.to_packing(), {k: np.asarray(v) for k, v in rec.items()})


@dataclass
class Forces:
    force: np.ndarray  # (N, 2) [F0]
    torque: np.ndarray  # (N,) [F0 d_max]
    stress: np.ndarray  # (2, 2) [F0/d_max], compression positive
    pressure: float  # P* = tr(σ)/2 [F0/d_max]
    contacts: dict  # i, j, normal, overlap, normal_force, tangential_force


def evaluate(pk) -> Forces:
    """Forces, torques and stress of the state of ``pk`` (history frozen, no damping)."""
    from dem.state import Sim

    sim = Sim.from_packing(pk, damping=0.0)
    sim.compute_forces(update=False)
    Kn = sim.params.Kn
    s = sim.stress * Kn
    st = np.array([[s[0], s[2]], [s[3], s[1]]])
    return Forces(sim.force * Kn, sim.torque * Kn, st, 0.5 * (s[0] + s[1]), sim.contact_arrays())
