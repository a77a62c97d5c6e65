"""The figures of a study's report, drawn from its numbers (:class:`.results.Numbers`) and its
runs, each saved in ``figures/`` in the scene's formats: the force network of the first
sample; its dispersion map with the continuum branches; the seed's wave figures
(displacement and rotation against x, the energy fraction near the wall against t); the
velocities and near-wall energy fractions against ω of the DEM and every continuum; cost
against error of every level; the contrast stage's figures, copied.

Axes in the project's reduced units: lengths in d_max, time in t0, ω in ω*, velocities in
d_max ω*. A point without a value is drawn, not dropped (:func:`powderwaves.style.mark_missing`).
"""
from __future__ import annotations

import os
import shutil

import numpy as np

from powderwaves import observables as obs
from powderwaves.style import figure_style, mark_missing, savefig

from .results import _read


def _save(fig, figdir, name, formats) -> str:
    for ext in formats:
        savefig(fig, os.path.join(figdir, f"{name}.{ext}"))
    return os.path.join(figdir, f"{name}.png")


def draw(scene, pl, numbers, figdir: str) -> dict:
    """Every figure of the report (module doc) into ``figdir``: name → path of its PNG."""
    fmts, seeds, r = scene.report.formats, scene.experiment.samples, numbers.results
    figs = {}
    if scene.report.force_network:
        figs["force_network"] = force_network_figure(pl.packing[seeds[0]].path("packing.h5"), figdir, fmts)
    if numbers.dispersion0 is not None:
        figs["dispersion_map"] = dispersion_figure(numbers.dispersion0, numbers.materials, figdir, fmts)
    fca = cost_accuracy_figure(numbers.rows, numbers.own, scene.observables.tolerance, figdir, fmts)
    if fca:
        figs["cost_accuracy"] = fca
    figs.update(wave_figures(scene, pl, figdir))
    figs["velocities"] = velocities_figure(scene, r["waves"]["summary"], r["moduli"], figdir)
    figs.update(copy_contrast_figures(pl, seeds[0], figdir, fmts))
    return figs


def force_network_figure(packing_file, figdir, fmts) -> str:
    """figures/force_network: the contact forces of a packing (seed Fig. 1)."""
    from dem.io import read_packing
    from dem.plot import force_network

    with figure_style() as plt:
        pk = read_packing(packing_file)
        fig, ax = plt.subplots(figsize=(8, 8 * pk.lengths[1] / pk.lengths[0] + 0.6))
        force_network(pk, ax=ax)
        path = _save(fig, figdir, "force_network", fmts)
        plt.close(fig)
    return path


def dispersion_figure(d, materials, figdir, fmts) -> str:
    """figures/dispersion_map: the spectral functions of a DEM dispersion with each medium's
    branches and band-gap edges."""
    from ..plot_dispersion import dispersion_map_media

    with figure_style() as plt:
        ax = dispersion_map_media(d, materials)
        path = _save(ax[0].figure, figdir, "dispersion_map", fmts)
        plt.close(ax[0].figure)
    return path


def wave_figures(scene, pl, figdir) -> dict:
    """The seed's wave figures of the first sample, the DEM beside one continuum medium (the
    first of cosserat-fit, -omega0, -static, classical the study has): fields_{P,S}_w{ω} at
    the lowest and highest ω, energy_fraction_{P,S} at every ω."""
    ex, s0, fmts = scene.experiment, scene.experiment.samples[0], scene.report.formats
    cmodel = next((m for m in ("cosserat-fit", "cosserat-omega0", "cosserat-static", "classical")
                   if m in scene.models), scene.models[0])

    def runs(p, w):
        out = [("DEM", _read(pl.waves[(s0, p, w)]))]
        if (cmodel, s0, p, w) in pl.continuum:
            out.append((cmodel, _read(pl.continuum[(cmodel, s0, p, w)])))
        return out

    figs = {}
    with figure_style() as plt:
        for p in ex.polarizations:
            for w in sorted({min(ex.omegas), max(ex.omegas)}):
                fig = fields_figure(plt, runs(p, w), p, w)
                figs[f"fields_{p}_w{w:g}"] = _save(fig, figdir, f"fields_{p}_w{w:g}", fmts)
                plt.close(fig)
            fig = energy_fraction_figure(plt, {w: runs(p, w) for w in sorted(ex.omegas)}, p,
                                         scene.observables.near_wall)
            figs[f"energy_fraction_{p}"] = _save(fig, figdir, f"energy_fraction_{p}", fmts)
            plt.close(fig)
    return figs


def fields_figure(plt, runs, p: str, w: float):
    """The drive's displacement component and the rotations (÷ A) against the distance from
    the driven wall at five times, one row per (label, run) of ``runs``."""
    fig, ax = plt.subplots(len(runs), 2, figsize=(10, 3.3 * len(runs)), squeeze=False, constrained_layout=True)
    comp = "u_x" if p == "P" else "u_y"
    for row, (label, r) in zip(ax, runs):
        n = len(r.time)
        idx = np.unique(np.linspace(n // 5, n - 1, 5).astype(int)) if n else []
        u = obs.drive_component(r)
        for i in idx:
            x = r.x - r.wall_x  # distance from the driven wall, the same axis for every model
            row[0].plot(x, u[i] / r.amplitude, label=rf"$t$ = {r.time[i]:.3g} $t_0$")
            line, = row[1].plot(x, r.theta[i] / r.amplitude)
            if r.theta_rms is not None:
                row[1].plot(x, r.theta_rms[i] / r.amplitude, ls="--", lw=0.8, color=line.get_color())
        row[0].set(xlabel=r"distance from the driven wall $x$ [$d_{\max}$]", ylabel=rf"${comp}/A$",
                   title=rf"{label}: {p}, $\omega$ = {w:g} $\omega^*$")
        row[1].set(xlabel=r"distance from the driven wall $x$ [$d_{\max}$]", ylabel=r"$\theta\,d_{\max}/A$"
                   + (r" (dashed: $\theta_{\rm rms}$)" if r.theta_rms is not None else ""),
                   title="rotations")
        row[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


def energy_fraction_figure(plt, runs_by_omega: dict, p: str, near_wall: float):
    """The fraction of the energy within ``near_wall`` [d_max] of the driven wall against time,
    one colour per ω, the DEM solid and the continuum (the second run of each ω) dashed."""
    fig, ax = plt.subplots(figsize=(8, 4))
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(runs_by_omega)))
    for (w, runs), c in zip(runs_by_omega.items(), colors):
        for (label, r), ls in zip(runs, ("-", "--")):
            ax.plot(r.time, obs.energy_fraction_near_wall(r, near_wall), color=c, ls=ls, label=f"{label} {w:g}")
    ax.set(xlabel=r"$t$ [$t_0$]", ylabel=rf"energy fraction within {near_wall:g} $d_{{\max}}$ of the wall",
           title=f"{p} waves", ylim=(0, 1.05))
    ax.legend(title=r"model, $\omega/\omega^*$", fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return fig


def velocities_figure(scene, summary: dict, moduli: dict, figdir) -> str:
    """figures/velocities: time of flight (with the DEM's precursors), energy-front velocity and
    the final near-wall energy fraction against ω, the DEM and each continuum (mean ± sd over
    the samples; seed Figs. 14, 15), the static C_p or C_s dotted."""
    ex, o = scene.experiment, scene.observables
    panels = (("tof_velocity", f"time of flight at {100 * o.rel:g} % of A [$d_{{\\max}}\\omega^*$]"),
              ("energy_velocity", "energy front [$d_{\\max}\\omega^*$]"),
              ("energy_fraction_near_wall", f"final energy fraction within {o.near_wall:g} $d_{{\\max}}$"))
    with figure_style() as plt:
        fig, ax = plt.subplots(len(ex.polarizations), 3, figsize=(14, 3.6 * len(ex.polarizations)), squeeze=False,
                               constrained_layout=True)
        for row, p in zip(ax, ex.polarizations):
            for a, (n, lab) in zip(row, panels):
                _velocity_panel(a, scene, summary, moduli, p, n, lab)
        seen = {}
        for a in ax.flat:
            for h, lab in zip(*a.get_legend_handles_labels()):
                seen.setdefault(lab, h)
        fig.legend(list(seen.values()), list(seen.keys()), loc="outside right upper", fontsize=8)
        path = _save(fig, figdir, "velocities", scene.report.formats)
        plt.close(fig)
    return path


def _velocity_panel(a, scene, summary, moduli, p: str, n: str, lab: str) -> None:
    """One panel of :func:`velocities_figure`: observable ``n`` of polarization ``p``."""
    from matplotlib.ticker import NullFormatter

    from ..media import COLORS, MARKERS

    o, ws = scene.observables, sorted(scene.experiment.omegas)
    styles = {m: (COLORS[m], MARKERS[m] + ("-" if m == "dem" else "--")) for m in COLORS}
    for i, m in enumerate(["dem"] + scene.models):
        c, st = styles.get(m, ("gray", "x-"))
        vals = [summary[m][f"{p}|{w:g}"][n] for w in ws]
        y = np.array([v["mean"] if v["mean"] is not None else np.nan for v in vals], float)
        e = np.array([v["std"] if v["std"] is not None else 0.0 for v in vals], float)
        name = "DEM" if m == "dem" else m
        a.errorbar(ws, y, yerr=e, fmt=st, color=c, ms=4, capsize=2,
                   label=name + (" (± sd over samples)" if len(scene.experiment.samples) > 1 else ""))
        # a frequency with no measured value is shown, not dropped; one row per model
        mark_missing(a, ws, y, label=f"{name}: not measured", color=c, marker="x", edge=0.04 * i)
    if n == "tof_velocity":  # the DEM's precursors beside its bulk arrival
        for pn, ls, lab_ in (("front_velocity", ":", f"DEM front at {100 * o.front_rel:g} % of A (precursor)"),
                             ("first_signal_velocity", "-.",
                              f"DEM first signal at {100 * o.first_rel:g} % of each slice's max (precursor)")):
            yv = [summary["dem"][f"{p}|{w:g}"][pn]["mean"] for w in ws]
            a.plot(ws, [np.nan if v is None else v for v in yv], ls=ls, color="0.35", lw=1.2, label=lab_)
    if n != "energy_fraction_near_wall":
        ref = moduli["Cp" if p == "P" else "Cs"]["mean"]
        if ref:
            a.axhline(ref, color="0.4", ls=":", lw=0.9, label=f"static $C_{{{'p' if p == 'P' else 's'}}}$")
    if len(ws) > 1:
        a.set_xscale("log")
        a.set_xticks(ws, [f"{w:g}" for w in ws])  # only the swept ω: no crowded log ticks
        a.xaxis.set_minor_formatter(NullFormatter())
    a.set(xlabel=r"$\omega/\omega^*$", ylabel=lab, title=f"{p} waves")


def copy_contrast_figures(pl, s0, figdir, fmts) -> dict:
    """The contrast stage's figures of sample ``s0``, copied as figures/contrast_*."""
    figs = {}
    e = pl.contrast.get(s0)
    if e is None:
        return figs
    for f in sorted(os.listdir(e.path("figures"))):
        stem, ext = os.path.splitext(f)
        if ext.lstrip(".") in fmts:
            shutil.copy(e.path(os.path.join("figures", f)), os.path.join(figdir, f"contrast_{f}"))
        if ext == ".png":
            figs[f"contrast_{stem}"] = os.path.join(figdir, f"contrast_{f}")
    return figs


def cost_accuracy_figure(rows: list, own: dict, tolerance: float, figdir: str, fmts) -> str | None:
    """figures/cost_accuracy: error against cost, one point per level and question, in three
    panels (velocities, energy fraction, dispersion), the study's chosen level ringed."""
    from ..media import COLORS

    if not rows:
        return None
    marker = {"analytic": "s", "fem1d": "^", "fem2d": "D", "dem": "o"}
    panels = [("velocities", lambda r: r["branch"] is None and r["observable"] != "energy_fraction_near_wall"),
              ("energy fraction near the wall", lambda r: r["observable"] == "energy_fraction_near_wall"),
              ("dispersion branches", lambda r: r["branch"] is not None)]
    panels = [(t, f) for t, f in panels if any(f(r) for r in rows)]
    chosen = {id(v) for v in own.values() if v is not None}
    with figure_style() as plt:
        fig, axs = plt.subplots(1, len(panels), figsize=(4.6 * len(panels) + 2.2, 4.0), squeeze=False,
                                constrained_layout=True)
        costs = [r["cost_s"] for r in rows if r["cost_s"]]
        cmin = max(min(costs) / 3, 1e-7) if costs else 1e-6
        floor, top = 1e-4, 10.0
        for a, (title, f) in zip(axs[0], panels):
            for r in rows:
                if not f(r) or r["level"] == "dem":
                    continue
                x = r["cost_s"] or cmin
                y = top if r["error"] is None else min(max(r["error"], floor), top)
                a.plot(x, y, marker[r["level"]], color=COLORS.get(r["medium"], "gray"), ms=5, alpha=0.8, mfc="none"
                       if r["error"] is None else None, ls="none")
                if id(r) in chosen:
                    a.plot(x, y, "o", ms=11, mfc="none", mec="k", mew=1.0, ls="none")
            dem = [r for r in rows if f(r) and r["level"] == "dem" and r["cost_s"]]
            for r in dem:
                a.plot(r["cost_s"], floor, "o", color="k", ms=5, ls="none")
                if id(r) in chosen:
                    a.plot(r["cost_s"], floor, "o", ms=11, mfc="none", mec="k", mew=1.0, ls="none")
            a.axhline(tolerance, color="0.4", ls=":", lw=1.0)
            a.set_xscale("log")
            a.set_yscale("log")
            from matplotlib.ticker import LogLocator, NullFormatter

            a.xaxis.set_major_locator(LogLocator(base=10, numticks=6))  # decades only: minor labels overlap
            a.xaxis.set_minor_formatter(NullFormatter())
            a.set_ylim(floor / 2, top * 2)
            a.set(xlabel="cost [s, this run]", ylabel="error against the DEM", title=title)
        from matplotlib.lines import Line2D

        h = [Line2D([], [], color=c, marker="s", ls="none", label=m) for m, c in COLORS.items() if m != "dem"
             and any(r["medium"] == m for r in rows)]
        h += [Line2D([], [], color="0.3", marker=mk, ls="none", mfc="none", label=lv) for lv, mk in marker.items()
              if any(r["level"] == lv for r in rows)]
        h += [Line2D([], [], color="k", marker="o", ms=11, mfc="none", ls="none", label="chosen by this study"),
              Line2D([], [], color="0.4", ls=":", label=f"tolerance {tolerance:g}")]
        fig.legend(handles=h, loc="outside right upper", fontsize=8)
        path = _save(fig, figdir, "cost_accuracy", fmts)
        plt.close(fig)
    return path
