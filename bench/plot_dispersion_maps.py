"""Dispersion maps of a DEM packing with two reduced Cosserat media drawn over them.

Reads a ``compare dispersion`` output (DIR/dispersion.json, maps included), the moduli record
of the packing (``dem moduli --out``: the static-moduli medium, its branches in green and its
band gap in grey, as ``Dispersion.plot`` draws them) and optionally a ``compare fit`` result
(fit.json: the fitted medium's branches in red and its band gap hatched). Units: k in 1/d_max,
ω in ω*.

    python bench/plot_dispersion_maps.py DISP_DIR/dispersion.json moduli.json [--fit fit.json]
        --out map.png [--omega-lim 7] [--dpi 110]
"""
from __future__ import annotations

import argparse
import json
import types

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dispersion")
    ap.add_argument("moduli")
    ap.add_argument("--fit", default=None)
    ap.add_argument("--out", required=True, help="PNG or PDF path")
    ap.add_argument("--omega-lim", type=float, default=None)
    ap.add_argument("--dpi", type=float, default=110)
    ap.add_argument("--title", default=None)
    a = ap.parse_args(argv)
    from compare.dispersion import POLS, Dispersion
    from cosserat.dispersion import branches
    from cosserat.material import make_material, material_from_moduli
    from powderwaves.style import figure_style, savefig

    d = json.load(open(a.dispersion))
    stub = types.SimpleNamespace(k=np.array(d["k"]), omega_grid=np.array(d["omega_grid"]),
                                 S={p: np.array(d["S"][p]) for p in POLS},
                                 omega={p: np.array(d[p]["omega"]) for p in POLS},
                                 direction=d["direction"], method=d["method"])
    static = material_from_moduli(a.moduli)
    with figure_style() as plt:
        ax = Dispersion.plot(stub, material=static, omega_lim=a.omega_lim)
        if a.fit:
            m = json.load(open(a.fit))["material"]
            fitted = make_material(m["C11"], m["G"], m["alpha"], m["rho"], m["J"], m.get("beta", 0.0),
                                   m.get("gamma", 0.0))
            kk = np.linspace(0.0, float(stub.k[-1] + 0.5 * stub.k[0]), 300)
            br = branches(fitted, kk)
            for axis in ax[1:]:
                axis.plot(kk, br["T_acoustic"], "--", lw=1.0, color="tab:red", label="fitted T acoustic")
                axis.plot(kk, br["T_optical"], ":", lw=1.4, color="tab:red",
                          label=f"fitted T optical (α = {fitted.alpha:.3g})")
                g0, g1 = fitted.band_gap
                if g1 > g0:
                    axis.axhspan(g0, g1, facecolor="none", edgecolor="tab:red", hatch="///", lw=0.0,
                                 alpha=0.5, label="fitted band gap")
                axis.legend(loc="upper left", fontsize="x-small")
            if fitted.beta != 0.0:
                ax[0].plot(kk, br["L"], "-", lw=1.0, color="tab:red", label="fitted L")
                ax[0].legend(loc="upper left", fontsize="x-small")
        if a.title:
            ax[0].figure.suptitle(a.title, fontsize=9)
        ax[0].figure.set_dpi(a.dpi)
        if a.out.endswith(".png"):
            ax[0].figure.savefig(a.out, dpi=a.dpi)
        else:
            savefig(ax[0].figure, a.out)


if __name__ == "__main__":
    main()
