"""The isotropic 2D reduced Cosserat medium: parameters, positive definiteness, units.

Theory
------
Fields: displacement u = (u_x, u_y) [d_max] and rotation θ [rad] of the grains. With
ε_s the symmetric strain, curl u = ∂x u_y − ∂y u_x and ψ = θ − ½ curl u the rotation of
the grains relative to the local rotation of the background, the energy per unit area
[K_N d_max⁻¹ · d_max² / d_max² → K_N] is::

    W = (λ/2)(tr ε)² + μ ε_s:ε_s + 2α ψ² + β tr(ε) ψ + (γ/2)|∇θ|²

with λ = C11 − 2μ. The first two terms are classical isotropic elasticity, 2αψ² is the
reduced-Cosserat rotational spring (α: Cosserat couple modulus), β tr(ε) ψ an optional
volumetric–rotational coupling (2D analogue of Grekova's coupling, MMS 21(1), 2016) and
γ/2 |∇θ|² an optional couple-stress energy (full Cosserat medium; γ = 0 is the
*reduced* medium). Equations of motion: ρ ü = div σ, J θ̈ = −∂W/∂θ + div(γ∇θ), with the
stress σ = ∂W/∂(∇u) (not symmetric when ψ ≠ 0).

Uniform body moment. In a fixed periodic cell ∇u ≡ 0, so ψ = θ and the static balance
of a uniform body moment m [K_N] is 0 = −∂W/∂θ + m = −4αθ + m, i.e. **m = 4α⟨θ⟩**.
Free uniform rotation: J θ̈ = −4αθ, i.e. **ω0² = 4α/J**.

Positive definiteness (2D). Write ε_s = (tr ε / 2) I + dev ε. Then
(λ/2)(tr ε)² + μ ε_s:ε_s = (K/2)(tr ε)² + μ dev ε:dev ε with the 2D bulk modulus
K = λ + μ = C11 − μ. The volumetric–rotational part (K/2) t² + β t ψ + 2α ψ² is positive
definite iff K > 0, α > 0 and 4αK > β². Hence W > 0 for every non-zero (ε_s, ψ) iff
**μ > 0, C11 > μ, α > 0, β² < 4α(C11 − μ)**, and γ ≥ 0 (γ > 0 adds H¹ energy of θ).

Classical limit. For ω ≪ ω0 (equivalently J → 0 at fixed α, or α → ∞) the rotation
follows the background, ψ → 0 (with β = 0), and the medium is classical elasticity
with C_p = √(C11/ρ), C_s = √(μ/ρ). For α → 0 the rotation decouples from u: u obeys
classical elasticity at every frequency and θ is a zero-frequency (γ = 0) mode.

Units (reduced): lengths d_max, mass m (mass of a d_max disk), so 2D moduli are in
K_N (force per length), ρ in m/d_max², J in m (mass·d_max²/area), frequencies in
ω* = √(K_N/m): C/ρ is in (d_max ω*)² and 4α/J in ω*².
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, replace

from powderwaves import units
from powderwaves.errors import InputError

UNITS = units.MATERIAL


@dataclass(frozen=True)
class Material:
    """Reduced Cosserat material (isotropic, 2D).

    C11: longitudinal modulus λ + 2μ [K_N]; G: shear modulus μ [K_N]; alpha: Cosserat
    couple modulus α [K_N]; rho: areal mass density [m/d_max²]; J: areal rotational
    inertia density [m]; beta: volumetric–rotational coupling β [K_N]; gamma:
    couple-stress modulus γ [K_N d_max²] (0 = reduced medium).
    """

    C11: float
    G: float
    alpha: float
    rho: float
    J: float
    beta: float = 0.0
    gamma: float = 0.0

    # ---- derived quantities -------------------------------------------------
    @property
    def mu(self) -> float:
        """Shear modulus μ = G [K_N]."""
        return self.G

    @property
    def lam(self) -> float:
        """Lamé λ = C11 − 2μ [K_N]."""
        return self.C11 - 2 * self.G

    @property
    def bulk(self) -> float:
        """2D bulk modulus K = λ + μ = C11 − μ [K_N]."""
        return self.C11 - self.G

    @property
    def Cp(self) -> float:
        """Classical longitudinal velocity √(C11/ρ) [d_max ω*]."""
        return math.sqrt(self.C11 / self.rho)

    @property
    def Cs(self) -> float:
        """Classical shear velocity √(μ/ρ) [d_max ω*]."""
        return math.sqrt(self.G / self.rho)

    @property
    def omega0(self) -> float:
        """Cut-off (free rotation) frequency √(4α/J) [ω*]."""
        return math.sqrt(4 * self.alpha / self.J)

    @property
    def band_gap(self) -> tuple[float, float]:
        """Transverse band gap (ω0 √(μ/(μ+α)), ω0) [ω*] of the reduced medium (β = γ = 0).

        With γ > 0 or β ≠ 0 use :func:`cosserat.dispersion.band_gap` (numerical)."""
        w0 = self.omega0
        return (w0 * math.sqrt(self.G / (self.G + self.alpha)), w0)

    @property
    def front_speed(self) -> float:
        """Largest characteristic speed of the hyperbolic system [d_max ω*]
        (the speed of a discontinuity; max of √(C11/ρ), √((μ+α)/ρ), √(γ/J) for β = 0)."""
        import numpy as np

        K2 = np.array([[self.C11, -self.beta / 2], [-self.beta / 2, self.G + self.alpha]]) / self.rho
        c2 = float(np.max(np.linalg.eigvalsh(K2)))
        return math.sqrt(max(c2, self.gamma / self.J))

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(omega0=self.omega0, Cp=self.Cp, Cs=self.Cs, band_gap=list(self.band_gap))
        return d

    def with_(self, **kw) -> "Material":
        return replace(self, **kw)

    # ---- validation -----------------------------------------------------------
    def validate(self) -> "Material":
        """Raise :class:`InputError` (one line) unless the energy is positive definite."""
        for name in ("C11", "G", "alpha", "rho", "J", "beta", "gamma"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{name} must be a finite number, got {v!r}")
        if self.rho <= 0:
            raise InputError(f"rho must be positive (areal density in m/d_max^2), got {self.rho!r}")
        if self.J <= 0:
            raise InputError(f"J must be positive (rotational inertia density in m), got {self.J!r}")
        if self.G <= 0:
            raise InputError(f"G (shear modulus mu) must be positive, got {self.G!r}")
        if self.C11 <= self.G:
            raise InputError(
                f"C11 = {self.C11!r} must exceed G = {self.G!r} (2D bulk modulus C11 - G > 0)"
            )
        if self.alpha <= 0:
            raise InputError(f"energy not positive definite: alpha must be positive, got {self.alpha!r}")
        if self.beta**2 >= 4 * self.alpha * self.bulk:
            raise InputError(
                f"energy not positive definite: beta^2 = {self.beta**2:.4g} must be below "
                f"4 alpha (C11 - G) = {4 * self.alpha * self.bulk:.4g}"
            )
        if self.gamma < 0:
            raise InputError(f"gamma (couple-stress modulus) must be non-negative, got {self.gamma!r}")
        return self


def make_material(C11, G, alpha, rho, J, beta=0.0, gamma=0.0) -> Material:
    """Build and validate a :class:`Material` (one-line InputError on bad values)."""
    try:
        vals = [float(v) for v in (C11, G, alpha, rho, J, beta, gamma)]
    except (TypeError, ValueError):
        raise InputError(f"material parameters must be numbers, got {(C11, G, alpha, rho, J, beta, gamma)!r}")
    return Material(*vals).validate()


def material_from_record(src, where: str = "moduli", **overrides) -> Material:
    """Material from a moduli source: a :class:`powderwaves.moduli.ModuliRecord`, or the plain
    JSON object of ``dem moduli --json`` (keys ``C11``, ``G`` (or ``mu``), ``alpha``, ``rho``,
    ``J``; optional ``beta``, ``gamma``; a nested ``{"moduli": {...}}`` is accepted).
    ``overrides`` that are not None replace the source's values."""
    from powderwaves.moduli import ModuliRecord

    if isinstance(src, ModuliRecord):
        d = {"C11": src.C11, "G": src.G, "alpha": src.alpha, "rho": src.rho, "J": src.J}
    else:
        d = src
        if "moduli" in d and isinstance(d["moduli"], dict):
            d = {**d, **d["moduli"]}
    vals = {}
    for key in ("C11", "G", "alpha", "rho", "J"):
        if overrides.get(key) is not None:
            vals[key] = overrides[key]
        elif key in d and d[key] is not None:
            vals[key] = d[key]
        elif key == "G" and d.get("mu") is not None:
            vals[key] = d["mu"]
        else:
            raise InputError(f"{where}: moduli JSON lacks {key!r}")
    for key in ("beta", "gamma"):
        v = overrides.get(key)
        vals[key] = v if v is not None else d.get(key, 0.0) or 0.0
    return make_material(**vals)


def material_from_moduli(path: str | os.PathLike, **overrides) -> Material:
    """Material from a moduli file: a moduli record (``dem moduli --out``) or the JSON line of
    ``dem moduli --json`` (:func:`powderwaves.moduli.read_moduli`); see :func:`material_from_record`."""
    from powderwaves.moduli import read_moduli

    return material_from_record(read_moduli(path), os.fspath(path), **overrides)


# ---- the seed's sample and grain population -------------------------------------------
def grain_moments(dmin: float = 0.5, dmax: float = 1.0) -> dict:
    """Moments of a number-uniform distribution of diameters on [dmin, dmax] [d_max^n].

    Returns ⟨d²⟩ and ⟨d⁴⟩ (for the mean grain area π⟨d²⟩/4 and the inertia of a disk
    of mass d² (disk density 4/π): I = m d²/8 = d⁴/8)."""
    def mom(n):
        return (dmax ** (n + 1) - dmin ** (n + 1)) / ((n + 1) * (dmax - dmin)) if dmax > dmin else dmax**n

    return {"d2": mom(2), "d4": mom(4)}


def seed_density(phi: float = 0.80, dmin: float = 0.5, dmax: float = 1.0) -> tuple[float, float]:
    """(ρ [m/d_max²], J [m]) of a packing of disks at solid fraction Φ.

    ρ = Φ·4/π (disks of density 4/π). J = (number density)·⟨I⟩ = ρ⟨d⁴⟩/(8⟨d²⟩), i.e.
    ρ × the mass-weighted ⟨R²⟩/2. For Φ = 0.8, d ∈ [0.5, 1]: ρ = 1.0186, J = 0.0846."""
    m = grain_moments(dmin, dmax)
    rho = phi * 4 / math.pi
    J = rho * m["d4"] / (8 * m["d2"])
    return rho, J


def seed_sample_size(n_grains: int = 6300, phi: float = 0.80, aspect: float = 2.0,
                     dmin: float = 0.5, dmax: float = 1.0) -> tuple[float, float]:
    """(length L_x, height L_y) [d_max] of a rectangular sample of ``n_grains`` disks at
    solid fraction Φ with L_x/L_y = ``aspect`` (seed: 6300 grains, Φ ≈ 0.8, aspect ≈ 2).

    Area A = N π⟨d²⟩/(4Φ) with ⟨d²⟩ = 0.75² + 0.25²/3 for d ∈ [0.5, 1]; L_x = √(aspect·A).
    Seed values: A = 3608 d_max², L_x = 84.9, L_y = 42.5."""
    m = grain_moments(dmin, dmax)
    area = n_grains * math.pi * m["d2"] / (4 * phi)
    Lx = math.sqrt(aspect * area)
    return Lx, Lx / aspect


def seed_material(**kw) -> Material:
    """The seed's measured moduli (C11 = 0.46, μ = 0.16, α = 0.158 K_N) with ρ, J of
    :func:`seed_density` at Φ = 0.8 — a typical DEM-like material for examples and tests."""
    rho, J = seed_density()
    vals = dict(C11=0.46, G=0.16, alpha=0.158, rho=rho, J=J)
    vals.update(kw)
    return make_material(**vals)


def fitted_material(fit) -> Material:
    """The medium of a fit of the Cosserat continuum to a DEM dispersion (``compare fit``):
    a Material as it is, an object with a ``material`` attribute (a ``compare.fit.CosseratFit``),
    a fit.json path (its last line a JSON object with a ``material`` table) or such a dict
    (``C11``, ``G``, ``alpha``, ``rho``, ``J`` and optional ``beta``, ``gamma``; units as
    :class:`Material`'s). InputError naming what is missing or wrong."""
    if isinstance(fit, Material):
        return fit
    if hasattr(fit, "material"):
        return fit.material
    if isinstance(fit, (str, os.PathLike)):
        import json

        path = os.fspath(fit)
        if not os.path.exists(path):
            raise InputError(f"fit file not found: {path}")
        with open(path) as f:
            text = f.read()
        try:
            d = json.loads(text.strip().splitlines()[-1])
        except (ValueError, IndexError):
            raise InputError(f"{path}: not a fit JSON (compare fit's fit.json)")
        fit = d
    if isinstance(fit, dict):
        m = fit.get("material", fit)
        try:
            return make_material(**{q: m[q] for q in ("C11", "G", "alpha", "rho", "J")},
                                 beta=m.get("beta", 0.0) or 0.0, gamma=m.get("gamma", 0.0) or 0.0)
        except KeyError as e:
            raise InputError(f"fit lacks the material parameter {e}")
    raise InputError(f"fit must be a fit.json path, a CosseratFit or a Material, got {type(fit).__name__}")
