"""Wave observables shared by the DEM and the continuum (seed Figs. 3-15).

A leaf module: numpy only. Each function takes the slice-averaged arrays of a
:class:`powderwaves.wavefile.WaveRun` (or the run itself) and returns plain numbers/arrays.

Definitions (all documented so DEM and continuum are measured identically):

* **Arrival time** of the displacement at a slice: first time at which the
  |displacement component along the drive| exceeds ``rel`` × drive amplitude
  (default rel = 0.01). Slices never reached get NaN.
* **Time-of-flight velocity** [d_max ω*]: least-squares slope of slice position
  against arrival time, over reached slices at least ``skip`` d_max from the driven
  wall (seed Fig. 14) whose arrival precedes the far wall's reflection
  (:func:`before_reflection`: a slice near the fixed far wall, where the incident pulse and
  its inverted reflection cancel, may reach the threshold only much later, or never, and
  would then time the reflection, not the pulse).
* **Energy arrival** at a slice: first time its energy (kinetic + elastic) exceeds
  ``rel_energy`` × the largest slice energy seen anywhere in the run; the
  **energy velocity** is the slope of position against that time (seed Fig. 15).
  Energy that stays near the wall reaches no far slice above the threshold, so the
  velocity comes out small (or NaN where fewer than 3 slices are reached).
* **Energy fraction near the wall**: energy in slices whose centre lies within
  ``width`` (default 10 d_max) of the driven wall over the total slice energy
  (seed Fig. 13).
* **Energy drift**: (max − min)/mean of the total energy after the drive has
  ended (t > 2π/ω); zero for an exactly conservative integrator.
* **Coherent / incoherent rotation**: rms over slices of the slice-mean rotation,
  and rms of the within-slice spread (``theta_rms``) where recorded.
* **First-signal velocity** (:func:`first_signal_velocity`, added for the seed's Fig. 14
  remark "register the first signal arriving"): as the time of flight, but a slice's arrival
  is the first time |u| exceeds ``rel`` × that slice's own largest |u| over the run, so a
  strongly attenuated high-frequency signal is still timed by its first arrival.
"""
from __future__ import annotations

import numpy as np

from . import units


def drive_component(run) -> np.ndarray:
    """Displacement component along the drive: u_x for P, u_y for S (n_t, n_slices) [d_max]."""
    return run.ux if run.polarization.upper() == "P" else run.uy


def arrival_times(time, signal, threshold) -> np.ndarray:
    """First time at which |signal[:, s]| > threshold, for each slice s (NaN if never)."""
    time = np.asarray(time, float)
    a = np.abs(np.asarray(signal, float)) > threshold
    hit = a.any(axis=0)
    first = np.argmax(a, axis=0)
    out = np.full(a.shape[1], np.nan)
    out[hit] = time[first[hit]]
    return out


def slope_fit(t, x, min_points: int = 3) -> float:
    """Slope dx/dt of a least-squares line through finite (t, x) points (NaN if too few)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    ok = np.isfinite(t) & np.isfinite(x)
    if ok.sum() < min_points or np.ptp(t[ok]) <= 0:
        return float("nan")
    p = np.polyfit(t[ok], x[ok], 1)
    return float(p[0])


def _distance(run) -> np.ndarray:
    return np.asarray(run.x, float) - float(run.wall_x)


def _window(run, skip: float, x_max: float | None):
    d = _distance(run)
    sel = d >= skip
    if x_max is not None:
        sel &= d <= x_max
    return sel


def before_reflection(run, ta, front_rel: float = 0.01) -> np.ndarray:
    """Slices whose arrival time ``ta`` [t0] comes before the far wall's reflection can reach them.

    The front (the first time |u along the drive| exceeds ``front_rel`` × the drive amplitude,
    t_f) reaches the slice nearest the far wall at t_f(L) (the farthest slice centre within the
    run's free ``length`` of the driven wall); its reflection comes back to a
    slice at x no earlier than t_f(L) + (t_f(L) − t_f(x)) = 2 t_f(L) − t_f(x), the front taking
    the same time back as out. A slice is kept when ``ta`` ≤ 2 t_f(L) − t_f(x), or when the
    front never reached the far slice (no reflection in the record). Model-free: the DEM and
    every continuum are cut by their own front."""
    ta = np.asarray(ta, float)
    tf = arrival_times(run.time, drive_component(run), front_rel * abs(run.amplitude))
    d = _distance(run)
    length = float(getattr(run, "length", float("nan")))
    inside = d <= length if np.isfinite(length) and np.any(d <= length) else np.ones(d.shape, bool)
    far = int(np.flatnonzero(inside)[np.argmax(d[inside])])
    if not np.isfinite(tf[far]):
        return np.ones(ta.shape, bool)
    with np.errstate(invalid="ignore"):
        return ~(ta > 2.0 * tf[far] - tf)


def tof_velocity(run, rel: float = 0.01, skip: float = 5.0, x_max: float | None = None,
                 reflection_cut: bool = True) -> float:
    """Time-of-flight velocity of the displacement arrival at ``rel`` of the amplitude
    [d_max ω*], over the slices from ``skip`` [d_max] (to ``x_max``) and, with
    ``reflection_cut``, whose arrival precedes the far wall's reflection
    (:func:`before_reflection`)."""
    ta = arrival_times(run.time, drive_component(run), rel * abs(run.amplitude))
    sel = _window(run, skip, x_max)
    if reflection_cut:
        sel &= before_reflection(run, ta)
    return slope_fit(ta[sel], _distance(run)[sel])


def first_signal_velocity(run, rel: float = 0.01, skip: float = 5.0, x_max: float | None = None,
                          floor: float = 1e-9) -> float:
    """Slope [d_max ω*] of distance against the first time each slice's |u along the drive|
    exceeds ``rel`` × its own maximum (slices whose maximum is below ``floor`` × the drive
    amplitude count as not reached)."""
    u = np.abs(np.asarray(drive_component(run), float))
    peak = u.max(axis=0) if u.size else np.zeros(len(run.x))
    reached = peak > floor * abs(run.amplitude)
    a = u > rel * peak[None, :]
    first = np.argmax(a, axis=0)
    ta = np.where(reached & a.any(axis=0), np.asarray(run.time, float)[first], np.nan)
    sel = _window(run, skip, x_max)
    return slope_fit(ta[sel], _distance(run)[sel])


def energy_arrival_times(run, rel_energy: float = 0.01) -> np.ndarray:
    """First time each slice's energy exceeds rel_energy × the run's largest slice energy [t0]."""
    e = run.energy
    return arrival_times(run.time, e, rel_energy * float(np.max(e)) if e.size else 0.0)


def energy_velocity(run, rel_energy: float = 0.01, skip: float = 5.0, x_max: float | None = None) -> float:
    """Velocity of the energy front [d_max ω*] (NaN when the energy stays at the wall)."""
    ta = energy_arrival_times(run, rel_energy)
    sel = _window(run, skip, x_max)
    return slope_fit(ta[sel], _distance(run)[sel])


def energy_fraction_near_wall(run, width: float = 10.0) -> np.ndarray:
    """Fraction of the slice energy within ``width`` [d_max] of the driven wall, against time."""
    e = run.energy
    near = _distance(run) < width
    tot = e.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = e[:, near].sum(axis=1) / tot
    return np.where(tot > 0, frac, np.nan)


def energy_drift(run) -> float:
    """Relative spread (max − min)/mean of the total energy after the drive ended."""
    t = np.asarray(run.time, float)
    E = np.asarray(run.total_energy, float)
    after = t > run.drive_duration * (1 + 1e-9)
    if after.sum() < 2:
        return float("nan")
    Ea = E[after]
    m = float(np.mean(Ea))
    return float((Ea.max() - Ea.min()) / m) if m > 0 else float("nan")


def rotation_parts(run) -> tuple[np.ndarray, np.ndarray | None]:
    """(coherent, incoherent) rotation amplitude against time [rad]:
    rms over slices of the slice-mean θ, and rms over slices of the within-slice spread."""
    coh = np.sqrt(np.mean(np.asarray(run.theta, float) ** 2, axis=1))
    inc = None
    if run.theta_rms is not None:
        inc = np.sqrt(np.mean(np.asarray(run.theta_rms, float) ** 2, axis=1))
    return coh, inc


def summarize(run, width: float = 10.0, rel: float = 0.01, rel_energy: float = 0.01, skip: float = 5.0) -> dict:
    """The per-frequency JSON entry shared by ``dem waves`` and ``cosserat waves``."""
    frac = energy_fraction_near_wall(run, width)
    return {
        "polarization": run.polarization,
        "omega": float(run.omega),
        "tof_velocity": tof_velocity(run, rel=rel, skip=skip),
        "energy_velocity": energy_velocity(run, rel_energy=rel_energy, skip=skip),
        "energy_fraction_near_wall": {
            "width": width,
            "time": np.asarray(run.time, float).tolist(),
            "fraction": frac.tolist(),
        },
        "energy_drift": energy_drift(run),
        "units": units.OBSERVABLES,
    }
