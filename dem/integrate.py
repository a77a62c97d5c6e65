"""Numba kernels of the engine: velocity Verlet for translations and rotations, the race-free
force scatter, the list rebuild and the pressure-controlled periodic cell (barostat).

Engine units (dem.state): lengths d_max, masses m, time t0 = sqrt(m/K_n), forces K_n d_max,
stresses K_n. The Python API over these kernels is dem.simulate (``run``, ``evaluate``) and
the live state dem.state.Sim.

The barostat's state is one float64 vector (kernels take arrays); its slots are named by the
``BARO_*`` constants below, and the modes by ``MODE_*``: nothing reads it by a bare index.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from dem import contact, neighbors
from dem.contact import KN, KT

# slots of the barostat vector ``baro``
BARO_MODE = 0  # MODE_FIXED, MODE_PR or MODE_GAIN
BARO_P = 1  # target pressure [K_n]
BARO_MASS = 2  # cell mass M_c (mode PR)
BARO_DAMPING = 3  # cell damping rate γ [1/t0] (mode PR)
BARO_RATE_MAX = 4  # cap on |ε̇_a| [1/t0]
BARO_GAIN_X = 5  # gain of the x axis [1/(t0 K_n)] (mode GAIN; also the aspect-holding gain)
BARO_GAIN_Y = 6  # gain of the y axis (must stay BARO_GAIN_X + 1: indexed by axis)
BARO_KEEP_ASPECT = 7  # 1.0: one strain rate for both axes, driven by the mean stress
BARO_SHEAR = 8  # 1.0: the cell's tilt is a degree of freedom driven to σ_xy = 0 (see _baro_half)
BARO_TILT_MAX = 9  # bound on |xy| [d_max] of the shear degree of freedom
BARO_SLOTS = 10
MODE_FIXED = 0.0  # fixed cell
MODE_PR = 1.0  # Parrinello-Rahman-like, second order
MODE_GAIN = 2.0  # overdamped limit, first order

# slots of the cell's tilt vector ``tilt`` (dem.state.Sim.tilt): the cell is spanned by
# a_1 = (L_x, 0), a_2 = (xy, L_y) (dem.neighbors); its velocity gradient is
# [[ε̇_x, γ̇], [0, ε̇_y]] (the affine velocity of a point r is (ε̇_x x + γ̇ y, ε̇_y y))
TILT_XY = 0  # tilt xy [d_max]
TILT_RATE = 1  # shear rate γ̇ [1/t0]
TILT_REF = 2  # tilt at the last list build [d_max]
TILT_SLOTS = 3

# slots of the ladder's relaxation vector ``fire`` (dem.state.Sim.fire): the FIRE rule's state
# (Bitzek et al., PRL 97, 170201, 2006; fire_step) and the rates of the two other per-grain
# rules, local_damping and network_drag, each off at 0
FIRE_ON = 0  # 1.0: the velocity rule runs after every step
FIRE_ALPHA = 1  # current mixing coefficient a
FIRE_NPOS = 2  # steps since the last reset (P > 0 all along)
FIRE_ALPHA0 = 3  # a after a reset
FIRE_FALPHA = 4  # a *= f_alpha per step once more than n_min steps went uphill-free
FIRE_NMIN = 5  # n_min
FIRE_RESETS = 6  # number of resets (P < 0) so far (diagnostic)
FIRE_LOCAL = 7  # coefficient of the local (Cundall) damping, local_damping; 0: off (independent of FIRE_ON)
FIRE_NETWORK_DRAG = 8  # rate [1/t0] of the drag on the grains that touch something (network_drag); 0: off
FIRE_SLOTS = 9
FIRE_BLOCK = 256  # grains per block of the power reduction (fixed: the sum order is thread-independent)


@njit(cache=True, inline="always")
def _kick_drift_one(i, pos, vel, omega, theta, force, torque, minv, iinv, dt, h, keep, sx, sy, cxy, pos_ref, rx,
                    ry, cref, disp2, closing):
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
    x = pos[i, 0] * sx + vx * dt + cxy * pos[i, 1]
    y = pos[i, 1] * sy + vy * dt
    pos[i, 0] = x
    pos[i, 1] = y
    theta[i] += w * dt
    ddx = x - rx * pos_ref[i, 0] - cref * pos_ref[i, 1]
    ddy = y - ry * pos_ref[i, 1]
    disp2[i] = ddx * ddx + ddy * ddy
    force[i, 0] = 0.0
    force[i, 1] = 0.0
    torque[i] = 0.0


@njit(parallel=True, cache=True)
def kick_drift(pos, vel, omega, theta, force, torque, minv, iinv, dt, drag, sx, sy, cxy, pos_ref, rx, ry, cref,
               disp2, closing, serial):
    """Half kick with the old forces (two half kicks, the closing one of the previous step
    first, when ``closing``: the same arithmetic as two separate passes), drift (the affine
    map of the cell's step included: x ← s_x x + c_xy y, y ← s_y y), squared peculiar
    displacement since the last list build into disp2 (the affine map since then:
    x_ref → r_x x_ref + c_ref y_ref, y_ref → r_y y_ref); zeroes force and torque for the
    scatter that follows. ``serial``: a plain loop (no thread launch), same results."""
    h = 0.5 * dt
    keep = 1.0 - h * drag
    # serial twin of the prange loop below: a prange loop always launches the thread pool,
    # which costs more than the loop itself on one thread or at small N (dem.state.SERIAL_BELOW);
    # both visit the same grains with the same arithmetic, so the results are bitwise the same
    if serial:
        for i in range(pos.shape[0]):
            _kick_drift_one(i, pos, vel, omega, theta, force, torque, minv, iinv, dt, h, keep, sx, sy, cxy, pos_ref,
                            rx, ry, cref, disp2, closing)
    else:
        for i in prange(pos.shape[0]):
            _kick_drift_one(i, pos, vel, omega, theta, force, torque, minv, iinv, dt, h, keep, sx, sy, cxy, pos_ref,
                            rx, ry, cref, disp2, closing)


@njit(cache=True, inline="always")
def _half_kick(i, vel, omega, force, torque, minv, iinv, h, keep):
    vel[i, 0] = vel[i, 0] * keep + h * force[i, 0] * minv[i]
    vel[i, 1] = vel[i, 1] * keep + h * force[i, 1] * minv[i]
    omega[i] = omega[i] * keep + h * torque[i] * iinv[i]


@njit(parallel=True, cache=True)
def kick(force, torque, vel, omega, minv, iinv, dt, drag, serial):
    """Second half kick with the new forces (``serial``: plain loop, same results). The same
    arithmetic is written out in _kick_drift_one rather than calling _half_kick there: it
    keeps the velocities in registers between its two half kicks and the drift, measurably
    faster per particle-step."""
    h = 0.5 * dt
    keep = 1.0 - h * drag
    if serial:  # serial twin of the prange loop (see kick_drift)
        for i in range(vel.shape[0]):
            _half_kick(i, vel, omega, force, torque, minv, iinv, h, keep)
    else:
        for i in prange(vel.shape[0]):
            _half_kick(i, vel, omega, force, torque, minv, iinv, h, keep)


@njit(cache=True)
def stripes(pos, L, width, xy=0.0):
    """Rows of the half list grouped in stripes along x of width >= ``width`` (the list
    cutoff), for the race-free scatter: ``sstart, srows`` (CSR, rows of stripe s in increasing
    index) and the number of stripes S, a multiple of 3 (or 1 when the cell is narrower than
    3 stripes). A listed pair joins grains of the same or adjacent stripes, so stripes of
    the same colour (s mod 3) write disjoint sets of grains. In a cell of tilt ``xy`` the
    stripes are |xy| wider (a pair across the y boundary is offset by xy along x)."""
    n = pos.shape[0]
    ns = int(L[0] / (width + abs(xy)))
    ns = 3 * (ns // 3) if ns >= 3 else 1
    w = L[0] / ns
    key = np.empty(n, np.int64)
    for i in range(n):
        s = int(pos[i, 0] / w)
        key[i] = min(max(s, 0), ns - 1)
    sstart, srows = neighbors._counting_sort(key, ns)
    return sstart, srows, ns


@njit(cache=True, inline="always")
def _scatter_row(i, pos, vel, omega, radius, Lx, Ly, xy, edot, gdot, start, nbr, shx, shy, act, xi, psi, cm, par,
                 skn, skt, dt, update, force, torque, srow):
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
        dx = pos[j, 0] - pix + shx[k] * Lx + shy[k] * xy
        dy = pos[j, 1] - piy + shy[k] * Ly
        c, fx, fy, ti, tj, gx, gy = contact.pair_law(i, j, k, dx, dy, dx * dx + dy * dy, pos, vel,
                                                     omega, radius, cm, edot, gdot, act, xi, psi, par,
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
                   sstart, srows, nstripes, force, torque, srow, stress, serial, xy=0.0, gdot=0.0):
    """Forces, torques and stress of the half list, each pair added to both grains (Newton's
    third law) by the thread that owns the row's stripe; the three colours of stripes run one
    after the other, the stripes of a colour in parallel (no two write the same grain). The
    sum of a grain thus receives its pairs in an order fixed by the geometry at the last list
    build (colour, then stripe, then row index): bitwise the same for any number of threads,
    and for ``serial`` (plain loops in the same order, no thread launch).
    ``force``, ``torque`` must be zero on entry. With ``update`` the history advances by one
    step dt (see contact.pair_law). srow[i] = row sums of f_{i→j} ⊗ r_ij (conservative
    part); stress = Σ_i srow[i] / area, summed in row order. ``xy``: the cell's tilt
    [d_max], ``gdot``: its shear rate γ̇ [1/t0] (dem.neighbors, TILT_*)."""
    Lx = L[0]
    Ly = L[1]
    skn = math.sqrt(par[KN])
    skt = math.sqrt(par[KT])
    ncol = 3 if nstripes >= 3 else 1
    for col in range(ncol):
        nq = (nstripes - col + ncol - 1) // ncol
        if serial:  # serial twin of the prange loop (see kick_drift); same order within each stripe
            for q in range(nq):
                s = col + ncol * q
                for r in range(sstart[s], sstart[s + 1]):
                    _scatter_row(srows[r], pos, vel, omega, radius, Lx, Ly, xy, edot, gdot, start, nbr, shx, shy, act,
                                 xi, psi, cm, par, skn, skt, dt, update, force, torque, srow)
        else:
            for q in prange(nq):
                s = col + ncol * q
                for r in range(sstart[s], sstart[s + 1]):
                    _scatter_row(srows[r], pos, vel, omega, radius, Lx, Ly, xy, edot, gdot, start, nbr, shx, shy, act,
                                 xi, psi, cm, par, skn, skt, dt, update, force, torque, srow)
    contact.stress_sum(srow, L[0] * L[1], stress)


@njit(cache=True)
def rebuild(pos, radius, mass, L, extra, cell_size, start, nbr, act, xi, psi, xy=0.0):
    """Wrap positions, build a new list, carry the contact history over; stripes for the
    scatter (width cell_size >= the list cutoff) and the pair damping factors. ``xy``: the
    cell's tilt [d_max]."""
    neighbors.wrap_positions(pos, L, xy)
    nstart, nnbr, shx, shy = neighbors.build(pos, radius, L, extra, cell_size, xy)
    p = nnbr.shape[0]
    nact = np.zeros(p, np.int8)
    nxi = np.zeros(p)
    npsi = np.zeros(p)
    neighbors.carry_history(start, nbr, act, xi, psi, nstart, nnbr, nact, nxi, npsi)
    cm = contact.pair_mass_factor(nstart, nnbr, mass)
    sstart, srows, ns = stripes(pos, L, cell_size, xy)
    return nstart, nnbr, shx, shy, nact, nxi, npsi, cm, sstart, srows, ns


# Spatial order of the grains: at a list rebuild the engine renumbers its grains in list-cell
# order (cell columns along x, cells along y within a column, grains of a cell in their old
# order) when more than SORT_DECAY of the grains stand before a grain of a lower cell (the
# order has decayed: neighbours far apart in memory, and the threads' stripes sharing cache
# lines). Sorted once, a packing drifts back above the threshold only by flowing.
SORT_DECAY = 0.1


@njit(cache=True)
def order_keys(pos, L, cell_size, xy):
    """List-cell key of each (wrapped) grain, x-major (the grid of dem.neighbors.build)."""
    n = pos.shape[0]
    ncx = max(1, int(L[0] / (cell_size + abs(xy))))
    ncy = max(1, int(L[1] / cell_size))
    wx = L[0] / ncx
    wy = L[1] / ncy
    key = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(int(pos[i, 0] / wx), 0), ncx - 1)
        cy = min(max(int(pos[i, 1] / wy), 0), ncy - 1)
        key[i] = cx * ncy + cy
    return key, ncx * ncy


@njit(cache=True)
def order_decay(key):
    """Fraction of grains whose cell key is below that of the grain before them (0: sorted)."""
    n = key.shape[0]
    d = 0
    for i in range(1, n):
        if key[i] < key[i - 1]:
            d += 1
    return d / max(n, 1)


@njit(cache=True)
def _permute_rows(a, perm):
    t = a.copy()
    for i in range(perm.shape[0]):
        a[i] = t[perm[i]]


@njit(cache=True)
def _permute_rows2(a, perm):
    t = a.copy()
    for i in range(perm.shape[0]):
        a[i, 0] = t[perm[i], 0]
        a[i, 1] = t[perm[i], 1]


@njit(cache=True)
def permute_list(inv, start, nbr, act, xi, psi):
    """The contacts (act != 0) of a half list renumbered by ``inv`` (old index -> new), as a
    half list again (rows by the smaller new index, sorted by j). A pair whose ends swap keeps
    its tangential spring (δ_t is symmetric in i, j) and changes the sign of its rolling
    spring (ω_i − ω_j)."""
    n = start.shape[0] - 1
    cnt = np.zeros(n + 1, np.int64)
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            if act[k] != 0:
                a = inv[i]
                b = inv[nbr[k]]
                cnt[min(a, b) + 1] += 1
    for i in range(n):
        cnt[i + 1] += cnt[i]
    m = cnt[n]
    nstart = cnt.copy()
    fill = cnt[:-1].copy()
    nnbr = np.empty(m, np.int64)
    nact = np.empty(m, np.int8)
    nxi = np.empty(m)
    npsi = np.empty(m)
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            if act[k] != 0:
                a = inv[i]
                b = inv[nbr[k]]
                sg = 1.0
                if a > b:
                    a, b = b, a
                    sg = -1.0
                f = fill[a]
                nnbr[f] = b
                nact[f] = act[k]
                nxi[f] = xi[k]
                npsi[f] = sg * psi[k]
                fill[a] = f + 1
    for i in range(n):  # insertion sort of each row by j (rows are short)
        for a in range(nstart[i] + 1, nstart[i + 1]):
            vj = nnbr[a]
            va = nact[a]
            vx = nxi[a]
            vp = npsi[a]
            b = a - 1
            while b >= nstart[i] and nnbr[b] > vj:
                nnbr[b + 1] = nnbr[b]
                nact[b + 1] = nact[b]
                nxi[b + 1] = nxi[b]
                npsi[b + 1] = npsi[b]
                b -= 1
            nnbr[b + 1] = vj
            nact[b + 1] = va
            nxi[b + 1] = vx
            npsi[b + 1] = vp
    return nstart, nnbr, nact, nxi, npsi


@njit(cache=True)
def sort_grains(grains, ids, L, cell_size, xy, start, nbr, act, xi, psi, decay):
    """Renumber the grains in list-cell order when the order has decayed beyond ``decay``
    (:func:`order_decay`; positions wrapped first, as a rebuild does). Every per-grain array of
    ``grains`` (the tuple of :func:`advance`) and ``ids`` (engine slot -> grain id) are
    permuted in place; returns (sorted?, the contact history renumbered as a half list)."""
    pos, vel, omega, theta, force, torque, minv, iinv, radius, mass, srow, disp2 = grains
    neighbors.wrap_positions(pos, L, xy)
    key, nb = order_keys(pos, L, cell_size, xy)
    if order_decay(key) <= decay:
        return False, start, nbr, act, xi, psi
    _, perm = neighbors._counting_sort(key, nb)
    n = perm.shape[0]
    inv = np.empty(n, np.int64)
    for i in range(n):
        inv[perm[i]] = i
    _permute_rows2(pos, perm)
    _permute_rows2(vel, perm)
    _permute_rows2(force, perm)
    _permute_rows(srow, perm)
    _permute_rows(omega, perm)
    _permute_rows(theta, perm)
    _permute_rows(torque, perm)
    _permute_rows(minv, perm)
    _permute_rows(iinv, perm)
    _permute_rows(radius, perm)
    _permute_rows(mass, perm)
    _permute_rows(disp2, perm)
    _permute_rows(ids, perm)
    nstart, nnbr, nact, nxi, npsi = permute_list(inv, start, nbr, act, xi, psi)
    return True, nstart, nnbr, nact, nxi, npsi


@njit(cache=True)
def _baro_half(edot, L, stress, baro, dt, area, tilt):
    """Cell strain rates, half a step (slots of ``baro``: the BARO_* constants).

    MODE_PR (Parrinello–Rahman-like, second order): ε̈_a = (L_b/L_a)(σ_aa − P)/M_c − γ ε̇_a.
    MODE_GAIN (overdamped limit, first order): ε̇_a = gain_a (σ_aa − P).
    In both |ε̇_a| ≤ rate_max. keep_aspect = 1: one rate for both axes, driven by the mean
    stress (σ_xx + σ_yy)/2 − P (MODE_PR without the L_b/L_a factor, MODE_GAIN with gain_x).

    BARO_SHEAR = 1: the shear rate γ̇ = tilt[TILT_RATE] is driven by the symmetric shear
    stress s = (σ_xy + σ_yx)/2 (compression positive, so that the elastic energy of the cell
    falls as γ̇ s > 0: −∂U/∂γ = A s) towards s = 0: MODE_PR γ̈ = s/M_c − γ γ̇, MODE_GAIN
    γ̇ = gain_x s; |γ̇| ≤ rate_max, and γ̇ = 0 when it would take |xy| beyond BARO_TILT_MAX."""
    mode = baro[BARO_MODE]
    if mode == MODE_FIXED:
        return
    if baro[BARO_SHEAR] == 1.0:
        ss = 0.5 * (stress[2] + stress[3])
        if mode == MODE_PR:
            g = tilt[TILT_RATE] + 0.5 * dt * (ss / baro[BARO_MASS] - baro[BARO_DAMPING] * tilt[TILT_RATE])
        else:
            g = baro[BARO_GAIN_X] * ss
        g = min(max(g, -baro[BARO_RATE_MAX]), baro[BARO_RATE_MAX])
        if abs(tilt[TILT_XY]) >= baro[BARO_TILT_MAX] and g * tilt[TILT_XY] > 0.0:
            g = 0.0
        tilt[TILT_RATE] = g
    P = baro[BARO_P]
    rmax = baro[BARO_RATE_MAX]
    if baro[BARO_KEEP_ASPECT] == 1.0:
        sm = 0.5 * (stress[0] + stress[1])
        if mode == MODE_PR:
            e = edot[0] + 0.5 * dt * ((sm - P) / baro[BARO_MASS] - baro[BARO_DAMPING] * edot[0])
        else:
            e = baro[BARO_GAIN_X] * (sm - P)
        e = min(max(e, -rmax), rmax)
        edot[0] = e
        edot[1] = e
        return
    for a in range(2):
        b = 1 - a
        if mode == MODE_PR:
            acc = (L[b] / L[a]) * (stress[a] - P) / baro[BARO_MASS] - baro[BARO_DAMPING] * edot[a]
            e = edot[a] + 0.5 * dt * acc
        else:
            e = baro[BARO_GAIN_X + a] * (stress[a] - P)
        if e > rmax:
            e = rmax
        elif e < -rmax:
            e = -rmax
        edot[a] = e


@njit(cache=True, inline="always")
def _fire_block(b, vel, omega, force, torque, part):
    """Sums over the grains of block b that touch something (force or torque not exactly zero):
    power F·v + τ ω, |v|², |F|², ω², τ²."""
    n = vel.shape[0]
    p = 0.0
    vv = 0.0
    ff = 0.0
    ww = 0.0
    tt = 0.0
    for i in range(b * FIRE_BLOCK, min((b + 1) * FIRE_BLOCK, n)):
        fx = force[i, 0]
        fy = force[i, 1]
        tq = torque[i]
        if fx == 0.0 and fy == 0.0 and tq == 0.0:
            continue
        vx = vel[i, 0]
        vy = vel[i, 1]
        w = omega[i]
        p += fx * vx + fy * vy + tq * w
        vv += vx * vx + vy * vy
        ff += fx * fx + fy * fy
        ww += w * w
        tt += tq * tq
    part[b, 0] = p
    part[b, 1] = vv
    part[b, 2] = ff
    part[b, 3] = ww
    part[b, 4] = tt


@njit(cache=True, inline="always")
def _fire_mix_block(b, vel, omega, force, torque, keep, cv, cw):
    n = vel.shape[0]
    for i in range(b * FIRE_BLOCK, min((b + 1) * FIRE_BLOCK, n)):
        fx = force[i, 0]
        fy = force[i, 1]
        tq = torque[i]
        if fx == 0.0 and fy == 0.0 and tq == 0.0:
            continue
        vel[i, 0] = keep * vel[i, 0] + cv * fx
        vel[i, 1] = keep * vel[i, 1] + cv * fy
        omega[i] = keep * omega[i] + cw * tq


@njit(parallel=True, cache=True)
def fire_step(vel, omega, force, torque, fire, part, serial):
    """FIRE velocity rule after a full step (velocities and forces at the same time), on the
    grains that touch something; a grain with no contact (force and torque exactly zero) keeps
    its velocity, so it flies on until a collision, where only the contact law dissipates.
    P = Σ F·v + τ ω > 0: v ← (1 − a) v + a (|v|/|F|) F and ω ← (1 − a) ω + a (|ω|/|τ|) τ
    (norms over those grains; translations and rotations mixed separately, each in its own
    units), a *= f_alpha after n_min such steps; P ≤ 0: v = ω = 0 on those grains, a = a0.
    The time step is not adapted (the ladder's step is already near the damped stability
    limit). Sums per block of FIRE_BLOCK grains, then over blocks in order: bitwise the same
    for any thread count and for ``serial``."""
    nb = part.shape[0]
    if serial:
        for b in range(nb):
            _fire_block(b, vel, omega, force, torque, part)
    else:
        for b in prange(nb):
            _fire_block(b, vel, omega, force, torque, part)
    p = 0.0
    vv = 0.0
    ff = 0.0
    ww = 0.0
    tt = 0.0
    for b in range(nb):
        p += part[b, 0]
        vv += part[b, 1]
        ff += part[b, 2]
        ww += part[b, 3]
        tt += part[b, 4]
    a = fire[FIRE_ALPHA]
    if p > 0.0:
        cv = a * math.sqrt(vv / ff) if ff > 0.0 else 0.0
        cw = a * math.sqrt(ww / tt) if tt > 0.0 else 0.0
        keep = 1.0 - a
    else:
        cv = 0.0
        cw = 0.0
        keep = 0.0
    if serial:
        for b in range(nb):
            _fire_mix_block(b, vel, omega, force, torque, keep, cv, cw)
    else:
        for b in prange(nb):
            _fire_mix_block(b, vel, omega, force, torque, keep, cv, cw)
    if p > 0.0:
        fire[FIRE_NPOS] += 1.0
        if fire[FIRE_NPOS] > fire[FIRE_NMIN]:
            fire[FIRE_ALPHA] = a * fire[FIRE_FALPHA]
    else:
        fire[FIRE_NPOS] = 0.0
        fire[FIRE_ALPHA] = fire[FIRE_ALPHA0]
        fire[FIRE_RESETS] += 1.0


@njit(cache=True, inline="always")
def _local_damping_one(i, vel, omega, force, torque, c):
    # each component of the net force and the torque loses c times its magnitude, against the
    # velocity at which the forces were evaluated (half step); a force-free grain is untouched
    fx = force[i, 0]
    fy = force[i, 1]
    tq = torque[i]
    vx = vel[i, 0]
    vy = vel[i, 1]
    w = omega[i]
    if vx > 0.0:
        force[i, 0] = fx - c * abs(fx)
    elif vx < 0.0:
        force[i, 0] = fx + c * abs(fx)
    if vy > 0.0:
        force[i, 1] = fy - c * abs(fy)
    elif vy < 0.0:
        force[i, 1] = fy + c * abs(fy)
    if w > 0.0:
        torque[i] = tq - c * abs(tq)
    elif w < 0.0:
        torque[i] = tq + c * abs(tq)


@njit(parallel=True, cache=True)
def local_damping(vel, omega, force, torque, c, serial):
    """Local non-viscous damping (Cundall & Strack's "local damping" of PFC): F_a ← F_a −
    c |F_a| sign(v_a) per component, τ ← τ − c |τ| sign(ω), 0 ≤ c < 1. It takes a fraction
    c of the work of the net force in each oscillation, whatever its frequency, acts on no
    grain moving without a net force (a grain with no contact flies on, and a steady motion is
    not braked, unlike a lab-frame drag), and vanishes with the force in equilibrium.
    Per grain, race-free; ``serial``: plain loop, same results."""
    if serial:
        for i in range(vel.shape[0]):
            _local_damping_one(i, vel, omega, force, torque, c)
    else:
        for i in prange(vel.shape[0]):
            _local_damping_one(i, vel, omega, force, torque, c)


@njit(cache=True, inline="always")
def _network_drag_one(i, vel, omega, force, torque, keep):
    if force[i, 0] == 0.0 and force[i, 1] == 0.0 and torque[i] == 0.0:
        return
    vel[i, 0] *= keep
    vel[i, 1] *= keep
    omega[i] *= keep


@njit(parallel=True, cache=True)
def network_drag(vel, omega, force, torque, keep, serial):
    """The background drag on the grains that touch something (net force or torque not exactly
    zero): v, ω ← keep × (v, ω) once per step. A grain with no contact is spared: it flies on
    to the next collision instead of being held in its pore. Per grain, race-free."""
    if serial:
        for i in range(vel.shape[0]):
            _network_drag_one(i, vel, omega, force, torque, keep)
    else:
        for i in prange(vel.shape[0]):
            _network_drag_one(i, vel, omega, force, torque, keep)


@njit(cache=True)
def advance(nsteps, dt, drag, grains, cell, geometry, nlist, serial, fire):
    """n steps of velocity Verlet (translation, rotation, cell strain rates); rebuilds the
    neighbour list when the largest peculiar displacement since the last build plus the
    affine strain could bring an unlisted pair into contact. Returns the (possibly new)
    list, history and stripe arrays, the number of rebuilds and of re-sorts (at a rebuild,
    :func:`sort_grains`). ``serial``: plain loops,
    no thread launches (for one thread; bitwise the same trajectory).

    The state comes in four tuples (dem.state.Sim.step builds them), updated in place:
    ``grains`` = (pos, vel, omega, theta, force, torque, minv, iinv, radius, mass, srow, disp2),
    ``cell`` = (L, edot, stress, baro, par, tilt), the list geometry ``geometry`` = (extra,
    cell_size, skin, cutmax, pos_ref, L_ref, ids, sort_decay: engine slot -> grain id and the
    threshold of :func:`sort_grains`, negative: never sort) and the list ``nlist`` = (start, nbr, shx, shy,
    act, xi, psi, cm, sstart, srows, nstripes), as :func:`rebuild` returns it. ``fire``: the FIRE
    state (slots FIRE_*; its slot FIRE_LOCAL > 0: :func:`local_damping` on the forces of each
    step, before its kicks; FIRE_NETWORK_DRAG > 0: :func:`network_drag` there too); when FIRE is on, every step ends with its closing half kick and
    :func:`fire_step` (the closing kick is then not fused into the next step's pass)."""
    pos, vel, omega, theta, force, torque, minv, iinv, radius, mass, srow, disp2 = grains
    L, edot, stress, baro, par, tilt = cell
    extra, cell_size, skin, cutmax, pos_ref, L_ref, ids, sort_decay = geometry
    nsort = 0
    start, nbr, shx, shy, act, xi, psi, cm, sstart, srows, nstripes = nlist
    nreb = 0
    fire_on = fire[FIRE_ON] == 1.0
    ldamp = fire[FIRE_LOCAL]
    ndrag = fire[FIRE_NETWORK_DRAG]
    part = np.zeros(((pos.shape[0] + FIRE_BLOCK - 1) // FIRE_BLOCK, 5)) if fire_on else np.zeros((1, 5))
    for s in range(nsteps):
        _baro_half(edot, L, stress, baro, dt, L[0] * L[1], tilt)
        sx = math.exp(edot[0] * dt)
        sy = math.exp(edot[1] * dt)
        # the cell's step H ← [[s_x, c_xy], [0, s_y]] H (a_2 = (xy, L_y) → (s_x xy + c_xy L_y, s_y L_y))
        cxy = tilt[TILT_RATE] * dt
        tilt[TILT_XY] = sx * tilt[TILT_XY] + cxy * L[1]
        L[0] *= sx
        L[1] *= sy
        rx = L[0] / L_ref[0]
        ry = L[1] / L_ref[1]
        cref = (tilt[TILT_XY] - rx * tilt[TILT_REF]) / L_ref[1]
        # the closing half kick of the previous step is fused into this pass (it does not
        # depend on the cell update above)
        kick_drift(pos, vel, omega, theta, force, torque, minv, iinv, dt, drag, sx, sy, cxy, pos_ref, rx, ry, cref,
                   disp2, s > 0 and not fire_on, serial)
        dmax = 0.0
        for i in range(disp2.shape[0]):
            if disp2[i] > dmax:
                dmax = disp2[i]
        strain = max(abs(rx - 1.0), abs(ry - 1.0)) + abs(cref)
        if 2.0 * math.sqrt(dmax) + strain * cutmax > skin:
            if sort_decay >= 0.0:
                done, start, nbr, act, xi, psi = sort_grains(grains, ids, L, cell_size, tilt[TILT_XY], start, nbr,
                                                             act, xi, psi, sort_decay)
                nsort += done
            start, nbr, shx, shy, act, xi, psi, cm, sstart, srows, nstripes = rebuild(
                pos, radius, mass, L, extra, cell_size, start, nbr, act, xi, psi, tilt[TILT_XY])
            pos_ref[:, :] = pos
            L_ref[:] = L
            tilt[TILT_REF] = tilt[TILT_XY]
            nreb += 1
        scatter_forces(pos, vel, omega, radius, L, edot, start, nbr, shx, shy, act, xi, psi, cm, par, dt, True,
                       sstart, srows, nstripes, force, torque, srow, stress, serial, tilt[TILT_XY], tilt[TILT_RATE])
        if ldamp > 0.0:
            local_damping(vel, omega, force, torque, ldamp, serial)
        if ndrag > 0.0:
            network_drag(vel, omega, force, torque, 1.0 - dt * ndrag, serial)
        if fire_on:
            kick(force, torque, vel, omega, minv, iinv, dt, drag, serial)
            fire_step(vel, omega, force, torque, fire, part, serial)
        elif s == nsteps - 1:
            kick(force, torque, vel, omega, minv, iinv, dt, drag, serial)
        _baro_half(edot, L, stress, baro, dt, L[0] * L[1], tilt)
    return start, nbr, shx, shy, act, xi, psi, cm, sstart, srows, nstripes, nreb, nsort
