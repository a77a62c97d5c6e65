"""Assembly of cohesive packings (seed §2.2; Gilabert, Roux & Castellanos, PRE 75 011303, 2007).

The protocol, its parameters in dem.params.AssemblyParams, in three stages:

1. Gas (dem.gas): N disks placed at random without overlap at solid fraction ``phi_gas``,
   random velocities of rms ``v0``.
2. Ballistic aggregation in the fixed cell (dem.clusters), dissipative sticky collisions,
   until all grains form one static cluster; time step ``dt_safety`` × sqrt(m_min/K_n).
3. Quasistatic isotropic compression through the ladder of P* = ``pressures`` (with
   ``preconsolidation``: on to P*_max and back through ``unloading`` to the last P*;
   ``AssemblyParams.ladder``), each rung's equilibrium kept (dem.ladder); time step ``dt_safety_compress`` ×
   sqrt(m_min/K_n).

Why these choices: docs/dem-packing.md, "Assembly".

:func:`assemble` runs them in order: :func:`start` (or :func:`from_checkpoint`), :func:`run_stage`
for the aggregation, then for the ladder, :func:`finish`. Each is callable on its own, on an
:class:`Assembly` (the live state and the stage's bookkeeping).

Checkpoints (dem.io.write_checkpoint): every ``checkpoint_steps`` steps (and at every stage
change) the state is written to ``<out>.ckpt.h5``; a checkpoint is always preceded by a
neighbour-list rebuild, also when no file is written, so that a resumed run follows the
uninterrupted trajectory bitwise.
"""
from __future__ import annotations

import json
import math
import os
import time as _time
from dataclasses import asdict, dataclass, field

import numpy as np

from powderwaves.errors import InputError
from dem import clusters
from dem import ladder as ladder_stage
from dem.contact import CN, CT, MU
from dem.gas import make_gas
from dem.integrate import FIRE_LOCAL, FIRE_NETWORK_DRAG
from dem.io import checkpoint_path, read_checkpoint, write_checkpoint
from dem.params import AssemblyParams, ContactParams, SizeParams
from dem.state import Sim


@dataclass
class Assembly:
    """A running assembly: parameters, the live state ``sim`` and the bookkeeping of its stage
    (everything a checkpoint keeps, so that a resumed run continues bitwise)."""

    ap: AssemblyParams
    cp: ContactParams
    sp: SizeParams
    sim: Sim
    config: dict  # the resolved configuration (JSON-ready), kept in every state written
    ckpt: str | None = None  # checkpoint path (None: no files)
    stage: str = "aggregate"  # "aggregate", "ladder", "done"
    rung: int = 0
    stage_steps: int = 0
    settling: bool = False  # aggregation: one cluster reached, drag_settle on
    mass_factor: float = 1.0  # ladder: barostat cell mass factor of the rung (x4 per Nyquist flip)
    relaxing: bool = False  # ladder: relaxation damping on
    relax_at: int | None = None  # ladder: step of the rung at the last switch to relaxation
    shear_at: int | None = None  # ladder (cell_shear or cell_shape = "release"): step of the last rung at which the cell was released
    mu_at: int | None = None  # ladder (mu_compress): step of the top rung at which the contact law's mu was restored
    creep: dict = field(default_factory=ladder_stage.creep_state)
    history: list = field(default_factory=list)  # one entry per finished stage / rung
    agg: dict = field(default_factory=dict)  # aggregation bookkeeping (ke0, flights, ...)
    ladder: list = field(default_factory=list)  # the equilibrium Packing of each finished rung
    gs: dict | None = None  # adaptive barostat: secant stiffness state (dem.ladder.initial_gain_state)
    seconds_before: float = 0.0  # wall time of the runs before a resume [s]
    t_start: float = field(default_factory=_time.perf_counter)

    def install(self) -> None:
        """Time step, damping, drag and barostat of the current stage and rung."""
        ap, sim = self.ap, self.sim
        sim.dt = (ap.dt_safety if self.stage == "aggregate" else ap.dt_safety_compress) * math.sqrt(
            float(sim.mass.min()))
        if self.stage == "aggregate":
            sim.par[CN] = ap.damping_agg
            sim.par[CT] = ap.damping_t_agg
            sim.drag = ap.drag_settle if self.settling else ap.drag_agg
            sim.set_barostat(None)
            sim.set_fire(False)
            sim.par[MU] = self.cp.mu
            sim.fire[FIRE_LOCAL] = 0.0
            sim.fire[FIRE_NETWORK_DRAG] = 0.0
        else:
            sim.par[CN] = ap.damping_relax if self.relaxing else ap.damping
            sim.par[CT] = ap.damping_t
            sim.par[MU] = ladder_stage.friction_now(self)
            sim.drag = ap.drag_relax if self.relaxing else ap.drag
            sim.fire[FIRE_NETWORK_DRAG] = 0.0
            if ap.drag_spares_free:
                sim.drag, sim.fire[FIRE_NETWORK_DRAG] = 0.0, sim.drag
            e = sim.edot.copy()
            sim.set_barostat(ap.ladder[self.rung], cell_mass=ap.cell_mass * self.mass_factor,
                             damping_rate=ap.cell_damping, inertial_number=ap.inertial_number,
                             keep_aspect=ladder_stage.aspect_held(self), shear=ladder_stage.shear_on(self),
                             tilt_max=ap.shear_max * float(sim.L[1]))
            sim.edot[:] = e
            sim.set_fire(ap.fire, ap.fire_alpha0, ap.fire_f_alpha, ap.fire_n_min)
            sim.fire[FIRE_LOCAL] = ap.local_damping

    def seconds(self) -> float:
        return self.seconds_before + _time.perf_counter() - self.t_start

    def checkpoint(self) -> None:
        """Rebuild the list (always, so that a resumed run is bitwise the same) and, with a
        checkpoint path, write the state and the bookkeeping."""
        self.sim.rebuild()
        if self.ckpt is None:
            return
        pk = self.sim.to_packing(seed=self.ap.seed, config=self.config)
        pk.pressure_target = self.ap.ladder[self.rung] if self.stage == "ladder" else float("nan")
        info = {"stage": self.stage, "rung": self.rung, "stage_steps": self.stage_steps, "gain_state": self.gs,
                "config": self.config, "seconds": self.seconds(), "settling": self.settling,
                "history": self.history, "agg": self.agg, "mass_factor": self.mass_factor,
                "relaxing": self.relaxing, "relax_at": self.relax_at, "creep": self.creep, "shear_at": self.shear_at, "mu_at": self.mu_at,
                "fire": self.sim.fire.tolist()}
        write_checkpoint(self.ckpt, pk, self.ladder, info)

    def next_stage(self) -> None:
        """From the aggregation to the first rung of the ladder (checkpointed)."""
        self.stage, self.rung, self.stage_steps = "ladder", 0, 0
        self.install()
        ladder_stage.update_gain(self)
        self.checkpoint()


def _config(ap, cp, sp) -> dict:
    return json.loads(json.dumps({"assembly": asdict(ap), "contact": cp.as_dict(), "sizes": asdict(sp)},
                                 default=str))


def _begin(a: Assembly) -> Assembly:
    """What every start and resume does: the stage's engine settings, ke0, the gain state."""
    a.install()
    if "ke0" not in a.agg:
        a.agg["ke0"] = a.sim.kinetic_energy() / len(a.sim.radius)
    if a.gs is None:
        a.gs = ladder_stage.initial_gain_state(a)
    if a.stage == "ladder" and a.ap.barostat == "adaptive":
        ladder_stage.set_gain(a)
    return a


def start(ap: AssemblyParams, cp: ContactParams | None = None, sp: SizeParams | None = None,
          out=None) -> Assembly:
    """A new assembly: the gas (stage 1) of ``ap.seed``, ready for the aggregation. ``out``: the
    packing path whose checkpoint ``<out>.ckpt.h5`` is written (None: no files)."""
    cp = cp or ContactParams()
    sp = sp or SizeParams()
    gas = make_gas(ap, sp, cp, np.random.default_rng(ap.seed))
    return _begin(Assembly(ap, cp, sp, Sim.from_packing(gas), _config(ap, cp, sp),
                           checkpoint_path(out) if out is not None else None))


def from_checkpoint(ap: AssemblyParams, cp: ContactParams | None = None, sp: SizeParams | None = None,
           out=None) -> Assembly:
    """The assembly of the checkpoint of ``out``, as it was written (InputError when there is
    none or it was written with another configuration)."""
    cp = cp or ContactParams()
    sp = sp or SizeParams()
    ckpt = checkpoint_path(out) if out is not None else None
    if ckpt is None or not os.path.exists(ckpt):
        raise InputError(f"--resume: no checkpoint {ckpt}")
    pk, rungs, info = read_checkpoint(ckpt)
    config = _config(ap, cp, sp)
    if info.get("config") != config:
        raise InputError(f"{ckpt}: checkpoint was written with a different configuration")
    a = Assembly(ap, cp, sp, Sim.from_packing(pk), config, ckpt, stage=info["stage"], rung=info["rung"],
                 stage_steps=info["stage_steps"], settling=bool(info.get("settling", False)),
                 mass_factor=float(info.get("mass_factor", 1.0)), relaxing=bool(info.get("relaxing", False)),
                 relax_at=info.get("relax_at"), shear_at=info.get("shear_at"), mu_at=info.get("mu_at"), creep=dict(info.get("creep", ladder_stage.creep_state())),
                 history=list(info.get("history", [])), agg=dict(info.get("agg", {})), ladder=rungs,
                 gs=info.get("gain_state"), seconds_before=info.get("seconds", 0.0))
    _begin(a)
    if "fire" in info:  # the FIRE rule's running state, as it was (install only sets its parameters)
        a.sim.fire[:] = info["fire"]
    return a


STAGES = {"aggregate": (lambda a: a.sim.step(a.ap.check_every), clusters.aggregation_check),
          "ladder": (ladder_stage.advance, ladder_stage.rung_check)}


def run_stage(a: Assembly, progress=None, log=None, stop_after_steps=None) -> bool:
    """Run the current stage of ``a`` to its end: check intervals of ``check_every`` steps, each
    followed by the stage's check; a regular checkpoint every ``checkpoint_steps`` steps.
    ``stop_after_steps``: return False right after the first regular checkpoint at or beyond
    that many steps (a simulated interruption, for tests of resume); else True."""
    stage = a.stage
    advance, check = STAGES[stage]
    while a.stage == stage:
        advance(a)
        a.stage_steps += a.ap.check_every
        if check(a, progress, log):
            continue  # the stage or rung changed, and was checkpointed
        if a.stage_steps % a.ap.checkpoint_steps == 0:
            a.checkpoint()
            if stop_after_steps is not None and a.sim.steps >= stop_after_steps:
                return False
    return True


def finish(a: Assembly, keep_checkpoint: bool = False):
    """(final Packing, ladder list, info dict) of a finished assembly; removes its checkpoint
    unless ``keep_checkpoint`` (a caller that still has to write the final file keeps it until
    that file is safely written, so an interruption in between loses nothing)."""
    info = {"gain_state": a.gs, "history": a.history, "steps": a.sim.steps, "seconds": a.seconds(),
            "rebuilds": a.sim.rebuilds}
    if not keep_checkpoint and a.ckpt is not None and os.path.exists(a.ckpt):
        os.remove(a.ckpt)
    return a.ladder[-1], a.ladder, info


def assemble(ap: AssemblyParams, cp: ContactParams | None = None, sp: SizeParams | None = None, out=None,
             resume=False, progress=None, log=None, stop_after_steps=None, keep_checkpoint=False):
    """Run the whole assembly; returns (final Packing, ladder list, info dict).

    ``out``: the packing path, used for the checkpoint ``<out>.ckpt.h5`` (None: no files).
    ``resume``: continue from that checkpoint. ``stop_after_steps``: stop (after writing a
    checkpoint) once this many steps are done, for tests of resume; returns None then.
    ``keep_checkpoint``: leave the checkpoint for the caller to remove (see :func:`finish`).
    """
    a = from_checkpoint(ap, cp, sp, out) if resume else start(ap, cp, sp, out)
    while a.stage != "done":
        if not run_stage(a, progress, log, stop_after_steps):
            return None
    return finish(a, keep_checkpoint)

