"""Stage 3 of the assembly (dem.assemble): quasistatic isotropic compression through the
ladder of P* = ``pressures``.

Time step ``dt_safety_compress`` × sqrt(m_min/K_n). At each rung the barostat
(dem.state.Sim.set_barostat; cell mass ×4 for the rest of the rung when the cell oscillates
at the Nyquist frequency, :func:`advance`) drives the cell, with normal damping ``damping`` ×
critical, tangential damping ``damping_t`` and background drag ``drag`` (on the grains that
touch something when ``drag_spares_free``: a grain that loses its last contact flies on) while
the packing densifies, ``damping_relax`` and ``drag_relax`` once the stress is within ``relax_switch`` of
its target (back above 3 × ``relax_switch``, or when the static force imbalance has not
halved in ``relax_patience`` steps: the packing creeps, and stays densifying for at least
``relax_patience`` steps), until: largest net force < ``force_tol`` F0, largest torque / R <
``force_tol`` F0, |σ_aa − P| < ``stress_tol`` P (a = x, y), kinetic energy per grain <
``ke_tol`` F0 d_max, or ``rung_max_steps``. Each rung's equilibrium is kept (ladder/k in the
packing file). ``cell_shape`` = "free" (default): σ_xx and σ_yy are each driven to P, the
aspect ratio drifts; "aspect": L_x/L_y is held and the mean stress is driven to P (the stress
tolerance then applies to the mean; σ_xx − σ_yy is left free and reported). ``cell_shear`` =
"release": once the last rung is in equilibrium, the cell's tilt xy becomes a degree of
freedom too, driven by the shear stress towards σ_xy = 0 (|xy| ≤ ``shear_max`` L_y), and the
rung goes on until |σ_xy| < ``stress_tol`` P holds with the rest of its equilibrium; "all":
the tilt is free on every rung. (Free while the packing densifies, the tilt creeps with the
plastic flow, by 1e-2 in a 300-grain sample; freed in an equilibrium state it moves by the
elastic strain σ_xy/G, ~1e-5.)

With ``preconsolidation`` the rungs are ``AssemblyParams.ladder``: ``pressures``, P*_max,
``unloading`` and the final P* again, each certified by the same criteria at its own P*.
``mu_compress``: the contacts' friction on the rungs up to the top rung's equilibrium, where
the law's μ is restored (:func:`friction_now`); ``cell_shape`` = "release": the aspect held
until the last rung's equilibrium, then each normal stress driven to P (:func:`aspect_held`).

The functions take the assembly ``a`` (dem.assemble.Assembly): its parameters ``ap``, live
state ``sim`` and the rung's bookkeeping.
"""
from __future__ import annotations

import math

import numpy as np

from dem.measure import live_metrics

NYQUIST_STEPS = 6  # steps watched one by one at the end of each check interval


def released(a) -> bool:
    """Whether the cell's release at the last rung's equilibrium (``cell_shear`` or
    ``cell_shape`` = "release") has happened (``a.shear_at`` set by :func:`rung_check`)."""
    return a.stage == "ladder" and a.shear_at is not None


def wants_release(ap) -> bool:
    """Whether the last rung frees a degree of freedom of the cell at its equilibrium."""
    return ap.cell_shear == "release" or ap.cell_shape == "release"


def aspect_held(a) -> bool:
    """Whether the cell holds L_x/L_y now (driving the mean stress only): always with
    ``cell_shape = "aspect"``, before the release with "release"."""
    c = a.ap.cell_shape
    return c == "aspect" or (c == "release" and not released(a))


def friction_now(a) -> float:
    """The Coulomb coefficient of the contacts now: ``mu_compress`` on the ladder's rungs up to
    the equilibrium of the top rung (``a.mu_at`` set by :func:`rung_check`), the contact law's
    μ otherwise (aggregation included)."""
    mc = a.ap.mu_compress
    if mc is not None and a.stage == "ladder" and a.mu_at is None:
        return float(mc)
    return float(a.cp.mu)


def shear_on(a) -> bool:
    """Whether the cell's shear degree of freedom is on now: on every rung with
    ``cell_shear = "all"``; with "release", once the last rung has reached its equilibrium
    in the rectangular cell (``a.shear_at`` set by :func:`rung_check`)."""
    c = a.ap.cell_shear
    return a.stage == "ladder" and (c == "all" or (c == "release" and a.shear_at is not None))



def creep_state() -> dict:
    """Relaxation bookkeeping of a rung: best static imbalance [F0] since the switch to the
    relaxation damping and its step, step before which the rung stays densifying, count."""
    return {"best": float("inf"), "best_at": 0, "until": 0, "switches": 0}


def initial_gain_state(a) -> dict:
    """Adaptive barostat gain: secant stiffness C_a = |Δσ_aa/Δε_a| over the last check interval
    (bounded), gain_a = barostat_rate / C_a: ε̇_a = gain_a (σ_aa − P), capped by the inertial
    number. Stiff (elastic) states get a small gain (stable), collapsing states a large one."""
    sim, ap = a.sim, a.ap
    return {"C": [ap.stiffness_max, ap.stiffness_max], "s": [float(sim.stress[0]), float(sim.stress[1])],
            "e": [math.log(sim.L[0]), math.log(sim.L[1])]}


def set_gain(a) -> None:
    """Install the adaptive barostat's gains of the current secant stiffness."""
    a.sim.set_gain(a.ap.barostat_rate / a.gs["C"][0], a.ap.barostat_rate / a.gs["C"][1])


def update_gain(a) -> None:
    """New secant stiffness from the change of stress and strain since the last call (adaptive
    barostat only), and its gains."""
    ap, sim, gs = a.ap, a.sim, a.gs
    if ap.barostat != "adaptive":
        return
    for k in range(2):
        s_now = float(sim.stress[k])
        e_now = math.log(sim.L[k])
        de = e_now - gs["e"][k]
        if abs(de) > 1e-12:
            c = abs(s_now - gs["s"][k]) / abs(de)
            gs["C"][k] = min(max(c, ap.stiffness_min, 0.25 * gs["C"][k]), ap.stiffness_max)
        gs["s"][k] = s_now
        gs["e"][k] = e_now
    set_gain(a)


def advance(a) -> None:
    """``check_every`` steps of a rung. With the Parrinello-Rahman barostat the last steps run
    one by one: a cell oscillating at the Nyquist frequency (a cell too light for the stiffness
    of the packing, ω_c dt ≳ 2) flips the sign of the change of σ_aa at every step; a physical
    vibration (period ≥ several steps) does not. A flip: cell mass ×4 for the rest of the rung."""
    ap, sim = a.ap, a.sim
    if not (ap.barostat == "pr" and ap.check_every > 2 * NYQUIST_STEPS):
        sim.step(ap.check_every)
        return
    sim.step(ap.check_every - NYQUIST_STEPS)
    ss = [sim.stress[:2].copy()]
    for _ in range(NYQUIST_STEPS):
        sim.step(1)
        ss.append(sim.stress[:2].copy())
    d = np.diff(np.array(ss), axis=0)
    tol = ap.stress_tol * ap.ladder[a.rung] / a.cp.Kn
    flip = np.all(d[1:] * d[:-1] < 0, axis=0) & np.all(np.abs(d) > tol, axis=0)
    if np.any(flip):
        a.mass_factor *= 4.0
        a.install()


def _static_imbalance(sim, cons=None):
    """Largest net force and torque / R [F0] of the conservative law (no damping)."""
    fs, ts = cons if cons is not None else sim.static_forces()
    return float(np.sqrt((fs**2).sum(1)).max()), float((np.abs(ts) / sim.radius).max())


def _relaxation(a, m):
    """Switch between the densifying and the relaxation damping (module docstring); returns the
    conservative forces and torques when they were computed for the creep test, else None."""
    ap, creep = a.ap, a.creep
    if not a.relaxing and m["stress_err"] < ap.relax_switch and a.stage_steps >= creep["until"]:
        # the cell has (nearly) stopped: the viscous stress of damping under the affine
        # scaling no longer throttles it, so the soft modes are now damped strongly
        a.relaxing = True
        a.relax_at = a.stage_steps
        creep["best"], creep["best_at"] = float("inf"), a.stage_steps
        a.install()
    elif a.relaxing and m["stress_err"] > 3.0 * ap.relax_switch:
        # the packing creeps again: back to the low damping that lets it densify
        a.relaxing = False
        a.install()
    elif a.relaxing:
        # a packing that yields at this pressure flows slowly with the stress within
        # relax_switch, held by the viscous forces of the strong relaxation damping (its
        # static imbalance then stays put): after relax_patience steps without the static
        # imbalance halving, back to the low damping for at least relax_patience steps
        cons = a.sim.static_forces()
        f_now = max(_static_imbalance(a.sim, cons))
        if f_now < 0.5 * creep["best"]:
            creep["best"], creep["best_at"] = f_now, a.stage_steps
        elif a.stage_steps - creep["best_at"] >= ap.relax_patience:
            a.relaxing = False
            creep["until"] = a.stage_steps + ap.relax_patience
            creep["switches"] += 1
            a.install()
        return cons
    return None


def rung_check(a, progress=None, log=None) -> bool:
    """One convergence check of the current rung after its ``check_every`` steps. Converged
    (confirmed on the conservative forces, as measure.summary reports) or capped: the rung's
    equilibrium is kept and ``a`` moves to the next rung (:func:`next_rung`). Returns True
    when the rung ended."""
    ap, sim = a.ap, a.sim
    lad = ap.ladder
    P = lad[a.rung]
    update_gain(a)
    m = live_metrics(sim, P, mean_only=aspect_held(a), shear=shear_on(a))
    cons = _relaxation(a, m)
    if progress is not None:
        progress.set_postfix_str(f"P*={P:g} phi={m['phi']:.4f} z={m['z']:.2f} "
                                 f"dF={m['max_force']:.1e} dP={m['stress_err']:.1e}")
        progress.update(ap.check_every)
    ok = (m["max_force"] < ap.force_tol and m["max_torque_R"] < ap.force_tol
          and m["stress_err"] < ap.stress_tol and m["ke"] < ap.ke_tol)
    if ok:
        m["max_force"], m["max_torque_R"] = _static_imbalance(sim, cons)
        ok = m["max_force"] < ap.force_tol and m["max_torque_R"] < ap.force_tol
    last = a.rung == len(lad) - 1
    if ok and a.rung == ap.top_rung and ap.mu_compress is not None and a.mu_at is None:
        # the equilibrium at the reduced friction: restore the contact law's μ (every spring
        # already within μ_c N_e <= μ N_e) and go on to an equilibrium certified with it
        a.mu_at = a.stage_steps
        a.install()
        return False
    if ok and last and wants_release(ap) and a.shear_at is None:
        # the equilibrium in the rectangular cell (aspect held): free the tilt (σ_xy -> 0)
        # and/or the aspect (σ_xx, σ_yy -> P each) and go on to that equilibrium
        a.shear_at = a.stage_steps
        a.install()
        return False
    if not (ok or a.stage_steps >= (ap.final_rung_max_steps if last else ap.rung_max_steps)):
        return False
    m.update(stage="ladder", rung=a.rung, pressure_target=P, steps=a.stage_steps, converged=bool(ok),
             cell_mass_factor=a.mass_factor, relax_at=a.relax_at, creep_switches=a.creep["switches"],
             shear_at=a.shear_at, mu_at=a.mu_at if a.rung == ap.top_rung else None, mu=friction_now(a),
             aspect=float(sim.L[0] / sim.L[1]),
             kind="unload" if a.rung > ap.top_rung else ("top" if a.rung == ap.top_rung else "load"))
    a.history.append(m)
    if log:
        log(m)
    next_rung(a)
    return True


def next_rung(a) -> None:
    """Keep the rung's equilibrium (list rebuilt, positions wrapped) and start the next rung
    (checkpointed), or end the stage after the last."""
    ap, sim = a.ap, a.sim
    if a.rung == ap.top_rung and ap.mu_compress is not None and a.mu_at is None:
        # the top rung ended at its step cap before its equilibrium at mu_compress: the rungs
        # after it still run at the law's μ (its history entry says it ended at μ_c)
        a.mu_at = a.stage_steps
    sim.rebuild()
    st = sim.to_packing(seed=ap.seed, config=a.config)
    st.pressure_target = ap.ladder[a.rung]
    a.ladder.append(st)
    a.rung += 1
    a.stage_steps = 0
    if a.rung == len(ap.ladder):
        a.stage = "done"
        return
    a.mass_factor = 1.0
    a.relaxing = False
    a.relax_at = None
    a.creep = creep_state()
    a.sim.set_fire(False)  # each rung's FIRE rule starts afresh (install switches it on again)
    a.install()
    if ap.barostat == "adaptive":
        set_gain(a)
    a.checkpoint()
