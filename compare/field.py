"""The field medium (``cosserat-field``) beside the DEM: its runs and what of the DEM it recovers.

:func:`simulate` runs the wall-driven experiment on the heterogeneous, locally anisotropic
reduced Cosserat medium of a packing's moduli grid (cosserat.field, 2D FE, the packing's own
sample: length L_x − 2 wall_width, height L_y, periodic in y), recording beside the slice means
the within-slice spread of θ (the incoherent rotation, :class:`cosserat.field.ThetaSpread`).

:func:`recovery` measures, for one contrast row (one polarization and ω), how much of the DEM's
departure from the homogeneous medium (``cosserat-static``: the same origin of α, the field's
mean) a field level recovers:

* ``localization``: the area between the near-wall energy-fraction curves,
  R = ∫(f_field − f_hom) dt / ∫(f_DEM − f_hom) dt over the DEM's recorded times (1: the field
  medium keeps the DEM's energy near the wall; 0: no more than the homogeneous medium);
  ``area_dem`` is the denominator [t0] (the DEM's excess, the seed's Fig. 13 against a continuum);
* ``incoherent``: the largest incoherent rotation (rms over slices of the within-slice spread)
  of the field medium over the DEM's, R_inc = max θ_inc,field / max θ_inc,DEM;
* ``incoherent_over_coherent``: max θ_inc / max θ_coh of the DEM and of the field level (the
  homogeneous medium has no incoherent rotation; in P waves its coherent one vanishes too).
"""
from __future__ import annotations

import math

import numpy as np

from .media import field_window


def simulate(mat, grid_file: str, wall_width: float, length: float, height: float, polarization: str,
             omega: float, amplitude: float, t_end: float, dt_out: float, per_slice: int | None = None,
             order: int = 1):
    """(WaveRun with ``theta_rms``, solver info, model description) of the field medium of
    ``grid_file`` (``dem moduli --grid``), about the homogeneous ``mat`` (its β, γ); ``per_slice``
    elements per d_max (None: :func:`cosserat.waves.default_resolution` of ``mat`` at ω)."""
    from cosserat.fem2d import load_moduli_grid
    from cosserat.field import ThetaSpread
    from cosserat.waves import build_model, run_waves

    grid = load_moduli_grid(grid_file, wall_width=wall_width)
    model = build_model(mat, length, height, omega, dim=2, order=order, n_per_slice=per_slice or None, grid=grid)
    spread = ThetaSpread(model)
    run, info = run_waves(model, polarization, omega, amplitude=amplitude, t_end=t_end, dt_out=dt_out,
                          frames=spread)
    th = spread.array()
    n = len(run.time)
    if th.shape[0] < n:  # pragma: no cover - the solver records every frame it passes to ``frames``
        raise RuntimeError(f"the field run recorded {n} frames but passed {th.shape[0]} states")
    run.theta_rms = th[:n]
    return run, info, model.describe()


def _area(t, f):
    ok = np.isfinite(f)
    return float(np.trapezoid(f[ok], t[ok])) if ok.sum() > 1 else float("nan")


def recovery(row: dict, hom: str = "cosserat-static") -> dict:
    """{field label: {localization, area_dem, area_field, incoherent, incoherent_over_coherent_dem,
    incoherent_over_coherent, final_fraction}} for the field levels of one contrast row (module
    doc); ``row``: a row of :meth:`compare.contrast.Contrast` (``dem`` and ``models`` observables)."""
    out = {}
    d = row["dem"]
    t = np.asarray(d["fraction_time"], float)
    fd = np.asarray(d["fraction"], float)

    def on_dem_times(o):
        tt, ff = np.asarray(o["fraction_time"], float), np.asarray(o["fraction"], float)
        ok = np.isfinite(ff)
        return np.interp(t, tt[ok], ff[ok]) if ok.sum() > 1 else np.full(t.shape, np.nan)

    fh = on_dem_times(row["models"][hom]) if hom in row["models"] else np.zeros_like(fd)
    a_dem = _area(t, fd - fh)

    def ratio(a, b):
        return a / b if (math.isfinite(a) and math.isfinite(b) and b > 0) else float("nan")

    for name, o in row["models"].items():
        if field_window(name) is None:
            continue
        fm = on_dem_times(o)
        a_f = _area(t, fm - fh)
        out[name] = {"window": field_window(name), "localization": ratio(a_f, a_dem), "area_dem": a_dem,
                     "area_field": a_f,
                     "incoherent": ratio(o["rotation_incoherent_max"], d["rotation_incoherent_max"]),
                     "incoherent_over_coherent_dem": ratio(d["rotation_incoherent_max"], d["rotation_coherent_max"]),
                     "incoherent_over_coherent": ratio(o["rotation_incoherent_max"], o["rotation_coherent_max"]),
                     "coherent": ratio(o["rotation_coherent_max"], d["rotation_coherent_max"]),
                     "final_fraction": {"dem": float(fd[-1]) if fd.size else float("nan"),
                                        "homogeneous": float(fh[-1]) if fh.size else float("nan"),
                                        "field": float(fm[-1]) if fm.size else float("nan")}}
    return out
