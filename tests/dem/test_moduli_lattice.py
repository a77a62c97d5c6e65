r"""A perfect cohesive triangular lattice, imported through ``dem import`` from a LAMMPS data
file written here, has exact linear moduli. Derivation (2D, force per length, d = 2R = 1 the
disk diameter, a = d − F0/K_n the zero-load spacing, so every contact carries N = K_n h − F0 = 0
and T = 0; 6 contacts per grain, 3 bond directions n_k at 0°, 60°, 120°, area per grain
A_s = (√3/2) a²):

* **Strain.** Under a uniform symmetric strain ε with u_i = ε·r_i and θ_i = θ, every contact has
  δ_n = a n·ε·n and δ_t = a t·ε·n − 2Rθ. The lattice is centro-symmetric: the bonds n and −n of
  a grain give equal δ's with opposite n, t, so their forces cancel — force balance holds for any
  θ. The torque on a grain is R K_t Σ_6 δ_t = R K_t (a Σ_6 t⊗n : ε − 12 R θ), and Σ_6 t⊗n =
  3(e_y⊗e_x − e_x⊗e_y) is antisymmetric, so torque balance gives θ = 0: the affine field is the
  equilibrium (K is PSD, so it is the minimum). With the 3-direction identities
  Σ_3 n_a n_b n_c n_d = (3/8)(δ_ab δ_cd + δ_ac δ_bd + δ_ad δ_bc) and Σ_3 n_b n_d = (3/2) δ_bd:
  Σ_3 (n·ε·n)² = (3/8)((tr ε)² + 2 ε:ε), Σ_3 (t·ε·n)² = (3/4) ε:ε − (3/8)(tr ε)², and
  W = (a²/2A_s)[K_n Σ_3 (n·ε·n)² + K_t Σ_3 (t·ε·n)²] = (λ/2)(tr ε)² + μ ε:ε with

      λ = (√3/4)(K_n − K_t),  μ = G = (√3/4)(K_n + K_t),  C11 = λ + 2μ = (√3/4)(3K_n + K_t),

  independent of a (for K_t = 0: C11 = 3√3/4 K_n, the central-spring result); B = λ + μ =
  (√3/2) K_n; the lattice is isotropic (C_xxxx = C_yyyy, C_xxxy = 0).
* **Couple modulus.** Under a uniform body moment with u = 0, θ_i = θ: every contact has
  δ_n = 0, δ_t = −2Rθ; the bonds n, −n again cancel in force, so u = 0 is the equilibrium and
  the response is affine: α = α_affine. W per grain = 3·½K_t(2Rθ)² = 2α A_s θ², so
  α = 3 K_t d²/(4 A_s) = (√3/2) K_t (d/a)².
* **ω0.** Uniform rotation is then an exact eigenmode (u stays 0): I θ̈ = −R Σ_6 K_t 2R θ =
  −12 K_t R² θ, I = m R²/2, m = 4R² = 1, so ω0² = 24 K_t/m (√24 ω* = 4.899 ω* for K_t = K_n);
  the same as 4α/J with J = I/A_s, up to the (d/a)² = 1 + 2e-5 factor.
* ρ = m/A_s = 2/(√3 a²): C_p = √(C11/ρ), C_s = √(G/ρ) (= √1.5 and √0.75 d_max ω* for K_t = K_n).
"""
import json
import subprocess
import sys

import numpy as np
import pytest

KN = 1e5


def _write_lattice_data(path, nx, ny, a, d=1.0):
    """nx × ny triangular lattice; an odd ny closes only in a tilted cell, a_2 = (a/2, L_y)
    (the 'xy xz yz' line of a LAMMPS triclinic box)."""
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x = a * (i + 0.5 * (j % 2)) + 0.3
    y = a * np.sqrt(3) / 2 * j + 0.2
    Lx, Ly = float(nx * a), float(ny * a * np.sqrt(3) / 2)
    tilt = [f"{0.5 * a!r} 0.0 0.0 xy xz yz"] if ny % 2 else []
    lines = ["triangular lattice (test)", "", f"{nx * ny} atoms", "1 atom types", "",
             f"0.0 {Lx!r} xlo xhi", f"0.0 {Ly!r} ylo yhi", "-0.5 0.5 zlo zhi", *tilt, "", "Atoms # sphere", ""]
    for k, (xx, yy) in enumerate(zip(x.ravel().tolist(), y.ravel().tolist())):
        lines.append(f"{k + 1} 1 {d!r} {4 / np.pi!r} {xx!r} {yy!r} 0.0")
    path.write_text("\n".join(lines) + "\n")


def _dem(*args):
    r = subprocess.run([sys.executable, "-m", "dem", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("kt,ny", [(1.0, 8), (0.5, 8), (1.0, 9)])
def test_triangular_lattice_exact_moduli(tmp_path, kt, ny):
    """ny = 9: the same lattice in a tilted periodic cell (its contacts across the y boundary
    close only through the tilt); its moduli are the lattice's, exactly."""
    F0 = 1.0
    a = 1.0 - F0 / KN
    data = tmp_path / "tri.data"
    _write_lattice_data(data, 12, ny, a)
    h5 = tmp_path / "tri.h5"
    _dem("import", data, "--format", "lammps-data", "--out", h5, "--Kn", KN, "--Kt", kt * KN)
    out = json.loads(_dem("moduli", h5, "--json", "--omega0-duration", 60).strip().splitlines()[-1])
    s3 = np.sqrt(3)
    n = 12 * ny
    assert out["n_grains"] == n and out["n_contacts"] == 3 * n
    assert out["n_rattlers"] == 0 and out["n_floppy_backbone"] == 0
    lam, mu = s3 / 4 * (1 - kt), s3 / 4 * (1 + kt)
    assert out["C11"] == pytest.approx(lam + 2 * mu, rel=1e-9)
    assert out["C22"] == pytest.approx(lam + 2 * mu, rel=1e-9)
    assert out["C12"] == pytest.approx(lam, abs=1e-9)
    assert out["G"] == pytest.approx(mu, rel=1e-9)
    assert out["C66"] == pytest.approx(mu, rel=1e-9)
    assert out["B"] == pytest.approx(s3 / 2, rel=1e-9)
    assert out["anisotropy"] < 1e-9 and abs(out["Cxxxy"]) < 1e-9
    alpha = s3 / 2 * kt / a**2
    assert out["alpha"] == pytest.approx(alpha, rel=1e-9)
    assert out["alpha_affine"] == pytest.approx(alpha, rel=1e-12)
    rho = 2 / (s3 * a * a)
    assert out["rho"] == pytest.approx(rho, rel=1e-12)
    assert out["J"] == pytest.approx(rho / 8, rel=1e-12)
    assert out["omega0"] == pytest.approx(np.sqrt(24 * kt), rel=1e-5)
    assert out["omega0_from_alpha"] == pytest.approx(np.sqrt(24 * kt) / a**0, rel=1e-4)
    assert out["Cp"] == pytest.approx(np.sqrt((lam + 2 * mu) / rho), rel=1e-9)
    assert out["Cs"] == pytest.approx(np.sqrt(mu / rho), rel=1e-9)
    assert set(out["units"]) >= {"moduli", "omega", "velocity"}


def test_bloch_spectrum_triangular_lattice(lattice):
    """On the perfect lattice every plane wave is a Bloch eigenmode (or a pair of degenerate
    ones): the weighted median and centroid frequencies of each (k, polarization) are that
    mode, the weight is (almost) all in it, and its velocity is the static Christoffel velocity
    up to the lattice dispersion, below it by less than (k a)²/12 (a nearest-neighbour chain:
    ω = (2c/a) sin(ka/2), relative drop (ka)²/24). The wavevectors 2π/L_x, 4π/L_x, 2π/L_y and
    the diagonals; the static velocities are √(C11/ρ) = √1.5 and √(G/ρ) = √0.75 d_max ω* in
    every direction (the lattice is isotropic)."""
    from dem.moduli import bloch_spectrum

    pk = lattice(24, 14)
    a = 1.0 - 1.0 / KN
    b = bloch_spectrum(pk, n_modes=60)
    assert len(b["waves"]) == 10
    for w in b["waves"]:
        static = np.sqrt(1.5 if w["polarization"] == "L" else 0.75)
        assert w["static_velocity"] == pytest.approx(static, rel=1e-4)
        assert w["weight"] > 0.98
        assert w["median_velocity"] == pytest.approx(w["centroid_velocity"], rel=1e-6)
        drop = 1 - w["median_velocity"] / w["static_velocity"]
        assert 0 <= drop < (w["k"] * a) ** 2 / 12, w
