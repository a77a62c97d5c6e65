"""Time integration of M ü + K u = 0 with prescribed (wall) dofs.

Dofs split into free (I) and prescribed (D, the walls). On the free dofs
M_II ü_I + K_II u_I = −K_ID u_D(t) − M_ID ü_D(t).

Explicit central differences (lumped mass M_l; M_ID = 0)::

    u^{n+1}_I = 2u^n_I − u^{n−1}_I − Δt² M_l⁻¹ (K u^n)_I,     u^{n+1}_D = u_D(t_{n+1})

For a mode of frequency ω the amplification factors z solve z² − (2 − ω²Δt²) z + 1 = 0:
|z| = 1 iff ωΔt ≤ 2, so the scheme is stable iff **Δt ≤ Δt_c = 2/ω_max** with
ω_max² = λ_max(M_l⁻¹ K_II), computed here with ARPACK (``eigsh``) on the symmetrized
M_l^{-1/2} K_II M_l^{-1/2} (M_l is diagonal, or block diagonal for a discontinuous θ,
whose Cholesky factor is used). Above Δt_c the highest mode grows by |z| per step.
Exactly conserved while the walls rest: E_n = ½ v_{n+½}ᵀ M v_{n−½} + ½ u_nᵀ K u_n (with
M(v_{n+½} − v_{n−½}) = −Δt K u_n, E_{n+1} − E_n = −½(u_{n+1} − u_n)ᵀK(u_{n+1} + u_n) +
½(u_{n+1}ᵀKu_{n+1} − u_nᵀKu_n) = 0 for symmetric K); it is the recorded total. The slice
energies use the centred v_n, ½ v_nᵀ M v_n + ½ u_nᵀ K u_n, whose sum oscillates by
O((ωΔt)²) about it (most at the Courant-1 step of a classical wave, ωΔt → 2 for the
shortest waves).

Implicit Newmark, average acceleration (β = 1/4, γ = 1/2), unconditionally stable and
exactly energy conserving for the free linear system (its amplification matrix is a
Cayley transform, |z| = 1 for every ωΔt). Displacement form with S = K_II + 4/Δt² M_II,
**LU-factorized once** (``scipy.sparse.linalg.splu``)::

    S u^{n+1}_I = f_I^{n+1} + M_II (4/Δt² u^n + 4/Δt v^n + a^n)_I
    a^{n+1} = 4/Δt² (u^{n+1} − u^n) − 4/Δt v^n − a^n,  v^{n+1} = v^n + Δt/2 (a^n + a^{n+1})

Its period error: the discrete frequency is ω_h = (2/Δt) arctan(ωΔt/2), i.e. a
relative period elongation (ωΔt)²/12 + O(Δt⁴) (tested). The drive's velocity jumps
(at t = 0 and at the end of the drive) are impulses of −M_ID ü_D for a consistent mass:
they are applied exactly as velocity jumps Δv_I = −M_II⁻¹ M_ID Δv_D.

Units: time in t0 = 1/ω*, ω in ω*.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from powderwaves.drive import duration as drive_duration
from powderwaves.drive import sine_drive, sine_drive_acceleration, sine_drive_velocity
from powderwaves.errors import InputError


@dataclass
class Drive:
    """Prescribed wall displacement u_D(t) = e(t) u(t) [d_max] with u the sine drive of
    :func:`powderwaves.drive.sine_drive`, A sin(ωt) for 0 ≤ t < cycles·2π/ω and 0 after.

    ``cycles = 1`` with no envelope (e = 1) is the DEM's drive, the same function.
    ``ramp_cycles`` > 0 multiplies by a smooth sin² envelope e(t) rising over that many
    periods (to excite one frequency cleanly, e.g. inside the band gap). ``value``,
    ``velocity`` and ``acceleration`` take a scalar or an array of times [t0]."""

    omega: float  # [ω*]
    amplitude: float  # [d_max]
    cycles: float = 1.0
    ramp_cycles: float = 0.0

    @property
    def duration(self) -> float:
        """End of the drive, cycles·2π/ω [t0]."""
        return drive_duration(self.omega, self.cycles)

    def _env(self, t):
        """e, de/dt, d²e/dt² of the envelope at t (arrays)."""
        if self.ramp_cycles <= 0:
            return np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
        Tr = self.ramp_cycles * 2 * math.pi / self.omega
        s = np.clip(t / Tr, 0, 1)
        c = math.pi / (2 * Tr)
        inside = (t < Tr)
        e = np.sin(math.pi * s / 2) ** 2
        de = np.where(inside, 2 * c * np.sin(math.pi * s / 2) * np.cos(math.pi * s / 2), 0.0)
        dde = np.where(inside, 2 * c * c * np.cos(math.pi * s), 0.0)
        return e, de, dde

    def _sine(self, fn, t):
        """The shared scalar drive function ``fn`` at every time of ``t``."""
        if t.ndim == 0:
            return np.asarray(fn(float(t), self.amplitude, self.omega, self.cycles))
        f = np.frompyfunc(lambda x: fn(x, self.amplitude, self.omega, self.cycles), 1, 1)
        return f(t).astype(float)

    def _derivative(self, t, n: int):
        """The n-th time derivative (n ≤ 2) of e(t) u(t), by Leibniz's rule
        Σ_k C(n, k) e⁽ᵏ⁾ u⁽ⁿ⁻ᵏ⁾; without an envelope exactly the shared u⁽ⁿ⁾."""
        t = np.asarray(t, float)
        u = [self._sine(fn, t) for fn in _SINE_DERIVATIVES[:n + 1]]
        if self.ramp_cycles <= 0:
            return u[n]
        e = self._env(t)
        return sum(math.comb(n, k) * e[k] * u[n - k] for k in range(n + 1))

    def value(self, t):
        """u_D(t) [d_max]."""
        return self._derivative(t, 0)

    def velocity(self, t):
        """du_D/dt [d_max ω*] (0 after the drive)."""
        return self._derivative(t, 1)

    def acceleration(self, t):
        """d²u_D/dt² [d_max ω*²] (without the impulses of the velocity jumps)."""
        return self._derivative(t, 2)


_SINE_DERIVATIVES = (sine_drive, sine_drive_velocity, sine_drive_acceleration)


def _symmetric_factor(Minv: sp.spmatrix) -> sp.csr_matrix:
    """F with F Fᵀ = M⁻¹, for a block-diagonal M⁻¹ (diagonal, plus small DG-θ blocks):
    Cholesky of each connected block. Then Fᵀ K F is symmetric and similar to M⁻¹K."""
    from scipy.sparse.csgraph import connected_components

    Minv = Minv.tocsr()
    n = Minv.shape[0]
    if sp.triu(Minv, 1).nnz == 0:
        return sp.diags(np.sqrt(Minv.diagonal())).tocsr()
    ncomp, lab = connected_components(Minv, directed=False)
    order = np.argsort(lab, kind="stable")
    sizes = np.bincount(lab)
    starts = np.concatenate([[0], np.cumsum(sizes)])
    R, C, V = [], [], []
    for bs in np.unique(sizes):
        comps = np.where(sizes == bs)[0]
        idx = np.stack([order[starts[c]:starts[c] + bs] for c in comps])  # (nb, bs)
        blocks = np.empty((comps.size, bs, bs))
        for i in range(bs):
            for j in range(bs):
                blocks[:, i, j] = np.asarray(Minv[idx[:, i], idx[:, j]]).ravel()
        L = np.linalg.cholesky(blocks)
        R.append(np.repeat(idx[:, :, None], bs, axis=2).ravel())
        C.append(np.repeat(idx[:, None, :], bs, axis=1).ravel())
        V.append(L.ravel())
    return sp.csr_matrix((np.concatenate(V), (np.concatenate(R), np.concatenate(C))), shape=(n, n))


def omega_max(K_II: sp.spmatrix, Minv_II: sp.spmatrix, max_band: int = 400) -> float:
    """Largest frequency √λ_max(M_l⁻¹ K_II) [ω*] of the lumped-mass free system.

    A = Fᵀ K F (F Fᵀ = M_l⁻¹) is symmetric; reordered by reverse Cuthill–McKee it is
    banded in 1D (bandwidth ~ 10), where λ_max is found by bisection on the banded Cholesky
    factorization of σI − A (:func:`_top_eigenvalue_banded`, O(n) a try); otherwise (2D) ARPACK
    (slow: the top of the spectrum is nearly degenerate)."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    n = K_II.shape[0]
    F = _symmetric_factor(Minv_II)
    A = (F.T @ K_II @ F).tocsr()
    A = 0.5 * (A + A.T)
    if n <= 400:
        return math.sqrt(max(float(np.linalg.eigvalsh(A.toarray())[-1]), 0.0))
    perm = reverse_cuthill_mckee(A.tocsr(), symmetric_mode=True)
    Ap = A[perm][:, perm].tocoo()
    band = int(np.max(np.abs(Ap.row - Ap.col)))
    if band <= max_band:
        ab = np.zeros((band + 1, n))
        up = Ap.col >= Ap.row
        ab[band + Ap.row[up] - Ap.col[up], Ap.col[up]] = Ap.data[up]
        lam = _top_eigenvalue_banded(ab, float(np.max(np.asarray(abs(Ap).sum(axis=1)).ravel())),
                                     float(np.max(Ap.diagonal())))
    else:
        lam = spla.eigsh(A, k=1, which="LA", tol=1e-10, return_eigenvectors=False, ncv=min(n, 40))[0]
    return math.sqrt(max(float(lam), 0.0))


def _top_eigenvalue_banded(ab, hi: float, lo: float, rtol: float = 1e-13) -> float:
    """λ_max of the symmetric banded matrix ``ab`` (LAPACK upper band storage) to ``rtol``:
    σI − A is positive definite (its banded Cholesky factorization, ``dpbtrf``, succeeds) iff
    σ > λ_max; bisection between a lower (``lo``: the largest diagonal entry) and an upper bound
    (``hi``: Gershgorin's). Returns the upper end of the final bracket (a step from it is on the
    stable side). Each try costs O(n b²), against the O(n² b) of a tridiagonal reduction."""
    from scipy.linalg.lapack import dpbtrf

    band = ab.shape[0] - 1
    neg = -ab
    hi = max(hi, lo) * (1 + 1e-12) + 1e-300
    while hi - lo > rtol * hi:
        sig = 0.5 * (lo + hi)
        m = neg.copy()
        m[band] += sig
        if dpbtrf(m, lower=0, overwrite_ab=1)[1] == 0:
            hi = sig
        else:
            lo = sig
    return hi


def cfl_limit(K: sp.spmatrix, Minv: sp.spmatrix, free: np.ndarray) -> float:
    """Central-difference stability limit Δt_c = 2/ω_max [t0] on the free dofs (exact λ_max)."""
    KI = K[free][:, free].tocsr()
    MI = Minv[free][:, free].tocsr()
    return 2.0 / omega_max(KI, MI)


def cfl_bound(K: sp.spmatrix, Minv: sp.spmatrix, free: np.ndarray) -> float:
    """A safe step 2/√g ≤ Δt_c [t0], g = max row sum of |Fᵀ K_II F| (F Fᵀ = M_l⁻¹): the
    Gershgorin bound on the largest eigenvalue of that symmetric matrix, similar to M⁻¹K.

    Cheap (one sparse product); used for the default step of large (2D) models, where
    ARPACK converges slowly (the top of the spectrum is nearly degenerate), and to decide
    whether the exact limit must be computed at all (only when a requested step exceeds it)."""
    F = _symmetric_factor(Minv[free][:, free])
    A = (F.T @ K[free][:, free] @ F).tocsr()
    nrm = float(np.max(np.asarray(abs(A).sum(axis=1)).ravel()))
    return 2.0 / math.sqrt(nrm)


def short_column_mass(K: sp.spmatrix, m: np.ndarray, short: np.ndarray, groups) -> np.ndarray:
    """Diagonal lumped masses ``m`` with those of the dofs marked ``short`` (the last, shorter
    element column of a mesh whose edges lie on the slice boundaries: the sample's length is
    rarely a whole number of elements) raised so that none of them has a larger Gershgorin
    frequency Σ_j |K_ij| / m_i than the largest of the other dofs of its field (``groups``:
    index arrays of u_x, u_y, θ). A column of width w ≪ h would otherwise set the explicit step
    (its local frequency grows as h/w) and keep the uniform mesh from its own limit, at which
    a classical wave is stepped exactly (Courant number 1). The stiffness, the other masses
    and the energy bookkeeping (½ vᵀ M_l v) are unchanged; the column, at the fixed wall, is
    reached at the end of the run, and its heavier nodes shift the far wall's reflection by
    less than one step. Returns the new masses."""
    g = np.asarray(abs(K).sum(axis=1)).ravel() / m
    out = np.array(m, float)
    for grp in groups:
        grp = np.asarray(grp, int)
        sel = short[grp]
        if not sel.any() or sel.all():
            continue
        ref = float(np.max(g[grp[~sel]]))
        idx = grp[sel]
        out[idx] *= np.maximum(1.0, g[idx] / ref)
    return out


@dataclass
class RunResult:
    steps: int
    dt: float
    blew_up: bool = False
    blowup_time: float | None = None
    wall_s: float = 0.0
    cpu_s: float = 0.0  # process CPU time of the stepping, all threads (compiled path)


def _blowup(u, amplitude, factor=1e4) -> bool:
    m = np.max(np.abs(u)) if u.size else 0.0
    return (not np.isfinite(m)) or m > factor * max(abs(amplitude), 1e-300)


def aligned_step(dt: float, drive: Drive) -> float:
    """Largest Δt' ≤ Δt such that the end of the drive falls on a step."""
    n = max(1, int(math.ceil(drive.duration / dt - 1e-9)))
    return drive.duration / n


def central_difference_reference(K, Minv, drive_dofs, fixed_dofs, drive: Drive, dt: float, t_end: float,
                       record, record_every: int = 1, dt_crit: float | None = None, force: bool = False,
                       progress=None, M_lumped=None) -> RunResult:
    """Explicit central differences, one Python iteration per step: the reference that
    :func:`central_difference` (compiled) is tested against. ``Minv``: inverse lumped mass
    (sparse). ``record(t, u, v, E)`` is called every ``record_every`` steps (v centred; E the
    scheme's exact invariant ½ v₊ᵀ M_l v₋ + ½ uᵀ K u, v± the one-sided velocities, constant
    while the walls rest; ``M_lumped``: M_l, by default the inverse of ``Minv``). Refuses Δt > Δt_c unless ``force``;
    a forced unstable run stops at the blow-up (|u| > 10⁴ A or non-finite) and is reported."""
    import time as _time

    N = K.shape[0]
    pres = np.concatenate([np.atleast_1d(drive_dofs), np.atleast_1d(fixed_dofs)]).astype(int)
    free = np.setdiff1d(np.arange(N), pres)
    if dt_crit is None:
        dt_crit = cfl_limit(K, Minv, free)
    if dt > dt_crit and not force:
        raise InputError(f"explicit step dt = {dt:.6g} t0 exceeds the CFL limit dt_crit = {dt_crit:.6g} t0 "
                         "(use the newmark scheme, a smaller step, or --force)")
    K = K.tocsr()
    MinvI = Minv[free][:, free].tocsr()
    KI = K[free]  # rows of free dofs, all columns
    M_l = spla.inv(Minv.tocsc()).tocsr() if M_lumped is None else M_lumped
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    u_prev = np.zeros(N)
    u = np.zeros(N)
    t0 = _time.perf_counter()
    dd = np.atleast_1d(drive_dofs)
    res = RunResult(steps=0, dt=dt)
    # step 0 → 1 (start from rest: u^{-1} = u^0 = 0 on free dofs)
    for n in range(n_steps):
        t1 = (n + 1) * dt
        u_next = np.empty(N)
        acc = -(MinvI @ (KI @ u))
        u_next[free] = 2 * u[free] - u_prev[free] + dt * dt * acc
        u_next[pres] = 0.0
        u_next[dd] = drive.value(t1)
        if n % record_every == 0:
            v = (u_next - u_prev) / (2 * dt)
            vp, vm = (u_next - u) / dt, (u - u_prev) / dt
            record(n * dt, u, v, 0.5 * vp @ (M_l @ vm) + 0.5 * u @ (K @ u))
            if _blowup(u, drive.amplitude):
                res.blew_up = True
                res.blowup_time = n * dt
                res.steps = n
                break
        u_prev, u = u, u_next
        res.steps = n + 1
        if progress is not None:
            progress.update(1)
    res.wall_s = _time.perf_counter() - t0
    return res


#: below this many free dofs one thread steps faster than a parallel region per step
PARALLEL_MIN_DOFS = 20000


@dataclass
class Recorded:
    """Frames of a compiled run: time [t0] (n_frames,), slice means ux, uy [d_max], theta [rad]
    and slice energies kinetic, elastic [K_N d_max²], each (n_frames, n_slices)."""

    time: np.ndarray
    ux: np.ndarray
    uy: np.ndarray
    theta: np.ndarray
    kinetic: np.ndarray
    elastic: np.ndarray
    total: np.ndarray  # the scheme's invariant ½ v₊ᵀ M v₋ + ½ uᵀ K u [K_N d_max²] (n_frames,)

    def arrays(self) -> dict:
        return {"time": self.time, "ux": self.ux, "uy": self.uy, "theta": self.theta, "kinetic": self.kinetic,
                "elastic": self.elastic, "total": self.total}


def step_matrix(K, Minv, free, dt: float) -> sp.csr_matrix:
    """G = Δt² M_l⁻¹ K on the free rows (all columns) [dimensionless]: one explicit step is
    u^{n+1}_I = 2u^n_I − u^{n−1}_I − (G u^n)_I."""
    K = K.tocsr()
    G = (dt * dt) * (Minv[free][:, free].tocsr() @ K[free]).tocsr()
    G.sum_duplicates()
    G.sort_indices()
    return G


def _prune(form, active, N: int, n_slices):
    """A recorder form (F: (indptr, indices, data); a slice-split form: plus row_dof and
    slice_ptr) without the entries and rows of the dofs held at exactly zero (walls, inert
    dofs): they add exact zeros, so the frames are unchanged and cheaper."""
    on = np.zeros(N, bool)
    on[active] = True
    ptr, idx, dat = form[:3]
    A = sp.csr_matrix((dat, idx, ptr), shape=(ptr.size - 1, N))
    A = (A @ sp.diags(on.astype(float))).tocsr()
    A.eliminate_zeros()
    A.sort_indices()
    if n_slices is None:
        return (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data)
    row_dof, slice_ptr = form[3], form[4]
    rows = np.where(on[row_dof])[0]
    row_s = np.repeat(np.arange(n_slices), np.diff(slice_ptr))[rows]
    A = A[rows]
    sp_new = np.searchsorted(row_s, np.arange(n_slices + 1)).astype(np.int64)
    return (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data, row_dof[rows], sp_new)


def _fused_elastic(Ee, Minv, free, N: int, n_slices: int, dt: float):
    """Split the recorder's elastic form: the rows of free dofs whose stiffness lies in one
    slice (interior nodes, P0 θ) are recorded from the step's own G u = Δt² M⁻¹ K u (a
    diagonal M_l only), the rest (slice-boundary nodes, walls) by the slice-split form.
    Saves most of a matrix–vector product per frame. Returns (Ee rows left, Ef)."""
    ptr, idx, dat, row_dof, slice_ptr = Ee
    row_slice = np.full(free.size, -1, np.int64)
    diag = sp.triu(Minv, 1).nnz == 0 and sp.tril(Minv, -1).nnz == 0
    if not diag:
        return Ee, (row_slice, np.zeros(free.size), np.zeros(free.size), np.zeros(0))
    row_s = np.repeat(np.arange(n_slices), np.diff(slice_ptr))
    pos = np.full(N, -1)
    pos[free] = np.arange(free.size)
    single = (np.bincount(row_dof, minlength=N)[row_dof] == 1) & (pos[row_dof] >= 0)
    row_slice[pos[row_dof[single]]] = row_s[single]
    row_w = 1.0 / (dt * dt * np.asarray(Minv.diagonal())[free])
    B = sp.csr_matrix((dat, idx, ptr), shape=(ptr.size - 1, N))[np.where(~single)[0]]
    rows = np.where(~single)[0]
    sp_left = np.searchsorted(row_s[rows], np.arange(n_slices + 1)).astype(np.int64)
    left = (B.indptr.astype(np.int64), B.indices.astype(np.int64), B.data, row_dof[rows], sp_left)
    return left, (row_slice, row_w, np.zeros(free.size), 1.0 / np.asarray(Minv.diagonal(), float))


#: widest band (places either side of the diagonal) stepped by diagonals (:func:`cosserat.kernels.banded_steps`)
BAND_MAX = 12


def _banded(G, free, dd, N: int):
    """The step matrix on the free and driven dofs as diagonals (:func:`cosserat.kernels.banded_steps`),
    or None when its reverse Cuthill–McKee band is wider than BAND_MAX or than pays against the
    row loop (2b + 1 > 2 × nonzeros per row + 3): 1D meshes only, in practice. Returns (D, b, perm)
    with perm[r] the dof of row r."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    act = np.union1d(free, dd)
    if act.size > 200_000:
        return None
    pos = np.full(N, -1, np.int64)
    pos[act] = np.arange(act.size)
    Gc = G.tocoo()
    keep = pos[Gc.col] >= 0  # the columns of dofs held at zero add nothing
    r, c, v = pos[free[Gc.row[keep]]], pos[Gc.col[keep]], Gc.data[keep]
    A = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(act.size, act.size))
    perm = reverse_cuthill_mckee((A + A.T).tocsr(), symmetric_mode=True)
    inv = np.empty(act.size, np.int64)
    inv[perm] = np.arange(act.size)
    r, c = inv[r], inv[c]
    b = int(np.max(np.abs(c - r))) if r.size else 0
    if b > BAND_MAX or 2 * b + 1 > 2 * G.nnz / max(1, free.size) + 3:
        return None
    D = np.zeros((2 * b + 1, act.size))
    np.add.at(D, (c - r + b, r), v)
    return D, b, act[perm]


def _row_ops(F, Ek, Ee, rows, N: int, n_slices: int):
    """The recorder's forms (pruned, full dof columns) for :func:`cosserat.kernels.banded_steps`:
    their columns, and the dofs of the quadratic forms' rows, mapped to the stepped rows ``rows``
    (rows[r] = dof), with the slice of each quadratic row."""
    pos = np.full(N, -1, np.int64)
    pos[rows] = np.arange(rows.size)
    ptr, idx, dat = F
    out = [(ptr, pos[idx], dat)]
    for ptr, idx, dat, row_dof, slice_ptr in (Ek, Ee):
        out.append((ptr, pos[idx], dat, pos[row_dof], np.repeat(np.arange(n_slices), np.diff(slice_ptr))))
    return tuple(out)


def central_difference(K, Minv, drive_dofs, fixed_dofs, drive: Drive, dt: float, t_end: float, recorder,
                       record_every: int = 1, dt_crit: float | None = None, force: bool = False, progress=None,
                       frames=None, parallel: bool | None = None) -> tuple[RunResult, Recorded]:
    """Explicit central differences, compiled (:func:`cosserat.kernels.explicit_steps`): the
    same steps, records, CFL refusal and blow-up report as :func:`central_difference_reference`
    (equal to round-off, tested). ``recorder``: the lumped-mass
    :class:`cosserat.slices.SliceRecorder` of the model, evaluated inside the kernel;
    ``frames(t, u)`` (optional) receives each recorded state; ``parallel``: row-parallel
    update (default: from PARALLEL_MIN_DOFS free dofs on). ``wall_s`` is the stepping
    alone (the step matrix and the recorder's arrays are set up before)."""
    import numba

    from . import kernels

    N = K.shape[0]
    dd = np.atleast_1d(drive_dofs).astype(np.int64)
    pres = np.concatenate([dd, np.atleast_1d(fixed_dofs)]).astype(np.int64)
    free = np.setdiff1d(np.arange(N), pres).astype(np.int64)
    if dt_crit is None:
        dt_crit = cfl_limit(K, Minv, free)
    if dt > dt_crit and not force:
        raise InputError(f"explicit step dt = {dt:.6g} t0 exceeds the CFL limit dt_crit = {dt_crit:.6g} t0 "
                         "(use the newmark scheme, a smaller step, or --force)")
    G = step_matrix(K, Minv, free, dt)
    ity = np.int32 if G.nnz < 2**31 - 1 else np.int64  # 4-byte indices: less memory traffic per step
    Gt = (G.indptr.astype(ity), G.indices.astype(ity), G.data)
    n_steps = int(math.ceil(t_end / dt - 1e-9))
    times = (np.arange(n_steps) + 1) * dt
    dvals = kernels.drive_values(times, float(drive.amplitude), float(drive.omega), float(drive.cycles))
    if drive.ramp_cycles > 0:
        dvals = drive._env(times)[0] * dvals
    F, Ek, Ee = recorder.compiled_ops()
    active = np.union1d(free, dd).astype(np.int64)
    F, Ek, Ee = _prune(F, active, N, None), _prune(Ek, active, N, recorder.n_slices), \
        _prune(Ee, active, N, recorder.n_slices)
    diag = sp.triu(Minv, 1).nnz == 0 and sp.tril(Minv, -1).nnz == 0
    band = _banded(G, free, dd, N) if diag else None
    if band is not None:
        Ee, Ef = _fused_elastic(Ee, Minv, free, N, recorder.n_slices, dt)
        return _banded_run(band, (F, Ek, Ee), Ef[:2], Minv, free, dd, N, recorder.n_slices, dt, n_steps,
                           int(record_every), dvals, drive, frames, progress)
    Ee, Ef = _fused_elastic(Ee, Minv, free, N, recorder.n_slices, dt)
    Ef = Ef + (active,)
    ns = recorder.n_slices
    every = int(record_every)
    n_frames = (n_steps + every - 1) // every
    fields = np.zeros((n_frames, 3 * ns))
    kin = np.zeros((n_frames, ns))
    ela = np.zeros((n_frames, ns))
    tot = np.zeros(n_frames)
    u_prev, u, u_next, v = (np.zeros(N) for _ in range(4))
    if parallel is None:
        parallel = free.size >= PARALLEL_MIN_DOFS and numba.get_num_threads() > 1
    limit = 1e4 * max(abs(drive.amplitude), 1e-300)
    st = [u_prev, u, u_next]

    def step(n, n1):
        done, blew, *st[:] = kernels.explicit_steps(n, n1, every, dt, Gt, free, dd, dvals, *st, v, F, Ek, Ee, Ef,
                                                    fields, kin, ela, tot, limit, bool(parallel))
        return done, blew

    res, nf, t = _chunked(step, lambda: st[1].copy(), free.size, dt, n_steps, every, n_frames, frames, progress)
    rec = Recorded(time=t, ux=fields[:nf, :ns], uy=fields[:nf, ns:2 * ns], theta=fields[:nf, 2 * ns:],
                   kinetic=kin[:nf], elastic=ela[:nf], total=tot[:nf])
    return res, rec


def _chunked(step, frame_u, size, dt, n_steps, every, n_frames, frames, progress):
    """Run ``step(n, n1) -> (done, blew)`` over the steps in kernel calls: one per frame where
    ``frames`` takes the displacement ``frame_u()``, else at most 50 calls (progress, interrupts)
    of at least ~2e6 dof-steps each (a call costs tens of µs, a whole 1D run a few ms). Returns
    the :class:`RunResult` (steps, blow-up, wall and CPU seconds), the frames recorded and
    their times [t0]."""
    import time as _time

    res = RunResult(steps=0, dt=dt)
    per = max(-(-n_steps // 50), -(-2_000_000 // max(1, size)))
    chunk = every if frames is not None else every * max(1, -(-per // every))
    t0, c0 = _time.perf_counter(), _time.process_time()
    n = 0
    while n < n_steps:
        if frames is not None:
            frames(n * dt, frame_u())
        done, blew = step(n, min(n + chunk, n_steps))
        if progress is not None:
            progress.update(done - n)
        n = done
        if blew:
            res.blew_up, res.blowup_time = True, n * dt
            break
    res.steps = n
    res.wall_s, res.cpu_s = _time.perf_counter() - t0, _time.process_time() - c0
    nf = (n // every + 1) if res.blew_up else n_frames
    return res, nf, np.arange(nf) * every * dt


def _banded_run(band, forms, fused, Minv, free, dd, N, ns, dt, n_steps, every, dvals, drive, frames, progress):
    """:func:`central_difference` on a banded step matrix (:func:`cosserat.kernels.banded_steps`):
    the same steps, frames, invariant and blow-up report."""
    from . import kernels

    D, b, rows = band
    m = rows.size
    pos = np.full(N, -1, np.int64)
    pos[rows] = np.arange(m)
    drive_pos = pos[dd]
    mdiag = 1.0 / np.asarray(Minv.diagonal(), float)[rows]
    F, Ek, Ee = _row_ops(*forms, rows, N, ns)
    # the fused elastic rows (:func:`_fused_elastic`, by free dof) on the stepped rows
    fpos = np.full(N, -1, np.int64)
    fpos[free] = np.arange(free.size)
    on = fpos[rows] >= 0
    row_slice, row_w = np.full(m, -1, np.int64), np.zeros(m)
    row_slice[on], row_w[on] = fused[0][fpos[rows[on]]], fused[1][fpos[rows[on]]]
    n_frames = (n_steps + every - 1) // every
    fields = np.zeros((n_frames, 3 * ns))
    kin = np.zeros((n_frames, ns))
    ela = np.zeros((n_frames, ns))
    kin_inv = np.zeros(n_frames)
    u_prev, u, u_next = (np.zeros(m + 2 * b) for _ in range(3))
    gu = np.zeros(m)
    UT, VT = np.zeros((m, kernels.FRAME_BLOCK)), np.zeros((m, kernels.FRAME_BLOCK))
    limit = 1e4 * max(abs(drive.amplitude), 1e-300)
    st = [u_prev, u, u_next]

    def step(n, n1):
        done, blew, *st[:] = kernels.banded_steps(n, n1, every, dt, D, b, drive_pos, dvals, *st, gu, UT, VT, mdiag,
                                                  F, Ek, Ee, row_slice, row_w, fields, kin, ela, kin_inv, limit)
        return done, blew

    def full():
        out = np.zeros(N)
        out[rows] = st[1][b:b + m]
        return out

    res, nf, t = _chunked(step, full, m, dt, n_steps, every, n_frames, frames, progress)
    rec = Recorded(time=t, ux=fields[:nf, :ns], uy=fields[:nf, ns:2 * ns], theta=fields[:nf, 2 * ns:],
                   kinetic=kin[:nf], elastic=ela[:nf], total=kin_inv[:nf] + ela[:nf].sum(axis=1))
    return res, rec


def newmark(K, M, drive_dofs, fixed_dofs, drive: Drive, dt: float, t_end: float, record,
            record_every: int = 1, progress=None) -> RunResult:
    """Implicit Newmark average acceleration, S = K_II + 4/Δt² M_II factorized once."""
    import time as _time

    N = K.shape[0]
    dd = np.atleast_1d(drive_dofs).astype(int)
    pres = np.concatenate([dd, np.atleast_1d(fixed_dofs)]).astype(int)
    free = np.setdiff1d(np.arange(N), pres)
    K = K.tocsr()
    M = M.tocsr()
    KII = K[free][:, free].tocsc()
    MII = M[free][:, free].tocsc()
    KID = K[free][:, dd].tocsr()
    MID = M[free][:, dd].tocsr()
    c = 4.0 / (dt * dt)
    t0 = _time.perf_counter()
    S = spla.splu((KII + c * MII).tocsc())
    has_mid = MID.nnz > 0
    Msolve = spla.splu(MII) if has_mid else None
    nI = free.size
    uI = np.zeros(nI)
    vI = np.zeros(nI)
    aI = np.zeros(nI)
    ones = np.ones(dd.size)
    if has_mid:  # impulse of the wall's velocity jump at t = 0
        vI -= Msolve.solve(MID @ (ones * float(drive.velocity(0.0))))

    def force(t):
        f = -(KID @ (ones * float(drive.value(t))))
        if has_mid:
            f -= MID @ (ones * float(drive.acceleration(t)))
        return f

    full_u = np.zeros(N)
    full_v = np.zeros(N)

    def emit(t):
        full_u[:] = 0
        full_v[:] = 0
        full_u[free] = uI
        full_v[free] = vI
        full_u[dd] = float(drive.value(t))
        full_v[dd] = float(drive.velocity(t))
        record(t, full_u, full_v)

    n_steps = int(math.ceil(t_end / dt - 1e-9))
    n_end = int(round(drive.duration / dt))
    res = RunResult(steps=0, dt=dt)
    for n in range(n_steps):
        if n % record_every == 0:
            emit(n * dt)
            if _blowup(uI, drive.amplitude):
                res.blew_up, res.blowup_time = True, n * dt
                break
        t1 = (n + 1) * dt
        rhs = force(t1) + MII @ (c * uI + (4.0 / dt) * vI + aI)
        u1 = S.solve(rhs)
        a1 = c * (u1 - uI) - (4.0 / dt) * vI - aI
        vI = vI + 0.5 * dt * (aI + a1)
        uI, aI = u1, a1
        if has_mid and n + 1 == n_end:  # the wall stops: velocity jump −Aω e(T)
            dv = 0.0 - float(drive.velocity(drive.duration * (1 - 1e-12)))
            vI -= Msolve.solve(MID @ (ones * dv))
        res.steps = n + 1
        if progress is not None:
            progress.update(1)
    res.wall_s = _time.perf_counter() - t0
    return res
