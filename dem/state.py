"""Structure-of-arrays simulation state (grains, cell, neighbour list, contact history).

Engine units: lengths d_max, masses m, time t0 = sqrt(m/K_n) (so K_n = 1 inside the
kernels), forces in K_n d_max, stresses in K_n. The conversions to F0 happen only at the
boundary (``contact_arrays``, ``pressure``, energies), never on the evolving state, so a
state written to a packing file and read back continues bitwise identically.
"""
from __future__ import annotations

import math

import numpy as np

from dem import contact, integrate
from dem.integrate import (BARO_DAMPING, BARO_GAIN_X, BARO_GAIN_Y, BARO_KEEP_ASPECT, BARO_MASS, BARO_MODE,
                           BARO_P, BARO_RATE_MAX, BARO_SHEAR, BARO_SLOTS, BARO_TILT_MAX, FIRE_ALPHA, FIRE_ALPHA0,
                           FIRE_FALPHA, FIRE_NMIN, FIRE_NPOS, FIRE_ON, FIRE_SLOTS, MODE_GAIN, MODE_PR, TILT_RATE,
                           TILT_REF, TILT_SLOTS, TILT_XY)
from dem.params import DT_SAFETY, ContactParams

# Below this many grains the step runs as plain loops even with several numba threads: the
# thread launches and colour barriers (four per step) cost more than they save (two threads
# are slower than plain loops at N = 400, faster at N = 1600; the crossover lies in between,
# 1000 is not measured). The serial and parallel loops give bitwise the same trajectory.
SERIAL_BELOW = 1000
# Below this many grains the engine keeps the order it was given (dem.integrate.sort_grains):
# a small state fits the caches in any order.
SORT_BELOW = 1000


def default_dt(mass, safety: float = DT_SAFETY) -> float:
    """Time step [t0]: safety × sqrt(m_min/m) (safety × sqrt(m_min/K_n) in physical time).

    With safety 0.2 the fastest pair oscillation of the smallest grain (a rotational mode,
    ω² ≈ 2 z K/m for z ≈ 4 contacts) is sampled with ω dt ≲ 0.8 < 2 (Verlet stability);
    energy is conserved to ~1e-5 relative over 1e4 steps (tests/dem/test_integrate.py)."""
    return safety * math.sqrt(float(np.min(mass)))


class Sim:
    """A live DEM state. Attributes in engine units (see module docstring).

    From ``SORT_BELOW`` grains the engine renumbers its grains in space at a list rebuild when
    their order has decayed (dem.integrate.sort_grains): every per-grain array (``pos``,
    ``vel``, ``radius``, ...) and the contact list are in the engine's order, ``ids[k]`` is
    the index grain k had in the state the Sim was made from (:meth:`in_grain_order`); a
    packing written by :meth:`to_packing` keeps the engine's order with those ids
    (``grain_id``), so that a run continued from it is bitwise the same."""

    def __init__(self, lengths, position, radius, params: ContactParams, mass=None, inertia=None,
                 velocity=None, omega=None, rotation=None, skin=None, tilt=0.0):
        self.params = params
        self.par = self._scaled_par(params)
        # own copies: a re-sort permutes these in place (the caller's arrays stay as given)
        self.radius = np.array(radius, float).reshape(-1)
        n = len(self.radius)
        self.mass = np.array(4.0 * self.radius**2 if mass is None else mass, float).reshape(n)
        self.inertia = np.array(0.5 * self.mass * self.radius**2 if inertia is None else inertia, float).reshape(n)
        self.minv = 1.0 / self.mass
        self.iinv = 1.0 / self.inertia
        self.L = np.array(lengths, float).reshape(2).copy()
        self.pos = np.array(position, float).reshape(n, 2).copy()
        self.vel = np.zeros((n, 2)) if velocity is None else np.array(velocity, float).reshape(n, 2).copy()
        self.omega = np.zeros(n) if omega is None else np.array(omega, float).copy()
        self.theta = np.zeros(n) if rotation is None else np.array(rotation, float).copy()
        self.edot = np.zeros(2)
        # the cell's tilt: a_2 = (xy, L_y) [d_max], its shear rate γ̇ [1/t0] and the tilt at the
        # last list build (slots dem.integrate.TILT_*)
        self.tilt = np.zeros(TILT_SLOTS)
        self.tilt[TILT_XY] = float(tilt)
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        self.stress = np.zeros(4)
        self.dt = default_dt(self.mass)
        self.drag = 0.0
        self.time = 0.0
        self.steps = 0
        self.rebuilds = 0
        rmax = float(self.radius.max())
        self.skin = 0.1 * 2 * rmax if skin is None else float(skin)
        self.baro = np.zeros(BARO_SLOTS)  # the barostat's state, slots dem.integrate.BARO_*
        # the ladder's relaxation rules (FIRE state, local damping, network drag; all off),
        # slots dem.integrate.FIRE_*
        self.fire = np.zeros(FIRE_SLOTS)
        self.serial = None  # None: plain loops on one thread or small N (see _serial)
        # the grains' spatial order: engine slot -> grain id (the index in the state given), and
        # the re-sort policy (None: from SORT_BELOW grains up; True/False: always/never)
        self.ids = np.arange(n, dtype=np.int64)
        self.sort = None
        self.sorts = 0
        self._set_cut()
        self.disp2 = np.zeros(n)
        self.srow = np.zeros((n, 4))
        # empty list; filled by rebuild()
        self.start = np.zeros(n + 1, np.int64)
        self.nbr = np.zeros(0, np.int64)
        self.act = np.zeros(0, np.int8)
        self.xi = np.zeros(0)
        self.psi = np.zeros(0)
        self.cm = np.zeros(0)

    @staticmethod
    def _scaled_par(p: ContactParams) -> np.ndarray:
        v = contact.param_vector(p)
        Kn = p.Kn
        v[contact.KN] = 1.0
        v[contact.KT] = p.Kt / Kn
        v[contact.F0] = p.F0 / Kn
        v[contact.KR] = p.Kr / Kn
        return v

    def _set_cut(self):
        rmax = float(self.radius.max())
        D0 = self.params.D0
        lmin = float(self.L.min())
        # each pair must have a single periodic image inside the list cutoff (a tilt offsets
        # the images across the y boundary along x)
        smax = 0.5 * lmin - 2 * rmax - D0 - abs(float(self.tilt[TILT_XY]))
        if smax <= 0:
            from powderwaves.errors import InputError

            raise InputError(f"periodic cell {self.L.tolist()} too small for grains of diameter {2 * rmax} "
                             f"(need L > 2 (d_max + D0))")
        self.skin = min(self.skin, 0.99 * smax)
        self.extra = D0 + self.skin
        self.cell_size = 2 * rmax + self.extra
        self.cutmax = 2 * rmax + self.extra

    # ---- barostat ---------------------------------------------------------------------
    def set_barostat(self, pressure, cell_mass=1.0, damping_rate=2.0, inertial_number=1e-2, keep_aspect=False,
                     shear=False, tilt_max=None):
        """Drive L_x, L_y to the isotropic stress ``pressure`` [P*] (None: fixed cell).

        Parrinello–Rahman-like: the strain rates ε̇_a = L̇_a/L_a [1/t0] are dynamic variables,
            M_c ε̈_a = (L_b/L_a)(σ_aa − P) − M_c γ ε̇_a,   |ε̇_a| ≤ r_max = I sqrt(P/m),
        with γ = ``damping_rate`` [1/t0], the rate cap set by the inertial number
        I = ``inertial_number``, and M_c = ``cell_mass`` × P/(γ r_max). σ is the conservative
        contact stress. For the assembly, :meth:`set_gain` switches to the overdamped limit
        (first order) with a stiffness-adapted gain.
        ``keep_aspect``: one strain rate for both axes, driven by the mean stress,
            M_c ε̈ = (σ_xx + σ_yy)/2 − P − M_c γ ε̇, so that L_x/L_y stays fixed and
            σ_xx − σ_yy is free (not controlled).
        ``shear``: the cell's tilt is a degree of freedom too, its shear rate driven by the
            symmetric shear stress s = (σ_xy + σ_yx)/2 towards 0 (the same cell mass, damping
            and rate cap; with :meth:`set_gain`, γ̇ = g_x s), |xy| ≤ ``tilt_max`` [d_max]
            (None: 1e-2 L_y); without it the tilt stays where it is.
        """
        if pressure is None:
            self.baro[:] = 0.0
            self.edot[:] = 0.0
            self.tilt[TILT_RATE] = 0.0
            return
        Ps = float(pressure) / self.params.Kn
        rmax = float(inertial_number) * math.sqrt(Ps / 1.0)
        gam = float(damping_rate)
        mc = float(cell_mass) * Ps / (gam * rmax)
        self.baro[BARO_MODE] = MODE_PR
        self.baro[BARO_P] = Ps
        self.baro[BARO_MASS] = mc
        self.baro[BARO_DAMPING] = gam
        self.baro[BARO_RATE_MAX] = rmax
        self.baro[BARO_KEEP_ASPECT] = 1.0 if keep_aspect else 0.0
        self.baro[BARO_SHEAR] = 1.0 if shear else 0.0
        self.baro[BARO_TILT_MAX] = 1e-2 * float(self.L[1]) if tilt_max is None else float(tilt_max)
        if not shear:
            self.tilt[TILT_RATE] = 0.0
        self.p_target = float(pressure)

    def set_gain(self, gx, gy):
        """Overdamped (first-order) barostat: ε̇_a = g_a (σ_aa − P) [1/(t0 K_n)], still capped."""
        self.baro[BARO_MODE] = MODE_GAIN
        self.baro[BARO_GAIN_X] = float(gx)
        self.baro[BARO_GAIN_Y] = float(gy)

    def set_fire(self, on: bool, alpha0: float = 0.0, f_alpha: float = 0.99, n_min: int = 5, restart=False):
        """FIRE velocity rule after every step (dem.integrate.fire_step) on or off. Its running
        state (a, steps since the last reset) starts afresh when it is switched on or with
        ``restart``, and is kept otherwise (so that a change of the other settings within a
        rung does not reset it)."""
        was = self.fire[FIRE_ON] == 1.0
        self.fire[FIRE_ON] = 1.0 if on else 0.0
        self.fire[FIRE_ALPHA0] = float(alpha0)
        self.fire[FIRE_FALPHA] = float(f_alpha)
        self.fire[FIRE_NMIN] = float(n_min)
        if on and (restart or not was):
            self.fire[FIRE_ALPHA] = float(alpha0)
            self.fire[FIRE_NPOS] = 0.0

    # ---- neighbour list ---------------------------------------------------------------
    # the list, its contact history and the stripes of the scatter, in the order the kernels
    # (dem.integrate.rebuild, advance) return them
    LIST_ARRAYS = ("start", "nbr", "shx", "shy", "act", "xi", "psi", "cm", "sstart", "srows", "nstripes")

    def _set_list(self, arrays) -> None:
        for name, value in zip(self.LIST_ARRAYS, arrays, strict=True):
            setattr(self, name, value)

    def _sort_decay(self) -> float:
        sort = len(self.radius) >= SORT_BELOW if self.sort is None else bool(self.sort)
        return integrate.SORT_DECAY if sort else -1.0

    def _grains(self):
        return (self.pos, self.vel, self.omega, self.theta, self.force, self.torque, self.minv, self.iinv,
                self.radius, self.mass, self.srow, self.disp2)

    def _after_sort(self, ids0) -> np.ndarray:
        """The arrays the kernels do not permute, after a re-sort from the order ``ids0``;
        returns the permutation (new slot -> old slot)."""
        perm = np.argsort(ids0)[self.ids]
        self.inertia = np.ascontiguousarray(self.inertia[perm])
        return perm

    def rebuild(self):
        """Wrap positions into the cell, re-sort the grains if their order has decayed
        (dem.integrate.sort_grains), rebuild the list, carry the history (a no-op physically)."""
        self._set_cut()
        decay = self._sort_decay()
        if decay >= 0.0:
            ids0 = self.ids.copy()
            done, start, nbr, act, xi, psi = integrate.sort_grains(
                self._grains(), self.ids, self.L, self.cell_size, self.tilt[TILT_XY], self.start, self.nbr,
                self.act, self.xi, self.psi, decay)
            if done:
                self.start, self.nbr, self.act, self.xi, self.psi = start, nbr, act, xi, psi
                self._after_sort(ids0)
                self.sorts += 1
        self._set_list(integrate.rebuild(self.pos, self.radius, self.mass, self.L, self.extra, self.cell_size,
                                         self.start, self.nbr, self.act, self.xi, self.psi, self.tilt[TILT_XY]))
        self.pos_ref = self.pos.copy()
        self.L_ref = self.L.copy()
        self.tilt[TILT_REF] = self.tilt[TILT_XY]

    def set_history(self, ci, cj, xi, psi=None):
        """Install contact history from a contact table (i < j) and rebuild the list."""
        from dem.neighbors import csr_from_pairs

        n = len(self.radius)
        ci = np.asarray(ci, np.int64)
        cj = np.asarray(cj, np.int64)
        sw = ci > cj
        ci, cj = np.where(sw, cj, ci), np.where(sw, ci, cj)
        xi = np.asarray(xi, float)  # δ_t is symmetric in i, j: the spring keeps its sign
        psi = np.zeros(len(ci)) if psi is None else np.where(sw, -1.0, 1.0) * np.asarray(psi, float)  # ω_i − ω_j
        start, nbr, order = csr_from_pairs(n, ci, cj)
        self.start, self.nbr = start, nbr
        self.act = np.ones(len(nbr), np.int8)
        self.xi = np.ascontiguousarray(xi[order])
        self.psi = np.ascontiguousarray(psi[order])
        self.rebuild()

    # ---- forces -----------------------------------------------------------------------
    def _scatter(self, act, xi, psi, par, update, force, torque, srow, stress):
        force[:] = 0.0
        torque[:] = 0.0
        integrate.scatter_forces(self.pos, self.vel, self.omega, self.radius, self.L, self.edot, self.start,
                                 self.nbr, self.shx, self.shy, act, xi, psi, self.cm, par, self.dt, update,
                                 self.sstart, self.srows, self.nstripes, force, torque, srow, stress,
                                 self._serial(), self.tilt[TILT_XY], self.tilt[TILT_RATE])

    def compute_forces(self, update=False):
        """Forces, torques and stress of the current state (history frozen unless update)."""
        self._scatter(self.act, self.xi, self.psi, self.par, update, self.force, self.torque, self.srow,
                      self.stress)

    def static_forces(self):
        """Net forces and torques [F0, F0 d_max] of the conservative law at the current state
        (history frozen, no damping), without touching the evolving state."""
        par = self.par.copy()
        par[contact.CN] = 0.0
        par[contact.CT] = 0.0
        f = np.zeros_like(self.force)
        tq = np.zeros_like(self.torque)
        self._scatter(self.act.copy(), self.xi.copy(), self.psi.copy(), par, False, f, tq, np.zeros_like(self.srow),
                      np.zeros(4))
        return f * self.params.Kn, tq * self.params.Kn

    def _serial(self) -> bool:
        """Plain loops (no thread launches) on one numba thread or below SERIAL_BELOW grains,
        unless ``self.serial`` (True/False) says otherwise."""
        if self.serial is not None:
            return bool(self.serial)
        import numba

        return numba.get_num_threads() == 1 or len(self.radius) < SERIAL_BELOW

    def step(self, n: int):
        """Advance n velocity-Verlet steps (threads: numba.set_num_threads; the trajectory is
        bitwise the same for any number)."""
        if n <= 0:
            return
        grains = self._grains()
        cell = (self.L, self.edot, self.stress, self.baro, self.par, self.tilt)
        geometry = (self.extra, self.cell_size, self.skin, self.cutmax, self.pos_ref, self.L_ref, self.ids,
                    self._sort_decay())
        nlist = tuple(getattr(self, name) for name in self.LIST_ARRAYS)
        ids0 = self.ids.copy()
        out = integrate.advance(int(n), self.dt, self.drag, grains, cell, geometry, nlist, self._serial(), self.fire)
        self._set_list(out[:-2])
        nreb, nsort = out[-2], out[-1]
        if nsort:  # the kernel permuted its own arrays; the inertia is not among them
            self._after_sort(ids0)
            self.sorts += int(nsort)
        self.rebuilds += int(nreb)
        self.steps += int(n)
        self.time += n * self.dt

    # ---- observables (F0 units) ---------------------------------------------------------
    @property
    def shear_strain(self) -> float:
        """Tilt of the cell as a shear strain γ = xy / L_y [1]."""
        return float(self.tilt[TILT_XY] / self.L[1])

    def pressure(self) -> float:
        """Measured P* = (σ_xx + σ_yy)/2 [F0/d_max] (contact part, compression positive)."""
        return 0.5 * (self.stress[0] + self.stress[1]) * self.params.Kn

    def stress_tensor(self) -> np.ndarray:
        s = self.stress * self.params.Kn
        return np.array([[s[0], s[2]], [s[3], s[1]]])

    def kinetic_energy(self) -> float:
        """Translational + rotational kinetic energy [F0 d_max] (peculiar velocities)."""
        ke = 0.5 * float(np.sum(self.mass * (self.vel**2).sum(1))) + 0.5 * float(np.sum(self.inertia * self.omega**2))
        return ke * self.params.Kn

    def elastic_energy(self) -> float:
        """Contact potential energy [F0 d_max] (dem.contact.elastic_energy)."""
        return float(contact.elastic_energy(self.pos, self.radius, self.L, self.start, self.nbr, self.shx, self.shy,
                                            self.act, self.xi, self.psi, contact.param_vector(self.params),
                                            self.tilt[TILT_XY]))

    def force_F0(self):
        return self.force * self.params.Kn, self.torque * self.params.Kn

    def contact_arrays(self) -> dict:
        ci, cj, nrm, h, N, T, M, X, P = contact.contact_table(
            self.pos, self.radius, self.L, self.start, self.nbr, self.shx, self.shy, self.act, self.xi, self.psi,
            contact.param_vector(self.params), self.tilt[TILT_XY])
        return {"i": ci, "j": cj, "normal": nrm, "overlap": h, "normal_force": N, "tangential_force": T,
                "rolling_moment": M, "tangential_spring": X, "rolling_spring": P}

    def in_grain_order(self, a) -> np.ndarray:
        """A per-grain array of the engine (its order: ``ids``) in the order of the grains of the
        state the run started from."""
        a = np.asarray(a)
        out = np.empty_like(a)
        out[self.ids] = a
        return out

    def velocity_t0(self):
        """Velocities [d_max/t0] and angular velocities [rad/t0] (engine units are t0)."""
        return self.vel, self.omega

    # ---- packing conversion ---------------------------------------------------------------
    @classmethod
    def from_packing(cls, pk, damping=None, skin=None) -> "Sim":
        params = ContactParams.from_dict(pk.params)
        if damping is not None:
            params.damping = float(damping)
        sim = cls(pk.lengths, pk.position, pk.radius, params, mass=pk.mass, inertia=pk.inertia,
                  velocity=pk.velocity, omega=pk.angular_velocity, rotation=pk.rotation, skin=skin, tilt=pk.tilt)
        sim.tilt[TILT_RATE] = float(pk.tilt_rate)
        es = getattr(pk, "engine_strain_rate", None)
        if es is not None:
            sim.edot[:] = es
        elif pk.cell_velocity is not None:
            sim.edot[:] = np.asarray(pk.cell_velocity, float) / sim.L
        sim.time = float(pk.time)
        sim.steps = int(pk.steps)
        if getattr(pk, "grain_id", None) is not None:
            sim.ids = np.array(pk.grain_id, np.int64)
        if getattr(pk, "engine_dt", None):
            sim.dt = float(pk.engine_dt)
        spring = pk.tangential_spring if pk.tangential_spring is not None else np.zeros(len(pk.ci))
        ids0 = sim.ids.copy()
        sim.set_history(pk.ci, pk.cj, spring, pk.rolling_spring)  # may re-sort (rebuild)
        perm = np.argsort(ids0)[sim.ids]  # engine slot -> row of the packing
        ef = getattr(pk, "engine_force", None)
        if ef is not None and len(ef) == len(sim.radius):
            sim.force[:] = np.asarray(ef)[perm]
            sim.torque[:] = np.asarray(pk.engine_torque)[perm]
            sim.stress[:] = pk.engine_stress
        else:
            sim.compute_forces(update=False)
        return sim

    def to_packing(self, **extra):
        """The current state as a Packing (forces a list rebuild: positions wrapped)."""
        from dem.io import Packing

        self.rebuild()
        c = self.contact_arrays()
        pk = Packing(
            lengths=self.L.copy(), position=self.pos.copy(), radius=self.radius.copy(), params=self.params.as_dict(),
            rotation=self.theta.copy(), velocity=self.vel.copy(), angular_velocity=self.omega.copy(),
            cell_velocity=self.edot * self.L, tilt=float(self.tilt[TILT_XY]), tilt_rate=float(self.tilt[TILT_RATE]),
            mass=self.mass.copy(), inertia=self.inertia.copy(),
            ci=c["i"], cj=c["j"], normal=c["normal"], overlap=c["overlap"], normal_force=c["normal_force"],
            tangential_force=c["tangential_force"], tangential_spring=c["tangential_spring"],
            rolling_spring=c["rolling_spring"] if self.params.Kr > 0 else None,
            pressure=self.pressure(), time=self.time, steps=self.steps, grain_id=self.ids.copy(), **extra)
        pk.engine_force = self.force.copy()
        pk.engine_torque = self.torque.copy()
        pk.engine_stress = self.stress.copy()
        pk.engine_strain_rate = self.edot.copy()
        pk.engine_dt = self.dt
        return pk
