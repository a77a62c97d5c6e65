"""The couple modulus α fitted to the DEM's wave observables (not to its dispersion).

For a trial α (C11, G, ρ, J and β = γ = 0 held at the moduli's values, or at those of
``base``), every run of the reference waves file is repeated on the 1D continuum by
:class:`compare.contrast.Contrast` (same sample length, duration, recording interval and
observables), and the misfit is

    Φ(α) = Σ_runs Σ_obs e²,

e the relative velocity error (v_model/v_DEM − 1) for each velocity observable of
``observables`` (arrival_<rel>, first_signal, energy_velocity) and the rms difference of
the near-wall energy fractions for "energy_fraction"; terms where the DEM or the model has
no value (NaN) are left out and counted (``n_missing``). log α is scanned on ``grid``
(default 8 values from 0.01 to 1 K_N) and refined ``refine`` times (default 2) on a
7-point log grid between the best point's neighbours. Arrival times are read on the recorded frames, so
Φ is piecewise constant on the scale of the recording interval: the scan (``scan``) is the
honest picture of how well α is fixed, not a covariance.
"""
from __future__ import annotations

import math

import numpy as np

from cosserat.material import make_material
from powderwaves.errors import InputError

from .contrast import Contrast
from .fit import load_moduli

OBSERVABLES = ("arrival_0.01", "arrival_0.3", "first_signal", "energy_fraction")


class WaveObservableFit:
    """``WaveObservableFit(observables, grid, polarizations).compute(waves, moduli)``: sets
    ``alpha`` [K_N] (best), ``misfit`` (Φ at it), ``scan`` (list of {alpha, misfit, n_terms,
    n_missing}), ``material``; ``as_dict()``, ``plot(ax=None)`` (Φ against α, log axes)."""

    def __init__(self, observables=OBSERVABLES, grid=None, polarizations=("P", "S"), refine: int = 2):
        self.observables = tuple(observables)
        for q in self.observables:
            if not (q.startswith("arrival_") or q in ("first_signal", "energy_velocity", "energy_fraction")):
                raise InputError(f"unknown observable {q!r}")
        self.grid = np.asarray(grid if grid is not None else np.geomspace(0.01, 1.0, 8), float)
        if self.grid.size < 2 or np.any(self.grid <= 0):
            raise InputError("the alpha grid needs at least two positive values")
        self.polarizations = tuple(p.upper() for p in polarizations)
        self.refine = int(refine)

    def _misfit(self, alpha, runs, base):
        ths = sorted({float(q.split("_", 1)[1]) for q in self.observables if q.startswith("arrival_")}) or [0.01]
        mat = make_material(alpha=alpha, **base)
        c = Contrast(thresholds=ths).compute(runs, models={"m": mat})
        tot, n, miss = 0.0, 0, 0
        for row in c.rows:
            e = row["errors"]["m"]
            for q in self.observables:
                v = e.get(q)
                if v is None or not math.isfinite(v):
                    miss += 1
                    continue
                tot += v * v
                n += 1
        return tot, n, miss

    def compute(self, waves, moduli, base: dict | None = None):
        from .contrast import _runs_of

        attrs, runs = _runs_of(waves)
        runs = [r for r in runs if r.polarization.upper() in self.polarizations]
        if not runs:
            raise InputError("no run of the requested polarizations in the waves file")
        mod = load_moduli(moduli)
        b = dict(C11=float(mod["C11"]), G=float(mod.get("G", mod.get("mu"))), rho=float(mod["rho"]),
                 J=float(mod["J"]))
        b.update(base or {})
        self.base = b
        scan = []
        for a in self.grid:
            tot, n, miss = self._misfit(float(a), runs, b)
            scan.append({"alpha": float(a), "misfit": tot, "n_terms": n, "n_missing": miss})
        i = int(np.argmin([s["misfit"] for s in scan]))
        best = scan[i]
        for _ in range(self.refine):
            # a finer log grid between the best point's neighbours (Φ is too rugged for a
            # line search: the arrival times jump by one recording interval)
            srt = sorted(scan, key=lambda s: s["alpha"])
            j = next(n for n, s in enumerate(srt) if s is best)
            lo = srt[max(j - 1, 0)]["alpha"]
            hi = srt[min(j + 1, len(srt) - 1)]["alpha"]
            for a in np.geomspace(lo, hi, 9)[1:-1]:
                if any(abs(a / s["alpha"] - 1) < 1e-9 for s in scan):
                    continue
                tot, n, miss = self._misfit(float(a), runs, b)
                scan.append({"alpha": float(a), "misfit": tot, "n_terms": n, "n_missing": miss})
            best = min(scan, key=lambda s: s["misfit"])
        self.scan = sorted(scan, key=lambda s: s["alpha"])
        self.alpha = best["alpha"]
        self.misfit = best["misfit"]
        self.material = make_material(alpha=self.alpha, **b)
        self.on_edge = self.alpha in (float(self.grid.min()), float(self.grid.max()))
        return self

    def as_dict(self) -> dict:
        return {"alpha": self.alpha, "misfit": self.misfit, "on_grid_edge": self.on_edge,
                "observables": list(self.observables), "polarizations": list(self.polarizations),
                "scan": self.scan, "material": self.material.to_dict(),
                "units": {"alpha": "K_N", "misfit": "dimensionless (sum of squared relative errors)"}}

    def plot(self, ax=None):
        from powderwaves.style import pyplot

        plt = pyplot()
        if ax is None:
            _, ax = plt.subplots(figsize=(4.5, 3.5))
        a = [s["alpha"] for s in self.scan]
        ax.plot(a, [s["misfit"] for s in self.scan], "o-")
        ax.axvline(self.alpha, color="0.5", ls=":")
        ax.set_xscale("log")
        ax.set_xlabel(r"$\alpha$ [$K_N$]")
        ax.set_ylabel(r"misfit $\Phi$")
        return ax
