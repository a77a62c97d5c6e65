"""The Cosserat fit on dispersions that the continuum did not make: the exact Bloch branches
of a square lattice of disks, whose long-wave limit is known by hand.

The lattice: disks of mass m, radius R, inertia I = m R²/2 on a square lattice of spacing
a = 2R (touching), waves along a lattice axis. Each contact has a normal spring k_n, a
tangential spring k_t (on the relative displacement of the contact points) and a rolling spring
k_r (on the relative rotation). Per cell, with Bloch amplitudes (U_x, U_y, Θ) e^{i(kna − ωt)}:

* L: only the horizontal normal springs act: m ω² = 4 k_n sin²(ka/2);
* T and R: the horizontal contact slides by δ_h = (e^{ika} − 1) U_y − R (1 + e^{ika}) Θ, the
  vertical one (same phase above and below) by δ_v = 2RΘ, the horizontal rolling spring turns
  by (e^{ika} − 1) Θ, so the energy per cell k_t(|δ_h|² + |δ_v|²)/2 + k_r |e^{ika} − 1|²|Θ|²/2
  gives the Hermitian stiffness
  D = [[4k_t sin²(ka/2), 2i k_t R sin ka], [c.c., 4k_t R² cos²(ka/2) + 4k_t R² + 4k_r sin²(ka/2)]]
  against the mass diag(m, I).

Long waves (δ_h → a(∂u_y − θ), per area a²): the energy density k_t[(∂u_y − θ)² + θ²]/2 is the
reduced medium's [G (∂u_y)² + α(∂u_y − 2θ)²]/2 with G = α = k_t/2, and the rolling term
cancels the rotational gradient term −k_t R² (ka)² of the tangential springs when k_r = k_t R²:
then γ = 0, and the lattice's long-wave limit is C11 = k_n, G = α = k_t/2, ρ = m/a², J = I/a²,
β = γ = 0, ω0² = 4α/J = 2k_t a²/I (exact at k = 0). The branches differ from the medium's at
O((ka)²) (the lattice's dispersion), so a fit converges to that limit as the largest k fitted
shrinks, and a fit of the whole Brillouin zone is detected as a wrong model by its χ².
"""
import math

import numpy as np
import pytest

from compare.fit import CosseratFit, model_branches

KN, KT, M, A = 1.0, 0.5, 1.0, 1.0
R = A / 2
I_DISK = M * R**2 / 2
KR = KT * R**2  # cancels the rotational gradient term: γ = 0 (module doc)
LIMIT = dict(C11=KN, G=KT / 2, alpha=KT / 2, rho=M / A**2, J=I_DISK / A**2, beta=0.0, gamma=0.0)


def lattice_branches(k):
    """Exact Bloch branches (L, lower T, upper R) of the lattice (module doc) [ω*]."""
    k = np.asarray(k, float)
    wl = 2 * math.sqrt(KN / M) * np.abs(np.sin(k * A / 2))
    D = np.zeros((k.size, 2, 2), complex)
    D[:, 0, 0] = 4 * KT * np.sin(k * A / 2) ** 2
    D[:, 0, 1] = 2j * KT * R * np.sin(k * A)
    D[:, 1, 0] = np.conj(D[:, 0, 1])
    D[:, 1, 1] = 4 * KT * R**2 * np.cos(k * A / 2) ** 2 + 4 * KT * R**2 + 4 * KR * np.sin(k * A / 2) ** 2
    s = np.array([1 / math.sqrt(M), 1 / math.sqrt(I_DISK)])
    w2 = np.linalg.eigvalsh(D * s[None, :, None] * s[None, None, :])
    w = np.sqrt(np.maximum(w2, 0.0))
    return {"L": wl, "T": w[:, 0], "R": w[:, 1]}


def dispersion(k, rel_noise=0.0, rng=None):
    """The lattice's branches as a ``compare dispersion`` dict; noise N(0, (rel_noise ω)²) is
    added and reported as the width (the fit's σ)."""
    b = lattice_branches(k)
    d = {"k": np.asarray(k, float).tolist()}
    for key, w in b.items():
        sig = rel_noise * w
        noise = rng.normal(0.0, 1.0, w.size) * sig if rng is not None else 0.0
        d[key] = {"omega": (w + noise).tolist(), "width": sig.tolist()}
    return d


def moduli():
    # the lattice's static moduli; the α given here is only a starting point (replaced by the
    # R branch's lowest point)
    return {"C11": LIMIT["C11"], "G": LIMIT["G"], "rho": LIMIT["rho"], "J": LIMIT["J"], "alpha": 0.1}


def test_the_lattice_long_wave_limit_is_the_reduced_medium():
    # the hand derivation (module doc) against the medium's own branches: they agree to
    # O((ka)²) for L and T (the lattice's sin(ka/2)), to O((ka)⁴) for R (γ = 0), and exactly
    # at k = 0 for the optical cut-off
    def med(k):
        return model_branches(LIMIT["C11"], LIMIT["G"], LIMIT["alpha"], LIMIT["rho"], LIMIT["J"], 0.0, 0.0,
                              np.asarray(k, float))

    names = {"L": "L", "T": "T_acoustic", "R": "T_optical"}
    for k in (0.02, 0.04):
        lat, m = lattice_branches([k, 2 * k]), med([k, 2 * k])
        for key, order in (("L", 2), ("T", 2), ("R", 4)):
            dev = np.abs(m[names[key]] / lat[key] - 1)
            assert dev[0] < 0.1 * k**order, (key, k, dev)
            assert dev[1] / dev[0] == pytest.approx(2.0**order, rel=0.02), (key, k, dev)
    assert lattice_branches([0.0])["R"][0] == pytest.approx(math.sqrt(4 * LIMIT["alpha"] / LIMIT["J"]), rel=1e-12)


def test_fit_converges_to_the_lattice_long_wave_limit():
    # noise-free lattice data on the optical branch up to kmax: α enters the branch through its
    # curvature α k²/ρ, the lattice departs from the medium at O(k⁴), so the fitted α and J
    # are off by O(kmax²) (measured −2.69 % at kmax = 0.3, −0.67 % at 0.15), and ω0 = √(4α/J),
    # the exact cut-off, is fitted to 4e-6 at kmax = 0.3
    errs = []
    for kmax in (0.3, 0.15):
        k = np.linspace(kmax / 20, kmax, 20)
        fit = CosseratFit(free=("alpha", "J"), branches=("R",), n_boot=0, floor=1e-5).compute(dispersion(k), moduli())
        errs.append((fit.params["alpha"] / LIMIT["alpha"] - 1, fit.params["J"] / LIMIT["J"] - 1))
        assert fit.alphas["omega0_fitted"] == pytest.approx(math.sqrt(4 * LIMIT["alpha"] / LIMIT["J"]), rel=2e-5)
    (ea1, ej1), (ea2, ej2) = errs
    assert abs(ea1) < 0.04 and abs(ej1) < 0.04, errs
    assert ea1 / ea2 == pytest.approx(4.0, rel=0.05) and ej1 / ej2 == pytest.approx(4.0, rel=0.05), errs


def test_noisy_lattice_fit_recovers_the_limit_within_its_stated_stderr():
    # 0.03 % noise on the optical branch below ka = 0.3: the noise-driven standard error of α
    # (~14 %) is several times the lattice's own O(k²) offset (2.7 %, above), so for each of
    # 8 noise draws the truth lies within 3 stated standard errors, and the normalized errors z
    # of α have a mean square near 1 (χ²(8)/8: 95 % within 0.27–1.94; measured 1.24, largest
    # |z| 2.07, stderr 11–18 % of α, ω0 within 3e-4)
    k = np.linspace(0.015, 0.3, 20)
    z2 = []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        fit = CosseratFit(free=("alpha", "J"), branches=("R",), n_boot=0, floor=0.0).compute(
            dispersion(k, 3e-4, rng), moduli())
        for p in ("alpha", "J"):
            z = (fit.params[p] - LIMIT[p]) / fit.stderr[p]
            assert abs(z) < 3, (seed, p, fit.params[p], fit.stderr[p])
        z2.append(((fit.params["alpha"] - LIMIT["alpha"]) / fit.stderr["alpha"]) ** 2)
        assert fit.stderr["alpha"] < 0.3 * LIMIT["alpha"]  # informative
        # the cut-off ω0 is fixed far better than α or J apart (they trade along α/J = const)
        assert fit.alphas["omega0_fitted"] == pytest.approx(math.sqrt(4 * LIMIT["alpha"] / LIMIT["J"]), rel=1e-3)
        assert 0.3 < fit.chi2_red < 2.0
    assert 0.27 < np.mean(z2) < 1.94, z2


def test_the_whole_zone_of_a_lattice_is_not_a_continuum():
    # the same lattice over its whole Brillouin zone (L at ka = π is 36 % below the continuum):
    # with 1 % noise the fit's χ²_red is far above 1 (measured 214), while its long-wave part
    # fits at χ²_red ≈ 1
    rng = np.random.default_rng(4)
    k = np.linspace(0.05, math.pi, 30)
    fit = CosseratFit(free=("alpha", "J"), n_boot=0).compute(dispersion(k, 1e-2, rng), moduli())
    assert fit.chi2_red > 50
    k = np.linspace(0.015, 0.3, 20)
    fit = CosseratFit(free=("alpha", "J"), branches=("L", "R"), n_boot=0).compute(dispersion(k, 1e-2, rng), moduli())
    assert fit.chi2_red < 2
