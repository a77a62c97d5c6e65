"""The wall drive of the seed's wave experiment (seed §2.3), defined once for both models.

The driven wall is displaced by

    u(t) = A sin(ωt)   for 0 ≤ t < n·2π/ω,   u(t) = 0 otherwise,

with n = ``cycles`` = 1 for the seed's one-period drive: the wall returns to its rest
position at t = 2π/ω and stays there. A [d_max], ω [ω*], t [t0]. The velocity and the
acceleration below are the derivatives on the same half-open support, so the wall's
velocity jumps from Aω to 0 at the end of the drive (the instant t = n·2π/ω itself counts as
"after": u there is A sin(2πn) = 0 up to round-off either way).

The functions are scalar and use only ``math``, so the DEM's Numba kernels compile them
(``numba.njit(drive.sine_drive)``) and call the same definition as the continuum
(:class:`cosserat.timestep.Drive`, which multiplies it by an optional smooth envelope).
"""
from __future__ import annotations

import math


def duration(omega: float, cycles: float = 1.0) -> float:
    """Length of the drive, n·2π/ω [t0]."""
    return cycles * (2.0 * math.pi / omega)


# How long a wall-driven run lasts after its drive ends, as a fraction of one drive period:
# long enough that the energy left after the drive (and its drift) is recorded for every ω.
AFTER_DRIVE = 0.25


def run_length(free_length: float, velocity: float, omega: float, cycles: float = 1.0) -> float:
    """How long a wall-driven run lasts [t0], one rule for the DEM and every continuum:
    ``max(L_free / C, (cycles + AFTER_DRIVE) · 2π/ω)``.

    ``free_length`` [d_max] is the distance from the driven wall's face to the fixed wall's;
    ``velocity`` [d_max ω*] is the static velocity of the driven polarization (C_p for a P
    drive, C_s for an S drive: a transverse run timed by C_p would stop when its front has
    crossed only C_s/C_p of the sample). The run ends when that front has crossed the free
    length, and no earlier than :data:`AFTER_DRIVE` of a period after the drive ends."""
    if not (free_length > 0 and velocity > 0 and omega > 0 and cycles > 0):
        from .errors import InputError

        raise InputError(f"run length needs a positive free length, velocity, omega and cycles, got "
                         f"{free_length!r}, {velocity!r}, {omega!r}, {cycles!r}")
    return max(free_length / velocity, (cycles + AFTER_DRIVE) * (2.0 * math.pi / omega))


def driven_velocity(polarization: str, cp: float, cs: float) -> float:
    """The static velocity that times a ``polarization`` drive: C_p for P, C_s for S [d_max ω*]."""
    pol = str(polarization).upper()
    if pol not in ("P", "S"):
        from .errors import InputError

        raise InputError(f"polarization must be P or S, got {polarization!r}")
    return float(cp if pol == "P" else cs)


def sine_drive(t: float, amplitude: float, omega: float, cycles: float = 1.0) -> float:
    """Wall displacement u(t) [d_max] (module doc)."""
    if 0.0 <= t < cycles * (2.0 * math.pi / omega):
        return amplitude * math.sin(omega * t)
    return 0.0


def sine_drive_velocity(t: float, amplitude: float, omega: float, cycles: float = 1.0) -> float:
    """Wall velocity du/dt [d_max ω*] on the support of :func:`sine_drive`, 0 outside."""
    if 0.0 <= t < cycles * (2.0 * math.pi / omega):
        return amplitude * omega * math.cos(omega * t)
    return 0.0


def sine_drive_acceleration(t: float, amplitude: float, omega: float, cycles: float = 1.0) -> float:
    """Wall acceleration d²u/dt² [d_max ω*²] on the support of :func:`sine_drive`, 0 outside
    (the impulses of the velocity jumps at both ends are not included)."""
    if 0.0 <= t < cycles * (2.0 * math.pi / omega):
        return -amplitude * omega * omega * math.sin(omega * t)
    return 0.0
