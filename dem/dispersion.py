"""Dispersion of a DEM packing: spectral functions S_L, S_T, S_R(k, ω) of its linearized
periodic contact network, by two independent estimators (``python -m dem dispersion``; its
figures, with the continuum's branches beside them: ``python -m compare dispersion`` and
:mod:`compare.plot_dispersion`).

Units: k in 1/d_max, ω in ω* = √(K_N/m), velocities in d_max ω*, S in 1/ω* (a density in ω),
time t0 = 1/ω* (DESIGN.md).

Network
-------
The linear network of :mod:`dem.linear` (seed Eq. 1, lever arms R). ``network="contacts"``
(default): every grain with at least one contact; rattlers (no contact) are left out with
their mass: they carry no wave. Dangling grains and chains (fewer than 2 contacts, peeled by
:func:`dem.linear.backbone`) stay: at low frequency they follow the grain they hang on
(their mass counts in the acoustic velocities, a few % of the velocity), at high frequency
they are local resonators. ``network="backbone"``: the peeled backbone only (the network of
the static moduli of :mod:`dem.moduli`). Degrees of freedom q = (u_x, u_y, θ) per grain, θ in
rad, M = diag(m, m, I). Zero modes (rigid translations, the rolling/sliding mechanisms of
dangling grains, any backbone mechanism) carry no wave: they are left out of S in both
estimators, and their share of each plane wave is reported as ``zero_weight``. The modes
estimator finds them as eigenvalues below 1e-9 λ_max; the time estimator (and the Lanczos
windows) project them out with the exact null space built from local pieces
(:meth:`Dispersion._null_space`); the two counts agree (a test).

Spectral functions
------------------
Along the direction k̂ (x or y) the allowed wave numbers of the periodic cell are
k_n = 2π n/L (n = 1, 2, … up to ``kmax``). The mass-weighted plane waves (y = M^{1/2} q)

    w_L,i = √m_i (k̂ e^{ik·r_i}, 0),   w_T,i = √m_i (t̂ e^{ik·r_i}, 0),   w_R,i = √I_i (0, 0, e^{ik·r_i}),

t̂ = ẑ × k̂, are projected on the orthonormal eigenvectors e_n of A = M^{-1/2} K M^{-1/2}
(A e_n = ω_n² e_n):

    S_a(k, ω) = Σ_{ω_n > 0} W_n [L_η(ω − ω_n) + L_η(ω + ω_n)],   W_n = |⟨e_n|w_a⟩|²/|w_a|²,

L_η(x) = (η/π)/(x² + η²) the Lorentzian of half width η. **Sum rule**: Σ_n W_n = 1 over all
modes (completeness), so ∫_0^∞ S_a(k, ω) dω + zero_weight = 1 exactly (the image term
L_η(ω + ω_n) makes the half-line integral of each line exactly W_n).

Broadening: η_k = ``broadening`` × k (``broadening`` a velocity [d_max ω*], default 0.02, i.e.
~3 % of ω_L and ~7 % of ω_T for this project's packings): a constant *relative* resolution of
the acoustic branches. For S_R, η = max(η_k, ``rot_broadening``) (default 0.05 ω*, ~1 % of
ω0): the rotational band is a forest of localized modes, and at the η_k of the lowest k
its peak would be that of a single line. ``width`` (HWHM of the peak) includes it: for a Lorentzian line of
intrinsic half width Γ the measured width is Γ + η_k (``eta`` is reported beside it).
The stored maps ``S`` live on the common grid ``omega_grid`` with the broadening
max(η_k, 1.5 Δω) so that the grid resolves every line (the map then also obeys the sum
rule on the grid); peaks and widths are read on the η_k-broadened functions (a coarse
maximum on the grid, refined on a local fine grid). Phase velocity ω/k per branch.

Estimator ``modes``: dense ``eigh`` of A (networks up to ``dense_max`` grains); above it,
shift-invert Lanczos windows (``scipy.sparse.linalg.eigsh``) covering ω ≤ ``omega_window``
(default: the largest acoustic frequency needed, 1.6 C_affine k_max); the weight found is
``captured`` (< 1 when the window leaves modes out; 1 for the dense route). Also the
density of states g(ω) = (1/n_modes) Σ_n L_η_dos(ω − ω_n) (``dos``), the rotational DOS
g_R (each mode weighted by its rotational share Σ_i I_i θ_i²/|e|², ``dos_rot``), the
participation ratio of each mode P_n = (Σ_i p_i)²/(N Σ_i p_i²), p_i the kinetic weight of
grain i in the mode (1 for a plane wave, ~1/N for a mode on one grain), and the ω0
shoulder: the maximum of g_R above the acoustic range.

Estimator ``time``: for each k and polarization, standing waves cos(k·r) and sin(k·r)
(the two real parts of w_a, with the null space projected out) as the initial displacement
at rest, integrated with the leapfrog (a matrix-free Numba CSR block kernel, all six
vectors of one k per step; step ``safety`` × 2/ω_max) for T_k = ``decay``/η_k; the
projected signals C(t) = ⟨w_a|y(t)⟩/|w_a|² = Σ_n W_n cos(ω̃_n t) (sum of the cos and sin
runs) give S by the damped cosine transform

    S̃(ω̃) = (2/π) ∫_0^T C(t) e^{−η t} cos(ω̃ t) dt,

exactly the Lorentzian-broadened S of the modes estimator (up to the truncation e^{−decay}),
in the frequency ω̃ of the discrete leapfrog, mapped back to ω by the exact leapfrog
dispersion of a linear mode, ω = (2/dt) sin(ω̃ dt/2) (with its Jacobian for S). So both
estimators measure the same quantity and agree to round-off on the same network when both
are converged: the comparison is a check of both. Starting from a displacement at rest
(rather than a velocity) gives the same spectral weights W_n and cos(ω̃ t) signals.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy.sparse as sp
from numba import njit

from powderwaves.errors import InputError

POLS = ("L", "T", "R")
ZERO_REL = 1e-9  # an eigenvalue below ZERO_REL·λ_max is a zero mode (dem.linear.ZERO_TOL)


# --------------------------------------------------------------------------- kernels

@njit(cache=True)
def _leapfrog_block6(indptr, indices, data, minv, q, v, W, dt, nsteps, out):
    """nsteps free leapfrog steps of 6 vectors at once (q, v, W: (n, 6), C order: the cos and
    sin standing waves of L, T, R), recording out[s + 1, j] = Σ_r W[r, j] q_{s+1}[r, j].
    K (CSR) is read once per step for all six; the six accumulators are scalars so that the
    row loop stays in registers. Leapfrog as dem.waves: v ← v − dt M⁻¹ K q, q ← q + dt v."""
    n = q.shape[0]
    qn = np.empty_like(q)
    for s in range(nsteps):
        r0 = r1 = r2 = r3 = r4 = r5 = 0.0
        for r in range(n):
            a0 = a1 = a2 = a3 = a4 = a5 = 0.0
            for p in range(indptr[r], indptr[r + 1]):
                c = indices[p]
                d = data[p]
                a0 += d * q[c, 0]
                a1 += d * q[c, 1]
                a2 += d * q[c, 2]
                a3 += d * q[c, 3]
                a4 += d * q[c, 4]
                a5 += d * q[c, 5]
            h = dt * minv[r]
            v0 = v[r, 0] - h * a0
            v1 = v[r, 1] - h * a1
            v2 = v[r, 2] - h * a2
            v3 = v[r, 3] - h * a3
            v4 = v[r, 4] - h * a4
            v5 = v[r, 5] - h * a5
            v[r, 0] = v0
            v[r, 1] = v1
            v[r, 2] = v2
            v[r, 3] = v3
            v[r, 4] = v4
            v[r, 5] = v5
            x0 = q[r, 0] + dt * v0
            x1 = q[r, 1] + dt * v1
            x2 = q[r, 2] + dt * v2
            x3 = q[r, 3] + dt * v3
            x4 = q[r, 4] + dt * v4
            x5 = q[r, 5] + dt * v5
            qn[r, 0] = x0
            qn[r, 1] = x1
            qn[r, 2] = x2
            qn[r, 3] = x3
            qn[r, 4] = x4
            qn[r, 5] = x5
            r0 += W[r, 0] * x0
            r1 += W[r, 1] * x1
            r2 += W[r, 2] * x2
            r3 += W[r, 3] * x3
            r4 += W[r, 4] * x4
            r5 += W[r, 5] * x5
        out[s + 1, 0] = r0
        out[s + 1, 1] = r1
        out[s + 1, 2] = r2
        out[s + 1, 3] = r3
        out[s + 1, 4] = r4
        out[s + 1, 5] = r5
        tmp = q
        q = qn
        qn = tmp
    return q


# --------------------------------------------------------------------------- helpers

def _lorentz_sum(omega: np.ndarray, wn: np.ndarray, weights: np.ndarray, eta: float, chunk: int = 256):
    """Σ_n weights_n [L_η(ω − ω_n) + L_η(ω + ω_n)] on the grid ``omega`` (1D)."""
    out = np.zeros(len(omega))
    keep = weights > 0
    wn, weights = wn[keep], weights[keep]
    for a in range(0, len(omega), chunk):
        o = omega[a:a + chunk, None]
        out[a:a + chunk] = (eta / np.pi) * np.sum(
            weights * (1.0 / ((o - wn) ** 2 + eta * eta) + 1.0 / ((o + wn) ** 2 + eta * eta)), axis=1)
    return out


def _peak_width(f, coarse_omega: np.ndarray, coarse_S: np.ndarray, eta: float, omega_hi: float):
    """Peak ω and half width at half maximum of the η-broadened function ``f`` (callable on
    arrays), starting from the maximum of the coarse map; the local grid has spacing η/8 and
    grows until the function falls below half its maximum on both sides."""
    i = int(np.argmax(coarse_S))
    w0 = float(coarse_omega[i])
    span = max(2.0 * (coarse_omega[1] - coarse_omega[0]), 12.0 * eta)
    for _ in range(8):
        lo, hi = max(w0 - span, 0.0), min(w0 + span, omega_hi)
        n = int(min(max((hi - lo) / (eta / 8.0), 64), 4000))
        g = np.linspace(lo, hi, n)
        s = f(g)
        j = int(np.argmax(s))
        if 0 < j < n - 1:
            a, b, c = s[j - 1], s[j], s[j + 1]
            den = a - 2 * b + c
            off = 0.5 * (a - c) / den if den != 0 else 0.0
            wp = float(g[j] + off * (g[1] - g[0]))
        else:
            wp = float(g[j])
        half = 0.5 * s[j]
        left = np.nonzero(s[:j] < half)[0]
        right = np.nonzero(s[j:] < half)[0]
        okl = len(left) > 0 or lo <= 0.0
        okr = len(right) > 0 or hi >= omega_hi
        if okl and okr and 0 < j < n - 1:
            wl = _cross(g, s, left[-1], half) if len(left) else 0.0
            wr = _cross(g, s, j + right[0] - 1, half) if len(right) else omega_hi
            return wp, 0.5 * (wr - wl)
        w0 = wp
        span *= 3.0
    return wp, float("nan")


def _cross(g, s, i, half):
    """Linear interpolation of the crossing of ``half`` between grid points i and i+1."""
    a, b = s[i], s[i + 1]
    if a == b:
        return float(g[i])
    return float(g[i] + (half - a) / (b - a) * (g[i + 1] - g[i]))


class Dispersion:
    """Dispersion of a packing along ``direction`` (module doc), freud style::

        d = Dispersion(direction="x", kmax=2.0, method="modes").compute(packing)
        d.k, d.omega["L"], d.width["T"], d.S["R"]

    (its figures: :class:`compare.dispersion.Dispersion`, the same with ``plot`` and ``plot_dos``).

    Parameters: ``direction`` "x" | "y"; ``kmax`` [1/d_max] (the allowed k = 2πn/L up to it);
    ``method`` "modes" | "time"; ``broadening`` [d_max ω*] (η_k = broadening·k, the Lorentzian
    HWHM); ``n_omega`` grid points of the maps, up to ``omega_top`` (default 1.05 ω_max);
    ``dense_max`` (grains; above, shift-invert windows); ``omega_window`` [ω*] (modes method
    above ``dense_max``: eigenpairs with ω below it); ``decay`` (time method: T_k = decay/η_k);
    ``safety`` (time step = safety × 2/ω_max); ``dos_broadening`` [ω*]; ``rot_broadening``
    [ω*] (floor of η for S_R); ``geometric`` (prestress term of dem.linear.stiffness);
    ``network`` "contacts" | "backbone".

    Results (attributes after ``compute``): ``k`` (nk,) [1/d_max]; ``omega[p]``, ``width[p]``
    (nk,) [ω*] for p in L, T, R; ``velocity[p]`` = ω/k [d_max ω*]; ``eta[p]`` (nk,) [ω*];
    ``omega_grid`` (nω,) [ω*]; ``S[p]`` (nk, nω) [1/ω*]; ``zero_weight[p]``, ``captured[p]``
    (nk,); modes method also ``mode_omega`` (n_modes,) [ω*], ``participation`` (n_modes,),
    ``dos``, ``dos_rot`` (nω,) [1/ω*], ``omega0_shoulder`` [ω*]; ``omega_max`` [ω*],
    ``wall_time`` [s], ``info`` (dict).
    """

    def __init__(self, direction: str = "x", kmax: float = 2.0, method: str = "modes",
                 broadening: float = 0.02, n_omega: int = 600, omega_top: float | None = None,
                 dense_max: int = 3000, omega_window: float | None = None, decay: float = 5.0,
                 safety: float = 0.8, dos_broadening: float = 0.05, geometric: bool = False,
                 network: str = "contacts", rot_broadening: float = 0.05):
        if direction not in ("x", "y"):
            raise InputError(f"direction must be x or y, got {direction!r}")
        if method not in ("modes", "time"):
            raise InputError(f"method must be modes or time, got {method!r}")
        for name, val in (("kmax", kmax), ("broadening", broadening), ("decay", decay),
                          ("dos_broadening", dos_broadening), ("rot_broadening", rot_broadening)):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise InputError(f"{name} must be a positive number, got {val!r}")
        if not (0 < safety < 1):
            raise InputError(f"safety must be in (0, 1), got {safety}")
        if network not in ("contacts", "backbone"):
            raise InputError(f"network must be contacts or backbone, got {network!r}")
        self.network = network
        self.rot_broadening = float(rot_broadening)
        if int(n_omega) < 16:
            raise InputError(f"n_omega must be at least 16, got {n_omega}")
        self.direction, self.kmax, self.method = direction, float(kmax), method
        self.broadening, self.n_omega, self.omega_top = float(broadening), int(n_omega), omega_top
        self.dense_max, self.omega_window, self.decay = int(dense_max), omega_window, float(decay)
        self.safety, self.dos_broadening, self.geometric = float(safety), float(dos_broadening), bool(geometric)

    # ------------------------------------------------------------------ setup
    def _setup(self, packing):
        from dem import linear
        from dem.waves import omega_max_lanczos

        net = linear.network_from_packing(packing)
        deg = np.bincount(net.ci, minlength=net.n) + np.bincount(net.cj, minlength=net.n)
        kb_all, binfo = linear.backbone(net.n, net.ci, net.cj)
        if not kb_all.any():
            raise InputError("the contact network has no rigid backbone (every grain has < 2 contacts)")
        keep = kb_all if self.network == "backbone" else deg > 0
        bb = net.subset(keep)
        self._bb, self._K = bb, linear.stiffness(bb, self.geometric)
        self._md = bb.mass_diag()
        self.omega_max = omega_max_lanczos(self._K, self._md)
        self.info = {"network": self.network, "n_grains": int(net.n), "n_network": int(bb.n),
                     "n_rattlers": int(binfo["n_rattlers"]), "n_dangling": int(binfo["n_removed"] - binfo["n_rattlers"]),
                     "n_contacts_network": int(bb.n_contacts), "lengths": bb.lengths.tolist(),
                     "omega_max": self.omega_max,
                     "mass_fraction_network": float(bb.mass.sum() / net.mass.sum())}
        if self.method == "time" or bb.n > self.dense_max:
            self._null = self._null_space()
        axis = 0 if self.direction == "x" else 1
        L = float(bb.lengths[axis])
        nmax = int(np.floor(self.kmax * L / (2 * np.pi) + 1e-9))
        if nmax < 1:
            raise InputError(f"kmax = {self.kmax} is below the lowest wave number 2π/L = {2 * np.pi / L:.4g} "
                             f"of the cell along {self.direction}")
        self.k = 2 * np.pi * np.arange(1, nmax + 1) / L
        eta = self.broadening * self.k
        self.eta = {"L": eta, "T": eta.copy(), "R": np.maximum(eta, self.rot_broadening)}
        khat = np.zeros(2)
        khat[axis] = 1.0
        self._khat = khat
        self._that = np.array([-khat[1], khat[0]])
        # the coordinate along the wave: x − γ y along x in a cell of shear γ = xy/L_y, so that
        # cos(k ·) is periodic under both cell vectors (L_x, 0) and (xy, L_y) (dem.neighbors)
        self._xk = bb.position[:, axis] - (bb.tilt / bb.lengths[1] * bb.position[:, 1] if axis == 0 else 0.0)

    def _null_space(self) -> np.ndarray:
        """M-orthonormal null space Φ (3N × n0) of the network's K, built from local pieces:
        the null space of the backbone (:func:`dem.linear.null_space`: the translations and
        any mechanism), each vector extended to the grains off the backbone (dangling grains
        and chains) by the least-squares static response K_rr x_r = −K_rb φ_b and kept if the
        extension costs no energy; plus the zero modes of the off-backbone grains with the
        backbone held fixed (a dense eigenproblem on their few dofs: such a vector is null for
        the whole network, every contact it strains being then unstrained). Any null vector
        restricted to the backbone is a backbone null vector, so this is the whole null space
        when every backbone vector extends (counted in ``info``: ``n_floppy_backbone``, the
        backbone mechanisms, and ``n_floppy_unextended``)."""
        import scipy.linalg as sla

        from dem import linear

        net, K, md = self._bb, self._K, self._md
        lam_max = self.omega_max ** 2
        kb, _ = linear.backbone(net.n, net.ci, net.cj)
        core = np.nonzero(kb)[0]
        off = np.nonzero(~kb)[0]
        cidx = (3 * core[:, None] + np.arange(3)[None, :]).reshape(-1)
        idx = (3 * off[:, None] + np.arange(3)[None, :]).reshape(-1)
        sub = net.subset(kb)
        _, Vb, _ = linear.null_space(linear.stiffness(sub, self.geometric), sub.mass_diag())
        self.info["n_floppy_backbone"] = max(Vb.shape[1] - 2, 0)
        Vb = np.concatenate([linear.translations(sub.n, sub.mass_diag()), Vb], axis=1)
        Pb = np.zeros((3 * net.n, Vb.shape[1]))
        Pb[cidx] = Vb
        parts = []
        if len(off):
            Krr = K[idx][:, idx].toarray()
            Pb[idx] = np.linalg.lstsq(Krr, -(K[idx][:, cidx] @ Vb), rcond=None)[0]
            s = 1.0 / np.sqrt(md[idx])
            lam, U = sla.eigh(s[:, None] * Krr * s[None, :])
            z = lam < ZERO_REL * lam_max
            N = np.zeros((3 * net.n, int(z.sum())))
            N[idx] = s[:, None] * U[:, z]
            parts.append(N)
        # keep the extended backbone vectors that are null (Rayleigh quotient ~ 0)
        num = np.einsum("ij,ij->j", Pb, K @ Pb)
        den = np.einsum("ij,ij->j", Pb, md[:, None] * Pb)
        ok = num < ZERO_REL * lam_max * den
        parts.insert(0, Pb[:, ok])
        Phi = np.concatenate(parts, axis=1)
        G = Phi.T @ (md[:, None] * Phi)
        ev, V = np.linalg.eigh(0.5 * (G + G.T))
        good = ev > 1e-10 * ev.max()
        Phi = Phi @ (V[:, good] / np.sqrt(ev[good]))
        self.info["n_floppy_unextended"] = int(max(self.info["n_floppy_backbone"] + 2 - np.linalg.matrix_rank(
            Pb[:, ok][cidx], tol=1e-8) if ok.any() else self.info["n_floppy_backbone"] + 2, 0))
        self.info["n_zero_modes"] = int(Phi.shape[1])
        return Phi

    def _patterns(self, k: float, phase: str) -> np.ndarray:
        """Physical displacement patterns p (3N, 3) of the L, T, R standing waves (cos or sin)."""
        n = self._bb.n
        ph = k * self._xk
        f = np.cos(ph) if phase == "cos" else np.sin(ph)
        P = np.zeros((3 * n, 3))
        P[0::3, 0] = f * self._khat[0]
        P[1::3, 0] = f * self._khat[1]
        P[0::3, 1] = f * self._that[0]
        P[1::3, 1] = f * self._that[1]
        P[2::3, 2] = f
        return P

    def _grid(self):
        top = self.omega_top if self.omega_top is not None else 1.05 * self.omega_max
        self.omega_grid = np.linspace(0.0, float(top), self.n_omega)
        self._dw = float(self.omega_grid[1] - self.omega_grid[0])
        self.eta_map = {p: np.maximum(self.eta[p], 1.5 * self._dw) for p in POLS}

    # ------------------------------------------------------------------ compute
    def compute(self, packing) -> "Dispersion":
        t0 = _time.perf_counter()
        self._setup(packing)
        self._grid()
        if self.method == "modes":
            self._compute_modes()
        else:
            self._compute_time()
        self.velocity = {p: self.omega[p] / self.k for p in POLS}
        self.wall_time = _time.perf_counter() - t0
        return self

    def _eigenpairs(self):
        """(ω_n of the non-zero modes, their M^{1/2}-weighted eigenvectors (3N × n), captured range)."""
        import scipy.linalg as sla

        md = self._md
        s = 1.0 / np.sqrt(md)
        A = (sp.diags(s) @ self._K @ sp.diags(s)).tocsr()
        lmax = self.omega_max ** 2
        if self._bb.n <= self.dense_max:
            lam, V = sla.eigh(A.toarray(), overwrite_a=True, check_finite=False)
            self.info["eigen"] = "dense"
        else:
            lam, V = self._eigsh_windows(A, lmax)
        nz = lam > ZERO_REL * lmax
        if self.info["eigen"] == "dense":
            V0 = V[:, ~nz]
            self.info["n_zero_modes"] = int((~nz).sum())
        else:
            # the windows are deflated of the exact null space (Lanczos does not resolve a
            # degenerate zero eigenvalue reliably), which gives the zero modes
            V0 = np.sqrt(md)[:, None] * self._null
        return np.sqrt(lam[nz]), V[:, nz], V0

    def _eigsh_windows(self, A, lmax):
        """All eigenpairs with ω ≤ omega_window by shift-invert Lanczos: each solve at σ returns
        the nev eigenvalues nearest σ, i.e. every eigenvalue in (σ − r, σ + r) with r the
        farthest returned; windows are placed until [0, ω_window²] is covered."""
        import scipy.sparse.linalg as spl

        top = self.omega_window
        if top is None:
            c_aff = math.sqrt(max(float(self._affine_c2()), 1e-12))
            top = 1.6 * c_aff * float(self.k[-1])
        top = min(float(top), self.omega_max)
        self.info["eigen"] = f"shift-invert windows up to omega = {top:.4g}"
        self.info["omega_window"] = top
        ndof = A.shape[0]
        nev = int(min(max(64, ndof // 60), 400, ndof - 2))
        Y0 = np.sqrt(self._md)[:, None] * self._null  # orthonormal null space in y = M^{1/2} q

        def defl(x):
            x = np.asarray(x, float).reshape(-1)
            return x - Y0 @ (Y0.T @ x)

        v0 = np.random.default_rng(0).standard_normal(ndof)
        found_l, found_v = [], []
        covered = -np.inf
        sigma = -1e-6 * lmax  # A − σ is then positive definite (A has zero modes)
        target = top * top
        while covered < target:
            lu = spl.splu((A - sigma * sp.identity(ndof, format="csc")).tocsc())
            op = spl.LinearOperator(A.shape, matvec=lambda x, lu=lu: defl(lu.solve(defl(x))), dtype=float)
            lam, V = spl.eigsh(A, k=nev, sigma=sigma, which="LM", OPinv=op, tol=1e-10, v0=defl(v0))
            r = float(np.max(np.abs(lam - sigma)))
            lo, hi = sigma - r, sigma + r
            keep = lam > covered if np.isfinite(covered) else np.ones(len(lam), bool)
            # the window is complete on (σ − r, σ + r): keep what lies above the covered part
            # (so an eigenvalue found by two windows counts once, a degenerate pair twice)
            if np.isfinite(covered) and lo > covered:
                # a gap: move σ back so the next window overlaps the covered part
                sigma = covered + 0.8 * r
                continue
            found_l.append(lam[keep])
            found_v.append(V[:, keep])
            covered = hi
            sigma = hi + 0.8 * r
        lam = np.concatenate(found_l)
        V = np.concatenate(found_v, axis=1)
        o = np.argsort(lam)
        lam, V = lam[o], V[:, o]
        sel = lam <= target
        return lam[sel], V[:, sel]

    def _affine_c2(self):
        """A rough velocity² scale: Rayleigh quotient of the lowest transverse/longitudinal plane waves / k²."""
        k = float(self.k[0])
        P = self._patterns(k, "cos")
        md = self._md
        num = np.einsum("ij,ij->j", P, self._K @ P)
        den = np.einsum("ij,ij->j", P, md[:, None] * P)
        return np.max(num[:2] / den[:2]) / k ** 2

    def _compute_modes(self):
        wn, V, V0 = self._eigenpairs()
        md = self._md
        sq = np.sqrt(md)
        nk = len(self.k)
        self.mode_omega = wn
        self.omega = {p: np.empty(nk) for p in POLS}
        self.width = {p: np.empty(nk) for p in POLS}
        self.S = {p: np.empty((nk, self.n_omega)) for p in POLS}
        self.zero_weight = {p: np.empty(nk) for p in POLS}
        self.captured = {p: np.empty(nk) for p in POLS}
        self.weights = {p: np.empty((nk, len(wn))) for p in POLS}
        top = float(self.omega_grid[-1])
        for ik, k in enumerate(self.k):
            Wc = sq[:, None] * self._patterns(k, "cos")  # mass-weighted
            Ws = sq[:, None] * self._patterns(k, "sin")
            norm = np.sum(Wc ** 2, axis=0) + np.sum(Ws ** 2, axis=0)  # |w_a|²
            wts = ((V.T @ Wc) ** 2 + (V.T @ Ws) ** 2) / norm  # (n_modes, 3)
            # zero-mode share: the part of w in the null space of the backbone
            zero = (np.sum((V0.T @ Wc) ** 2, axis=0) + np.sum((V0.T @ Ws) ** 2, axis=0)) / norm
            for a, p in enumerate(POLS):
                w = wts[:, a]
                self.weights[p][ik] = w
                self.zero_weight[p][ik] = zero[a]
                self.captured[p][ik] = float(w.sum() + zero[a])
                self.S[p][ik] = _lorentz_sum(self.omega_grid, wn, w, float(self.eta_map[p][ik]))
                eta = float(self.eta[p][ik])
                sig = w > 1e-12 * max(w.max(), 1e-300)
                wsel, nsel = w[sig], wn[sig]
                f = (lambda g, nsel=nsel, wsel=wsel, eta=eta: _lorentz_sum(g, nsel, wsel, eta))
                self.omega[p][ik], self.width[p][ik] = _peak_width(f, self.omega_grid, self.S[p][ik], eta, top)
        # density of states, rotational DOS, participation
        E = V ** 2  # kinetic weights per dof (eigenvectors are unit vectors in y = M^{1/2} q)
        n = self._bb.n
        pg = E[0::3] + E[1::3] + E[2::3]  # (N, n_modes) per grain
        self.participation = (pg.sum(axis=0) ** 2) / (n * np.sum(pg ** 2, axis=0))
        rot = E[2::3].sum(axis=0)
        self.rot_share = rot
        nm = len(wn)
        self.dos = _lorentz_sum(self.omega_grid, wn, np.full(nm, 1.0 / nm), self.dos_broadening)
        self.dos_rot = _lorentz_sum(self.omega_grid, wn, rot / nm, self.dos_broadening)
        self.participation_grid = self._binned(wn, self.participation)
        # ω0 shoulder: the maximum of the rotational DOS above the acoustic range (ω > 1)
        sel = self.omega_grid > min(1.0, 0.3 * top)
        self.omega0_shoulder = float(self.omega_grid[sel][np.argmax(self.dos_rot[sel])]) if sel.any() else float("nan")

    def _binned(self, wn, values):
        """Mean of ``values`` over the modes in each cell of omega_grid (NaN where empty)."""
        edges = np.concatenate([[-np.inf], 0.5 * (self.omega_grid[1:] + self.omega_grid[:-1]), [np.inf]])
        idx = np.searchsorted(edges, wn) - 1
        s = np.bincount(idx, weights=values, minlength=self.n_omega)[: self.n_omega]
        c = np.bincount(idx, minlength=self.n_omega)[: self.n_omega]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(c > 0, s / np.maximum(c, 1), np.nan)

    def _compute_time(self):
        from dem.waves import LinearSystem

        md = self._md
        sysm = LinearSystem(self._K, md)
        dt = sysm.resolve_dt(None, safety=self.safety)
        self.dt = dt
        self.info["dt"] = dt
        nk = len(self.k)
        self.omega = {p: np.empty(nk) for p in POLS}
        self.width = {p: np.empty(nk) for p in POLS}
        self.S = {p: np.empty((nk, self.n_omega)) for p in POLS}
        self.zero_weight = {p: np.empty(nk) for p in POLS}
        self.captured = {p: np.ones(nk) for p in POLS}
        self.signals = []
        Phi = self._null
        indptr, indices, data, minv = sysm.indptr, sysm.indices, sysm.data, sysm.minv
        top = float(self.omega_grid[-1])
        steps_total = 0
        for ik, k in enumerate(self.k):
            nsteps = int(np.ceil(self.decay / float(self.eta["L"][ik]) / dt))  # the narrowest η
            Pc, Ps = self._patterns(k, "cos"), self._patterns(k, "sin")
            P = np.concatenate([Pc, Ps], axis=1)  # (3N, 6)
            norm_each = np.sum(md[:, None] * P * P, axis=0)
            norm = norm_each[:3] + norm_each[3:]
            # remove the null-space part: it does not oscillate (zero modes)
            Q0 = P - Phi @ (Phi.T @ (md[:, None] * P))
            zero = 1.0 - (np.sum(md[:, None] * Q0 * Q0, axis=0)[:3] + np.sum(md[:, None] * Q0 * Q0, axis=0)[3:]) / norm
            W = np.ascontiguousarray(md[:, None] * Q0)
            q = np.ascontiguousarray(Q0)
            v = np.ascontiguousarray(0.5 * dt * minv[:, None] * (self._K @ Q0))
            out = np.empty((nsteps + 1, 6))
            out[0] = np.sum(W * Q0, axis=0)
            _leapfrog_block6(indptr, indices, data, minv, q, v, W, dt, nsteps, out)
            steps_total += nsteps
            C = (out[:, :3] + out[:, 3:]) / norm  # (nsteps+1, 3), C(0) = 1 − zero
            self.signals.append(C)
            for a, p in enumerate(POLS):
                self.zero_weight[p][ik] = zero[a]
                eta = float(self.eta[p][ik])
                self.S[p][ik] = self._cosine_transform(C[:, a], dt, float(self.eta_map[p][ik]), self.omega_grid)
                f = (lambda g, c=C[:, a], eta=eta: self._cosine_transform(c, dt, eta, g))
                self.omega[p][ik], self.width[p][ik] = _peak_width(f, self.omega_grid, self.S[p][ik], eta, top)
        self.info["steps_total"] = steps_total

    def _cosine_transform(self, c, dt, eta, omega):
        """S(ω) from the leapfrog signal c_s = C(s dt) (module doc): the damped cosine
        transform in the discrete-time frequency ω̃(ω), with the damping rate η·dω̃/dω at each
        ω so that a line has half width η in ω (as in the modes estimator), times dω̃/dω."""
        x_raw = 0.5 * np.asarray(omega, float) * dt
        x = np.clip(x_raw, 0.0, 1.0 - 1e-12)
        wt = 2.0 / dt * np.arcsin(x)
        jac = 1.0 / np.sqrt(1.0 - x * x)
        eta_t = eta * jac
        n = int(min(len(c), np.ceil(self.decay / float(eta_t.min()) / dt) + 1))
        t = dt * np.arange(n)
        a = np.array(c[:n], float)
        a[0] *= 0.5
        Sw = np.empty(len(wt))
        step = max(1, int(2_000_000 // max(n, 1)))
        for i0 in range(0, len(wt), step):
            sl = slice(i0, i0 + step)
            Sw[sl] = (np.exp(-np.outer(eta_t[sl], t)) * np.cos(np.outer(wt[sl], t))) @ a
        # no leapfrog mode lies above ω = 2/dt (the step is stable): S = 0 there
        return np.where(x_raw < 1.0, (2.0 / np.pi) * dt * Sw * jac, 0.0)

    # ------------------------------------------------------------------ results
    def departure(self, Cp: float, Cs: float, tol: float = 0.05) -> dict:
        """Lowest k [1/d_max] where |ω/k / C − 1| > tol, for L (C = C_p) and T (C = C_s);
        None when the phase velocity stays within tol up to kmax."""
        out = {}
        for p, c in (("L", Cp), ("T", Cs)):
            dev = np.abs(self.velocity[p] / c - 1.0)
            bad = np.nonzero(dev > tol)[0]
            out[p] = float(self.k[bad[0]]) if len(bad) else None
            out[p + "_deviation"] = dev.tolist()
        return out

    def as_dict(self, maps: bool = True) -> dict:
        d = {"direction": self.direction, "method": self.method, "kmax": self.kmax,
             "broadening": self.broadening, "k": self.k.tolist(), "eta": {p: self.eta[p].tolist() for p in POLS},
             "omega_max": self.omega_max, "wall_time": self.wall_time, "info": self.info,
             "units": {"k": "1/d_max", "omega": "omega*", "width": "omega* (HWHM)",
                       "velocity": "d_max omega*", "S": "1/omega*", "dos": "1/omega*"}}
        for p in POLS:
            d[p] = {"omega": self.omega[p].tolist(), "width": self.width[p].tolist(),
                    "velocity": self.velocity[p].tolist(), "zero_weight": self.zero_weight[p].tolist(),
                    "captured": self.captured[p].tolist()}
        if maps:
            d["omega_grid"] = self.omega_grid.tolist()
            d["eta_map"] = {p: self.eta_map[p].tolist() for p in POLS}
            d["S"] = {p: self.S[p].tolist() for p in POLS}
        if self.method == "modes":
            d["omega0_shoulder"] = self.omega0_shoulder
            if maps:
                d["dos"] = self.dos.tolist()
                d["dos_rot"] = self.dos_rot.tolist()
                d["participation_grid"] = self.participation_grid.tolist()
        return d
