"""Speed against accuracy of the reduced Cosserat solvers (prints a table, saves a chart).

    python bench/bench_cosserat_accuracy.py [OUTDIR]   (default runs/)

Material: the seed's moduli (C11 = 0.46, μ = 0.16, α = 0.158 K_N) with ρ, J of a Φ = 0.8
packing (cosserat.material.seed_material). Sections:

1. FE Bloch dispersion: max relative error over the three branches at k = 0.3, 1, 3
   against the analytic branches, P1/P2, consistent/lumped mass, 5–40 elements per
   wavelength; wall time of a 200-point curve (target < 2 s).
2. 1D time domain on the seed's sample length (L = 85 d_max): S drive at ω = 0.3,
   error = max over slices and time of |u_y(FE) − u_y(exact)| / A, the exact slice means
   from the Fourier synthesis of the half-space solution (cosserat.dispersion
   .semi_infinite_response); explicit (0.9 Δt_c) and Newmark (several Δt) for P1/P2 and
   several meshes. Plus the wall time of runs at ω = 0.05, 1, 8 with default settings
   (target < 5 s).
3. 2D: the seed's sample 85 × 42.5 d_max, P1 triangles, 4 elements per d_max, explicit,
   S drive at ω = 0.3, same error measure (target < 2 min); and a 2D strip vs 1D.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np


def exact_slices(mat, run, dt=0.02):
    from cosserat.dispersion import semi_infinite_response
    from cosserat.timestep import Drive

    g, wg = np.polynomial.legendre.leggauss(4)
    xs = (run.x[:, None] + 0.5 * g[None, :]).ravel()
    d = Drive(run.omega, run.amplitude)
    t, u = semi_infinite_response(mat, run.polarization, d.value, xs, run.time[-1] + dt, dt=dt)
    u = (u.reshape(len(t), run.x.size, 4) * (0.5 * wg)).sum(axis=2)
    return np.stack([np.interp(run.time, t, u[:, s]) for s in range(u.shape[1])], axis=1)


def main(outdir="runs"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cosserat import dispersion as an
    from cosserat.fem1d import Model1D, bloch_dispersion
    from cosserat.fem2d import Model2D
    from cosserat.material import seed_material, seed_sample_size
    from cosserat.waves import run_waves

    mat = seed_material()
    Lx, Ly = seed_sample_size()
    L = float(round(Lx))
    print(f"# load: {os.getloadavg()}")
    print(f"# material: {mat.to_dict()}")
    rows = []

    # ---- 1. dispersion ------------------------------------------------------------------
    ks = np.array([0.3, 1.0, 3.0])
    ref = an.branches(mat, ks)
    kc = np.linspace(0.05, 3 * mat.omega0 / mat.Cs, 200)
    print("\n## FE Bloch dispersion (max rel. error over L, T_ac, T_opt at k = 0.3, 1, 3; time of a 200-point curve)")
    print(f"{'order':>5} {'mass':>11} {'el/wl':>6} {'error':>10} {'rate':>6} {'t200 [s]':>9}")
    disp = {}
    for order in (1, 2):
        for mass in ("consistent", "lumped"):
            prev = None
            for n in (5, 10, 20, 40):
                f = bloch_dispersion(mat, ks, order=order, elements_per_wavelength=n, mass=mass)
                e = max(np.max(np.abs(f[b] / ref[b] - 1)) for b in an.BRANCHES)
                t = time.perf_counter()
                bloch_dispersion(mat, kc, order=order, elements_per_wavelength=n, mass=mass)
                t = time.perf_counter() - t
                rate = np.log2(prev / e) if prev else float("nan")
                prev = e
                print(f"{order:5d} {mass:>11} {n:6d} {e:10.3e} {rate:6.2f} {t:9.3f}")
                disp.setdefault((order, mass), []).append((t, e, n))
                rows.append(("dispersion", f"P{order} {mass} {n}/wl", e, t))

    # ---- 2. 1D time domain -----------------------------------------------------------------
    print(f"\n## 1D time domain, L = {L:g} d_max, S drive omega = 0.3, error vs exact half-space slice means")
    print(f"{'scheme':>9} {'P':>2} {'el/d':>5} {'dt':>8} {'dt_c':>8} {'steps':>6} {'error/A':>9} {'wall [s]':>9}")
    td = {}
    omega = 0.3
    ex_cache = {}
    for order, nps_list in ((1, (2, 4, 8, 16)), (2, (1, 2, 4, 8))):
        for nps in nps_list:
            mod = Model1D(mat, L, order=order, n_per_slice=nps, height=Ly)
            cases = [("explicit", None)] + [("newmark", dt) for dt in (0.4, 0.1)]
            for scheme, dt in cases:
                t = time.perf_counter()
                run, info = run_waves(mod, "S", omega, scheme=scheme, dt=dt, dt_out=0.2)
                wall = time.perf_counter() - t
                key = run.time.size
                if key not in ex_cache:
                    ex_cache[key] = exact_slices(mat, run)
                e = np.max(np.abs(run.uy - ex_cache[key])) / run.amplitude
                print(f"{scheme:>9} {order:2d} {nps:5d} {info['dt']:8.4f} {info['dt_crit']:8.4f} {info['steps']:6d} "
                      f"{e:9.3e} {wall:9.3f}")
                td.setdefault((scheme, order), []).append((wall, e))
                rows.append(("1d", f"{scheme} P{order} {nps}/d dt={info['dt']:.3g}", e, wall))
    print(f"\n## 1D default runs over L = {L:g} (explicit, default mesh and step): wall time")
    for pol in ("P", "S"):
        for w in (0.05, 1.0, 8.0):
            from cosserat.waves import default_resolution

            nps = default_resolution(mat, w, 1)
            t = time.perf_counter()
            mod = Model1D(mat, L, order=1, n_per_slice=nps, height=Ly)
            run, info = run_waves(mod, pol, w)
            wall = time.perf_counter() - t
            print(f"{pol} omega={w:5g}: {nps:3d} el/d_max, {info['steps']:6d} steps, {run.time.size:5d} frames, "
                  f"{wall:6.2f} s (incl. assembly)")
            rows.append(("1d-default", f"{pol} omega={w:g}", float("nan"), wall))

    # ---- Newmark period error -------------------------------------------------------------
    print("\n## Newmark average acceleration: period error of a free oscillation at omega0 vs (omega dt)^2/12")
    import scipy.sparse as sp

    from cosserat.timestep import Drive, newmark

    w0 = mat.omega0  # dof 1: an oscillator at omega0 coupled to a driven dof 0 (timestep.newmark)
    K = sp.csr_matrix([[1.0, -0.5], [-0.5, w0 * w0]])
    M = sp.identity(2, format="csr")
    for dt in (0.4, 0.2, 0.1, 0.05):
        drive = Drive(omega=1.0, amplitude=1.0)
        rec = []
        newmark(K, M, np.array([0]), np.array([], int), drive, dt, 80.0, lambda t, u, v: rec.append((t, u[1])))
        ts, us = np.array(rec).T
        sel = ts > drive.duration + dt
        ts, us = ts[sel], us[sel]
        i = np.where(np.sign(us[1:]) != np.sign(us[:-1]))[0]
        tz = ts[i] - us[i] * dt / (us[i + 1] - us[i])
        err = 2 * np.mean(np.diff(tz)) / (2 * np.pi / w0) - 1
        print(f"dt = {dt:5.3f}: omega0 dt = {w0 * dt:5.3f}, period error {err:.3e}, (omega0 dt)^2/12 = "
              f"{(w0 * dt) ** 2 / 12:.3e}")

    # ---- 3. 2D -------------------------------------------------------------------------------
    print(f"\n## 2D, {L:g} x {Ly:.1f} d_max, P1 triangles, S drive omega = 0.3")
    d2 = []
    for nps in (2, 4):
        t = time.perf_counter()
        m2 = Model2D(mat, L, Ly, order=1, n_per_slice=nps)
        t_as = time.perf_counter() - t
        run, info = run_waves(m2, "S", omega, dt_out=0.2)
        wall = time.perf_counter() - t
        ex = exact_slices(mat, run)
        e = np.max(np.abs(run.uy - ex)) / run.amplitude
        print(f"el/d={nps}: {m2.describe()['elements']} triangles, {m2.N} dofs, assembly {t_as:.1f} s, "
              f"dt={info['dt']:.4f} (0.9 x safe bound {info['dt_crit_bound']:.4f}), {info['steps']} steps, "
              f"total {wall:.1f} s, "
              f"error/A = {e:.3e}")
        d2.append((wall, e))
        rows.append(("2d", f"explicit P1 {nps}/d full sample", e, wall))

    # ---- chart -------------------------------------------------------------------------------
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    ax = axs[0]
    for (order, mass), v in disp.items():
        v = np.array(v)
        ax.loglog(v[:, 2], v[:, 1], "o-", label=f"P{order} {mass}")
    ax.set_xlabel("elements per wavelength")
    ax.set_ylabel("max relative error of ω(k)")
    ax.set_title("FE Bloch dispersion")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax = axs[1]
    for (scheme, order), v in td.items():
        v = np.array(v)
        ax.loglog(v[:, 0], v[:, 1], "o" if scheme == "explicit" else "s", label=f"1D {scheme} P{order}",
                  mfc="none" if scheme == "newmark" else None)
    v = np.array(d2)
    ax.loglog(v[:, 0], v[:, 1], "k^", ms=8, label="2D explicit P1 (full sample)")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("max |u_y − exact| / A")
    ax.set_title(f"time domain, S drive ω = {omega}, L = {L:g}")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    os.makedirs(outdir, exist_ok=True)
    path = os.path.join(outdir, "bench_cosserat_accuracy.png")
    fig.savefig(path, dpi=110)
    print(f"\nchart: {path}")
    print(f"# load: {os.getloadavg()}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "runs")
