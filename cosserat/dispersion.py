"""Analytic plane waves of the reduced Cosserat medium (:mod:`cosserat.material`).

Theory
------
A plane wave along x, (u_x, u_y, θ) = (U_x, U_y, Θ) e^{i(kx − ωt)}, has strains
e = ∂x u_x, g = ∂x u_y, ψ = θ − g/2, h = ∂x θ, and the energy (per area)::

    W = C11 e²/2 + μ g²/2 + 2α (θ − g/2)² + β e (θ − g/2) + γ h²/2.

With the rotation amplitude rescaled as Θ = i Θ' the plane-wave stiffness is the real
symmetric matrix (unknowns U_x, U_y, Θ')::

    K(k) = [[ C11 k²,      −β k²/2,     β k          ],
            [ −β k²/2,     (μ+α) k²,    −2α k        ],
            [ β k,         −2α k,       4α + γ k²    ]]

and the mass matrix M = diag(ρ, ρ, J); the dispersion relation is det(K(k) − ω² M) = 0.
(Flipping k → −k is the similarity diag(1, 1, −1), so the determinant is even in k.)

β = 0: the longitudinal wave decouples, ω = C_p k with C_p = √(C11/ρ) (non-dispersive).
The transverse pair satisfies ((μ+α)k² − ρω²)(4α + γk² − Jω²) = 4α²k². For γ = 0,
solved for k²::

    k² = (ρω²/μ) (1 − ω²/ω0²) / (1 − ω²/ω_g²),   ω0² = 4α/J,  ω_g² = ω0² μ/(μ+α).

* k → 0: acoustic ω → C_s k, C_s = √(μ/ρ); optical ω → ω0 (the cut-off).
* k → ∞: acoustic ω → ω_g from below; optical ω → √((μ+α)/ρ) k.
* ω_g < ω < ω0: k² < 0, the **band gap**: k = iκ, the wave is evanescent with
  amplitude ∝ e^{−κx}, decay length 1/κ.
* α → 0: ω_g, ω0 → 0, the optical branch becomes the classical shear wave √(μ/ρ) k.

With β ≠ 0 or γ ≠ 0 the branches are the eigenvalues of the 3×3 pencil (K(k), M);
complex k at given ω are the roots of the polynomial det(K(k) − ω²M) in k.
Group velocity (Hellmann–Feynman): dω/dk = vᵀK'(k)v / (2ω vᵀMv) for the eigenvector v.

Units: k in 1/d_max, ω in ω*, velocities in d_max ω*.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import Polynomial as P

from .material import Material

BRANCHES = ("L", "T_acoustic", "T_optical")


def stiffness_matrix(mat: Material, k: float) -> np.ndarray:
    """Plane-wave stiffness K(k) (3×3, unknowns U_x, U_y, Θ' = −iΘ) [K_N / d_max²]."""
    C11, mu, a, b, g = mat.C11, mat.G, mat.alpha, mat.beta, mat.gamma
    return np.array([
        [C11 * k * k, -b * k * k / 2, b * k],
        [-b * k * k / 2, (mu + a) * k * k, -2 * a * k],
        [b * k, -2 * a * k, 4 * a + g * k * k],
    ])


def stiffness_derivative(mat: Material, k: float) -> np.ndarray:
    """dK/dk."""
    C11, mu, a, b, g = mat.C11, mat.G, mat.alpha, mat.beta, mat.gamma
    return np.array([
        [2 * C11 * k, -b * k, b],
        [-b * k, 2 * (mu + a) * k, -2 * a],
        [b, -2 * a, 2 * g * k],
    ])


def mass_matrix(mat: Material) -> np.ndarray:
    """M = diag(ρ, ρ, J)."""
    return np.diag([mat.rho, mat.rho, mat.J])


def determinant(mat: Material, k, omega) -> np.ndarray:
    """det(K(k) − ω² M) (vectorized over broadcast k, ω) [(K_N/d_max²)³ units]."""
    k = np.asarray(k, float)
    w2 = np.asarray(omega, float) ** 2
    C11, mu, a, b, g, rho, J = mat.C11, mat.G, mat.alpha, mat.beta, mat.gamma, mat.rho, mat.J
    A = C11 * k * k - rho * w2
    B = (mu + a) * k * k - rho * w2
    C = 4 * a + g * k * k - J * w2
    d = -b * k * k / 2
    e = b * k
    f = -2 * a * k
    return A * (B * C - f * f) - d * (d * C - f * e) + e * (d * f - B * e)


def determinant_scale(mat: Material, k, omega) -> np.ndarray:
    """A natural scale of the determinant (product of the diagonal magnitudes) to judge round-off."""
    k = np.asarray(k, float)
    w2 = np.asarray(omega, float) ** 2
    return ((mat.C11 * k * k + mat.rho * w2) * ((mat.G + mat.alpha) * k * k + mat.rho * w2)
            * (4 * mat.alpha + mat.gamma * k * k + mat.J * w2))


def _transverse_closed_form(mat: Material, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """β = 0: the two transverse branches from the quadratic in ω² (cancellation-free)."""
    rho, J, mu, a, g = mat.rho, mat.J, mat.G, mat.alpha, mat.gamma
    k2 = k * k
    A = rho * J
    Bq = rho * (4 * a + g * k2) + J * (mu + a) * k2
    Cq = k2 * (4 * a * mu + g * (mu + a) * k2)
    disc = np.sqrt(np.maximum(Bq * Bq - 4 * A * Cq, 0.0))
    w2_hi = (Bq + disc) / (2 * A)
    with np.errstate(invalid="ignore", divide="ignore"):
        w2_lo = np.where(w2_hi > 0, Cq / (A * w2_hi), 0.0)
    return np.sqrt(np.maximum(w2_lo, 0)), np.sqrt(w2_hi)


def branches(mat: Material, k) -> dict:
    """ω(k) [ω*] of the three branches at wavenumbers ``k`` [1/d_max].

    Returns {"k", "L", "T_acoustic", "T_optical", "ux_share"}. For β = 0 the labels are
    exact (L decoupled). For β ≠ 0 all three couple: "L" is the branch whose eigenvector
    carries the largest share of kinetic energy in u_x, the other two are the transverse
    (acoustic below, optical above); ``ux_share`` gives the u_x share of each label."""
    k = np.atleast_1d(np.abs(np.asarray(k, float)))
    if mat.beta == 0.0:
        ta, to = _transverse_closed_form(mat, k)
        L = mat.Cp * k
        share = {"L": np.ones_like(k), "T_acoustic": np.zeros_like(k), "T_optical": np.zeros_like(k)}
        return {"k": k, "L": L, "T_acoustic": ta, "T_optical": to, "ux_share": share}
    M = mass_matrix(mat)
    Mi = np.diag(1 / np.sqrt(np.diag(M)))
    out = {b: np.empty_like(k) for b in BRANCHES}
    share = {b: np.empty_like(k) for b in BRANCHES}
    for n, kk in enumerate(k):
        w2, v = np.linalg.eigh(Mi @ stiffness_matrix(mat, kk) @ Mi)
        w = np.sqrt(np.maximum(_polish(mat, kk, w2), 0))
        ux = v[0] ** 2  # share of u_x in the mass-normalized eigenvector
        iL = int(np.argmax(ux)) if kk > 0 else 0
        rest = [i for i in range(3) if i != iL]
        for name, i in zip(BRANCHES, [iL] + rest):
            out[name][n] = w[i]
            share[name][n] = ux[i]
    return {"k": k, **out, "ux_share": share}


def _omega2_polynomial(mat: Material, k: float) -> P:
    """det(K(k) − x M) as a cubic polynomial in x = ω²."""
    K = stiffness_matrix(mat, k)
    m = np.diag(mass_matrix(mat))
    A = [[P([K[i, j], -m[i] if i == j else 0.0]) for j in range(3)] for i in range(3)]
    return (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1])
            - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
            + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]))


def _polish(mat: Material, k: float, w2: np.ndarray, steps: int = 3) -> np.ndarray:
    """Newton steps on the cubic det(K − ω²M) in ω², so that the eigenvalues of the
    symmetric solver (absolute accuracy ~ eps·max ω²) become accurate relative to each ω²."""
    p = _omega2_polynomial(mat, k)
    dp = p.deriv()
    x = np.array(w2, float)
    for _ in range(steps):
        d = dp(x)
        ok = d != 0
        x[ok] = x[ok] - p(x[ok]) / d[ok]
    return x


def eigen(mat: Material, k: float) -> tuple[np.ndarray, np.ndarray]:
    """Sorted ω [ω*] and eigenvectors (columns, physical amplitudes U_x, U_y, Θ') at k."""
    M = mass_matrix(mat)
    Mi = np.diag(1 / np.sqrt(np.diag(M)))
    w2, v = np.linalg.eigh(Mi @ stiffness_matrix(mat, k) @ Mi)
    return np.sqrt(np.maximum(w2, 0)), Mi @ v


def group_velocities(mat: Material, k) -> dict:
    """dω/dk of each sorted branch (1, 2, 3 = ascending ω) [d_max ω*], Hellmann–Feynman."""
    k = np.atleast_1d(np.asarray(k, float))
    M = mass_matrix(mat)
    vg = np.empty((k.size, 3))
    for n, kk in enumerate(k):
        w, v = eigen(mat, kk)
        dK = stiffness_derivative(mat, kk)
        for i in range(3):
            vi = v[:, i]
            vg[n, i] = (vi @ dK @ vi) / (2 * w[i] * (vi @ M @ vi)) if w[i] > 0 else np.nan
    return {"k": k, "sorted": vg}


def phase_velocity(mat: Material, k) -> dict:
    """ω/k of each labelled branch [d_max ω*]."""
    br = branches(mat, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        return {b: br[b] / br["k"] for b in BRANCHES}


def _det_polynomial(mat: Material, omega: float) -> P:
    """det(K(k) − ω²M) as a polynomial in k."""
    w2 = omega * omega
    C11, mu, a, b, g, rho, J = mat.C11, mat.G, mat.alpha, mat.beta, mat.gamma, mat.rho, mat.J
    A = P([-rho * w2, 0, C11])
    B = P([-rho * w2, 0, mu + a])
    C = P([4 * a - J * w2, 0, g])
    d = P([0, 0, -b / 2])
    e = P([0, b])
    f = P([0, -2 * a])
    return A * (B * C - f * f) - d * (d * C - f * e) + e * (d * f - B * e)


def wavenumbers(mat: Material, omega: float) -> np.ndarray:
    """All wavenumbers k [1/d_max] (complex) at frequency ω, one per ± pair, chosen with
    Im k > 0 (decaying towards +x for e^{i(kx − ωt)}) or, if real, Re k ≥ 0. Sorted by |Im k|."""
    p = _det_polynomial(mat, omega)
    c = p.coef.copy()
    c[1::2] = 0.0  # exactly even in k (odd coefficients cancel up to round-off)
    s = P(c[0::2]).roots()  # roots in s = k²
    ks = np.sqrt(s.astype(complex))
    tol = 1e-12 * max(1.0, np.max(np.abs(ks))) if ks.size else 0
    out = []
    for kk in ks:
        if abs(kk.imag) <= tol:
            kk = complex(abs(kk.real), 0.0)
        elif kk.imag < 0:
            kk = -kk
        out.append(kk)
    out = np.array(out, dtype=complex)
    return out[np.argsort(np.abs(out.imag), kind="stable")]


def transverse_k2(mat: Material, omega) -> np.ndarray:
    """Closed form k²(ω) of the transverse waves for β = γ = 0 (negative in the gap) [1/d_max²]."""
    w2 = np.asarray(omega, float) ** 2
    w0 = mat.omega0
    wg2 = mat.band_gap[0] ** 2
    return (mat.rho * w2 / mat.G) * (1 - w2 / w0**2) / (1 - w2 / wg2)


def decay_rate(mat: Material, omega: float) -> float:
    """Spatial decay rate κ = Im k [1/d_max] of the transverse evanescent wave at ω.

    The smallest positive Im k among the roots (the slowest-decaying evanescent wave, the
    one that dominates far from the source); 0 if some root is real (propagating)."""
    ks = wavenumbers(mat, omega)
    im = np.abs(ks.imag)
    if np.any(im == 0):
        # propagating root(s) exist; return the decay of the slowest evanescent one if any
        pos = im[im > 0]
        return float(pos.min()) if pos.size else 0.0
    return float(im.min())


def _n_propagating(mat: Material, omega: float) -> int:
    ks = wavenumbers(mat, omega)
    return int(np.sum(np.abs(ks.imag) <= 1e-9 * max(1.0, float(np.max(np.abs(ks))))))


def scan_band_gap(mat: Material, n: int = 1500, w_max_factor: float = 1.5) -> tuple[float, float] | None:
    """Band gap found numerically: the first frequency interval in which fewer plane waves
    propagate (real k) than just below it, edges refined by bisection [ω*]."""
    w0 = mat.omega0
    ws = np.linspace(1e-3 * w0, w_max_factor * w0, n)
    cnt = np.array([_n_propagating(mat, w) for w in ws])
    drop = np.where(cnt[1:] < cnt[:-1])[0]
    if drop.size == 0:
        return None
    i = int(drop[0])
    base = cnt[i]
    rise = np.where(cnt[i + 1:] >= base)[0]
    if rise.size == 0:
        return None
    j = i + 1 + int(rise[0])

    def bisect(a, b, inside_right):
        for _ in range(60):
            c = 0.5 * (a + b)
            inside = _n_propagating(mat, c) < base
            if inside == inside_right:
                b = c
            else:
                a = c
        return 0.5 * (a + b)

    return bisect(ws[i], ws[i + 1], True), bisect(ws[j - 1], ws[j], False)


def band_gap(mat: Material) -> tuple[float, float] | None:
    """Transverse band gap [ω*]: closed form (ω0 √(μ/(μ+α)), ω0) for β = γ = 0; found
    numerically (:func:`scan_band_gap`) for β ≠ 0; None for γ > 0, where the acoustic
    branch is unbounded (ω² ≈ γk²/J at large k) and crosses ω0, so no complete gap."""
    if mat.gamma > 0:
        return None
    if mat.beta == 0:
        return mat.band_gap
    return scan_band_gap(mat)


def summary(mat: Material) -> dict:
    """Scalar characteristics: ω0, band gap, C_p, C_s, front speed."""
    gap = band_gap(mat)
    return {
        "omega0": mat.omega0,
        "band_gap": list(gap) if gap else None,
        "Cp": mat.Cp,
        "Cs": mat.Cs,
        "front_speed": mat.front_speed,
        "optical_speed_high_k": math.sqrt((mat.G + mat.alpha) / mat.rho),
    }


def transverse_wavenumber(mat: Material, omega) -> np.ndarray:
    """The causal transverse wavenumber k(Ω) for β = γ = 0 (a single root: θ carries no
    derivative): Im k ≥ 0, and sign(Re k) = sign(Ω) on the propagating bands, so that
    e^{i(kx − Ωt)} carries energy towards +x (both branches have positive group velocity)."""
    omega = np.asarray(omega, float)
    k2 = transverse_k2(mat, omega)
    k = np.sqrt(k2.astype(complex))
    k = np.where(k.imag < 0, -k, k)
    prop = k2 >= 0
    return np.where(prop, np.sign(omega) * np.abs(k.real), 1j * np.abs(k.imag))


def semi_infinite_response(mat: Material, polarization: str, drive_value, x, t_end: float, dt: float = 0.05,
                           pad: int = 8):
    """Exact response of the half-space x > 0 to a prescribed wall displacement along x
    (P) or y (S), by Fourier synthesis: û(x, Ω) = û_D(Ω) e^{i k(Ω) x}. For β = γ = 0.

    P is non-dispersive (u_x(x, t) = u_D(t − x/C_p)); S uses :func:`transverse_wavenumber`.
    ``drive_value(t)`` is the wall displacement; returns (t, u) with u of shape
    (n_t, len(x)) [d_max]. Independent of the finite-element code (used to check it)."""
    if mat.beta != 0 or mat.gamma != 0:
        raise ValueError("semi_infinite_response needs beta = gamma = 0")
    x = np.atleast_1d(np.asarray(x, float))
    n = int(math.ceil(t_end / dt)) + 1
    nfft = int(2 ** math.ceil(math.log2(n * pad)))
    tt = np.arange(nfft) * dt
    uD = np.asarray(drive_value(tt), float)
    uD[tt > t_end * pad / 2] = 0.0
    U = np.fft.rfft(uD)
    Om = 2 * math.pi * np.fft.rfftfreq(nfft, dt)
    if polarization.upper() == "P":
        k = Om / mat.Cp
    else:
        k = transverse_wavenumber(mat, Om)
    # numpy's FFT uses e^{-iΩt}: u(t) = Σ û e^{+iΩt}; a wave to +x is e^{i(Ωt − kx)} ⇒ phase e^{−ikx}
    # with Im k ≥ 0 ⇒ use conj: e^{−i k̄ x} decays for evanescent k = iκ.
    ph = np.exp(-1j * np.conj(k)[:, None] * x[None, :])
    u = np.fft.irfft(U[:, None] * ph, n=nfft, axis=0)
    return tt[:n], u[:n]
