"""Undamped linear dynamics of the contact network: the leapfrog kernel, the stable step and
the wall-driven waves of seed §2.3.

Units: time t0 = 1/ω*, frequencies ω*, lengths d_max, energies K_N d_max² (module
:mod:`dem.linear`).

Integrator: leapfrog (kick-drift form of velocity Verlet) on M q̈ = −K q − b u(t),

    v_{n+½} = v_{n−½} − dt M⁻¹ (K q_n + b u(t_n)),   q_{n+1} = q_n + dt v_{n+½},

symplectic, exactly time-reversible, stable for dt < 2/ω_max where ω_max² is the largest
eigenvalue of M^{-1/2} K M^{-1/2}. For a linear system it conserves the shadow energy
½ v_{n−½}ᵀ M v_{n+½} + ½ q_nᵀ K q_n exactly (to round-off) once the drive is off; the physical
energy ½ v_nᵀ M v_n + ½ q_nᵀ K q_n (with v_n = v_{n−½} + ½ dt a_n) oscillates by O((ω dt)²)
around it. The step is ``safety × 2/ω_max`` with ω_max from Lanczos (``eigsh``, relative
tolerance 1e-8; the Gershgorin bound max_r Σ_c |K_rc|/√(m_r m_c) is used for systems above
``LANCZOS_MAX`` dofs) and the default safety factor ``SAFETY = 0.5`` (ω_max dt = 1, phase
error of the highest drive frequency ω = 8 ω* below 1 %). An explicitly requested step above
the stable limit is refused with an error naming the limit; forced (``force=True``), the run
blows up, which is detected (non-finite or |q| > 1e8 × drive amplitude) and flagged.

Kernel: one Numba function runs many steps; each step is a sparse mat-vec over the 3 × 3 blocks
of K (one per grain and per contact: one column index per block, three row sums side by side,
each in the column order of the CSR rows, so the same bits as a scalar CSR loop) fused with
the velocity and position updates, ``prange`` over grains (grain b writes only its rows of v
and of the new position buffer qn, and reads only the old buffer q: race free), buffers
swapped each step. Systems below ``PARALLEL_MIN_DOFS`` use the serial twin of each kernel (the
same loops with ``range``): a ``prange`` loop launches the thread pool and waits at a barrier
every step, which a small system does not repay (BENCHMARKS.md, "Linear wave step": inside
``run_wave`` at N = 6300 the serial block step beats the prange one, although the bare prange
step is faster on two free cores). One Numba function cannot hold both loops, and the parallel flag is
not part of Numba's cache key (one Python function compiled twice would share a cache entry),
so the twins are two functions.

Waves (seed §2.3): the x-periodicity is replaced by two rigid walls: the grains whose centre
lies within ``wall_width`` (default 2 d_max) of x = 0 (left, driven) or of x = L_x (right,
fixed); contacts across the periodic seam at x = 0 ≡ L_x are removed; y stays periodic. Each
wall moves as one rigid body without rotation: the left wall's displacement along x (P) or
y (S) is u(t) = A sin(ω t) for 0 ≤ t ≤ 2π/ω, then 0; the right wall stays at 0. Recorded on
slices of width d_max along x (slice k covers [k, k+1) d_max from the left end of the cell;
``wall_x`` = wall_width is the driven wall's inner face, from which distances are measured)
at ``n_records`` evenly spaced times: mass-averaged u_x, u_y, θ; the mass-weighted spread of
θ about the slice mean (theta_rms); kinetic energy ½ m v² + ½ I ω² per slice; elastic energy
per slice, each contact's energy ½ eᵀQe split half to the slice of each of its two grains.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from powderwaves import drive
from powderwaves.errors import InputError

from . import linear
from .neighbors import nearest_image

SAFETY = 0.5
PARALLEL_MIN_DOFS = 150_000  # below this the serial twins run (module doc: the prange launch and
#                              barrier of every step does not pay off for a small system)
LANCZOS_MAX = 400_000  # dofs; above this the Gershgorin bound gives ω_max
BLOWUP = 1e8
SNAPSHOT_BYTES = 64 << 20  # memory for the q, v snapshots of one batch of records in run_wave

# The wall displacement u(t) of seed §2.3, compiled from its one definition for the kernels.
_sine_drive = njit(cache=True)(drive.sine_drive)


# --------------------------------------------------------------------------- kernels

@njit(cache=True, inline="always")
def _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt):
    """Grain b's three rows of the step: (K q)_r over the 3 × 3 blocks of block row b, then
    v_r ← v_r − dt (K q)_r / m_r and qn_r = q_r + dt v_r. Each row sums its terms in increasing
    column order, as the CSR rows of K do (a block's structural zeros add exact zeros): the
    same bits as the scalar CSR loop, with one column index per block instead of per entry and
    three independent sums."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for p in range(bptr[b], bptr[b + 1]):
        c = 3 * bcol[p]
        q0 = q[c]
        q1 = q[c + 1]
        q2 = q[c + 2]
        a0 += bdat[p, 0] * q0
        a1 += bdat[p, 3] * q0
        a2 += bdat[p, 6] * q0
        a0 += bdat[p, 1] * q1
        a1 += bdat[p, 4] * q1
        a2 += bdat[p, 7] * q1
        a0 += bdat[p, 2] * q2
        a1 += bdat[p, 5] * q2
        a2 += bdat[p, 8] * q2
    r = 3 * b
    v0 = v[r] - dt * minv[r] * a0
    v1 = v[r + 1] - dt * minv[r + 1] * a1
    v2 = v[r + 2] - dt * minv[r + 2] * a2
    v[r] = v0
    v[r + 1] = v1
    v[r + 2] = v2
    qn[r] = q[r] + dt * v0
    qn[r + 1] = q[r + 1] + dt * v1
    qn[r + 2] = q[r + 2] + dt * v2


@njit(cache=True, inline="always")
def _drive(v, minv, bidx, bval, dt, u):
    for k in range(bidx.size):
        r = bidx[k]
        v[r] -= dt * minv[r] * bval[k] * u


@njit(parallel=True, cache=True)
def _leapfrog(bptr, bcol, bdat, minv, q, qn, v, bidx, bval, amp, omega, t0, dt, nsteps):
    """nsteps leapfrog steps (module doc) over the 3 × 3 blocks of K (:func:`_block_row`).
    Returns 1 if the result ended in ``qn`` (odd nsteps)."""
    nb = bptr.size - 1
    for s in range(nsteps):
        if amp != 0.0:  # amp = 0: no drive (and omega may be 0)
            _drive(v, minv, bidx, bval, dt, _sine_drive(t0 + s * dt, amp, omega))
        for b in prange(nb):
            _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt)
        tmp = q
        q = qn
        qn = tmp
    return nsteps % 2


@njit(cache=True)
def _leapfrog_serial(bptr, bcol, bdat, minv, q, qn, v, bidx, bval, amp, omega, t0, dt, nsteps):
    """Serial twin of :func:`_leapfrog` (no per-step thread launch and barrier). Both give the
    same bits: every row is computed by the same arithmetic whichever thread runs it."""
    nb = bptr.size - 1
    for s in range(nsteps):
        if amp != 0.0:
            _drive(v, minv, bidx, bval, dt, _sine_drive(t0 + s * dt, amp, omega))
        for b in range(nb):
            _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt)
        tmp = q
        q = qn
        qn = tmp
    return nsteps % 2


@njit(parallel=True, cache=True)
def _leapfrog_snapshots(bptr, bcol, bdat, minv, q, qn, v, bidx, bval, amp, omega, dt, start, targets,
                        qs, vs, limit):
    """Driven leapfrog steps from step ``start`` through the record steps ``targets`` (increasing,
    ≥ start) in one call, copying q and v (v_{n−½}) into ``qs[k]``, ``vs[k]`` at step
    ``targets[k]``. The steps are those of :func:`_leapfrog` called once per record interval
    (the drive time is ``start_k·dt + s·dt`` within each interval, as there), so the bits are
    the same. Stops after the first record with a |q| not below ``limit`` (non-finite
    included). Returns (records written, 1 if the current state ended in ``qn``)."""
    n = q.size
    nb = bptr.size - 1
    cur = start
    swaps = 0
    for k in range(targets.size):
        t0 = cur * dt
        for s in range(targets[k] - cur):
            if amp != 0.0:
                _drive(v, minv, bidx, bval, dt, _sine_drive(t0 + s * dt, amp, omega))
            for b in prange(nb):
                _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt)
            tmp = q
            q = qn
            qn = tmp
            swaps += 1
        cur = targets[k]
        bad = 0
        for r in prange(n):
            qs[k, r] = q[r]
            vs[k, r] = v[r]
            if not (abs(q[r]) < limit):
                bad += 1
        if bad > 0:
            return k + 1, swaps % 2
    return targets.size, swaps % 2


@njit(cache=True)
def _leapfrog_snapshots_serial(bptr, bcol, bdat, minv, q, qn, v, bidx, bval, amp, omega, dt, start, targets,
                               qs, vs, limit):
    """Serial twin of :func:`_leapfrog_snapshots` (the same bits)."""
    n = q.size
    nb = bptr.size - 1
    cur = start
    swaps = 0
    for k in range(targets.size):
        t0 = cur * dt
        for s in range(targets[k] - cur):
            if amp != 0.0:
                _drive(v, minv, bidx, bval, dt, _sine_drive(t0 + s * dt, amp, omega))
            for b in range(nb):
                _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt)
            tmp = q
            q = qn
            qn = tmp
            swaps += 1
        cur = targets[k]
        bad = 0
        for r in range(n):
            qs[k, r] = q[r]
            vs[k, r] = v[r]
            if not (abs(q[r]) < limit):
                bad += 1
        if bad > 0:
            return k + 1, swaps % 2
    return targets.size, swaps % 2


@njit(parallel=True, cache=True)
def _leapfrog_record(bptr, bcol, bdat, minv, q, qn, v, w, dt, nsteps, out):
    """Free leapfrog steps recording out[s] = Σ_r w[r] q_{s+1}[r] after each step.

    The weighted sum is a ``prange`` reduction: its order, hence its last bits, depends on
    the number of threads (the positions themselves do not)."""
    nb = bptr.size - 1
    for s in range(nsteps):
        acc_w = 0.0
        for b in prange(nb):
            _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt)
            r = 3 * b
            acc_w += w[r] * qn[r] + w[r + 1] * qn[r + 1] + w[r + 2] * qn[r + 2]
        out[s] = acc_w
        tmp = q
        q = qn
        qn = tmp
    return nsteps % 2


@njit(cache=True)
def _leapfrog_record_serial(bptr, bcol, bdat, minv, q, qn, v, w, dt, nsteps, out):
    """Serial twin of :func:`_leapfrog_record`, kept for systems below ``PARALLEL_MIN_DOFS``:
    no per-step thread barrier, and the recorded sum is taken in row order, so the ω0 of
    ``dem moduli`` (measured from it) is the same to the bit whatever the thread count."""
    nb = bptr.size - 1
    for s in range(nsteps):
        acc_w = 0.0
        for b in range(nb):
            _block_row(b, bptr, bcol, bdat, minv, q, qn, v, dt)
            r = 3 * b
            acc_w += w[r] * qn[r]
            acc_w += w[r + 1] * qn[r + 1]
            acc_w += w[r + 2] * qn[r + 2]
        out[s] = acc_w
        tmp = q
        q = qn
        qn = tmp
    return nsteps % 2


@njit(parallel=True, cache=True)
def triad(a, b, c, s):
    """STREAM triad a = b + s c (bandwidth reference for the benchmark)."""
    for i in prange(a.size):
        a[i] = b[i] + s * c[i]


# --------------------------------------------------------------------------- linear system

def omega_max_gershgorin(K: sp.csr_matrix, mdiag: np.ndarray) -> float:
    """Upper bound of ω_max [ω*]: max_r Σ_c |K_rc| / √(m_r m_c)."""
    s = 1.0 / np.sqrt(mdiag)
    A = sp.diags(s) @ abs(K) @ sp.diags(s)
    return float(np.sqrt(np.max(np.asarray(A.sum(axis=1)).ravel())))


def omega_max_lanczos(K: sp.csr_matrix, mdiag: np.ndarray) -> float:
    """ω_max [ω*] from the largest eigenvalue of M^{-1/2} K M^{-1/2} (Lanczos).

    The start vector is a fixed pseudo-random one: ARPACK's own is drawn anew on every call,
    which moves ω_max, hence the default step and every recorded field, in the last bits
    from one run of the same command to the next."""
    import scipy.sparse.linalg as spl

    s = 1.0 / np.sqrt(mdiag)
    A = (sp.diags(s) @ K @ sp.diags(s)).tocsr()
    v0 = np.random.default_rng(0).standard_normal(A.shape[0])
    lam = spl.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-8, v0=v0)[0]
    return float(np.sqrt(max(lam, 0.0)))


class LinearSystem:
    """M q̈ = −K q − b u(t) on a set of dofs (K CSR, M diagonal)."""

    def __init__(self, K: sp.spmatrix, mdiag: np.ndarray, b: np.ndarray | None = None,
                 parallel: bool | None = None):
        self._parallel = parallel
        K = sp.csr_matrix(K)
        K.sum_duplicates()
        K.sort_indices()
        self.K = K
        self.indptr = K.indptr.astype(np.int64)
        self.indices = K.indices.astype(np.int32)
        self.data = K.data.astype(np.float64)
        if K.shape[0] % 3:
            raise InputError(f"the linear system has {K.shape[0]} dofs: 3 per grain (u_x, u_y, theta) expected")
        # the kernels' layout: K in 3 × 3 blocks (one per grain pair), rows of 9 in row-major order
        Kb = K.tobsr(blocksize=(3, 3))
        Kb.sort_indices()
        self.bptr = Kb.indptr.astype(np.int64)
        self.bcol = Kb.indices.astype(np.int32)
        self.bdat = np.ascontiguousarray(Kb.data.reshape(-1, 9), dtype=np.float64)
        self.mdiag = np.asarray(mdiag, float)
        if np.any(self.mdiag <= 0):
            raise InputError("non-positive mass or inertia in the linear system")
        self.minv = 1.0 / self.mdiag
        n = K.shape[0]
        if b is None:
            b = np.zeros(n)
        self.b = np.asarray(b, float)
        nz = np.nonzero(self.b)[0]
        self.bidx = nz.astype(np.int64)
        self.bval = self.b[nz].copy()
        self._omega_max = None
        self.omega_max_method = None

    @property
    def n(self) -> int:
        return self.K.shape[0]

    @property
    def omega_max(self) -> float:
        if self._omega_max is None:
            if self.n <= LANCZOS_MAX:
                self._omega_max = omega_max_lanczos(self.K, self.mdiag)
                self.omega_max_method = "lanczos"
            else:
                self._omega_max = omega_max_gershgorin(self.K, self.mdiag)
                self.omega_max_method = "gershgorin"
        return self._omega_max

    @property
    def dt_stable(self) -> float:
        """Stability limit of the leapfrog, 2/ω_max [t0]."""
        return 2.0 / self.omega_max

    def resolve_dt(self, dt: float | None, safety: float = SAFETY, force: bool = False) -> float:
        """The step [t0]: safety × 2/ω_max by default; an explicit dt above the limit is refused."""
        lim = self.dt_stable
        if dt is None:
            if not (0 < safety < 1):
                raise InputError(f"safety factor must be in (0, 1), got {safety}")
            return safety * lim
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"time step must be positive, got {dt}")
        if dt >= lim and not force:
            raise InputError(f"time step dt = {dt:.6g} t0 is unstable: the stable limit is 2/omega_max = {lim:.6g} t0")
        return dt

    @property
    def parallel(self) -> bool:
        return self.n >= PARALLEL_MIN_DOFS if self._parallel is None else self._parallel

    def step(self, q, qn, v, dt, nsteps, t0=0.0, amp=0.0, omega=0.0):
        """Advance ``nsteps`` in place from time ``t0`` [t0] under the wall drive
        :func:`powderwaves.drive.sine_drive` of amplitude ``amp`` [d_max] and frequency
        ``omega`` [ω*] (none for amp = 0); returns (q, qn) with q the current positions."""
        kern = _leapfrog if self.parallel else _leapfrog_serial
        odd = kern(self.bptr, self.bcol, self.bdat, self.minv, q, qn, v, self.bidx, self.bval,
                   float(amp), float(omega), float(t0), float(dt), int(nsteps))
        return (qn, q) if odd else (q, qn)

    def step_records(self, q, qn, v, dt, start, targets, qs, vs, amp=0.0, omega=0.0, limit=np.inf):
        """Advance from step ``start`` through the record steps ``targets`` in one kernel call,
        snapshots of q and v at each into ``qs``, ``vs`` (rows); stops after the first record
        with |q| ≥ ``limit``. Returns (records written, q, qn) with q the current positions."""
        kern = _leapfrog_snapshots if self.parallel else _leapfrog_snapshots_serial
        done, odd = kern(self.bptr, self.bcol, self.bdat, self.minv, q, qn, v, self.bidx, self.bval,
                         float(amp), float(omega), float(dt), int(start), np.asarray(targets, np.int64),
                         qs, vs, float(limit))
        return int(done), *((qn, q) if odd else (q, qn))

    def accel(self, q, u=0.0):
        return -self.minv * (self.K @ q + self.b * u)

    def free_run(self, q0, dt, nsteps, weights):
        """Free oscillation from q0 at rest; returns (t, Σ w q(t)) at every step, t = 0..nsteps·dt."""
        q = np.array(q0, float)
        qn = np.empty_like(q)
        v = 0.5 * dt * self.minv * (self.K @ q)  # v_{-1/2} = v_0 - (dt/2) a_0 with v_0 = 0, a_0 = -M^{-1} K q0
        out = np.empty(nsteps)
        kern = _leapfrog_record if self.parallel else _leapfrog_record_serial
        odd = kern(self.bptr, self.bcol, self.bdat, self.minv, q, qn, v, np.asarray(weights, float), float(dt),
                   int(nsteps), out)
        t = dt * np.arange(nsteps + 1)
        series = np.concatenate([[float(np.dot(weights, q0))], out])
        return t, series


# --------------------------------------------------------------------------- waves

class WaveSetup:
    """The wall geometry and the free-dof linear system of a packing (module doc)."""

    def __init__(self, pk, wall_width: float = 2.0, geometric: bool = False, slice_width: float = 1.0):
        if not (wall_width > 0):
            raise InputError(f"wall width must be positive, got {wall_width}")
        net = linear.network_from_packing(pk, cut_x_seam=True)
        if net.n_contacts == 0:
            raise InputError("packing has no contacts left after cutting the x seam")
        self.net = net
        self.geometric = bool(geometric)
        Lx = float(net.lengths[0])
        if Lx <= 2 * wall_width + 2 * slice_width:
            raise InputError(f"sample length L_x = {Lx:.4g} d_max too short for two walls of width {wall_width}")
        x = np.mod(net.position[:, 0], Lx)
        self.x = x
        self.Lx = Lx
        self.wall_width = float(wall_width)
        self.left = x < wall_width
        self.right = x >= Lx - wall_width
        self.free = ~(self.left | self.right)
        self.K_full = linear.stiffness(net, geometric)
        self.B = linear.deformation_operator(net)
        self.Q = linear.contact_matrices(net, geometric)
        self.fd = (3 * np.nonzero(self.free)[0][:, None] + np.arange(3)).reshape(-1)
        Kf = self.K_full[self.fd]
        self.Kff = Kf[:, self.fd].tocsr()
        self.Kf_rows = Kf
        md = net.mass_diag()
        self.md_full = md
        self.md = md[self.fd]
        self.slice_width = float(slice_width)
        self.n_slices = int(np.ceil(Lx / slice_width))
        self.slice_of = np.minimum((x / slice_width).astype(np.int64), self.n_slices - 1)
        self.slice_x = (np.arange(self.n_slices) + 0.5) * slice_width
        self.smass = np.bincount(self.slice_of, weights=net.mass, minlength=self.n_slices)
        self._systems = {}
        keep, info = linear.backbone(net.n, net.ci, net.cj)
        self.floppy = info

    def drive_vector(self, pol: str) -> np.ndarray:
        """d (3N): unit displacement of the left wall along x (P) or y (S)."""
        d = np.zeros(3 * self.net.n)
        comp = {"P": 0, "S": 1}[pol]
        d[3 * np.nonzero(self.left)[0] + comp] = 1.0
        return d

    def system(self, pol: str) -> LinearSystem:
        if pol not in self._systems:
            b = self.Kf_rows @ self.drive_vector(pol)
            s = LinearSystem(self.Kff, self.md, b)
            if self._systems:  # same K_ff: share ω_max
                other = next(iter(self._systems.values()))
                s._omega_max, s.omega_max_method = other._omega_max, other.omega_max_method
            self._systems[pol] = s
        return self._systems[pol]

    def record(self, q_full, v_full):
        """Slice fields and energies of a full state (3N) -> dict of (n_slices,) arrays."""
        net, s, ns = self.net, self.slice_of, self.n_slices
        m, I = net.mass, net.inertia
        Q = q_full.reshape(-1, 3)
        V = v_full.reshape(-1, 3)
        sm = np.where(self.smass > 0, self.smass, 1.0)
        out = {}
        for k, name in enumerate(("ux", "uy", "theta")):
            out[name] = np.bincount(s, weights=m * Q[:, k], minlength=ns) / sm
        dth = Q[:, 2] - out["theta"][s]
        out["theta_rms"] = np.sqrt(np.bincount(s, weights=m * dth * dth, minlength=ns) / sm)
        ke = 0.5 * (m * (V[:, 0] ** 2 + V[:, 1] ** 2) + I * V[:, 2] ** 2)
        out["kinetic"] = np.bincount(s, weights=ke, minlength=ns)
        ec = linear.contact_energy(net, q_full, self.B, self.Q)
        out["elastic"] = 0.5 * (np.bincount(s[net.ci], weights=ec, minlength=ns)
                                + np.bincount(s[net.cj], weights=ec, minlength=ns))
        return out

    def default_t_end(self, omega: float, cp: float, cs: float | None = None, polarization: str = "P") -> float:
        """How long a run lasts [t0]: :func:`powderwaves.drive.run_length` over the free length
        L_x − 2 wall_width with the static velocity of the driven polarization (C_p for P, C_s
        for S: an S run needs ``cs``)."""
        pol = str(polarization).upper()
        if pol == "S" and not cs:
            raise InputError("an S run's length needs the transverse velocity cs (or t_end)")
        return drive.run_length(self.Lx - 2 * self.wall_width, drive.driven_velocity(pol, cp, cs or cp), omega)


def run_wave(setup: WaveSetup, polarization: str, omega: float, amplitude: float = 1e-6,
             t_end: float | None = None, cp: float | None = None, dt: float | None = None,
             safety: float = SAFETY, force: bool = False, n_records: int = 200, cs: float | None = None):
    """One wall-driven run; returns a :class:`powderwaves.wavefile.WaveRun` (extra: dt, steps, ...).

    The BLAS thread pool is limited to one thread for the run: OpenBLAS workers left spinning
    by the Lanczos estimate and the recording's dot products otherwise hold the cores that the
    prange kernel needs (measured at N = 6300 with the prange kernel forced: 524 ns/grain/step
    against 69 with the limit; BENCHMARKS.md).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run_wave(setup, polarization, omega, amplitude=amplitude, t_end=t_end, cp=cp, dt=dt,
                         safety=safety, force=force, n_records=n_records, cs=cs)


def _record_one(setup, sysm, q, v, step, dt, amplitude, omega, tdrive, left_dofs, fields, times, shadow, t_shadow):
    """Append the record of the state (q_n, v_{n−½}) at step ``step``; True (nothing recorded)
    if it has blown up (non-finite or |q| ≥ BLOWUP × the drive amplitude)."""
    t = step * dt
    u = drive.sine_drive(t, amplitude, omega)
    du = drive.sine_drive_velocity(t, amplitude, omega)
    a = sysm.accel(q, u)
    vhalf_next = v + dt * a
    vn = v + 0.5 * dt * a
    if not (np.all(np.isfinite(q)) and np.max(np.abs(q), initial=0.0) < BLOWUP * abs(amplitude)):
        return True
    qf = np.zeros(3 * setup.net.n)
    vf = np.zeros(3 * setup.net.n)
    qf[setup.fd] = q
    vf[setup.fd] = vn
    qf[left_dofs] = u
    vf[left_dofs] = du
    r = setup.record(qf, vf)
    for k in fields:
        fields[k].append(r[k])
    times.append(t)
    if t > tdrive:
        shadow.append(0.5 * float(v @ (sysm.mdiag * vhalf_next)) + 0.5 * float(q @ (sysm.K @ q)))
        t_shadow.append(t)
    return False


def _run_wave(setup: WaveSetup, polarization: str, omega: float, amplitude: float = 1e-6,
              t_end: float | None = None, cp: float | None = None, dt: float | None = None,
              safety: float = SAFETY, force: bool = False, n_records: int = 200, cs: float | None = None):
    from powderwaves.wavefile import WaveRun

    pol = str(polarization).upper()
    if pol not in ("P", "S"):
        raise InputError(f"unknown polarization {polarization!r} (use P or S)")
    omega = float(omega)
    if not (math.isfinite(omega) and omega > 0):
        raise InputError(f"drive frequency omega must be positive, got {omega}")
    amplitude = float(amplitude)
    if not (math.isfinite(amplitude) and amplitude != 0):
        raise InputError(f"drive amplitude must be a nonzero number, got {amplitude}")
    sysm = setup.system(pol)
    dt = sysm.resolve_dt(dt, safety, force)
    tdrive = drive.duration(omega)
    if t_end is None:
        if cp is None:
            raise InputError("t_end or the static velocities cp (and cs for S) are needed")
        t_end = setup.default_t_end(omega, cp, cs, pol)
    t_end = float(t_end)
    if not (t_end > 0):
        raise InputError(f"t_end must be positive, got {t_end}")
    nsteps = int(np.ceil(t_end / dt))
    n_records = max(2, min(int(n_records), nsteps + 1))
    rec_steps = np.unique(np.round(np.linspace(0, nsteps, n_records)).astype(np.int64))
    comp = {"P": 0, "S": 1}[pol]
    left_dofs = 3 * np.nonzero(setup.left)[0] + comp
    n = sysm.n
    q = np.zeros(n)
    qn = np.zeros(n)
    v = np.zeros(n)  # v_{-1/2}: u(0) = 0 and q0 = 0 so a_0 = 0
    fields = {k: [] for k in ("ux", "uy", "theta", "theta_rms", "kinetic", "elastic")}
    times, shadow, t_shadow = [], [], []
    blew = False
    step_now = 0
    t_wall = 0.0
    # The steps between records run in one kernel call per batch of records (snapshots of q and
    # v_{n-1/2} kept in memory, at most SNAPSHOT_BYTES), the recording reads the snapshots
    # afterwards: a kernel entered every few steps runs on a cold cache and pays its launch
    # each time (BENCHMARKS.md, "Linear wave step").
    per = max(1, min(len(rec_steps), SNAPSHOT_BYTES // (16 * max(n, 1))))
    qs = np.empty((per, n))
    vs = np.empty((per, n))
    limit = BLOWUP * abs(amplitude)
    # a call with no record steps, outside the timing: the kernel's first call loads it from
    # Numba's cache (a few tenths of a second, more than a 6300-grain run's steps)
    sysm.step_records(q, qn, v, dt, 0, rec_steps[:0], qs, vs, amp=amplitude, omega=omega, limit=limit)
    for b0 in range(0, len(rec_steps), per):
        if blew:
            break
        targets = rec_steps[b0:b0 + per]
        c0 = _time.perf_counter()
        done, q, qn = sysm.step_records(q, qn, v, dt, step_now, targets, qs, vs, amp=amplitude, omega=omega,
                                        limit=limit)
        t_wall += _time.perf_counter() - c0
        for k in range(done):
            blew = _record_one(setup, sysm, qs[k], vs[k], int(targets[k]), dt, amplitude, omega, tdrive,
                               left_dofs, fields, times, shadow, t_shadow)
            step_now = int(targets[k])
            if blew:
                break
    arr = {k: (np.array(vv) if vv else np.zeros((0, setup.n_slices))) for k, vv in fields.items()}
    total = arr["kinetic"].sum(axis=1) + arr["elastic"].sum(axis=1) if len(times) else np.zeros(0)
    sh = np.array(shadow)
    shadow_drift = float((sh.max() - sh.min()) / np.mean(sh)) if len(sh) > 1 and np.mean(sh) > 0 else float("nan")
    extra = {
        "dt": dt, "dt_stable": sysm.dt_stable, "omega_max": sysm.omega_max,
        "omega_max_method": sysm.omega_max_method or "", "steps": int(step_now), "t_end": t_end,
        "blew_up": bool(blew), "shadow_energy_drift": shadow_drift, "wall_width": setup.wall_width,
        "n_wall_left": int(setup.left.sum()), "n_wall_right": int(setup.right.sum()),
        "geometric": bool(setup.geometric), "step_seconds": t_wall,
        "ns_per_grain_step": 1e9 * t_wall / max(step_now, 1) / max(int(setup.free.sum()), 1),
    }
    return WaveRun(polarization=pol, omega=omega, amplitude=amplitude, x=setup.slice_x, time=np.array(times),
                   ux=arr["ux"], uy=arr["uy"], theta=arr["theta"], theta_rms=arr["theta_rms"],
                   kinetic=arr["kinetic"], elastic=arr["elastic"], total=total, wall_x=setup.wall_width,
                   length=setup.Lx - 2 * setup.wall_width, slice_width=setup.slice_width, extra=extra)


# --------------------------------------------------------------------------- linear vs nonlinear

def compare_nonlinear(pk, amplitude: float, duration: float = 20.0, dt: float | None = None,
                      rng: np.random.Generator | None = None, n_checks: int = 10) -> dict:
    """Linear (this module) against nonlinear (dem.simulate) undamped dynamics in the
    fixed periodic cell, from the packing's state plus a random initial velocity field.

    Initial condition: positions and rotations of ``pk``, velocities v = A ω_ref ξ (ξ standard
    normal per dof; the rotational dof scaled by 1/R_i so that R θ̇ is comparable), with
    ω_ref = 1 ω*: the displacements then have rms of order ``amplitude`` A [d_max]. The nonlinear
    reference is the difference of a perturbed and an unperturbed nonlinear run (removing the
    drift of the residual imbalance of the packing). Both use velocity Verlet with the same step
    dt [t0] (default: the nonlinear engine's step, capped at 0.5 × the linear stable limit).

    Returns ``{"amplitude", "dt", "time", "error"}`` with error(t) = ‖q_nl − q_lin‖/‖q_lin‖
    over all 3N dofs (θ weighted by the radius), ``max_error`` over the checks, and the number
    of contacts that slid or broke in the perturbed nonlinear run (``n_changed_contacts``).
    """
    from dem.simulate import run as nl_run

    rng = np.random.default_rng(0) if rng is None else rng
    net = linear.network_from_packing(pk)
    K = linear.stiffness(net)
    md = net.mass_diag()
    sysm = LinearSystem(K, md)
    if dt is None:
        from dem.state import default_dt

        dt = min(default_dt(pk.mass), 0.5 * sysm.dt_stable)
    dt = float(dt)
    nsteps = int(np.ceil(duration / dt))
    every = max(1, nsteps // n_checks)
    R = net.radius
    xi = rng.normal(size=(net.n, 3))
    v0 = amplitude * xi
    v0[:, 2] /= R
    # linear run with records
    q = np.zeros(3 * net.n)
    qn = np.zeros(3 * net.n)
    v = v0.reshape(-1).copy()  # a_0 = 0 at q = 0: v_{-1/2} = v_0
    lin = [q.copy()]
    done = 0
    while done < nsteps:
        m = min(every, nsteps - done)
        q, qn = sysm.step(q, qn, v, dt, m)
        done += m
        lin.append(q.copy())

    def nonlinear(vel):
        p = _copy_packing(pk)
        p.velocity = vel[:, :2].copy()
        p.angular_velocity = vel[:, 2].copy()
        snaps = []

        def cb(sim):
            snaps.append(sim.in_grain_order(np.concatenate([sim.pos, sim.theta[:, None]], axis=1)))

        res = nl_run(p, nsteps, dt=dt, damping=0.0, fixed_cell=True, record_every=every, callback=cb)
        return snaps, res.packing

    base, _ = nonlinear(np.zeros((net.n, 3)))
    pert, pend = nonlinear(v0)
    L = net.lengths
    errs, times = [], []
    for k in range(1, len(lin)):
        d = pert[k] - base[k]
        d[:, :2] = nearest_image(d[:, :2], L, net.tilt)[0]
        d[:, 2] *= R
        ql = lin[k].reshape(-1, 3).copy()
        ql[:, 2] *= R
        errs.append(float(np.linalg.norm(d - ql) / np.linalg.norm(ql)))
        times.append(min(k * every, nsteps) * dt)
    # contacts that slid (|T| reached the Coulomb bound) or broke
    changed = _changed_contacts(pk, pend)
    return {"amplitude": float(amplitude), "dt": dt, "time": times, "error": errs,
            "max_error": float(max(errs)), "n_changed_contacts": changed, "n_contacts": pk.n_contacts}


def _copy_packing(pk):
    import copy

    p = copy.deepcopy(pk)
    if hasattr(p, "engine_force"):
        p.engine_force = None
    p.grain_id = None  # the engine's ids count from this packing's order (Sim.in_grain_order)
    return p


def _changed_contacts(pk0, pk1) -> int:
    """Contacts of pk0 missing in pk1 plus those at the Coulomb limit in pk1 (|T| ≥ 0.999 μ N_e)."""
    a = set(zip(pk0.ci.tolist(), pk0.cj.tolist()))
    b = set(zip(pk1.ci.tolist(), pk1.cj.tolist()))
    mu = float(pk1.params.get("mu", 0.0))
    ne = pk1.normal_force + float(pk1.params.get("F0", 1.0))
    at_limit = int(np.sum(np.abs(pk1.tangential_force) >= 0.999 * mu * np.maximum(ne, 0))) if mu > 0 else 0
    return len(a - b) + at_limit
