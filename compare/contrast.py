"""The DEM's wall-driven waves against continua, on the same observables from the same code.

For every run (polarization, ω) of a reference waves file (``dem waves``), each continuum
model is run on the 1D finite-element sample of :mod:`cosserat.waves` with the reference's
free length (``run.length``, distances from the driven wall's face), drive amplitude, duration
(its last recorded time) and recording interval, and both are measured with
:mod:`powderwaves.observables`:

* arrival velocity at each threshold ``rel`` (1, 2, 5, 10, 30, 50 % of the drive
  amplitude; :func:`~powderwaves.observables.tof_velocity`) [d_max ω*];
* first-signal velocity (each slice timed at 1 % of its own maximum) [d_max ω*];
* energy(-front) velocity [d_max ω*];
* the energy fraction within ``width`` (10 d_max) of the driven wall against time (the DEM's
  wall grains count in it, the continuum has no wall mass: the two differ by the wall's
  kinetic energy while it is driven, t < 2π/ω, and not after, when the wall is at rest);
* the largest coherent (slice-mean) and incoherent (within-slice, DEM only) rotation [rad].

Media (``models`` overrides; the names of :mod:`compare.media`): ``classical`` (isotropic
elasticity with the moduli's C11 and G), ``cosserat-static`` (the reduced Cosserat medium
with the body-moment α), ``cosserat-omega0`` (α = J ω0²/4 from the measured free rotation,
when the moduli have ω0) and ``cosserat-fit`` (the medium of ``compare fit``: its fit.json, a
:class:`compare.fit.CosseratFit` or a Material), when given. A medium given as runs (a waves
path or a list of WaveRun: the study passes its continuum stage's) is read, not solved. The
field medium (``cosserat-field-wW``, compare.field) is given as runs or as a moduli grid
(``grids``: solved in 2D on the packing's sample) and may cover a subset of the reference's
runs (2D runs are dear); each row with a field level also has ``field``, what of the DEM's
localization and incoherent rotation it recovers (:func:`compare.field.recovery`).

Error metrics, per model and observable: for a velocity v, the relative error
v_model/v_DEM − 1 at each (polarization, ω), summarized by its root mean square over the
runs where both are finite (``n``) with the number of runs where exactly one of them is
missing (``n_missing``: a model that sees no arrival where the DEM does, or the reverse); for
the energy fraction f(t), the rms difference √⟨(f_model − f_DEM)²⟩ over the DEM's recorded
times (f is dimensionless, in [0, 1]), the model's curve interpolated on the DEM's times.
"""
from __future__ import annotations

import math
import os

import numpy as np

from cosserat.material import Material
from powderwaves import observables as obs
from powderwaves.errors import InputError
from powderwaves.style import mark_missing

from .media import CLASSICAL_ALPHA, COLORS, color, field_label, field_window, fitted_material  # noqa: F401 - one vocabulary (compare.media)
from .media import material as medium_material

THRESHOLDS = (0.01, 0.02, 0.05, 0.1, 0.3, 0.5)

def _runs_of(src):
    """(attrs, runs) of a waves path, an (attrs, runs) pair or a list of WaveRun."""
    if isinstance(src, (str, os.PathLike)):
        from powderwaves.wavefile import read_waves

        if not os.path.exists(os.fspath(src)):
            raise InputError(f"waves file not found: {os.fspath(src)}")
        return read_waves(src)
    if isinstance(src, tuple) and len(src) == 2:
        return src
    if isinstance(src, list):
        return {}, src
    raise InputError(f"waves must be a file path or a list of runs, got {type(src).__name__}")


def measure(run, thresholds=THRESHOLDS, width: float = 10.0, skip: float = 5.0) -> dict:
    """The contrast's observables of one run (module doc); velocities in d_max ω*, time in t0."""
    coh, inc = obs.rotation_parts(run)
    return {
        "arrival": {f"{r:g}": obs.tof_velocity(run, rel=r, skip=skip) for r in thresholds},
        "first_signal": obs.first_signal_velocity(run, rel=0.01, skip=skip),
        "energy_velocity": obs.energy_velocity(run, skip=skip),
        "fraction_time": np.asarray(run.time, float),
        "fraction": obs.energy_fraction_near_wall(run, width),
        "rotation_coherent_max": float(np.max(coh)) if len(coh) else float("nan"),
        "rotation_incoherent_max": float(np.max(inc)) if inc is not None and len(inc) else float("nan"),
    }


def _rel(a, b):
    return a / b - 1 if (math.isfinite(a) and math.isfinite(b) and b != 0) else float("nan")


def _l2(t_ref, f_ref, t, f):
    ok = np.isfinite(f)
    okr = np.isfinite(f_ref)
    if ok.sum() < 2 or okr.sum() < 2:
        return float("nan")
    fm = np.interp(t_ref[okr], t[ok], f[ok])
    return float(np.sqrt(np.mean((fm - f_ref[okr]) ** 2)))


class Contrast:
    """The reference (DEM) waves against continuum models (module doc).

    ``Contrast(thresholds, width, skip, order).compute(waves, moduli, fit=None, models=None)``:
    ``waves`` a waves file (or runs); ``moduli`` the moduli JSON/dict (C11, G, alpha, rho, J,
    area) — needed to build the default models; ``fit`` adds the fitted medium; ``models``
    ({name: Material | waves path | runs}) replaces the defaults. Sets ``rows`` (one per
    reference run: polarization, omega, C (static C_p or C_s), ``dem`` and ``models``
    observables, per-run ``errors``), ``errors`` ({model: {observable: summary}}),
    ``materials``, ``runs`` ({model: [WaveRun]}); ``as_dict()``, ``plot(ax=None)`` (the
    arrival velocity against threshold), ``save_figures(dir)``, ``table_text()``.
    """

    def __init__(self, thresholds=THRESHOLDS, width: float = 10.0, skip: float = 5.0, order: int = 1):
        th = [float(r) for r in thresholds]
        if not th or any(not (0 < r < 1) for r in th):
            raise InputError(f"thresholds must be fractions in (0, 1), got {thresholds!r}")
        if not (width > 0):
            raise InputError(f"width must be positive, got {width!r}")
        self.thresholds = tuple(th)
        self.width = float(width)
        self.skip = float(skip)
        self.order = int(order)

    # ---- the continuum runs ----------------------------------------------------------
    def _simulate(self, mat: Material, ref, height: float):
        from cosserat.waves import build_model, run_waves

        if not (ref.length > 2):
            raise InputError(f"reference run has no usable sample length ({ref.length!r} d_max)")
        model = build_model(mat, ref.length, height, ref.omega, order=self.order)
        t = np.asarray(ref.time, float)
        dt_out = float(np.median(np.diff(t))) if t.size > 1 else None
        # a quarter interval past the last recorded time, so that rounding cannot drop the last frame
        t_end = float(t[-1]) + (0.25 * dt_out if dt_out else 0.0)
        run, info = run_waves(model, ref.polarization, ref.omega, amplitude=ref.amplitude, t_end=t_end, dt_out=dt_out)
        return run

    def _simulate_field(self, mat: Material, grid_file: str, ref, height: float):
        from .field import simulate

        t = np.asarray(ref.time, float)
        dt_out = float(np.median(np.diff(t))) if t.size > 1 else 0.5
        run, _, _ = simulate(mat, grid_file, ref.wall_x, ref.length, height, ref.polarization, ref.omega,
                             ref.amplitude, float(t[-1]) + 0.25 * dt_out, dt_out, order=self.order)
        return run

    def compute(self, waves, moduli=None, fit=None, models=None, grids=None):
        """``grids``: {window [d_max] or label: moduli grid file} of field levels solved here
        (with the moduli's cosserat-static medium as their mean)."""
        attrs, ref_runs = _runs_of(waves)
        if not ref_runs:
            raise InputError("the reference waves file has no run")
        mod = None
        if moduli is not None:
            from .fit import load_moduli

            mod = load_moduli(moduli)
        models = _media(mod, fit, models)
        grid_files = {}
        for w, g in (grids or {}).items():
            if mod is None:
                raise InputError("moduli are needed to build the field medium")
            grid_files[w if isinstance(w, str) else field_label(w)] = g
        base = medium_material("cosserat-static", mod) if grid_files else None
        self.materials = {n: (m.to_dict() if isinstance(m, Material) else None) for n, m in models.items()}
        given = {}
        for name, m in models.items():
            if not isinstance(m, Material):
                _, rr = _runs_of(m)
                given[name] = {(r.polarization, round(float(r.omega), 12)): r for r in rr}
        Cp = Cs = None
        if mod is not None:
            Cp = float(mod.get("Cp") or math.sqrt(mod["C11"] / mod["rho"]))
            Cs = float(mod.get("Cs") or math.sqrt(float(mod.get("G", mod.get("mu"))) / mod["rho"]))
        self.Cp, self.Cs = Cp, Cs
        self.runs = {n: [] for n in list(models) + list(grid_files)}
        rows = []
        for ref in ref_runs:
            height = 1.0
            if mod is not None and mod.get("area") and math.isfinite(ref.length):
                height = float(mod["area"]) / (ref.length + 2 * ref.wall_x)
            row = {"polarization": ref.polarization, "omega": float(ref.omega),
                   "C": (Cp if ref.polarization == "P" else Cs), "length": float(ref.length),
                   "dem": measure(ref, self.thresholds, self.width, self.skip), "models": {}, "errors": {}}
            for name, m in list(models.items()) + list(grid_files.items()):
                if name in grid_files:
                    run = self._simulate_field(base, m, ref, height)
                elif isinstance(m, Material):
                    run = self._simulate(m, ref, height)
                else:
                    run = given[name].get((ref.polarization, round(float(ref.omega), 12)))
                    if run is None:
                        if field_window(name) is not None:
                            continue  # a field level runs a subset of the questions
                        raise InputError(f"model {name!r} has no run at {ref.polarization} omega={ref.omega:g}")
                self.runs[name].append(run)
                o = measure(run, self.thresholds, self.width, self.skip)
                row["models"][name] = o
                row["errors"][name] = _errors(o, row["dem"])
            if any(field_window(n) is not None for n in row["models"]):
                from .field import recovery

                row["field"] = recovery(row)
            rows.append(row)
        self.rows = rows
        self.reference_model = attrs.get("model") if isinstance(attrs, dict) else None
        self.errors = self._summarize()
        return self

    def _summarize(self) -> dict:
        out = {}
        names = list(self.runs)
        keys = [f"arrival_{r:g}" for r in self.thresholds] + ["first_signal", "energy_velocity"]
        for name in names:
            s = {}
            for pol in ("P", "S", "all"):
                rows = [r for r in self.rows if (pol == "all" or r["polarization"] == pol) and name in r["errors"]]
                if not rows:
                    continue
                d = {}
                for q in keys:
                    v = np.array([r["errors"][name][q] for r in rows], float)
                    ok = np.isfinite(v)
                    d[q] = {"rms_relative_error": float(np.sqrt(np.mean(v[ok] ** 2))) if ok.any() else float("nan"),
                            "n": int(ok.sum()),
                            "n_missing": int(sum(r["errors"][name]["_missing"][q] for r in rows))}
                v = np.array([r["errors"][name]["energy_fraction"] for r in rows], float)
                ok = np.isfinite(v)
                d["energy_fraction"] = {"rms_l2": float(np.sqrt(np.mean(v[ok] ** 2))) if ok.any() else float("nan"),
                                        "n": int(ok.sum())}
                s[pol] = d
            out[name] = s
        return out

    # ---- output ------------------------------------------------------------------------
    def as_dict(self) -> dict:
        def clean(o):
            return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in o.items()}

        rows = []
        for r in self.rows:
            rows.append({**{k: r[k] for k in ("polarization", "omega", "C", "length")},
                         "dem": clean(r["dem"]), "models": {n: clean(o) for n, o in r["models"].items()},
                         "errors": {n: {k: v for k, v in e.items() if k != "_missing"} for n, e in r["errors"].items()},
                         **({"field": r["field"]} if "field" in r else {})})
        return {"thresholds": list(self.thresholds), "width": self.width, "skip": self.skip,
                "reference_model": self.reference_model, "Cp_static": self.Cp, "Cs_static": self.Cs,
                "models": self.materials, "errors": self.errors, "runs": rows,
                "metric": {"velocities": "relative error v_model/v_DEM - 1; summary: rms over runs where both finite, "
                                         "n_missing = runs where exactly one is NaN",
                           "energy_fraction": "rms over the DEM's times of f_model - f_DEM (dimensionless)"},
                "units": {"omega": "omega*", "velocity": "d_max omega*", "time": "t0", "width": "d_max",
                          "rotation": "rad"}}

    def _norm(self, row):
        return row["C"] if row["C"] else 1.0

    def plot(self, ax=None, polarization: str = "S", omega: float | None = None):
        """Arrival velocity (÷ static C_p or C_s when known) against threshold for one run
        (default: the lowest ω of ``polarization``); missing points (no arrival) drawn as
        open triangles on the lower axis. Returns the axes."""
        from powderwaves.style import pyplot

        plt = pyplot()
        if ax is None:
            _, ax = plt.subplots(figsize=(4.5, 3.5))
        rows = [r for r in self.rows if r["polarization"] == polarization.upper()]
        if not rows:
            raise InputError(f"no {polarization} run in the contrast")
        row = rows[0] if omega is None else min(rows, key=lambda r: abs(r["omega"] - omega))
        self._plot_arrival(ax, row)
        ax.legend(fontsize=7)
        return ax

    def _plot_arrival(self, ax, row):
        C = self._norm(row)
        th = np.array(self.thresholds)
        series = [("dem", row["dem"])] + list(row["models"].items())
        for i, (name, o) in enumerate(series):
            v = np.array([o["arrival"][f"{r:g}"] for r in th], float) / C
            c = color(name)
            style = dict(marker="o", ms=4, ls="-" if name != "dem" else "none")
            ax.plot(th, v, color=c, label="DEM" if name == "dem" else name, **style)
            # one row per series on the lower axis, so that coinciding misses stay visible; one legend
            # entry for all (save_figures)
            mark_missing(ax, th, v, label="_nolegend_", color=c, marker="v", edge=0.03 + 0.05 * i)
        ax.set_xscale("log")
        _plain_log_ticks(ax, th)
        ax.set_xlabel(r"threshold / drive amplitude")
        lab = r"$C_p$" if row["polarization"] == "P" else r"$C_s$"
        ax.set_ylabel(r"$v_{\rm arrival}$ / " + lab if row["C"] else r"$v_{\rm arrival}$ [$d_{\max}\omega^*$]")
        ax.set_title(_panel_title(row["polarization"], row["omega"]), fontsize=9)

    def save_figures(self, outdir) -> list[str]:
        """arrival_{P,S}, velocities, energy_fraction_{P,S} (PNG and PDF) in ``outdir``."""
        from powderwaves.style import figure_style, save_formats

        files = []
        os.makedirs(outdir, exist_ok=True)
        with figure_style() as plt:
            # numbers as text, not mathtext: every distinct tick label of the grids would be a
            # mathtext parse (~10 ms each, per output format)
            plt.rcParams["axes.formatter.use_mathtext"] = False

            def save(fig, stem):
                files.extend(save_formats(fig, outdir, stem))
                plt.close(fig)

            for pol in ("P", "S"):
                rows = [r for r in self.rows if r["polarization"] == pol]
                if not rows:
                    continue
                n = len(rows)
                nc = min(3, n)
                nr = int(math.ceil(n / nc))
                fig, axs = plt.subplots(nr, nc, figsize=(3.6 * nc, 3.0 * nr), squeeze=False)
                for a, r in zip(axs.flat, rows):
                    self._plot_arrival(a, r)
                _outer_labels(axs, n, nc)
                axs.flat[0].plot([], [], "kv", mfc="none", label="no arrival (NaN)")
                axs.flat[0].legend(fontsize=7)
                fig.tight_layout()
                save(fig, f"arrival_{pol}")
                fig, axs = plt.subplots(nr, nc, figsize=(3.6 * nc, 3.0 * nr), squeeze=False)
                for a, r in zip(axs.flat, rows):
                    a.plot(r["dem"]["fraction_time"], r["dem"]["fraction"], "k-", lw=2, label="DEM")
                    for name, o in r["models"].items():
                        a.plot(o["fraction_time"], o["fraction"], color=color(name), lw=1, label=name)
                    a.set_xlabel(r"$t$ [$t_0$]")
                    a.set_ylabel(rf"$E(x < {self.width:g}\,d_{{\max}})/E$")
                    a.set_title(_panel_title(pol, r["omega"]), fontsize=9)
                    a.set_ylim(-0.02, 1.02)
                _outer_labels(axs, n, nc)
                axs.flat[0].legend(fontsize=7)
                fig.tight_layout()
                save(fig, f"energy_fraction_{pol}")
            fig, axs = plt.subplots(2, 2, figsize=(8, 6), squeeze=False)
            for j, pol in enumerate(("P", "S")):
                rows = [r for r in self.rows if r["polarization"] == pol]
                if not rows:
                    axs[0, j].axis("off")
                    axs[1, j].axis("off")
                    continue
                w = np.array([r["omega"] for r in rows])
                C = np.array([self._norm(r) for r in rows])
                for i, (q, lab) in enumerate((("first_signal", "first-signal"), ("energy_velocity", "energy"))):
                    a = axs[i, j]
                    names = list(dict.fromkeys(n for r in rows for n in r["models"]))
                    for n_s, name in enumerate(["dem"] + names):
                        v = np.array([(r["dem"] if name == "dem" else r["models"].get(name, {q: np.nan}))[q]
                                      for r in rows], float) / C
                        c = color(name)
                        a.plot(w, v, marker="o", ms=4, color=c, ls="none" if name == "dem" else "-",
                               label="DEM" if name == "dem" else name)
                        mark_missing(a, w, v, label="_nolegend_", color=c, marker="v", edge=0.03 + 0.05 * n_s)
                    a.set_xscale("log")
                    if len(w) > 1:  # only the swept ω labelled: the log axis's minor labels overlap
                        from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

                        a.xaxis.set_major_locator(FixedLocator(sorted(set(w))))
                        a.set_xticklabels([f"{x:g}" for x in sorted(set(w))], fontsize=7)
                        a.xaxis.set_minor_locator(NullLocator())
                        a.xaxis.set_minor_formatter(NullFormatter())
                    a.set_xlabel(r"$\omega$ [$\omega^*$]")
                    cl = r"$C_p$" if pol == "P" else r"$C_s$"
                    a.set_ylabel(rf"$v_{{\rm {lab.split('-')[0]}}}$ / {cl}" if rows[0]["C"] else
                                 r"$v$ [$d_{\max}\omega^*$]")
                    a.set_title(f"{pol}: {lab} velocity", fontsize=9)
            axs[0, 0].plot([], [], "kv", mfc="none", label="missing (NaN)")
            axs[0, 0].legend(fontsize=7)
            fig.tight_layout()
            save(fig, "velocities")
        return files

    def table_text(self) -> str:
        """The arrival velocity at 1 % and 30 % (÷ C_p or C_s) for the DEM and each model."""
        names = list(self.runs)
        head = f"{'pol':>3} {'omega':>6} | " + " | ".join(f"{n:>17}" for n in ["dem"] + names)
        lines = [head, " " * 11 + "| " + " | ".join(f"{'v1%/C  v30%/C':>17}" for _ in range(len(names) + 1))]
        k1, k30 = "0.01", "0.3"
        for r in self.rows:
            C = self._norm(r)
            cells = []
            for o in [r["dem"]] + [r["models"].get(n, {"arrival": {}}) for n in names]:
                a = o["arrival"].get(k1, float("nan")) / C
                b = o["arrival"].get(k30, float("nan")) / C
                cells.append(f"{a:7.3f} {b:8.3f} ")
            lines.append(f"{r['polarization']:>3} {r['omega']:6.3g} | " + " | ".join(f"{c:>17}" for c in cells))
        return "\n".join(lines)


def _panel_title(pol: str, omega: float) -> str:
    # plain text: a grid of panels lays out each title, and mathtext costs a parse per string
    return f"{pol}, ω = {omega:g} ω*"


def _plain_log_ticks(ax, at) -> None:
    """Major ticks of a log axis at ``at``, labelled as numbers; no minor ticks (fewer labels
    to lay out than the 10ⁿ mathtext of the default formatter)."""
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullFormatter, NullLocator

    at = sorted(set(float(x) for x in at))
    ax.xaxis.set_major_locator(FixedLocator(at))
    ax.xaxis.set_major_formatter(FixedFormatter([f"{x:g}" for x in at]))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _outer_labels(axs, n: int, nc: int) -> None:
    """A grid of ``n`` panels in ``nc`` columns: axis labels on the left column and the bottom
    panel of each column only; the unused panels switched off."""
    flat = list(axs.flat)
    for i, a in enumerate(flat[:n]):
        if i % nc:
            a.set_ylabel("")
        if i + nc < n:
            a.set_xlabel("")
    for a in flat[n:]:
        a.axis("off")


def _media(mod, fit, models) -> dict:
    """The continuum media to solve: ``models`` as given (plus the fitted medium of ``fit``), or
    by default the classical, static, ω0 (when the moduli have it) and fitted media of ``mod``."""
    if models is not None:
        return {**models, "cosserat-fit": fitted_material(fit)} if fit is not None else models
    if mod is None:
        raise InputError("moduli are needed to build the continuum models")
    if mod.get("alpha") is None:
        raise InputError("moduli lack the static couple modulus 'alpha'")
    models = {"classical": medium_material("classical", mod),
              "cosserat-static": medium_material("cosserat-static", mod)}
    if mod.get("omega0"):
        models["cosserat-omega0"] = medium_material("cosserat-omega0", mod)
    if fit is not None:
        models["cosserat-fit"] = fitted_material(fit)
    return models


def _errors(o: dict, d: dict) -> dict:
    """A medium's observables ``o`` against the DEM's ``d``: the relative errors of the arrivals,
    the first signal and the energy velocity, the L2 distance of the near-wall fraction curves,
    and which of them one side measured and the other did not (``_missing``)."""
    e = {f"arrival_{r}": _rel(o["arrival"][r], d["arrival"][r]) for r in o["arrival"]}
    e["first_signal"] = _rel(o["first_signal"], d["first_signal"])
    e["energy_velocity"] = _rel(o["energy_velocity"], d["energy_velocity"])
    e["energy_fraction"] = _l2(d["fraction_time"], d["fraction"], o["fraction_time"], o["fraction"])
    e["_missing"] = {q: (math.isfinite(o[q]) != math.isfinite(d[q])) for q in ("first_signal", "energy_velocity")}
    e["_missing"].update({f"arrival_{r}": (math.isfinite(o["arrival"][r]) != math.isfinite(d["arrival"][r]))
                          for r in o["arrival"]})
    return e
