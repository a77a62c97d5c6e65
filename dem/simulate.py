"""The Python API of the engine: run the nonlinear dynamics from a packing, evaluate its forces.

Units of the packing file: d_max, m, F0, t0 = 1/ω* = sqrt(m/K_n).

``run(pk, n_steps, dt=None, damping=0.0, fixed_cell=True, pressure=None, record_every=0,
callback=None, threads=None, drag=0.0) -> RunResult``
    Integrate the full nonlinear contact law (history included) from the state of the
    Packing ``pk`` (not modified) for ``n_steps`` steps of ``dt`` [t0] (default
    dem.state.default_dt: 0.2 sqrt(m_min/m) t0 = 0.1 t0 for d_min = 0.5). ``damping``
    is the normal viscous damping as a fraction of the critical damping of each pair (0: the
    undamped dynamics, energy conserved). ``fixed_cell`` keeps L_x, L_y fixed; otherwise
    the barostat drives them to the isotropic pressure ``pressure`` [P* = P d_max/F0].
    Every ``record_every`` steps (0: never) the time [t0], kinetic and elastic energies
    [F0 d_max] and the pressure [F0/d_max] are recorded, and ``callback(sim)`` is called with
    the live :class:`dem.state.Sim` (``sim.pos``, ``sim.theta``, ``sim.velocity_t0()``, ...).
    Returns ``RunResult(packing, record)`` where ``packing`` is the final state (resumable).

``evaluate(pk) -> Forces``: net forces [F0] (N, 2), torques [F0 d_max] (N,), the stress
tensor [F0/d_max] (2, 2), pressure P* and the per-contact table, for the state of ``pk``
with its history frozen (no damping).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dem.state import Sim


@dataclass
class RunResult:
    packing: object
    record: dict = field(default_factory=dict)


def run(pk, n_steps, dt=None, damping=0.0, fixed_cell=True, pressure=None, record_every=0, callback=None,
        threads=None, drag=0.0):
    """See the module docstring. Returns RunResult(packing, record)."""
    if threads is not None:
        import numba

        numba.set_num_threads(int(threads))
    sim = Sim.from_packing(pk, damping=damping)
    if dt is not None:
        sim.dt = float(dt)
    sim.drag = float(drag)
    if fixed_cell:
        sim.set_barostat(None)
    else:
        sim.set_barostat(pk.pressure_target if pressure is None else pressure)
    rec = {"time": [], "kinetic": [], "elastic": [], "pressure": [], "steps": []}

    def _record():
        rec["time"].append(sim.time)
        rec["steps"].append(sim.steps)
        rec["kinetic"].append(sim.kinetic_energy())
        rec["elastic"].append(sim.elastic_energy())
        rec["pressure"].append(sim.pressure())
        if callback is not None:
            callback(sim)

    if record_every and record_every > 0:
        _record()
        done = 0
        while done < n_steps:
            m = min(record_every, n_steps - done)
            sim.step(m)
            done += m
            _record()
    else:
        sim.step(int(n_steps))
    return RunResult(sim.to_packing(), {k: np.asarray(v) for k, v in rec.items()})


@dataclass
class Forces:
    force: np.ndarray  # (N, 2) [F0]
    torque: np.ndarray  # (N,) [F0 d_max]
    stress: np.ndarray  # (2, 2) [F0/d_max], compression positive
    pressure: float  # P* = tr(σ)/2 [F0/d_max]
    contacts: dict  # i, j, normal, overlap, normal_force, tangential_force


def evaluate(pk) -> Forces:
    """Forces, torques and stress of the state of ``pk`` (history frozen, no damping)."""
    sim = Sim.from_packing(pk, damping=0.0)
    sim.compute_forces(update=False)
    Kn = sim.params.Kn
    s = sim.stress * Kn
    st = np.array([[s[0], s[2]], [s[3], s[1]]])
    return Forces(sim.force * Kn, sim.torque * Kn, st, 0.5 * (s[0] + s[1]), sim.contact_arrays())
