"""Contact law and size distribution parameters (validated dataclasses).

Units: lengths d_max, masses m (mass of a d_max disk), forces F0, stiffnesses F0/d_max.
Internally the engine integrates in the time unit tau = sqrt(m d_max / F0); the public API
(dem.integrate, the packing file) uses t0 = 1/omega* = sqrt(m/K_n) = tau / sqrt(K_n).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from powderwaves.errors import InputError


@dataclass
class ContactParams:
    """The contact law (seed §2.1; Gilabert, Roux & Castellanos PRE 75 011303, 2007).

    Kn [F0/d_max]   normal stiffness, N_e = Kn h for overlap h > 0
    Kt [F0/d_max]   tangential stiffness of the incremental spring (T = Kt xi)
    mu [1]          Coulomb coefficient, |T| <= mu N_e (on the elastic part, as in the seed)
    F0 [F0]         adhesion: N = Kn h - F0 while in contact
    D0 [d_max]      attraction range: for -D0 <= h < 0 the attraction decays linearly,
                    N = -F0 (1 + h/D0); a contact is created at touching (h >= 0) and broken
                    when the gap exceeds D0 (h < -D0). D0 = 0: broken as soon as h < 0, the
                    tensile strength is F0.
    damping [1]     viscous normal damping as a fraction of the critical damping of the pair,
                    2 sqrt(m_ij Kn) with m_ij = m_i m_j/(m_i+m_j) (assembly only; 0 for waves)
    damping_t [1]   same for the tangential direction (2 sqrt(m_ij Kt)); default 0
    Kr [F0 d_max]   rolling stiffness (rolling resistance, off when 0)
    mu_r [d_max]    rolling threshold |M| <= mu_r N_e
    """

    Kn: float = 1e5
    Kt: float = 1e5
    mu: float = 0.3
    F0: float = 1.0
    D0: float = 0.0
    damping: float = 0.0
    damping_t: float = 0.0
    Kr: float = 0.0
    mu_r: float = 0.0

    def __post_init__(self):
        for name in ("Kn", "Kt"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive stiffness, got {getattr(self, name)!r}")
            setattr(self, name, v)
        for name in ("mu", "F0", "D0", "damping", "damping_t", "Kr", "mu_r"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be a non-negative number, got {getattr(self, name)!r}")
            setattr(self, name, v)

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict | None) -> "ContactParams":
        d = dict(d or {})
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})


@dataclass
class SizeParams:
    """Disk diameters uniform by number in [d_min, d_max] (d_max = 1 is the length unit)."""

    d_min: float = 0.5
    d_max: float = 1.0

    def __post_init__(self):
        for name in ("d_min", "d_max"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive size, got {getattr(self, name)!r}")
            setattr(self, name, v)
        if self.d_min > self.d_max:
            raise InputError(f"d_min ({self.d_min}) must not exceed d_max ({self.d_max})")

    def sample(self, n: int, rng) -> "np.ndarray":  # noqa: F821
        """Radii of n disks [d_max], diameters uniform by number in [d_min, d_max]."""
        return 0.5 * rng.uniform(self.d_min, self.d_max, size=n)


def mass_of_radius(radius):
    """m = (4/π) π R² = 4 R² [m]: 2D density 4/π, so a d_max disk has mass 1."""
    return 4.0 * radius * radius


def inertia_of_radius(radius):
    """I = m R² / 2 [m d_max²]."""
    return 0.5 * mass_of_radius(radius) * radius * radius


DT_SAFETY = 0.2


def default_dt_tau(m_min: float, Kn: float, safety: float = DT_SAFETY) -> float:
    """Time step in tau = sqrt(m d_max/F0) units: safety × sqrt(m_min / Kn).

    With safety 0.2 the fastest pair oscillation of the smallest grain (a rotational mode,
    ω² ≈ 2 z K/m for z ≈ 4 contacts) is sampled with ω dt ≲ 0.8 < 2 (Verlet stability);
    energy is conserved to ~1e-5 relative over 1e4 steps (tests/test_dem_integrate.py).
    """
    return safety * math.sqrt(m_min / Kn)
