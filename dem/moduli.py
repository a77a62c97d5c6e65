"""Linear moduli of a packing in its periodic cell: C_ijkl, G, B, α, α_affine, ω0.

Units: moduli (2D, force per length) in K_N; frequencies in ω* = sqrt(K_N/m); densities ρ in
m/d_max², J in m (m d_max²/d_max²); velocities in d_max ω*.

* **Stiffness tensor** by static condensation (Gilabert, Roux & Castellanos, PRE 78 031305,
  2008): grain displacements u_i = E·r_i + ũ_i with ũ, θ periodic; every contact sees
  e = B q̃ + G vec(E). Minimizing the energy ½ eᵀQe over the periodic fluctuations q̃
  (backbone grains only, the null space held by Lagrange multipliers,
  :class:`dem.linear.StaticSolver`) gives

      C = (Gᵀ Q G − K_qEᵀ K⁺ K_qE)/A,   K_qE = Bᵀ Q G,

  i.e. ``C_abcd`` with W = ½ E_ab C_abcd E_cd per unit area (u_a = E_ab x_b). Major symmetry
  holds by construction; minor symmetry (an antisymmetric E is a rigid rotation, relaxed by a
  uniform θ) is a property checked by the tests.
  From it: C11 = ½(C_xxxx + C_yyyy) (the seed's λ + 2μ), C22 = C_yyyy, C12 = C_xxyy,
  C66 = C_xyxy, the bulk modulus B = (C_xxxx + C_yyyy + 2 C_xxyy)/4 (P = B tr ε) and the
  orientation-averaged shear modulus G = (C_xxxx + C_yyyy − 2 C_xxyy + 4 C_xyxy)/8 (the
  isotropic part of C: for an isotropic tensor C11 = B + G, G = μ). ``anisotropy`` =
  ‖C − C_iso‖/‖C‖ (Frobenius, on symmetric strains), plus ``anisotropy_axes`` =
  (C_xxxx − C_yyyy)/(C_xxxx + C_yyyy).
* **Couple modulus α** (seed §2.2): a uniform body moment m per unit area of the cell,
  carried by the backbone grains in proportion to their mass (uniform density: torque
  τ_i = m A m_i/Σm), in the fixed periodic cell (no macroscopic strain); the static
  response gives the mass-averaged rotation ⟨θ⟩ = Σ m_i θ_i/Σ m_i over the backbone and
  α = m/(4⟨θ⟩) (reduced Cosserat convention m = 4α ψ with ψ = θ − ½ curl u and ⟨curl u⟩ = 0
  in a fixed periodic cell, the convention of cosserat.material). ``alpha_inertia`` uses the I-weighted mean instead.
  **α_affine**: uniform rotation θ of every grain with centres held fixed,
  W = 2 α_aff θ² → α_aff = Σ_c K_t (R_i + R_j)²/(4A) (lever arms l_i + l_j in general).
* **ω0**: free undamped linear oscillation of the backbone in the fixed periodic cell from
  θ_i(0) = θ0 for every grain, u = 0, at rest; ⟨θ⟩(t) (mass-averaged) is recorded every
  step and ω0 is the peak of its spectrum (mean removed, Hann window, zero-padded FFT,
  parabolic interpolation of the peak), mapped back through the exact leapfrog dispersion
  of a linear mode, ω = (2/dt) sin(ω̃ dt/2) (ω̃ the discrete-time frequency; the step is
  0.25 × 2/ω_max so the correction is below 3 % even at ω_max). Also reported: ``omega0_from_alpha`` = √(4α/J),
  ``omega0_from_alpha_affine`` = √(4α_aff/J) with J = ΣI/A, and the exact spectral moments of
  the initial state: ``omega_rms`` = √(θ0ᵀKθ0/θ0ᵀMθ0) (the Rayleigh quotient of uniform
  rotation, which equals √(4α_aff/J) exactly) — the centroid of ω² weighted by the modal
  content of uniform rotation.
* ρ = Σ m_i/A, J = Σ I_i/A over all grains; C_p = √(C11/ρ), C_s = √(G/ρ) (seed Eq. 3).
"""
from __future__ import annotations

import numpy as np

from powderwaves import units
from powderwaves.errors import InputError

from . import linear

VEC = ("xx", "xy", "yx", "yy")
UNITS = units.MODULI


def stiffness_tensor(bb: linear.Network, K, solver: linear.StaticSolver, geometric: bool = False):
    """Condensed 4×4 tensor C[vec(E), vec(E)] [K_N] on the backbone, plus the max unbalanced fraction."""
    B = linear.deformation_operator(bb)
    Qd = linear.block_diag_Q(linear.contact_matrices(bb, geometric))
    G = linear.strain_operator(bb)
    QG = Qd @ G
    KEE = G.T @ QG
    KqE = B.T @ QG  # (3N, 4)
    x, unb = solver.solve(-KqE)
    C = (KEE + KqE.T @ x) / bb.area
    return 0.5 * (C + C.T), unb, x


def tensor_summary(C: np.ndarray) -> dict:
    """Named components and isotropic invariants of C (4×4 over vec(E) = xx, xy, yx, yy) [K_N]."""
    ix = {k: n for n, k in enumerate(VEC)}

    def c(a, b):
        return float(C[ix[a], ix[b]])

    cxxxx, cyyyy, cxxyy, cxyxy = c("xx", "xx"), c("yy", "yy"), c("xx", "yy"), c("xy", "xy")
    B = (cxxxx + cyyyy + 2 * cxxyy) / 4
    G = (cxxxx + cyyyy - 2 * cxxyy + 4 * cxyxy) / 8
    iso = np.zeros_like(C)
    lam = B - G
    for a in range(2):
        for b in range(2):
            for cc in range(2):
                for d in range(2):
                    iso[2 * a + b, 2 * cc + d] = lam * (a == b) * (cc == d) + G * ((a == cc) * (b == d) + (a == d) * (b == cc))
    # compare on the symmetric subspace only
    P = np.zeros((4, 4))
    for a in range(2):
        for b in range(2):
            P[2 * a + b, 2 * a + b] += 0.5
            P[2 * a + b, 2 * b + a] += 0.5
    Cs = P @ C @ P
    aniso = float(np.linalg.norm(Cs - iso) / np.linalg.norm(Cs))
    return {
        "C11": 0.5 * (cxxxx + cyyyy), "C22": cyyyy, "C12": cxxyy, "C66": cxyxy,
        "Cxxxx": cxxxx, "Cyyyy": cyyyy, "Cxxxy": c("xx", "xy"), "Cyyxy": c("yy", "xy"),
        "B": B, "G": G, "lambda": lam,
        "anisotropy": aniso, "anisotropy_axes": (cxxxx - cyyyy) / (cxxxx + cyyyy),
        # C_abcd against C_bacd and C_abdc, each pair swapped alone: swapping both at once
        # (C_badc) would not see a Cosserat part s(δ_ac δ_bd − δ_ad δ_bc), which is even under it
        "minor_symmetry_defect": float(max(np.abs(C - C[[0, 2, 1, 3]]).max(),
                                           np.abs(C - C[:, [0, 2, 1, 3]]).max()) / np.abs(C).max()),
        "C_tensor": C.tolist(),
        "C_tensor_order": list(VEC),
    }


def couple_modulus(bb: linear.Network, solver: linear.StaticSolver, m_body: float = 1.0) -> dict:
    """Static α from a uniform body moment m per unit area (module doc) [K_N]."""
    M = bb.mass.sum()
    tau = m_body * bb.area * bb.mass / M
    f = np.zeros(3 * bb.n)
    f[2::3] = tau
    x, unb = solver.solve(f)
    th = x[2::3]
    mean_m = float(np.sum(bb.mass * th) / M)
    mean_I = float(np.sum(bb.inertia * th) / bb.inertia.sum())
    return {"alpha": m_body / (4 * mean_m), "alpha_inertia": m_body / (4 * mean_I),
            "moment_unbalanced_fraction": unb, "theta_mean": mean_m}


# the static α is flagged ill-posed when more than this fraction of the uniform body moment falls
# in the floppy modes (the static problem has no answer there), or when the NEAR_FLOPPY_MODES
# softest non-floppy modes carry more than this fraction of the mean rotation (α then hangs on
# a handful of modes, not on the backbone as a medium)
ILL_POSED_FLOPPY = 0.01
ILL_POSED_NEAR_FLOPPY = 0.5
NEAR_FLOPPY_MODES = 10


def static_alpha_conditioning(bb: linear.Network, K, null: np.ndarray, n_modes: int = NEAR_FLOPPY_MODES) -> dict:
    """How well the body-moment (static) α is posed on the backbone stiffness K.

    With the mass-proportional moment f = m A w (w_i = m_i/Σm on the rotation dofs) the
    static mean rotation is ⟨θ⟩ = w·K⁺f = m A Σ_k (w·φ_k)²/λ_k over the M-orthonormal modes
    φ_k of K φ = λ M φ off the null space: every mode adds a non-negative share, the softest
    the most. Returned: ``alpha_floppy_fraction`` (|f − f_projected|/|f|, the part of the
    moment that falls in the floppy modes and that no static rotation balances),
    ``alpha_near_floppy_share`` (the share of ⟨θ⟩ carried by the ``n_modes`` softest
    non-floppy modes, their ω = √λ [ω*] in ``alpha_near_floppy_omegas``),
    ``alpha_without_near_floppy`` (the α the moment gives with those modes left out [K_N],
    = α / (1 − share)) and ``alpha_ill_posed`` (floppy fraction above
    :data:`ILL_POSED_FLOPPY` or near-floppy share above :data:`ILL_POSED_NEAR_FLOPPY`)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    md = bb.mass_diag()
    ndof = K.shape[0]
    w = np.zeros(ndof)
    w[2::3] = bb.mass / bb.mass.sum()
    f = w.copy()  # the moment's load, up to the factor m A
    fp = f - (md[:, None] * null) @ (null.T @ f)
    floppy = float(np.linalg.norm(f - fp) / np.linalg.norm(f))
    s = 1.0 / np.sqrt(md)
    A = sp.diags(s) @ K @ sp.diags(s)
    n0 = null.shape[1]
    k = min(n0 + n_modes, ndof - 2)
    if ndof <= 900:
        import scipy.linalg as sla

        lam, V = sla.eigh(A.toarray())
    else:
        lmax = float(spl.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0])
        sigma = -1e-7 * lmax
        lu = spl.splu((A - sigma * sp.identity(ndof)).tocsc())
        op = spl.LinearOperator((ndof, ndof), matvec=lu.solve, dtype=float)
        lam, V = spl.eigsh(A, k=k, sigma=sigma, which="LM", OPinv=op, tol=1e-10)
        order = np.argsort(lam)
        lam, V = lam[order], V[:, order]
    Phi = V * s[:, None]  # M-orthonormal modes
    Phi = Phi - null @ (null.T @ (md[:, None] * Phi))  # off the null space
    norms = np.sqrt(np.einsum("ij,ij->j", Phi, md[:, None] * Phi))
    keep = norms > 0.5  # the null modes project to ~0
    lam, Phi = lam[keep][:n_modes], Phi[:, keep][:, :n_modes] / norms[keep][:n_modes]
    # the full static response, once: theta_mean per unit m A
    solver = linear.StaticSolver(K, md, null)
    x, _ = solver.solve(fp)
    theta = float(w @ x)
    part = float(np.sum((w @ Phi) * (Phi.T @ fp) / lam))
    share = part / theta if theta > 0 else float("nan")
    return {"alpha_floppy_fraction": floppy, "alpha_near_floppy_share": share,
            "alpha_near_floppy_modes": int(len(lam)),
            "alpha_near_floppy_omegas": [float(np.sqrt(max(x_, 0.0))) for x_ in lam],
            "alpha_without_near_floppy": (1.0 / (4 * (theta - part) * bb.area)) if theta > part else float("nan"),
            "alpha_ill_posed": bool(floppy > ILL_POSED_FLOPPY or not (share <= ILL_POSED_NEAR_FLOPPY)),
            "alpha_ill_posed_rule": (f"floppy fraction > {ILL_POSED_FLOPPY:g} or the {n_modes} softest non-floppy "
                                     f"modes carry > {ILL_POSED_NEAR_FLOPPY:g} of the mean rotation")}


def affine_couple_modulus(net: linear.Network) -> float:
    """α_aff = Σ_c K_t (R_i + R_j)²/(4A) [K_N] (uniform rotation, centres fixed)."""
    s = net.lever_i + net.lever_j
    return float(net.kt * np.sum(s * s) / (4 * net.area))


def spectrum_peak(t: np.ndarray, y: np.ndarray, omega_min: float = 0.2, pad: int = 16) -> float:
    """Angular frequency [1/t-unit] of the largest spectral peak of y(t) above ω_min
    (mean removed, Hann window, zero-padded FFT, parabolic interpolation in log amplitude)."""
    y = np.asarray(y, float) - np.mean(y)
    dt = float(t[1] - t[0])
    n = len(y)
    win = np.hanning(n)
    nf = int(2 ** np.ceil(np.log2(n * pad)))
    F = np.abs(np.fft.rfft(y * win, nf))
    w = 2 * np.pi * np.fft.rfftfreq(nf, dt)
    ok = np.where(w >= omega_min)[0]
    if len(ok) < 3:
        return float("nan")
    k = ok[np.argmax(F[ok])]
    if 0 < k < len(F) - 1 and F[k - 1] > 0 and F[k + 1] > 0:
        a, b, c = np.log(F[k - 1]), np.log(F[k]), np.log(F[k + 1])
        den = a - 2 * b + c
        off = 0.5 * (a - c) / den if den != 0 else 0.0
        return float(w[k] + off * (w[1] - w[0]))
    return float(w[k])


def free_rotation(bb: linear.Network, K, duration: float = 100.0, theta0: float = 1e-3,
                  safety: float = 0.25) -> dict:
    """ω0 from free linear oscillations starting from a uniform rotation (module doc)."""
    from . import waves

    md = bb.mass_diag()
    sysm = waves.LinearSystem(K, md)
    dt = safety * sysm.dt_stable
    nsteps = int(np.ceil(duration / dt))
    q = np.zeros(3 * bb.n)
    q[2::3] = theta0
    w = np.zeros(3 * bb.n)
    w[2::3] = bb.mass / bb.mass.sum()
    t, series = sysm.free_run(q, dt, nsteps, weights=w)
    om_discrete = spectrum_peak(t, series)
    om = float(2 / dt * np.sin(0.5 * om_discrete * dt))
    th0 = np.zeros(3 * bb.n)
    th0[2::3] = 1.0
    rq = float(th0 @ (K @ th0) / (th0 @ (md * th0)))
    return {"omega0": om, "omega_rms": float(np.sqrt(rq)), "omega0_duration": duration, "omega0_dt": dt,
            "theta_series": series, "time": t}


def compute_moduli(pk, geometric: bool = False, omega0_duration: float = 100.0, with_omega0: bool = True,
                   lever: str = "radius") -> dict:
    """All moduli of a packing (module doc). Returns a JSON-ready dict (units in ``units``)."""
    net = linear.network_from_packing(pk, lever=lever)
    rep, bb, K = linear.analyse_floppy(net, geometric)
    md = bb.mass_diag()
    solver = linear.StaticSolver(K, md, rep.null_vectors)
    C, unb_strain, _ = stiffness_tensor(bb, K, solver, geometric)
    out = tensor_summary(C)
    out["strain_unbalanced_fraction"] = unb_strain
    out.update(couple_modulus(bb, solver))
    out.update(static_alpha_conditioning(bb, K, rep.null_vectors))
    out["alpha_affine"] = affine_couple_modulus(bb)
    A = net.area
    rho = float(net.mass.sum() / A)
    J = float(net.inertia.sum() / A)
    J_bb = float(bb.inertia.sum() / A)
    out.update(rho=rho, J=J, Cp=float(np.sqrt(out["C11"] / rho)), Cs=float(np.sqrt(max(out["G"], 0) / rho)))
    out["omega0_from_alpha"] = float(np.sqrt(4 * out["alpha"] / J)) if out["alpha"] > 0 else float("nan")
    out["omega0_from_alpha_affine"] = float(np.sqrt(4 * out["alpha_affine"] / J))
    if with_omega0:
        fr = free_rotation(bb, K, duration=omega0_duration)
        out.update({k: v for k, v in fr.items() if k not in ("theta_series", "time")})
    out["n_rattlers"] = rep.info["n_rattlers"]
    out.update({k: v for k, v in rep.as_dict().items() if k != "n_rattlers"})
    out.update(n_grains=net.n, n_contacts=net.n_contacts, z=2 * net.n_contacts / net.n,
               z_backbone=2 * bb.n_contacts / bb.n, phi=float(np.pi * np.sum(net.radius**2) / A),
               pressure=float(pk.pressure), Kt_over_Kn=net.kt, geometric=bool(geometric),
               J_backbone=J_bb, area=A, lever=lever)
    out["units"] = dict(UNITS)
    return out


def _lowest_modes(pk, n_modes: int):
    """(network of the grains with a contact, eigenvalues ω² [ω*²], eigenvectors of
    M^-1/2 K M^-1/2) of the lowest ``n_modes`` non-zero modes and the zero modes below them
    (shift-invert just below 0), the scaling M^-1/2 and the expected number of zero modes
    (from the backbone analysis)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    net = linear.network_from_packing(pk)
    _, info = linear.backbone(net.n, net.ci, net.cj)
    deg = np.bincount(net.ci, minlength=net.n) + np.bincount(net.cj, minlength=net.n)
    net = net.subset(deg > 0)
    n_zero = int(info["expected_zero_modes"]) - 3 * int(info["n_rattlers"])
    K = linear.stiffness(net)
    md = net.mass_diag()
    s = 1.0 / np.sqrt(md)
    A = (sp.diags(s) @ K @ sp.diags(s)).tocsc()
    sig = -1e-6
    lu = spl.splu((A - sig * sp.identity(A.shape[0])).tocsc())
    op = spl.LinearOperator(A.shape, matvec=lu.solve, dtype=float)
    w, V = spl.eigsh(A, k=min(n_modes + max(n_zero, 0) + 8, A.shape[0] - 2), sigma=sig, OPinv=op)
    return net, w, V, s, n_zero


def long_wave_modes(pk, n_modes: int = 60, min_weight: float = 0.5) -> dict:
    """The longest waves of the periodic packing, for an independent check of C11 and G.

    The lowest ``n_modes`` non-zero eigenpairs of K φ = ω² M φ (shift-invert Lanczos) are
    projected on k_x = 2π/L_x: a mode whose mass-weighted u_y (u_x) Fourier amplitude at k_x
    carries more than ``min_weight`` of its norm (a plane wave carries 1/√2 ≈ 0.71) is a shear
    (compressional) wave along x. Rattlers (grains without a contact: rows of K that are
    exactly zero, decoupled from every wave) are left out, and as many more eigenpairs are
    asked for as the zero modes of the rest (dangling grains and chains: 2 + 3 n_removed −
    2 n_removed_contacts − 3 n_rattlers, see dem.linear.backbone), so that the ``n_modes``
    are above them (a packing with 10 % rattlers has hundreds of zero modes below its longest
    waves). Returns the first two of each, their phase velocities ω/k_x [d_max ω*] and k_x
    [1/d_max], ``n_zero`` (zero modes skipped), and for each polarization the centroid
    Σ W_k ω_k / (k_x Σ W_k) of the weights W_k = (Fourier amplitude)² over the modes found
    (``*_centroid_velocity`` [d_max ω*], captured weight ``*_weight``, ≈ 1 when the modes
    found hold the whole wave): the measure for a wave spread by disorder over many modes.
    """
    net, w, V, s, n_zero = _lowest_modes(pk, n_modes)
    kx = 2 * np.pi / net.lengths[0]
    # x − γ y: periodic under both cell vectors of a tilted cell (γ = xy/L_y, dem.neighbors)
    c = np.exp(1j * kx * (net.position[:, 0] - net.tilt / net.lengths[1] * net.position[:, 1]))
    m = net.mass
    shear, comp = [], []
    spec = {"x": [0.0, 0.0], "y": [0.0, 0.0]}  # Σ weight², Σ weight² ω
    for k in np.argsort(w):
        if w[k] <= 1e-8:
            continue
        phi = V[:, k] * s
        ux, uy = phi[0::3], phi[1::3]
        norm = np.sqrt(np.sum(m * (ux**2 + uy**2)) * m.sum())
        om = float(np.sqrt(w[k]))
        wx = abs(np.sum(m * ux * c)) / norm
        wy = abs(np.sum(m * uy * c)) / norm
        spec["x"][0] += wx**2
        spec["x"][1] += wx**2 * om
        spec["y"][0] += wy**2
        spec["y"][1] += wy**2 * om
        if wy > min_weight:
            shear.append(om)
        elif wx > min_weight:
            comp.append(om)
    # centroid of the spectral weight of the k_x wave over the modes found: where disorder
    # spreads a wave over many modes (none above min_weight), its mean frequency
    cen = {a: (spec[a][1] / spec[a][0] / kx if spec[a][0] > 0 else float("nan")) for a in "xy"}
    return {"kx": kx, "shear_omega": shear[:2], "compression_omega": comp[:2], "n_zero": int(np.sum(w <= 1e-8)),
            "shear_velocity": [o / kx for o in shear[:2]], "compression_velocity": [o / kx for o in comp[:2]],
            "shear_centroid_velocity": cen["y"], "compression_centroid_velocity": cen["x"],
            "shear_weight": spec["y"][0], "compression_weight": spec["x"][0]}


def christoffel_velocities(C, rho: float, n) -> tuple[np.ndarray, np.ndarray]:
    """Plane-wave velocities [d_max ω*] and polarizations of the static tensor ``C`` (4×4 over
    vec(E) = xx, xy, yx, yy, W = ½ E_ab C_abcd E_cd, E_ab = ∂u_a/∂x_b) along the unit vector
    ``n``: the Christoffel matrix Γ_ac = C_abcd n_b n_d, ρ c² its eigenvalues (ascending: the
    quasi-shear wave first), the columns of the second array their polarizations."""
    C = np.asarray(C, float).reshape(2, 2, 2, 2)
    n = np.asarray(n, float) / np.linalg.norm(n)
    gam = np.einsum("abcd,b,d->ac", C, n, n)
    gam = 0.5 * (gam + gam.T)
    lam, vec = np.linalg.eigh(gam)
    return np.sqrt(np.maximum(lam, 0.0) / rho), vec


def bloch_spectrum(pk, harmonics=((1, 0), (2, 0), (0, 1), (1, 1), (1, -1)), n_modes: int = 250,
                   moduli: dict | None = None) -> dict:
    """The long-wave spectrum of the periodic packing over several wavevectors, a check of the
    static moduli that disorder cannot fool by splitting one wave into several modes.

    The lowest ``n_modes`` non-zero eigenpairs of K φ = ω² M φ (shift-invert Lanczos; grains
    without a contact left out, as many more pairs asked for as the zero modes of the rest, as
    in :func:`long_wave_modes`) are projected on the plane waves e^{i k·r} p of each
    wavevector k = 2π (h/L_x, l/L_y) of ``harmonics`` and each polarization p of the static
    tensor along k (:func:`christoffel_velocities`: quasi-shear ``T``, quasi-longitudinal
    ``L``). The weight of mode n is W_n = |Σ_i m_i φ_n,i·p e^{i k·r_i}|² / Σ_i m_i (mass-normalized
    modes: Σ_n W_n = 1 over the complete set; ``weight`` is the part the modes found hold).
    For each (k, p): the spectral centroid Σ W_n ω_n / (|k| Σ W_n) and the weighted median
    frequency over |k| [d_max ω*] against the static velocity along k. A wrong modulus moves
    all of them together; disorder spreads each wave over modes on both sides of it.
    Returns ``waves`` (one dict per (k, p)) and, per polarization, the mean over k of the
    ratios centroid/static and median/static (``T_centroid_ratio``, ``T_median_ratio``, ...)
    and the smallest captured weight (``T_weight_min``, ...).
    """
    mod = moduli if moduli is not None else compute_moduli(pk, with_omega0=False)
    net, w, V, s, n_zero = _lowest_modes(pk, n_modes)
    keep = w > 1e-8
    om = np.sqrt(w[keep])
    order = np.argsort(om)
    om = om[order]
    phi = (V[:, keep] * s[:, None])[:, order]
    ux, uy = phi[0::3], phi[1::3]
    m = net.mass
    msum = float(m.sum())
    L = np.asarray(net.lengths, float)
    rho = float(mod["rho"])
    waves = []
    for h, l in harmonics:
        # the reciprocal vector (h, l) of the cell (L_x, 0), (xy, L_y): k·a_1 = 2πh, k·a_2 = 2πl
        k = 2 * np.pi * np.array([h / L[0], (l - h * net.tilt / L[0]) / L[1]])
        kn = float(np.linalg.norm(k))
        c_static, pol = christoffel_velocities(mod["C_tensor"], rho, k)
        ph = np.exp(1j * (net.position @ k))
        for j, name in enumerate("TL"):
            p = pol[:, j]
            amp = (m * ph) @ (ux * p[0] + uy * p[1])
            W = np.abs(amp) ** 2 / msum
            tot = float(W.sum())
            cen = float((W * om).sum() / tot / kn) if tot > 0 else float("nan")
            cum = np.cumsum(W)
            med = float(om[np.searchsorted(cum, 0.5 * tot)] / kn) if tot > 0 else float("nan")
            waves.append({"harmonic": [int(h), int(l)], "k": kn, "polarization": name,
                          "direction": (k / kn).tolist(), "static_velocity": float(c_static[j]),
                          "centroid_velocity": cen, "median_velocity": med, "weight": tot,
                          "omega_max_found": float(om[-1])})
    out = {"waves": waves, "n_modes": int(len(om)), "n_zero": int(np.sum(~keep))}
    for name in "TL":
        ws = [x for x in waves if x["polarization"] == name]
        out[f"{name}_centroid_ratio"] = float(np.mean([x["centroid_velocity"] / x["static_velocity"] for x in ws]))
        out[f"{name}_median_ratio"] = float(np.mean([x["median_velocity"] / x["static_velocity"] for x in ws]))
        out[f"{name}_weight_min"] = float(min(x["weight"] for x in ws))
    return out
