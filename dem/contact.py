"""The contact law: the kernel of one listed pair (inlined into
dem.integrate.scatter_forces), with contact history; per-contact tables and energies over the
half neighbour list; and the numpy reference of the law (:func:`normal_force`,
:func:`contact_energy`) that dem.lammps, dem.linear and the tests use.

Conventions (docs, "The model"): n = unit vector from i to j, t = ẑ × n, overlap
h = R_i + R_j − |r_ij|. Normal force N (positive repulsive): N = K_n h − F0 for h ≥ 0,
N = −F0 (1 + h/D0) for −D0 ≤ h < 0 (attraction range), plus the viscous term
c_n ḣ_p with c_n = damping · 2 sqrt(m_ij K_n), ḣ_p the rate of approach from the peculiar
velocities (relative to the affine field of a deforming cell, so that a slow cell
deformation does not create a viscous stress). Tangential force T along t: T = K_t ξ where the
spring ξ grows by the relative tangential displacement at the contact,
dξ = [t·(v_j − v_i) − (R_i ω_i + R_j ω_j)] dt, and is capped so that |T| ≤ μ N_e
(N_e = K_n max(h, 0), the elastic part). ξ is a scalar along the current t, so the spring
stays tangent as the contact turns. Force on i from j: −N n + T t; torque on i: R_i T,
on j: R_j T. Optional rolling spring: ψ grows by (ω_i − ω_j) dt, moment M = −K_r ψ on i
(+K_r ψ on j), capped |M| ≤ μ_r N_e.

History per listed pair: ``act`` (1 while in contact: set at touching, cleared when
h < −D0), ``xi`` [d_max], ``psi`` [rad]; zero for pairs not in contact.

Units: the kernels take the parameter vector (:func:`param_vector`) in the force unit the
caller picks. The engine (dem.state) passes it scaled to K_n = 1: forces in K_n d_max, time
t0 = sqrt(m/K_n). Tables and energies are asked with the physical vector: forces in F0,
energies in F0 d_max.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# indices into the parameter vector
KN, KT, MU, F0, D0, CN, CT, KR, MUR = range(9)
_VECTOR = ("Kn", "Kt", "mu", "F0", "D0", "damping", "damping_t", "Kr", "mu_r")  # in index order


def param_vector(p) -> np.ndarray:
    """Pack a ContactParams (or the parameter dict of a packing) into the float64 vector the
    kernels take."""
    from dem.params import ContactParams

    if isinstance(p, dict):
        p = ContactParams.from_dict(p)
    return np.array([getattr(p, k) for k in _VECTOR], dtype=np.float64)


def normal_force(h, Kn: float, F0: float, D0: float) -> np.ndarray:
    """N [F0] of a contact with overlap h [d_max] (the conservative part, positive repulsive):
    K_n h − F0 for h ≥ 0; −F0 (1 + h/D0) for −D0 ≤ h < 0 (−F0 at h < 0 when D0 = 0), h
    clipped at −D0 (the contact breaks beyond). The numpy reference of pair_law."""
    h = np.asarray(h, float)
    if D0 > 0:
        return np.where(h >= 0, Kn * h - F0, -F0 * (1 + np.maximum(h, -D0) / D0))
    return np.where(h >= 0, Kn * h - F0, -F0)


def contact_energy(h, xi, psi, Kn: float, Kt: float, Kr: float, F0: float, D0: float) -> np.ndarray:
    """Potential energy [F0 d_max] of each contact in contact (overlap h ≥ −D0 [d_max],
    tangential spring xi [d_max], rolling spring psi [rad]):
    U = [K_n h²/2 − F0 h (h ≥ 0) | −F0 (h + h²/(2 D0)) (−D0 ≤ h < 0)] − F0 D0/2
        + K_t ξ²/2 + K_r ψ²/2,
    so that ∂U/∂h = N (:func:`normal_force`) and U = 0 when the contact breaks
    (h = −D0). (Creating a contact at touching when D0 > 0 lowers U by F0 D0/2: the law is
    hysteretic.)"""
    h = np.asarray(h, float)
    if D0 > 0:
        un = np.where(h >= 0, 0.5 * Kn * h * h - F0 * h, -F0 * (h + 0.5 * h * h / D0))
    else:
        un = np.where(h >= 0, 0.5 * Kn * h * h - F0 * h, 0.0)
    return un + 0.5 * Kt * np.asarray(xi) ** 2 + 0.5 * Kr * np.asarray(psi) ** 2 - 0.5 * F0 * D0


@njit(cache=True, inline="always")
def pair_law(i, j, k, dx, dy, d2, pos, vel, omega, radius, cm, edot, gdot, act, xi, psi, par, skn, skt, dt,
             update):
    """The contact law of listed pair k = (i, j) with branch vector (dx, dy), d2 = |r_ij|².

    Returns (c, fx, fy, ti, tj, gx, gy): c = False when the pair carries no force (fx .. gy
    are then 0); (fx, fy) = force on i from j, ti/tj = torques on i/j, (gx, gy) = the
    conservative part of the force (no viscous terms), for the stress. With ``update`` the
    history (act, xi, psi) of slot k advances by one step dt using the (half-step)
    velocities and the cell strain rates ``edot`` and shear rate ``gdot`` (affine part of the
    relative velocity, (ε̇_x dx + γ̇ dy, ε̇_y dy));
    without it the forces of the current history are evaluated (history frozen, newly
    touching pairs counted as in contact). ``cm[k]`` =
    2 sqrt(m_i m_j/(m_i + m_j)) (:func:`pair_mass_factor`), ``skn``, ``skt`` = sqrt(K_n),
    sqrt(K_t): the critical damping of the pair is cm[k] skn (normal), cm[k] skt (tangential).

    One function, longer than the others: it is inlined into the innermost loop of the force
    scatter, where its branches (normal, tangential with the Coulomb cap, rolling) share the
    geometry (h, n, t) and the elastic normal force N_e; kept whole, they stay in registers and
    the law's arithmetic in one place (any reordering changes the trajectories bitwise)."""
    Kn = par[KN]
    ri = radius[i]
    rj = radius[j]
    rs = ri + rj
    a = act[k]
    if a == 0 and d2 >= rs * rs:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d0 = par[D0]
    d = math.sqrt(d2)
    h = rs - d
    if h < -d0 or (a == 0 and h < 0.0):
        if update:
            act[k] = 0
            xi[k] = 0.0
            psi[k] = 0.0
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    x_old = xi[k] if a != 0 else 0.0
    inv = 1.0 / d
    nx = dx * inv
    ny = dy * inv
    tx = -ny
    ty = nx
    if h >= 0.0:
        ne = Kn * h
        nc = ne - par[F0]
    else:
        ne = 0.0
        nc = -par[F0] * (1.0 + h / d0)
    # peculiar relative velocity (damping acts on it) and affine part (spring)
    pvx = vel[j, 0] - vel[i, 0]
    pvy = vel[j, 1] - vel[i, 1]
    vn = pvx * nx + pvy * ny
    vtp = pvx * tx + pvy * ty - (ri * omega[i] + rj * omega[j])
    vt = vtp + (edot[0] * dx) * tx + (edot[1] * dy) * ty + (gdot * dy) * tx
    cn = par[CN]
    ct = par[CT]
    Kt = par[KT]
    ntot = nc
    if cn > 0.0:
        ntot -= cn * cm[k] * skn * vn
    if update:
        x = x_old + vt * dt
    else:
        x = x_old
    t = Kt * x
    lim = par[MU] * ne
    sliding = False
    if abs(t) > lim:
        t = lim if t > 0 else -lim
        x = t / Kt
        sliding = True
    ttot = t
    if ct > 0.0 and not sliding:
        ttot += ct * cm[k] * skt * vtp
    mrol = 0.0
    Kr = par[KR]
    if Kr > 0.0:
        p_old = psi[k] if a != 0 else 0.0
        pr = p_old + (omega[i] - omega[j]) * dt if update else p_old
        mrol = -Kr * pr
        mlim = par[MUR] * ne
        if abs(mrol) > mlim:
            mrol = mlim if mrol > 0 else -mlim
            pr = -mrol / Kr
        if update:
            psi[k] = pr
    if update:
        act[k] = 1
        xi[k] = x
    fx = -ntot * nx + ttot * tx
    fy = -ntot * ny + ttot * ty
    # stress of the conservative part (elastic + adhesion + spring): the viscous
    # forces do not enter the stress that drives the barostat
    gx = -nc * nx + t * tx
    gy = -nc * ny + t * ty
    return True, fx, fy, ri * ttot + mrol, rj * ttot - mrol, gx, gy


@njit(cache=True)
def pair_mass_factor(start, nbr, mass):
    """cm[k] = 2 sqrt(m_i m_j / (m_i + m_j)) for each listed pair k = (i, nbr[k]) [sqrt(m)]:
    the critical damping of the pair is cm[k] sqrt(K) (computed once per list build)."""
    cm = np.empty(nbr.shape[0])
    for i in range(start.shape[0] - 1):
        mi = mass[i]
        for k in range(start[i], start[i + 1]):
            mj = mass[nbr[k]]
            cm[k] = 2.0 * math.sqrt(mi * mj / (mi + mj))
    return cm


@njit(cache=True)
def stress_sum(srow, area, out):
    """σ = (1/A) Σ rows, summed serially in grain order (deterministic). out = [xx, yy, xy, yx]."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    for i in range(srow.shape[0]):
        a0 += srow[i, 0]
        a1 += srow[i, 1]
        a2 += srow[i, 2]
        a3 += srow[i, 3]
    out[0] = a0 / area
    out[1] = a1 / area
    out[2] = a2 / area
    out[3] = a3 / area


@njit(cache=True)
def _pair_geometry(pos, radius, L, i, j, sx, sy, xy):
    """Branch vector (dx, dy) from i to j with image shift (sx, sy) in the cell of tilt xy
    (dem.neighbors), distance d, overlap h."""
    dx = pos[j, 0] - pos[i, 0] + sx * L[0] + sy * xy
    dy = pos[j, 1] - pos[i, 1] + sy * L[1]
    d = math.sqrt(dx * dx + dy * dy)
    return dx, dy, d, radius[i] + radius[j] - d


@njit(cache=True)
def contact_table(pos, radius, L, start, nbr, shx, shy, act, xi, psi, par, xy=0.0):
    """Active contacts (history act = 1) as arrays: i, j, nx, ny, h, N (conservative part,
    adhesion included), T = K_t ξ, M (rolling), xi, psi. Serial, in (i, j) order."""
    n = pos.shape[0]
    m = 0
    for k in range(nbr.shape[0]):
        if act[k] != 0:
            m += 1
    ci = np.empty(m, np.int64)
    cj = np.empty(m, np.int64)
    nrm = np.empty((m, 2))
    h = np.empty(m)
    N = np.empty(m)
    T = np.empty(m)
    M = np.empty(m)
    X = np.empty(m)
    P = np.empty(m)
    Kn = par[KN]
    f0 = par[F0]
    d0 = par[D0]
    c = 0
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            if act[k] == 0:
                continue
            j = nbr[k]
            dx, dy, d, hh = _pair_geometry(pos, radius, L, i, j, shx[k], shy[k], xy)
            ci[c] = i
            cj[c] = j
            nrm[c, 0] = dx / d
            nrm[c, 1] = dy / d
            h[c] = hh
            if hh >= 0.0:
                N[c] = Kn * hh - f0
            else:
                N[c] = -f0 * (1.0 + hh / d0) if d0 > 0 else -f0
            T[c] = par[KT] * xi[k]
            M[c] = -par[KR] * psi[k]
            X[c] = xi[k]
            P[c] = psi[k]
            c += 1
    return ci, cj, nrm, h, N, T, M, X, P


def elastic_energy(pos, radius, L, start, nbr, shx, shy, act, xi, psi, par, xy=0.0) -> float:
    """Potential energy [F0 d_max, with the physical vector ``par``] of the active contacts:
    :func:`contact_energy` summed over :func:`contact_table` (cell tilt ``xy`` [d_max])."""
    _, _, _, h, _, _, _, X, P = contact_table(pos, radius, L, start, nbr, shx, shy, act, xi, psi, par, xy)
    return float(np.sum(contact_energy(h, X, P, par[KN], par[KT], par[KR], par[F0], par[D0])))
