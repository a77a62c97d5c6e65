"""The reduced units of the project: one spelling of each unit for files, records and JSON.

Every public quantity of ``dem``, ``cosserat`` and ``compare`` is in these units:

* length: d_max, the largest grain diameter;
* mass: m, the mass of a disk of diameter d_max (2D density 4/π, so a disk of diameter d
  has mass d²);
* force: F0, the contact adhesion force;
* stiffness: K_N, the normal contact stiffness (F0/d_max). 2D moduli and stresses are
  forces per length and are quoted in K_N;
* frequency: ω* = √(K_N/m); time: t0 = 1/ω*; velocity: d_max ω*;
* energy: K_N d_max² (= m ω*² d_max²);
* densities per area: ρ in m/d_max², the rotational inertia density J in m
  (m d_max² per d_max²).

The constants below are the strings written into the ``unit`` attributes of HDF5 datasets
and the ``units`` entries of JSON outputs; :data:`DEFINITIONS` says what each symbol means.
"""
from __future__ import annotations

LENGTH = "d_max"
MASS = "m"
FORCE = "F0"
MODULUS = "K_N"
OMEGA = "omega*"
TIME = "t0"
VELOCITY = "d_max omega*"
ENERGY = "K_N d_max^2"
DENSITY = "m/d_max^2"
INERTIA_DENSITY = "m"
ANGLE = "rad"
WAVENUMBER = "1/d_max"
AREA = "d_max^2"
DIMENSIONLESS = "1"

DEFINITIONS = {
    LENGTH: "largest grain diameter (unit of length)",
    MASS: "mass of a disk of diameter d_max, 2D density 4/pi (unit of mass)",
    FORCE: "contact adhesion force (unit of force)",
    MODULUS: "normal contact stiffness; 2D moduli are forces per length in K_N",
    OMEGA: "sqrt(K_N/m) (unit of frequency)",
    TIME: "1/omega* (unit of time)",
    VELOCITY: "unit of velocity",
    ENERGY: "= m omega*^2 d_max^2 (unit of energy)",
    DENSITY: "areal mass density",
    ANGLE: "rotation angle",
}


def describe(symbol: str) -> str:
    """``symbol`` with its definition, e.g. ``"omega* (sqrt(K_N/m) (unit of frequency))"``."""
    d = DEFINITIONS.get(symbol)
    return f"{symbol} ({d})" if d else symbol


# The ``units`` tables of the project's outputs (key → unit symbol).

WAVES = {
    "x": LENGTH,
    "time": TIME,
    "ux": LENGTH,
    "uy": LENGTH,
    "theta": ANGLE,
    "theta_rms": ANGLE,
    "kinetic": ENERGY,
    "elastic": ENERGY,
    "total": ENERGY,
    "omega": OMEGA,
    "amplitude": LENGTH,
    "velocity": VELOCITY,
}
"""The waves HDF5 file (:mod:`powderwaves.wavefile`) and the JSON of the wave commands."""

MODULI = {
    "moduli": MODULUS,
    "C11": MODULUS,
    "C22": MODULUS,
    "C12": MODULUS,
    "G": MODULUS,
    "B": MODULUS,
    "alpha": MODULUS,
    "alpha_affine": MODULUS,
    "omega": OMEGA,
    "omega0": OMEGA,
    "rho": DENSITY,
    "J": INERTIA_DENSITY,
    "velocity": VELOCITY,
    "Cp": VELOCITY,
    "Cs": VELOCITY,
    "time": TIME,
    "L_x": LENGTH,
    "L_y": LENGTH,
    "area": AREA,
    "phi": DIMENSIONLESS,
    "pressure": "P* = P d_max/F0",
}
"""The moduli of a packing (``dem moduli``) and the moduli record (:mod:`powderwaves.moduli`)."""

MATERIAL = {
    "C11": MODULUS,
    "G": MODULUS,
    "alpha": MODULUS,
    "beta": MODULUS,
    "gamma": "K_N d_max^2",
    "rho": DENSITY,
    "J": INERTIA_DENSITY,
    "omega0": OMEGA,
    "Cp": VELOCITY,
    "Cs": VELOCITY,
}
"""The reduced Cosserat material (:mod:`cosserat.material`)."""

DISPERSION = {"k": WAVENUMBER, "omega": OMEGA, "velocity": VELOCITY, "decay_length": LENGTH}
"""The JSON of ``cosserat dispersion``."""

OBSERVABLES = {"omega": OMEGA, "velocity": VELOCITY, "time": TIME, "width": LENGTH}
"""The JSON of :func:`powderwaves.observables.summarize`."""

DEM_WAVES = {"omega": OMEGA, "velocity": VELOCITY, "time": TIME, "amplitude": LENGTH}
"""The JSON of ``dem waves``."""
