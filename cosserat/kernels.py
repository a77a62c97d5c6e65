"""Numba kernels of the explicit (central-difference) stepping and of its slice recorder.

One step on the free dofs is one row-parallel CSR product fused with the update,
u^{n+1}_I = 2u^n_I − u^{n−1}_I − (G u^n)_I with G = Δt² M_l⁻¹ K restricted to the free rows
(all columns, so the walls' prescribed values enter as the −K_ID u_D term). Each row is
written by one thread: ``prange`` over rows is race-free. The wall values come from the
shared scalar drive (:func:`powderwaves.drive.sine_drive`, compiled here) times an
optional envelope tabulated once. The recorder is three linear maps and two
slice-split quadratic forms (see :class:`SliceOps`), evaluated in place into
preallocated (frame × slice) arrays: nothing is allocated per step.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from powderwaves.drive import sine_drive

_sine = njit(cache=True)(sine_drive)


@njit(cache=True)
def drive_values(times, amplitude, omega, cycles):
    """The shared sine drive at every time of ``times`` [t0] → [d_max]."""
    out = np.empty(times.size)
    for n in range(times.size):
        out[n] = _sine(times[n], amplitude, omega, cycles)
    return out


@njit(cache=True, parallel=True)
def _update_par(ptr, idx, dat, free, u, u_prev, u_next, gu, keep):
    for r in prange(free.size):
        s = 0.0
        for k in range(ptr[r], ptr[r + 1]):
            s += dat[k] * u[idx[k]]
        i = free[r]
        u_next[i] = 2.0 * u[i] - u_prev[i] - s
        if keep:
            gu[r] = s


@njit(cache=True)
def _update_ser(ptr, idx, dat, free, u, u_prev, u_next, gu, keep):
    for r in range(free.size):
        s = 0.0
        for k in range(ptr[r], ptr[r + 1]):
            s += dat[k] * u[idx[k]]
        i = free[r]
        u_next[i] = 2.0 * u[i] - u_prev[i] - s
        if keep:
            gu[r] = s


@njit(cache=True)
def _elastic_from_step(free, row_slice, row_w, u, gu, out):
    """Adds ½ u_i (K u)_i to the slice of each free dof whose stiffness row lies in one slice,
    with (K u)_i = (m_i/Δt²)(G u)_r taken from the step just made (``row_w`` = m_i/Δt²)."""
    for r in range(free.size):
        s = row_slice[r]
        if s >= 0:
            out[s] += 0.5 * u[free[r]] * row_w[r] * gu[r]


@njit(cache=True, parallel=True)
def _quad_par(ptr, idx, dat, row_dof, slice_ptr, x, out):
    """out[s] = ½ Σ_{rows r of slice s} x[row_dof[r]] (B x)_r: rows sorted by slice,
    one slice per thread (race-free)."""
    for s in prange(slice_ptr.size - 1):
        acc = 0.0
        for r in range(slice_ptr[s], slice_ptr[s + 1]):
            y = 0.0
            for k in range(ptr[r], ptr[r + 1]):
                y += dat[k] * x[idx[k]]
            acc += x[row_dof[r]] * y
        out[s] = 0.5 * acc


@njit(cache=True)
def _quad_ser(ptr, idx, dat, row_dof, slice_ptr, x, out):
    for s in range(slice_ptr.size - 1):
        acc = 0.0
        for r in range(slice_ptr[s], slice_ptr[s + 1]):
            y = 0.0
            for k in range(ptr[r], ptr[r + 1]):
                y += dat[k] * x[idx[k]]
            acc += x[row_dof[r]] * y
        out[s] = 0.5 * acc


@njit(cache=True)
def _linear(ptr, idx, dat, x, out):
    for r in range(ptr.size - 1):
        y = 0.0
        for k in range(ptr[r], ptr[r + 1]):
            y += dat[k] * x[idx[k]]
        out[r] = y


@njit(cache=True)
def _invariant_kinetic(ptr, idx, dat, row_dof, u_prev, u, u_next, dt):
    """½ v₊ᵀ M v₋ with v₊ = (u^{n+1} − u^n)/Δt, v₋ = (u^n − u^{n−1})/Δt and M the slice-split
    mass form (rows of all slices): the kinetic part of the scheme's exact invariant."""
    c = 1.0 / (dt * dt)
    acc = 0.0
    for r in range(ptr.size - 1):
        y = 0.0
        for k in range(ptr[r], ptr[r + 1]):
            j = idx[k]
            y += dat[k] * (u[j] - u_prev[j])
        i = row_dof[r]
        acc += (u_next[i] - u[i]) * y
    return 0.5 * c * acc


@njit(cache=True)
def _record(f, u, v, F, Ek, Ee, fields, kin, ela, parallel):
    """Slice fields (3 × n_slices rows of F·u), kinetic (½ vᵀ M_s v) and elastic (½ uᵀ K_s u)
    energies per slice of frame f."""
    _linear(F[0], F[1], F[2], u, fields[f])
    if parallel:
        _quad_par(Ek[0], Ek[1], Ek[2], Ek[3], Ek[4], v, kin[f])
        _quad_par(Ee[0], Ee[1], Ee[2], Ee[3], Ee[4], u, ela[f])
    else:
        _quad_ser(Ek[0], Ek[1], Ek[2], Ek[3], Ek[4], v, kin[f])
        _quad_ser(Ee[0], Ee[1], Ee[2], Ee[3], Ee[4], u, ela[f])


@njit(cache=True)
def explicit_steps(n0, n1, every, dt, G, free, drive_dofs, dvals, u_prev, u, u_next, v, F, Ek, Ee, Ef,
                   fields, kin, ela, tot, blowup_limit, parallel):
    """Central-difference steps n0 ≤ n < n1 in place on (u_prev, u) (buffers rotate: the
    state after the call is in the returned order). Frame n // every is recorded at each
    n % every == 0 from (t_n, u^n, v^n = (u^{n+1} − u^{n−1}) / 2Δt), with ``tot`` the scheme's
    exact invariant ½ v₊ᵀ M v₋ + ½ u^nᵀ K u^n (constant while the walls rest). ``Ef`` = (row_slice,
    row_w, gu, mdiag, active): the elastic energy of the free dofs whose stiffness row lies in one slice
    comes from the step's own G u^n (``Ee`` then holds the other rows only; row_slice all −1
    when unused), and with a diagonal lumped mass ``mdiag`` (empty otherwise) the kinetic
    part of the invariant comes from the velocity loop; ``active``: the free and driven dofs
    (every other dof is held at exactly 0, and the recorder's forms hold no entry of it); a
    frame with
    max|u^n| > blowup_limit or a non-finite value stops the run.
    Returns (last step done + 1 or the blow-up step, blew_up, u_prev, u, u_next)."""
    ptr, idx, dat = G
    row_slice, row_w, gu, mdiag, active = Ef
    for n in range(n0, n1):
        rec = n % every == 0
        if parallel:
            _update_par(ptr, idx, dat, free, u, u_prev, u_next, gu, rec)
        else:
            _update_ser(ptr, idx, dat, free, u, u_prev, u_next, gu, rec)
        val = dvals[n]
        for j in range(drive_dofs.size):
            u_next[drive_dofs[j]] = val
        if rec:
            c = 0.5 / dt
            m = 0.0
            finite = True
            kin_inv = 0.0
            for q in range(active.size):
                i = active[q]
                v[i] = (u_next[i] - u_prev[i]) * c
                if mdiag.size:
                    kin_inv += mdiag[i] * (u_next[i] - u[i]) * (u[i] - u_prev[i])
                a = abs(u[i])
                if not np.isfinite(a):
                    finite = False
                elif a > m:
                    m = a
            f = n // every
            _record(f, u, v, F, Ek, Ee, fields, kin, ela, parallel)
            _elastic_from_step(free, row_slice, row_w, u, gu, ela[f])
            if mdiag.size:
                kin_inv *= 0.5 / (dt * dt)
            else:
                kin_inv = _invariant_kinetic(Ek[0], Ek[1], Ek[2], Ek[3], u_prev, u, u_next, dt)
            tot[f] = kin_inv + np.sum(ela[f])
            if (not finite) or m > blowup_limit:
                return n, True, u_prev, u, u_next
        tmp = u_prev
        u_prev = u
        u = u_next
        u_next = tmp
    return n1, False, u_prev, u, u_next



#: frames evaluated together by :func:`banded_steps`: their states fit in the L2 cache
FRAME_BLOCK = 32


@njit(cache=True)
def _linear_block(ptr, idx, dat, X, nb, out, f0):
    """out[f0 + f, r] = (B x_f)_r for the nb frames held as columns of X (rows: dofs), the
    inner loops over frames (contiguous, SIMD)."""
    nr = ptr.size - 1
    acc = np.zeros((nr, nb))
    for r in range(nr):
        for k in range(ptr[r], ptr[r + 1]):
            a = dat[k]
            j = idx[k]
            for f in range(nb):
                acc[r, f] += a * X[j, f]
    for f in range(nb):
        for r in range(nr):
            out[f0 + f, r] = acc[r, f]


@njit(cache=True)
def _quad_block(ptr, idx, dat, row_pos, row_slice, X, nb, out, f0):
    """out[f0 + f, s] += ½ Σ_{rows r of slice s} x_f[row_pos[r]] (B x_f)_r, as :func:`_quad_ser`
    for the nb frames held as columns of X."""
    ns = out.shape[1]
    acc = np.zeros((ns, nb))
    y = np.empty(nb)
    for r in range(ptr.size - 1):
        for f in range(nb):
            y[f] = 0.0
        for k in range(ptr[r], ptr[r + 1]):
            a = dat[k]
            j = idx[k]
            for f in range(nb):
                y[f] += a * X[j, f]
        i = row_pos[r]
        s = row_slice[r]
        for f in range(nb):
            acc[s, f] += X[i, f] * y[f]
    for f in range(nb):
        for s in range(ns):
            out[f0 + f, s] += 0.5 * acc[s, f]


@njit(cache=True)
def _frames_block(UT, VT, nb, f0, F, Ek, Ee, fields, kin, ela):
    _linear_block(F[0], F[1], F[2], UT, nb, fields, f0)
    _quad_block(Ek[0], Ek[1], Ek[2], Ek[3], Ek[4], VT, nb, kin, f0)
    _quad_block(Ee[0], Ee[1], Ee[2], Ee[3], Ee[4], UT, nb, ela, f0)


@njit(cache=True)
def banded_steps(n0, n1, every, dt, D, b, drive_pos, dvals, u_prev, u, u_next, gu, UT, VT, mdiag, F, Ek, Ee,
                 row_slice, row_w, fields, kin, ela, kin_inv, blowup_limit):
    """The central-difference steps of :func:`explicit_steps` on a banded step matrix (a 1D mesh
    whose stepped dofs, reordered by reverse Cuthill–McKee, couple only within ``b`` places):
    G held by diagonals, ``D[k, r]`` the entry (r, r + k − b), and the state vectors padded by
    ``b`` zeros at each end, so that G u is 2b + 1 contiguous multiply–adds over all rows (SIMD)
    instead of a short indexed loop per row. Only the driven and free dofs are held (the others
    stay 0); ``drive_pos``: the driven ones' rows, whose D rows are 0. A frame (n % every == 0)
    stores u^n and the centred v^n as a column of ``UT``, ``VT`` (rows × FRAME_BLOCK) and the
    kinetic part of the scheme's invariant into ``kin_inv`` (diagonal mass ``mdiag``); each full
    block of frames (and the last, partial one) is evaluated at once by the recorder's forms on
    these rows (``F``: CSR; ``Ek``, ``Ee``: CSR, the row of each form row and its slice), the inner
    loops over frames. The elastic energy of the rows whose stiffness lies in one slice
    (``row_slice`` ≥ 0) comes from the step's own G u, ½ u_r w_r (G u)_r with w_r = m_r/Δt²
    (``Ee`` holds the other rows), as in :func:`explicit_steps`. Blow-up as in :func:`explicit_steps`. Returns (last step done + 1 or the
    blow-up step, blew_up, u_prev, u, u_next)."""
    nd, m = D.shape
    nb_max = UT.shape[1]
    c = 0.5 / dt
    nb = 0
    fb = -(-n0 // every)  # the first frame of the block being filled
    for n in range(n0, n1):
        for r in range(m):
            gu[r] = D[0, r] * u[r]
        for k in range(1, nd):
            for r in range(m):
                gu[r] += D[k, r] * u[r + k]
        for r in range(m):
            u_next[r + b] = 2.0 * u[r + b] - u_prev[r + b] - gu[r]
        val = dvals[n]
        for j in range(drive_pos.size):
            u_next[b + drive_pos[j]] = val
        if n % every == 0:
            mx = 0.0
            finite = True
            ki = 0.0
            for r in range(m):
                i = r + b
                VT[r, nb] = (u_next[i] - u_prev[i]) * c
                UT[r, nb] = u[i]
                ki += mdiag[r] * (u_next[i] - u[i]) * (u[i] - u_prev[i])
                a = abs(u[i])
                if not np.isfinite(a):
                    finite = False
                elif a > mx:
                    mx = a
            f = n // every
            kin_inv[f] = ki * 0.5 / (dt * dt)
            for r in range(m):
                sl = row_slice[r]
                if sl >= 0:
                    ela[f, sl] += 0.5 * u[r + b] * row_w[r] * gu[r]
            nb += 1
            blew = (not finite) or mx > blowup_limit
            if nb == nb_max or blew:
                _frames_block(UT, VT, nb, fb, F, Ek, Ee, fields, kin, ela)
                fb += nb
                nb = 0
            if blew:
                return n, True, u_prev, u, u_next
        tmp = u_prev
        u_prev = u
        u = u_next
        u_next = tmp
    if nb:
        _frames_block(UT, VT, nb, fb, F, Ek, Ee, fields, kin, ela)
    return n1, False, u_prev, u, u_next
