"""Figures of a waves file (seed Figs. 3-15), drawn from any file in the powderwaves.wavefile layout.

Per run (polarization, ω): ``<pol>_w<ω>_fields.png`` — displacement along the drive and the
slice-mean rotation θ (with the incoherent spread theta_rms dashed) against x at several times
(seed Figs. 3, 4, 6, 7); ``<pol>_w<ω>_energy.png`` — energy per slice against x at several
times (Figs. 5, 8-12). Per polarization: ``<pol>_energy_fraction.png`` — fraction of the
energy within 10 d_max of the driven wall against time, all frequencies (Fig. 13);
``<pol>_energy_map.png`` — energy per slice in the (x, t) plane for the lowest and highest ω;
``velocities.png`` — time-of-flight and energy-front velocities against ω for P and S with the
static C_p, C_s when the file records them (Figs. 14, 15).
Units: x in d_max, t in t0, energies in K_N d_max², velocities in d_max ω*.
"""
from __future__ import annotations

import os

import numpy as np

from powderwaves import observables as obs
from powderwaves.style import figure_style, savefig


def _times_idx(run, k=5):
    n = len(run.time)
    return np.unique(np.linspace(n // k, n - 1, k).astype(int)) if n else np.zeros(0, int)


def _tag(run):
    return f"{run.polarization}_w{run.omega:g}"


def plot_run(run, outdir):
    files = []
    idx = _times_idx(run)
    with figure_style() as plt:
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
        u = obs.drive_component(run)
        for i in idx:
            ax[0].plot(run.x, u[i] / run.amplitude, label=f"t={run.time[i]:.3g}")
            l, = ax[1].plot(run.x, run.theta[i] / run.amplitude)
            if run.theta_rms is not None:
                ax[1].plot(run.x, run.theta_rms[i] / run.amplitude, ls="--", color=l.get_color(), lw=0.8)
        comp = "u_x" if run.polarization == "P" else "u_y"
        ax[0].set(xlabel="x [d_max]", ylabel=f"{comp} / A", title=f"{run.polarization}, omega={run.omega:g} omega*")
        ax[1].set(xlabel="x [d_max]", ylabel="theta / (A/d_max)  (dashed: theta_rms)", title="rotations")
        ax[0].legend(fontsize=7)
        f = os.path.join(outdir, f"{_tag(run)}_fields.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
        fig, ax = plt.subplots(figsize=(6, 3.8))
        e = run.energy
        for i in idx:
            ax.semilogy(run.x, np.maximum(e[i], 1e-300) / max(run.total_energy.max(), 1e-300), label=f"t={run.time[i]:.3g}")
        ax.set(xlabel="x [d_max]", ylabel="slice energy / max total", title=f"{run.polarization}, omega={run.omega:g} omega*")
        ax.set_ylim(1e-8, 1)
        ax.legend(fontsize=7)
        f = os.path.join(outdir, f"{_tag(run)}_energy.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
    return files


def plot_polarization(runs, outdir, pol, width=10.0):
    files = []
    rs = sorted([r for r in runs if r.polarization == pol], key=lambda r: r.omega)
    if not rs:
        return files
    with figure_style() as plt:
        fig, ax = plt.subplots(figsize=(6, 4))
        colors = plt.cm.viridis(np.linspace(0, 0.95, len(rs)))
        for r, c in zip(rs, colors):
            ax.plot(r.time, obs.energy_fraction_near_wall(r, width), label=f"{r.omega:g}", color=c)
        ax.set(xlabel="t [t0]", ylabel=f"energy fraction within {width:g} d_max of wall",
               title=f"{pol} waves", xscale="log")
        ax.set_ylim(0, 1.05)
        ax.legend(title="omega/omega*", fontsize=7)
        f = os.path.join(outdir, f"{pol}_energy_fraction.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
        sel = [rs[0], rs[-1]] if len(rs) > 1 else rs
        fig, ax = plt.subplots(1, len(sel), figsize=(5 * len(sel), 4), squeeze=False)
        for a, r in zip(ax[0], sel):
            e = r.energy / max(r.energy.max(), 1e-300)
            im = a.pcolormesh(r.x, r.time, np.log10(np.maximum(e, 1e-8)), shading="auto", vmin=-8, vmax=0)
            a.set(xlabel="x [d_max]", ylabel="t [t0]", title=f"{pol}, omega={r.omega:g}: log10 energy")
            fig.colorbar(im, ax=a)
        f = os.path.join(outdir, f"{pol}_energy_map.png")
        savefig(fig, f)
        plt.close(fig)
        files.append(f)
    return files


def plot_velocities(runs, outdir, config):
    with figure_style() as plt:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for a, kind in zip(ax, ("tof", "energy")):
            for pol, mk in (("P", "o-"), ("S", "s-")):
                rs = sorted([r for r in runs if r.polarization == pol], key=lambda r: r.omega)
                if not rs:
                    continue
                w = [r.omega for r in rs]
                v = [obs.tof_velocity(r) if kind == "tof" else obs.energy_velocity(r) for r in rs]
                a.plot(w, v, mk, label=pol)
            for key, ls in (("Cp_static", "--"), ("Cs_static", ":")):
                if key in config:
                    a.axhline(config[key], ls=ls, color="k", lw=0.8, label=key.replace("_static", " static"))
            a.set(xscale="log", xlabel="omega/omega*", ylabel="velocity [d_max omega*]",
                  title="time of flight (first arrival)" if kind == "tof" else "energy front")
            a.legend(fontsize=7)
        f = os.path.join(outdir, "velocities.png")
        savefig(fig, f)
        plt.close(fig)
    return [f]


def plot_file(path, outdir) -> list[str]:
    from powderwaves.wavefile import read_waves

    attrs, runs = read_waves(path)
    os.makedirs(outdir, exist_ok=True)
    cfg = attrs.get("config") if isinstance(attrs.get("config"), dict) else {}
    files = []
    for r in runs:
        if len(r.time):
            files += plot_run(r, outdir)
    for pol in ("P", "S"):
        files += plot_polarization(runs, outdir, pol)
    files += plot_velocities(runs, outdir, cfg)
    return files
