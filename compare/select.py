"""Model no more than a question needs: the cheapest model level that answers it within tolerance.

A *question* (:class:`Question`) is one observable of one experiment of a scene: a polarization
(P, S) at a drive frequency ω [ω*], and an observable —

* ``"velocity"``: the time-of-flight velocity of the displacement at ``threshold`` × the drive
  amplitude (:func:`powderwaves.observables.tof_velocity`, ``rel=threshold``) [d_max ω*];
* ``"energy_velocity"``: the velocity of the energy front (:func:`~powderwaves.observables.energy_velocity`);
* ``"energy_fraction"``: the energy fraction within ``width`` d_max of the driven wall against time
  (:func:`~powderwaves.observables.energy_fraction_near_wall`), compared by its rms difference.

The model levels, cheapest first (:data:`LEVELS`):

1. ``classical``: analytic classical elasticity, C_p = √(C11/ρ), C_s = √(μ/ρ);
2. ``cosserat``: the analytic reduced Cosserat plane wave (:mod:`cosserat.dispersion`): the group
   velocity of the branch the drive excites;
3. ``fem1d``: the 1D finite-element wall-driven run (:func:`cosserat.waves.run_waves`, dim 1);
4. ``fem2d``: the same in 2D (needed only for a heterogeneous moduli grid: for a uniform
   material a plane wave along x is the 1D solution);
5. ``dem``: the linearized DEM (``dem waves``), the reference.

Error estimate of a level (relative, or absolute for the energy fraction) — the larger of

* its **model error against the next continuum level**, computed here: a one-period sine drive
  spreads its energy over a band around ω (``[ω/2, 3ω/2]``; down to ``[ω/4, 4ω]`` for an
  arrival threshold below 10 %, where the pulse's weak tails set the arrival), so the classical
  velocity is compared with the reduced Cosserat group velocity over that band, and the analytic
  group velocity at ω with its own spread over the band (the pulse's dispersion, which the FE run
  resolves); a band that reaches the band gap (:func:`cosserat.dispersion.band_gap`) has no
  propagating plane wave there, so no analytic level answers; the energy-fraction curve is not
  answered analytically at all;
* its **measured error against the DEM** from a chart (``bench/bench_model_levels.py`` writes
  one), read at the chart's frequency nearest to ω in ω/ω_g, within a factor 2 (ω_g the lower gap edge, so a chart
  measured on one packing carries over to another material) for the same polarization and
  observable: the disorder of the packing, which no continuum has, shows up only there.

With a chart, a continuum level at a frequency above the lower gap edge that the chart did not
measure (no row within the factor) is not trusted at all: there the DEM keeps the energy at the
wall, which the analytic estimate cannot see (in the seed-sized study the classical level,
estimated at 3 % for S at 4.7 ω*, was off by a factor 4 in the time of flight).

:func:`choose` returns the first level whose estimate is within the tolerance (the DEM when none
is) and why; ``force`` picks a level regardless (a scene's ``force_model``). The levels are tried
in the order above, or, when a chart gives every level's measured cost for the question, from the
cheapest measured up (on a small packing the Numba DEM can cost less than an FE run).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field

import numpy as np

from powderwaves.errors import InputError

LEVELS = ("classical", "cosserat", "fem1d", "fem2d", "dem")
OBSERVABLES = ("velocity", "energy_velocity", "energy_fraction")
# the names of powderwaves.observables (and of a scene's [observables] which)
ALIASES = {"tof_velocity": "velocity", "energy_fraction_near_wall": "energy_fraction"}
LABELS = {"classical": "classical elasticity", "cosserat": "analytic reduced Cosserat", "fem1d": "1D FE",
          "fem2d": "2D FE", "dem": "DEM"}


@dataclass(frozen=True)
class Question:
    """One observable of one experiment. omega [ω*]; threshold: the arrival threshold relative
    to the drive amplitude (velocity only); width [d_max]: the near-wall width (energy fraction);
    heterogeneous: the continuum needs a moduli grid (only 2D FE or the DEM then)."""

    polarization: str
    omega: float
    observable: str = "velocity"
    threshold: float = 0.3
    width: float = 10.0
    heterogeneous: bool = False

    def __post_init__(self):
        pol = str(self.polarization).upper()
        if pol not in ("P", "S"):
            raise InputError(f"question: polarization must be P or S, got {self.polarization!r}")
        object.__setattr__(self, "polarization", pol)
        object.__setattr__(self, "observable", ALIASES.get(self.observable, self.observable))
        if not (isinstance(self.omega, (int, float)) and math.isfinite(self.omega) and self.omega > 0):
            raise InputError(f"question: omega must be a positive number, got {self.omega!r}")
        if self.observable not in OBSERVABLES:
            raise InputError(f"question: observable must be one of {', '.join(OBSERVABLES + tuple(ALIASES))}, "
                             f"got {self.observable!r}")
        if not (0 < self.threshold < 1):
            raise InputError(f"question: threshold must be in (0, 1), got {self.threshold!r}")

    @property
    def label(self) -> str:
        obs = {"velocity": f"arrival velocity at {100 * self.threshold:g} %", "energy_velocity": "energy velocity",
               "energy_fraction": f"energy fraction within {self.width:g} d_max of the wall"}[self.observable]
        return f"{self.polarization} at omega = {self.omega:g} omega*: {obs}"


@dataclass
class Choice:
    """The chosen level, why, and the estimate behind it: ``estimate`` holds the error of the
    chosen level (``error``, relative; absolute rms for the energy fraction), where it comes
    from (``basis``), its measured cost if a chart gave one (``cost_s``), and every level's
    error estimate (``levels``)."""

    model: str
    reason: str
    estimate: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


# ---- analytic velocities --------------------------------------------------------------
def classical_velocity(mat, polarization: str) -> float:
    """C_p (P) or C_s (S) [d_max ω*]."""
    return mat.Cp if polarization.upper() == "P" else mat.Cs


def cosserat_velocity(mat, polarization: str, omega: float) -> float:
    """Group velocity [d_max ω*] at ω of the propagating reduced Cosserat plane wave that carries
    most of the drive's component (u_x for P, u_y for S); NaN when none propagates (band gap)."""
    from cosserat.dispersion import eigen, mass_matrix, stiffness_derivative, wavenumbers

    comp = 0 if polarization.upper() == "P" else 1
    M = mass_matrix(mat)
    best, share_best = float("nan"), 0.0
    for k in wavenumbers(mat, omega):
        if k.imag != 0 or k.real <= 0:
            continue
        w, v = eigen(mat, float(k.real))
        i = int(np.argmin(np.abs(w - omega)))
        vi = v[:, i]
        kin = M.diagonal() * vi**2
        share = float(kin[comp] / kin.sum())
        if share > share_best + 1e-12:
            dK = stiffness_derivative(mat, float(k.real))
            best, share_best = float((vi @ dK @ vi) / (2 * w[i] * (vi @ M @ vi))), share
    return best if share_best > 1e-3 else float("nan")


def pulse_band(omega: float, threshold: float) -> np.ndarray:
    """Frequencies [ω*] that carry a one-period sine drive's signal at the arrival threshold."""
    lo, hi = (0.5, 1.5) if threshold >= 0.1 else (0.25, 4.0)
    return omega * np.linspace(lo, hi, 41)


def gap_edge(mat) -> float:
    """Lower edge ω_g of the band gap [ω*] (inf when the medium has none)."""
    from cosserat.dispersion import band_gap

    gap = band_gap(mat)
    return float(gap[0]) if gap else math.inf


def model_errors(q: Question, mat) -> dict:
    """Each continuum level's error against the next one up, computed analytically (see module
    doc): {level: (error, why)}; inf where the level cannot answer."""
    inf = math.inf
    out = {}
    if q.observable == "energy_fraction":
        out["classical"] = (inf, "an analytic plane wave gives no energy-fraction curve")
        out["cosserat"] = out["classical"]
    else:
        pol = q.polarization
        band = pulse_band(q.omega, q.threshold if q.observable == "velocity" else 0.3)
        vc = np.array([cosserat_velocity(mat, pol, w) for w in band])
        v0 = cosserat_velocity(mat, pol, q.omega)
        if not np.all(np.isfinite(vc)) or not math.isfinite(v0):
            gap = gap_edge(mat)
            why = (f"the drive's band {band[0]:.3g}-{band[-1]:.3g} omega* reaches the band gap (from "
                   f"{gap:.3g} omega*), where no {pol} plane wave propagates")
            out["classical"] = (inf, why)
            out["cosserat"] = (inf, why)
        else:
            ccl = classical_velocity(mat, pol)
            e_cl = float(np.max(np.abs(ccl - vc) / vc))
            e_co = float(np.max(np.abs(vc - v0) / v0))
            name = "C_p" if pol == "P" else "C_s"
            out["classical"] = (e_cl, f"classical {name} = {ccl:.4g} is within {100 * e_cl:.2g} % of the reduced "
                                      f"Cosserat group velocity over the drive's band {band[0]:.3g}-{band[-1]:.3g} omega*")
            out["cosserat"] = (e_co, f"the reduced Cosserat group velocity varies by {100 * e_co:.2g} % over the "
                                     f"drive's band {band[0]:.3g}-{band[-1]:.3g} omega*")
    if q.heterogeneous:
        out["fem1d"] = (inf, "a heterogeneous moduli grid needs the 2D sample")
    else:
        out["fem1d"] = (0.0, "for a uniform material the plane wave along x is the 1D solution")
    out["fem2d"] = (0.0, "the FE run resolves the pulse (default resolution: 16 P1 elements on the shortest wavelength)")
    out["dem"] = (0.0, "the DEM is the reference")
    return out


# ---- the measured chart -----------------------------------------------------------------
def load_chart(path: str | os.PathLike) -> dict:
    """A model-level chart written by ``bench/bench_model_levels.py --out``."""
    try:
        with open(path, encoding="utf-8") as f:
            chart = json.load(f)
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read the model-level chart {os.fspath(path)!r}: {e}") from None
    if not isinstance(chart, dict) or not isinstance(chart.get("rows"), list) or "gap_edge" not in chart:
        raise InputError(f"{os.fspath(path)}: not a model-level chart (needs 'rows' and 'gap_edge')")
    return chart


MAX_CHART_FACTOR = 2.0  # a chart row stands for frequencies within this factor of its own (in ω/ω_g)
DEFAULT_CHART = os.path.join(os.path.dirname(os.path.abspath(__file__)), "model_levels.json")


def default_chart() -> dict:
    """The chart measured on the seed-sized packing (6300 grains, P* = 1, seed 1) that ships with
    the package (``bench/bench_model_levels.py``; BENCHMARKS.md gives the command and the table)."""
    return load_chart(DEFAULT_CHART)


def _chart_key(q: Question) -> str:
    return "velocity_%g" % q.threshold if q.observable == "velocity" else q.observable


def measured(chart: dict | None, q: Question, mat, level: str) -> dict | None:
    """The chart's row for ``level`` at the chart frequency nearest to q.omega in ω/ω_g (same
    polarization and observable), or None if the chart has none within a factor
    :data:`MAX_CHART_FACTOR`."""
    if not chart:
        return None
    key = _chart_key(q)
    rows = [r for r in chart["rows"] if r.get("model") == level and r.get("polarization") == q.polarization
            and key in r.get("errors", {})]
    if not rows:
        return None
    g_here, g_chart = gap_edge(mat), float(chart["gap_edge"])
    ratio = q.omega / g_here if math.isfinite(g_here) else q.omega
    dist = [abs(math.log((r["omega"] / g_chart if math.isfinite(g_chart) else r["omega"]) / ratio)) for r in rows]
    i = int(np.argmin(dist))
    if dist[i] > math.log(MAX_CHART_FACTOR) + 1e-12:
        return None  # no row near enough: the level is unmeasured there
    r = rows[i]
    err = r["errors"][key]
    vals = r.get("values") or {}
    return {"error": math.inf if err is None or not math.isfinite(err) else float(err), "omega": r["omega"],
            "cost_s": r.get("cost_s"), "no_arrival": key in vals and vals[key] is None and err == 0}


def choose(question: Question, material, tolerance: float, force: str | None = None,
           chart: dict | None = None) -> Choice:
    """The cheapest level of :data:`LEVELS` whose error estimate for ``question`` is within
    ``tolerance`` (relative; absolute rms for the energy fraction), or ``force`` if given.
    ``chart``: a measured model-level chart (:func:`load_chart`) that adds each level's error
    against the DEM."""
    if not (isinstance(tolerance, (int, float)) and tolerance > 0):
        raise InputError(f"tolerance must be a positive number, got {tolerance!r}")
    est = model_errors(question, material)
    levels = {}
    above_gap = question.omega >= gap_edge(material)
    for lev in LEVELS:
        e, why = est[lev]
        m = measured(chart, question, material, lev)
        if chart and m is None and lev != "dem" and above_gap:
            # above the lower gap edge the DEM localizes the energy at the wall, which no continuum
            # does (seed §3): a continuum level is trusted there only where the chart measured it
            e, why = math.inf, ("above the lower gap edge and outside the chart's measured range: no continuum "
                                "level is trusted unmeasured where the disorder localizes the energy")
        entry = {"model_error": e, "why": why, "error": e, "basis": "model"}
        if m is not None and lev == "dem":
            entry["cost_s"] = m["cost_s"]
        elif m is not None:
            entry.update(measured_error=m["error"], measured_at=m["omega"], cost_s=m["cost_s"],
                         no_arrival=m["no_arrival"])
            if m["error"] > e or not math.isfinite(m["error"]):
                entry.update(error=m["error"], basis="measured against the DEM")
        levels[lev] = entry
    f1, f2 = levels["fem1d"], levels["fem2d"]
    if not question.heterogeneous and f1["error"] > f2["error"]:
        # for a uniform material the 2D run solves the 1D problem: it cannot beat the 1D FE's error
        f2.update(error=f1["error"], basis="the 1D FE's (a uniform material: the same solution)")
    where = _where(question.omega, material)
    if force is not None:
        if force not in LEVELS:
            raise InputError(f"force_model must be one of {', '.join(LEVELS)}, got {force!r}")
        e = levels[force]
        return Choice(force, f"forced by the scene (force_model = {force}); estimated error {_pct(e['error'])}",
                      {"error": e["error"], "basis": e["basis"], "cost_s": e.get("cost_s"), "levels": levels,
                       "forced": True})
    tol_s = _pct(tolerance) if question.observable != "energy_fraction" else f"{tolerance:g}"
    order = list(LEVELS)
    costs = [levels[lev].get("cost_s") for lev in LEVELS]
    by_cost = all(isinstance(c, (int, float)) and math.isfinite(c) for c in costs)
    if by_cost:  # the chart's measured costs rank the levels (stable: ties keep the nominal order)
        order = sorted(LEVELS, key=lambda lev: levels[lev]["cost_s"])
    for lev in order:
        e = levels[lev]
        if e["error"] <= tolerance:
            skipped = []  # one entry per distinct reason, levels that share it named together
            for s in order[:order.index(lev)]:
                why = _why_not(levels[s])
                if skipped and skipped[-1][1] == why:
                    skipped[-1][0].append(LABELS[s])
                else:
                    skipped.append(([LABELS[s]], why))
            skipped = [f"{' nor '.join(names)} ({why})" for names, why in skipped]
            reason = f"{where}: {LABELS[lev]} answers within {tol_s}: {e['why']}"
            if e.get("no_arrival"):
                reason += (f"; at omega = {e['measured_at']:g} neither it nor the DEM finds an arrival at this "
                           "threshold (measured)")
            elif "measured_error" in e:
                reason += f"; measured against the DEM at omega = {e['measured_at']:g}: {_pct(e['measured_error'])}"
            if skipped:
                reason += "; not " + ", ".join(skipped)
            if by_cost:
                reason += f"; levels ranked by their measured cost ({', '.join(order)})"
            return Choice(lev, reason, {"error": e["error"], "basis": e["basis"], "cost_s": e.get("cost_s"),
                                        "levels": levels, "order": order})
    raise AssertionError("the DEM level always answers")  # pragma: no cover


def _where(omega: float, mat) -> str:
    from cosserat.dispersion import band_gap

    gap = band_gap(mat)
    w = f"omega = {omega:g} omega*"
    if not gap:
        return f"{w} (the medium has no band gap)"
    lo, hi = gap
    if omega < lo:
        return f"{w} is {lo / omega:.3g}x below the band gap ({lo:.3g}-{hi:.3g} omega*)"
    if omega <= hi:
        return f"{w} is inside the band gap ({lo:.3g}-{hi:.3g} omega*)"
    return f"{w} is above the band gap ({lo:.3g}-{hi:.3g} omega*), on the optical branch"


def _pct(e: float) -> str:
    return "n/a" if not math.isfinite(e) else f"{100 * e:.3g} %"


def _why_not(e: dict) -> str:
    if not math.isfinite(e["model_error"]):
        return e["why"]
    if e["basis"].startswith("the 1D FE"):
        return "as the 1D FE: the same solution for a uniform material"
    if e["basis"] != "model":
        if not math.isfinite(e["error"]):
            return f"no arrival where the DEM has one, or the reverse, at omega = {e['measured_at']:g}"
        return f"{_pct(e['error'])} off the DEM at omega = {e['measured_at']:g}"
    return f"{_pct(e['error'])}"


def choices_for(questions, material, tolerance: float, force: str | None = None, chart: dict | None = None) -> list[dict]:
    """:func:`choose` for each question, as JSON-ready dicts with the question's fields."""
    return [{"question": asdict(q), "label": q.label, **choose(q, material, tolerance, force, chart).to_dict()}
            for q in questions]
