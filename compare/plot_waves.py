"""Figures of a waves file (seed Figs. 3-15), drawn from any file in the powderwaves.wavefile layout.

Per run (polarization, ω): ``<pol>_w<ω>_fields.png`` — displacement along the drive and the
slice-mean rotation θ (with the incoherent spread θ_rms dashed) against x at several times
(seed Figs. 3, 4, 6, 7); ``<pol>_w<ω>_energy.png`` — energy per slice against x at several
times (Figs. 5, 8-12). Per polarization: ``<pol>_energy_fraction.png`` — fraction of the
energy within 10 d_max of the driven wall against time, all frequencies (Fig. 13), the time
the front of the polarization's static velocity reaches the far wall marked;
``<pol>_energy_map.png`` — energy per slice in the (x, t) plane for the lowest and highest ω;
``velocities.png`` — time-of-flight and energy-front velocities against ω for P and S with the
static C_p, C_s when the file records them (a DEM file's ``Cp_static``, ``Cs_static``, a
continuum file's material) (Figs. 14, 15); a frequency without a measured
arrival is drawn as a hollow marker on the lower edge ("no arrival").
Units: x in d_max, t in t0, energies in K_N d_max², velocities in d_max ω*.
"""
from __future__ import annotations

import os

import numpy as np

from powderwaves import observables as obs
from powderwaves import style as st
from powderwaves.style import figure_style, savefig


def _times_idx(run, k=5):
    n = len(run.time)
    return np.unique(np.linspace(n // k, n - 1, k).astype(int)) if n else np.zeros(0, int)


def _tag(run):
    return f"{run.polarization}_w{run.omega:g}"


def _title(run):
    return f"{run.polarization}, " + st.quantity(r"\omega", run.omega, r"\omega^*")


def _time_legend(idx, run):
    return [st.quantity("t", run.time[i], "t_0", ".3g") for i in idx]


def plot_fields(run, ax):
    """Seed Figs. 3, 4, 6, 7 on two axes: u along the drive / A and θ / (A/d_max) against x
    at five times (θ_rms dashed). Returns the times drawn [t0]."""
    idx = _times_idx(run)
    u = obs.drive_component(run)
    names = _time_legend(idx, run)
    for i, name in zip(idx, names):
        ax[0].plot(run.x, u[i] / run.amplitude, label=name)
        line, = ax[1].plot(run.x, run.theta[i] / run.amplitude)
        if run.theta_rms is not None:
            ax[1].plot(run.x, run.theta_rms[i] / run.amplitude, ls="--", color=line.get_color(), lw=0.8)
    comp = "u_x" if run.polarization == "P" else "u_y"
    ax[0].set(xlabel=st.X, ylabel=st.label(comp, "A"), title=_title(run))
    ax[1].set(xlabel=st.X, ylabel=st.label(r"\theta", r"A/d_{\max}"), title="rotations")
    ax[1].plot([], [], "k-", lw=1.0, label=r"slice mean $\theta$")
    if run.theta_rms is not None:
        ax[1].plot([], [], "k--", lw=0.8, label=r"spread $\theta_\mathrm{rms}$")
    st.legend_outside(ax[0])
    st.legend_outside(ax[1])
    return run.time[idx]


def plot_energy_profile(run, ax):
    """Seed Figs. 5, 8-12: energy per slice / the largest total energy, against x, log scale."""
    idx = _times_idx(run)
    e = run.energy
    for i, name in zip(idx, _time_legend(idx, run)):
        ax.semilogy(run.x, np.maximum(e[i], 1e-300) / max(run.total_energy.max(), 1e-300), label=name)
    ax.set(xlabel=st.X, ylabel=r"$E_\mathrm{slice}\ /\ \max_t E_\mathrm{total}$", title=_title(run))
    ax.set_ylim(1e-8, 1)
    st.legend_outside(ax)


def plot_run(run, outdir):
    files = []
    with figure_style() as plt:
        fig, ax = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"wspace": 0.55})
        plot_fields(run, ax)
        f = os.path.join(outdir, f"{_tag(run)}_fields.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
        fig, ax = plt.subplots(figsize=(6, 3.8))
        plot_energy_profile(run, ax)
        f = os.path.join(outdir, f"{_tag(run)}_energy.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
    return files


def transit_time(run, velocity) -> float:
    """Time [t0] a front at ``velocity`` [d_max ω*] takes from the driven wall to the far one."""
    return float(run.length) / velocity if velocity and np.isfinite(run.length) else float("nan")


def plot_energy_fraction(runs, ax, width=10.0, velocity=None):
    """Seed Fig. 13: fraction of the energy within ``width`` [d_max] of the driven wall against
    t (linear axis), one line per ω; with ``velocity`` [d_max ω*] (C_p for P, C_s for S) the
    time its front reaches the far wall is marked."""
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    rs = sorted(runs, key=lambda r: r.omega)
    for r, c in zip(rs, cmap(np.linspace(0, 0.95, len(rs)))):
        ax.plot(r.time, obs.energy_fraction_near_wall(r, width), label=f"{r.omega:g}", color=c)
    if velocity and rs:
        tt = transit_time(rs[0], velocity)
        if np.isfinite(tt):
            ax.axvline(tt, color="0.4", ls=":", lw=0.9, label=r"front at far wall")
    ax.set(xlabel=st.T, ylabel=rf"energy fraction within ${width:.3g}\,d_{{\max}}$ of the wall")
    ax.set_ylim(0, 1.05)
    ax.set_xlim(0, max((float(r.time[-1]) for r in rs if len(r.time)), default=1.0))
    st.legend_outside(ax, title=st.OMEGA)


def plot_polarization(runs, outdir, pol, width=10.0, config=None):
    files = []
    config = config or {}
    rs = sorted([r for r in runs if r.polarization == pol and len(r.time)], key=lambda r: r.omega)
    if not rs:
        return files
    with figure_style() as plt:
        fig, ax = plt.subplots(figsize=(6, 4))
        v = config.get("Cp_static" if pol == "P" else "Cs_static")
        plot_energy_fraction(rs, ax, width, velocity=v)
        length = rs[0].length
        ax.set_title(f"{pol} waves" + (rf", free length ${length:.3g}\,d_{{\max}}$" if np.isfinite(length) else ""))
        f = os.path.join(outdir, f"{pol}_energy_fraction.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
        sel = [rs[0], rs[-1]] if len(rs) > 1 else rs
        fig, ax = plt.subplots(1, len(sel), figsize=(5.2 * len(sel), 4), squeeze=False)
        for a, r in zip(ax[0], sel):
            e = r.energy / max(r.energy.max(), 1e-300)
            im = a.pcolormesh(r.x, r.time, np.log10(np.maximum(e, 1e-8)), shading="auto", vmin=-8, vmax=0,
                              rasterized=True)
            a.set(xlabel=st.X, ylabel=st.T, title=_title(r))
            a.grid(False)
            st.colorbar(im, a, r"$\log_{10}\,(E_\mathrm{slice} / \max E_\mathrm{slice})$")
        f = os.path.join(outdir, f"{pol}_energy_map.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
    return files


def plot_velocity_panel(ax, curves, kind, config=None):
    """Seed Figs. 14 (``kind`` "tof") or 15 ("energy") on one axis: ``curves`` maps a
    polarization to (ω [ω*], v [d_max ω*]); a NaN velocity (no arrival measured) is drawn
    as a hollow marker on the lower edge. Static C_p, C_s from ``config`` as lines."""
    config = config or {}
    allw = []
    colors = {"P": "C0", "S": "C1"}
    for n, (pol, (w, v)) in enumerate(curves.items()):
        w = np.asarray(w, float)
        v = np.asarray(v, float)
        allw += list(w)
        mk = "o" if pol == "P" else "s"
        ax.plot(w, v, mk + "-", color=colors.get(pol), label=pol)
        st.mark_missing(ax, w, v, label=f"{pol}: no arrival", color=colors.get(pol), marker=mk,
                        edge=0.045 * n)
    for key, ls, name in (("Cp_static", "--", r"$C_p$ static"), ("Cs_static", ":", r"$C_s$ static")):
        if key in config:
            ax.axhline(config[key], ls=ls, color="k", lw=0.8, label=name)
    st.log_axis(ax, "x", allw)
    ax.set(xlabel=st.OMEGA, ylabel=st.VELOCITY,
           title="time of flight (first arrival)" if kind == "tof" else "energy front")
    ax.set_ylim(bottom=0)
    st.legend_outside(ax)


def velocity_curves(runs, kind):
    out = {}
    for pol in ("P", "S"):
        rs = sorted([r for r in runs if r.polarization == pol], key=lambda r: r.omega)
        if rs:
            f = obs.tof_velocity if kind == "tof" else obs.energy_velocity
            out[pol] = ([r.omega for r in rs], [f(r) for r in rs])
    return out


def plot_velocities(runs, outdir, config):
    with figure_style() as plt:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"wspace": 0.6})
        for a, kind in zip(ax, ("tof", "energy")):
            plot_velocity_panel(a, velocity_curves(runs, kind), kind, config)
        f = os.path.join(outdir, "velocities.png")
        savefig(fig, f)
        plt.close(fig)
    return [f]


def plot_file(path, outdir) -> list[str]:
    from powderwaves.wavefile import read_waves

    attrs, runs = read_waves(path)
    os.makedirs(outdir, exist_ok=True)
    cfg = dict(attrs.get("config")) if isinstance(attrs.get("config"), dict) else {}
    mat = cfg.get("material") if isinstance(cfg.get("material"), dict) else {}
    for key, name in (("Cp_static", "Cp"), ("Cs_static", "Cs")):  # a continuum file: its material's
        if key not in cfg and isinstance(mat.get(name), (int, float)):
            cfg[key] = float(mat[name])
    files = []
    for r in runs:
        if len(r.time):
            files += plot_run(r, outdir)
    for pol in ("P", "S"):
        files += plot_polarization(runs, outdir, pol, config=cfg)
    files += plot_velocities(runs, outdir, cfg)
    return files
