"""The protocol map at P* = 1: how the assembly protocol moves the packing's state.

Each point of the map is the default protocol of ``dem pack`` (dem.params) with a few
parameters changed: the ladder drag (``drag``, ``drag_relax``), the aggregation agitation
(``v0``), the damping of the motion inside each cluster during aggregation
(``agg_internal_damping``: 0 = hot clusters, and its rate), the collision damping of the
aggregation (``damping_agg``), the compression damping (``damping``), the inertial-number cap
of the ladder (``inertial_number``) and the attraction range (``D0``). For each point and
seed it packs (dem.assemble, the engine of ``dem pack``), then measures (a packing already in ``--workdir`` under the point's name,
``<point>_n<N>_s<seed>.h5``, e.g. made by ``dem pack`` with the point's options, is measured
as it is)

* Φ, z, z of the backbone (grains left after peeling those with < 2 contacts), the fractions
  of grains with no contact and with exactly one;
* C11, G [K_N], α [K_N], ω0 [ω*] (dem.moduli.compute_moduli);
* the arrival velocities [d_max ω*] of a one-period drive at ω = 0.1 ω* (the linear wave
  engine of ``dem waves``), P and S, at the 1 % and 30 % thresholds of the drive amplitude
  (powderwaves.observables.tof_velocity).

It resumes: entries already in the output JSON (key point/n/seed) are skipped, the JSON is
rewritten after every entry, and a packing interrupted in ``--workdir`` continues from its
checkpoint. It prints the table (mean ± spread over seeds) and draws z
against Φ coloured by the knob each point turns (PNG and PDF, the shared style).

    NUMBA_NUM_THREADS=1 python bench/protocol_map.py --n 400 --seeds 1,2,3 \
        --out docs/protocol_map.json --fig docs/protocol_map
    python bench/protocol_map.py --n 1600 --seeds 1 --points drag0_D0 --out docs/protocol_map.json
    python bench/protocol_map.py --out docs/protocol_map.json --report   # table and figure only
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

DRAG0 = {"drag": 0.0, "drag_relax": 0.0}
SPARED = {"drag_spares_free": True, "cell_damping": 0.5}
# preset_base on top of MAP_BASE: today's ladder, D0 = 1e-3, the aspect held, three rungs
PRESET_ASSEMBLY = dict(SPARED, cell_shape="aspect", pressures=[0.1, 0.3, 1.0])
PRESET_CONTACT = {"D0": 1e-3}
# the ladder the map was measured with (before drag_spares_free and cell_damping = 0.5 became
# the defaults of dem.params): every point starts from it, so the map remakes what it recorded
MAP_BASE = {"assembly": {"drag_spares_free": False, "cell_damping": 2.0}}

# name: (knob, label, {section: {key: value}}); the knob colours the figure
POINTS = {
    "default": ("reference", "default protocol", {}),
    "drag0": ("drag", "drag = drag_relax = 0", {"assembly": DRAG0}),
    "default_D0": ("D0", "default, D0 = 1e-3", {"contact": {"D0": 1e-3}}),
    "drag0_D0": ("D0", "drag 0, D0 = 1e-3", {"assembly": DRAG0, "contact": {"D0": 1e-3}}),
    "drag0_D0.0003": ("D0", "drag 0, D0 = 3e-4", {"assembly": DRAG0, "contact": {"D0": 3e-4}}),
    "drag0_hot": ("agg_internal_damping", "drag 0, agg_internal_damping = 0",
                  {"assembly": dict(DRAG0, agg_internal_damping=0.0)}),
    "drag0_hot_D0": ("D0", "drag 0, hot clusters, D0 = 1e-3",
                     {"assembly": dict(DRAG0, agg_internal_damping=0.0), "contact": {"D0": 1e-3}}),
    "drag0_intdamp0.1": ("agg_internal_damping", "drag 0, agg_internal_damping = 0.1",
                         {"assembly": dict(DRAG0, agg_internal_damping=0.1)}),
    "drag0_v0.05": ("v0", "drag 0, v0 = 0.05", {"assembly": dict(DRAG0, v0=0.05)}),
    "drag0_v0.002": ("v0", "drag 0, v0 = 0.002", {"assembly": dict(DRAG0, v0=0.002)}),
    "drag0_dagg0.1": ("damping_agg", "drag 0, damping_agg = 0.1",
                      {"assembly": dict(DRAG0, damping_agg=0.1, damping_t_agg=0.1)}),
    "drag0_damp0.1": ("damping", "drag 0, damping = 0.1", {"assembly": dict(DRAG0, damping=0.1)}),
    "drag0_I0.003": ("inertial_number", "drag 0, inertial_number = 0.003",
                     {"assembly": dict(DRAG0, inertial_number=0.003)}),
    "drag0_D0_v0.05": ("D0", "drag 0, D0 = 1e-3, v0 = 0.05",
                       {"assembly": dict(DRAG0, v0=0.05), "contact": {"D0": 1e-3}}),
    "drag0_D0_I0.003": ("D0", "drag 0, D0 = 1e-3, inertial_number = 0.003",
                        {"assembly": dict(DRAG0, inertial_number=0.003), "contact": {"D0": 1e-3}}),
    # today's default ladder of dem.params: the drag only on the grains that touch something
    # (free grains fly), the cell damping 0.5
    "spared": ("drag", "free grains spared, cell_damping = 0.5", {"assembly": SPARED}),
    "spared_D0": ("D0", "free grains spared, cell_damping = 0.5, D0 = 1e-3",
                  {"assembly": SPARED, "contact": {"D0": 1e-3}}),
    # spared_D0 with the aspect held at 2 (the five-rung ladder)
    "spared_D0_aspect": ("D0", "spared_D0, aspect held",
                         {"assembly": dict(SPARED, cell_shape="aspect"), "contact": {"D0": 1e-3}}),
    # spared_D0_aspect with a shorter ladder, from the aggregate straight to P* = 0.1 (the same
    # state at N = 1600 within the seed-to-seed spread, a fifth of the steps): the base of the
    # points preset_* below
    "preset_base": ("ladder", "spared_D0_aspect, ladder P* = 0.1, 0.3, 1",
                    {"assembly": PRESET_ASSEMBLY, "contact": PRESET_CONTACT}),
    # the knobs of the map turned one at a time around preset_base; the seed preset
    # (scenes/seed.toml) is preset_v0.05, the closest to the seed's Phi and z at N = 1600
    "preset_D0_0": ("D0", "seed preset with D0 = 0", {"assembly": PRESET_ASSEMBLY, "contact": {"D0": 0.0}}),
    "preset_v0.05": ("v0", "seed preset, v0 = 0.05", {"assembly": dict(PRESET_ASSEMBLY, v0=0.05), "contact": PRESET_CONTACT}),
    "preset_v0.002": ("v0", "seed preset, v0 = 0.002", {"assembly": dict(PRESET_ASSEMBLY, v0=0.002),
                                                        "contact": PRESET_CONTACT}),
    "preset_hot": ("agg_internal_damping", "seed preset, agg_internal_damping = 0",
                   {"assembly": dict(PRESET_ASSEMBLY, agg_internal_damping=0.0), "contact": PRESET_CONTACT}),
    "preset_intdamp0.1": ("agg_internal_damping", "seed preset, agg_internal_damping = 0.1",
                          {"assembly": dict(PRESET_ASSEMBLY, agg_internal_damping=0.1), "contact": PRESET_CONTACT}),
    "preset_dagg0.1": ("damping_agg", "seed preset, damping_agg = damping_t_agg = 0.1",
                       {"assembly": dict(PRESET_ASSEMBLY, damping_agg=0.1, damping_t_agg=0.1), "contact": PRESET_CONTACT}),
    "preset_damp0.1": ("damping", "seed preset, damping = 0.1",
                       {"assembly": dict(PRESET_ASSEMBLY, damping=0.1), "contact": PRESET_CONTACT}),
    "preset_I0.01": ("inertial_number", "seed preset, inertial_number = 0.01",
                     {"assembly": dict(PRESET_ASSEMBLY, inertial_number=0.01), "contact": PRESET_CONTACT}),
}

# the seed preset's protocol with the isotropic final cell: the aspect held at 2 while the
# ladder compresses, then (cell_shape = "release") both normal stresses driven to P and the
# tilt freed at the final equilibrium; the base of the points iso_* (the friction of the
# loading rungs mu_compress, the preconsolidation P*_max, with and without D0)
ISO_ASSEMBLY = dict(PRESET_ASSEMBLY, v0=0.05, cell_shape="release", cell_shear="release")


def _iso(mu_c=None, pc=0.0, D0=1e-3, unloading=()):
    a = dict(ISO_ASSEMBLY)
    if mu_c is not None:
        a["mu_compress"] = mu_c
    if pc:
        a["preconsolidation"] = pc
        a["unloading"] = list(unloading)
    parts = ([f"mu_compress = {mu_c:g}"] if mu_c is not None else []) + ([f"P*_max = {pc:g}"] if pc else [])
    label = ", ".join(parts + [f"D0 = {D0:g}"])
    knob = ("mu_compress+preconsolidation" if mu_c is not None and pc else
            "mu_compress" if mu_c is not None else "preconsolidation" if pc else "iso")
    return (knob, "isotropic preset, " + label, {"assembly": a, "contact": {"D0": D0}})


POINTS.update({
    "iso": _iso(),
    "iso_pc10": _iso(pc=10.0),
    "iso_mu0.15": _iso(mu_c=0.15),
    "iso_mu0.2": _iso(mu_c=0.2),
    "iso_pc3": _iso(pc=3.0),
    "iso_mu0.2_pc3": _iso(mu_c=0.2, pc=3.0),
    "iso_mu0.15_pc3": _iso(mu_c=0.15, pc=3.0),
    "iso_mu0.2_pc10": _iso(mu_c=0.2, pc=10.0),
    "iso_D0_0": _iso(D0=0.0),
    "iso_D0_0_pc10": _iso(pc=10.0, D0=0.0),
    "iso_D0_0_mu0.15": _iso(mu_c=0.15, D0=0.0),
    "iso_D0_0_mu0.15_pc10": _iso(mu_c=0.15, pc=10.0, D0=0.0),
    "iso_D0_0_mu0.1_pc10": _iso(mu_c=0.1, pc=10.0, D0=0.0),
})

# iso_mu0.2_pc3 with the ladder from the aggregate straight to P* = 1 (then P*_max = 3 and
# back) and the clusters counted every 1000 steps: a third of the steps at N = 1600, and
# 0.28x at N = 6300, where phi comes out 0.005 above (six times the seed-to-seed spread)
POINTS["iso_mu0.2_pc3_p1"] = ("mu_compress+preconsolidation", "isotropic preset, mu_compress = 0.2, P*_max = 3, "
                              "D0 = 0.001, ladder from P* = 1",
                              {"assembly": dict(POINTS["iso_mu0.2_pc3"][2]["assembly"], pressures=[1.0],
                                                agg_check_every=1000), "contact": {"D0": 1e-3}})

# the map point that scenes/seed.toml is (tests/dem/test_scenes.py checks it)
SEED_PRESET = "iso_mu0.2_pc3"

COLOURS = {"reference": "k", "drag": "C0", "D0": "C3", "agg_internal_damping": "C1", "v0": "C2",
           "damping_agg": "C4", "damping": "C5", "inertial_number": "C6", "ladder": "C7",
           "iso": "C8", "mu_compress": "C9", "preconsolidation": "m", "mu_compress+preconsolidation": "y"}

SEED_TARGET = {"phi": 0.80, "z": 3.5, "C11": 0.46, "G": 0.16, "alpha": 0.158, "omega0": 4.7,
               "Cp": 0.640, "Cs": 0.385}

FIELDS = ["phi", "z", "z_backbone", "contactless_fraction", "single_contact_fraction", "C11", "G", "alpha",
          "omega0", "Cp", "Cs", "vP_1", "vP_30", "vS_1", "vS_30"]


def params_of(point: str, n: int, seed: int):
    """(ContactParams, SizeParams, AssemblyParams) of a map point: MAP_BASE with its changes."""
    from dem.params import SECTIONS, from_table

    tables = {s: dict(MAP_BASE.get(s, {})) for s in SECTIONS}
    for s, t in POINTS[point][2].items():
        tables[s].update(t)
    tables["assembly"].update(n=n, seed=seed)
    return tuple(from_table(cls, tables[s], point, s) for s, cls in SECTIONS.items())


def measure_point(point: str, n: int, seed: int, workdir: str, omega: float = 0.1) -> dict:
    """Pack one map point and measure it (module doc); the packing is kept in ``workdir``."""
    from powderwaves.observables import tof_velocity
    from dem import measure, waves
    from dem.assemble import assemble
    from dem.packing import history_summary
    from dem.io import read_packing, write_packing
    from dem.moduli import compute_moduli

    cp, sp, ap = params_of(point, n, seed)
    path = os.path.join(workdir, f"{point}_n{n}_s{seed}.h5")
    if os.path.exists(path):  # made before, e.g. by `dem pack` with the point's options: measured as it is
        final = read_packing(path)
        info = {"history": final.config.get("history", []), "steps": final.steps}
        t_pack = float("nan")
    else:
        t0 = time.perf_counter()
        from dem.io import checkpoint_path

        # an interrupted map resumes the packing from its checkpoint (bitwise the uninterrupted one)
        final, ladder, info = assemble(ap, cp, sp, out=path, resume=os.path.exists(checkpoint_path(path)))
        t_pack = time.perf_counter() - t0
        final.config = dict(final.config, history=info["history"], rebuilds=info["rebuilds"])
        write_packing(path, final, ladder)
    s = measure.summary(final)
    deg = np.bincount(final.ci, minlength=final.n) + np.bincount(final.cj, minlength=final.n)
    mod = compute_moduli(final)
    setup = waves.WaveSetup(final)
    vel = {}
    for pol in "PS":
        r = waves.run_wave(setup, pol, omega, cp=mod["Cp"], cs=mod["Cs"])
        for rel in (1, 30):
            vel[f"v{pol}_{rel}"] = tof_velocity(r, rel=rel / 100.0)
    hist = history_summary(info["history"])
    return dict(point=point, n=n, seed=seed, packing=os.path.basename(path), phi=s["phi"], z=s["z"], z_backbone=mod["z_backbone"],
                z_nonrattler=s["z_nonrattler"], contactless_fraction=float(np.mean(deg == 0)),
                single_contact_fraction=float(np.mean(deg == 1)), rattler_fraction=s["rattler_fraction"],
                aspect=s["aspect"], stress_xy_over_P=s["stress_xy"] / s["pressure"], pressure=s["pressure"],
                deviator=0.5 * (s["stress_xx"] - s["stress_yy"]) / s["pressure"],
                C11=mod["C11"], G=mod["G"], alpha=mod["alpha"], omega0=mod.get("omega0", float("nan")),
                Cp=mod["Cp"], Cs=mod["Cs"], omega=omega, **vel, steps=int(info["steps"]), seconds=t_pack,
                converged=hist["converged"], rung_steps=hist["rung_steps"],
                aggregation_clusters=hist["aggregation_clusters"],
                changes={k: v for t in POINTS[point][2].values() for k, v in t.items()})


def load(path: str) -> dict:
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    return {"units": {"phi": "1", "z": "1", "C11": "K_N", "G": "K_N", "alpha": "K_N", "omega0": "omega*",
                      "velocities": "d_max omega*", "seconds": "s"}, "entries": {}}


def save(path: str, data: dict) -> None:
    from powderwaves.files import dumps, write_text_atomic

    write_text_atomic(path, dumps(data) + "\n")


def aggregate(entries: dict) -> list[dict]:
    """One row per (point, n): the mean and the sample spread over its seeds."""
    groups: dict = {}
    for e in entries.values():
        groups.setdefault((e["point"], e["n"]), []).append(e)
    rows = []
    for (point, n), es in sorted(groups.items(), key=lambda kv: (kv[0][1], list(POINTS).index(kv[0][0])
                                                                  if kv[0][0] in POINTS else 99)):
        row = {"point": point, "n": n, "seeds": sorted(e["seed"] for e in es),
               "converged": all(e["converged"] for e in es)}
        for f in FIELDS:
            v = np.array([e[f] for e in es], float)
            row[f] = float(np.nanmean(v))
            row[f + "_sd"] = float(np.nanstd(v, ddof=1)) if len(v) > 1 else float("nan")
        rows.append(row)
    return rows


def table(rows: list[dict]) -> str:
    head = ("| point | N | seeds | Φ | z | z_bb | f0 | f1 | C11 | G | α | ω0 | C_p | v_P 1 % | v_P 30 % | "
            "C_s | v_S 1 % | v_S 30 % | conv |")
    lines = [head, "|" + "---|" * 19]
    for r in rows:
        def c(f, fmt):
            sd = r[f + "_sd"]
            return f"{r[f]:{fmt}}" + (f" ± {sd:{fmt}}" if np.isfinite(sd) else "")
        lines.append(f"| {r['point']} | {r['n']} | {','.join(map(str, r['seeds']))} | {c('phi', '.3f')} | "
                     f"{c('z', '.2f')} | {c('z_backbone', '.2f')} | {r['contactless_fraction']:.3f} | "
                     f"{r['single_contact_fraction']:.3f} | {c('C11', '.3f')} | {c('G', '.3f')} | "
                     f"{c('alpha', '.3f')} | {r['omega0']:.2f} | {r['Cp']:.3f} | {r['vP_1']:.3f} | {r['vP_30']:.3f} | "
                     f"{r['Cs']:.3f} | {r['vS_1']:.3f} | {r['vS_30']:.3f} | {'yes' if r['converged'] else 'no'} |")
    t = SEED_TARGET
    lines.append(f"| seed paper | 6300 | | {t['phi']:.2f} | {t['z']:.1f} | | | | {t['C11']:.2f} | {t['G']:.2f} | "
                 f"{t['alpha']:.3f} | {t['omega0']:.1f} | {t['Cp']:.3f} | | | {t['Cs']:.3f} | | | |")
    return "\n".join(lines)


def figure(rows: list[dict], entries: dict, prefix: str) -> None:
    from powderwaves.style import figure_style, savefig

    with figure_style() as plt:
        fig, ax = plt.subplots(figsize=(6.0, 4.4))
        seen = set()
        for r in rows:
            knob = POINTS.get(r["point"], ("reference",))[0]
            col = COLOURS.get(knob, "0.5")
            mk = "o" if r["n"] < 1600 else "s"
            lab = None if (knob, mk) in seen else f"{knob} (N = {r['n']})"
            seen.add((knob, mk))
            xe = r["phi_sd"] if np.isfinite(r["phi_sd"]) else None
            ye = r["z_sd"] if np.isfinite(r["z_sd"]) else None
            ax.errorbar(r["phi"], r["z"], xerr=xe, yerr=ye, fmt=mk, color=col, ms=6, capsize=2, label=lab,
                        mfc=col if r["n"] < 1600 else "none")
            ax.annotate(r["point"], (r["phi"], r["z"]), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.plot([SEED_TARGET["phi"]], [SEED_TARGET["z"]], "*", color="gold", mec="k", ms=14, label="seed paper")
        ax.set_xlabel("Φ")
        ax.set_ylabel("z")
        ax.set_title("protocol map at P* = 1 (mean ± sd over seeds)", fontsize=9)
        ax.legend(fontsize=6, loc="best")
        fig.tight_layout()
        for ext in ("png", "pdf"):
            savefig(fig, f"{prefix}.{ext}")
        plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=400, help="grains per packing (default 400)")
    ap.add_argument("--seeds", default="1,2,3", help="seeds, comma separated (default 1,2,3)")
    ap.add_argument("--points", default=",".join(POINTS), help="map points, comma separated (default all)")
    ap.add_argument("--out", default="protocol_map.json", help="JSON table (read first: resume)")
    ap.add_argument("--fig", default=None, help="figure prefix (PNG and PDF; default: --out without .json)")
    ap.add_argument("--workdir", default=None, help="where the packings are kept (default: a temporary dir)")
    ap.add_argument("--report", action="store_true", help="no new points: print the table, draw the figure")
    a = ap.parse_args(argv)
    points = [p.strip() for p in a.points.split(",") if p.strip()]
    for p in points:
        if p not in POINTS:
            print(f"error: unknown point {p!r} (known: {', '.join(POINTS)})", file=sys.stderr)
            return 2
    try:
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    except ValueError:
        print(f"error: --seeds must be integers, got {a.seeds!r}", file=sys.stderr)
        return 2
    if a.n < 2 or not seeds:
        print("error: --n must be at least 2 and --seeds not empty", file=sys.stderr)
        return 2
    data = load(a.out)
    workdir = a.workdir or tempfile.mkdtemp(prefix="protocol_map_")
    os.makedirs(workdir, exist_ok=True)
    if not a.report:
        for p in points:
            for s in seeds:
                key = f"{p}/n{a.n}/s{s}"
                if key in data["entries"]:
                    continue
                t0 = time.perf_counter()
                e = measure_point(p, a.n, s, workdir)
                data["entries"][key] = e
                save(a.out, data)
                print(f"{key}: phi {e['phi']:.4f} z {e['z']:.3f} z_bb {e['z_backbone']:.3f} "
                      f"f0 {e['contactless_fraction']:.3f} C11 {e['C11']:.3f} G {e['G']:.3f} "
                      f"alpha {e['alpha']:.3f} conv {e['converged']} {time.perf_counter() - t0:.0f} s",
                      flush=True)
    rows = aggregate(data["entries"])
    data["rows"] = rows
    save(a.out, data)
    print(table(rows))
    prefix = a.fig or (a.out[:-5] if a.out.endswith(".json") else a.out)
    if rows:
        figure(rows, data["entries"], prefix)
        print(f"figure: {prefix}.png, {prefix}.pdf")
    return 0


if __name__ == "__main__":
    sys.exit(main())
