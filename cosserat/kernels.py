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
