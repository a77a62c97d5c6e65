"""The whole data flow on a small packing, through the command lines a user types:

dem pack → dem moduli --out moduli.json → cosserat dispersion / waves --from-moduli →
dem waves → compare observables, on both waves files.

Physics asserted on the way: the continuum's long-wave velocities are √(C11/ρ), √(G/ρ) of the
packing's moduli; the continuum sample is the packing's (same length); both waves files are
read by the same observables code; at ω = 0.1 ω*, far below the band gap, the continuum's
front travels at its C_p.
"""
import json
import math

import h5py


def test_pack_moduli_continuum_waves_observables(tmp_path, small_packing, cli_json):
    mod = tmp_path / "moduli.json"
    m = cli_json("dem", "moduli", small_packing, "--out", mod, "--json")
    rec = json.loads(mod.read_text())
    for key in ("C11", "G", "alpha", "rho", "J", "Cp", "Cs"):
        assert math.isclose(rec[key], m[key], rel_tol=1e-12), key
    assert math.isclose(m["Cp"], math.sqrt(m["C11"] / m["rho"]), rel_tol=1e-9)

    disp = cli_json("cosserat", "dispersion", "--from-moduli", mod, "--k", "0.01", "--json")
    txt = json.dumps(disp)
    assert "omega" in txt or "branches" in txt

    cw = tmp_path / "cwaves.h5"
    cli_json("cosserat", "waves", "--from-moduli", mod, "--polarization", "P", "--omega", "0.1",
             "--dim", "1", "--out", cw, "--json")
    dw = tmp_path / "dwaves.h5"
    cli_json("dem", "waves", small_packing, "--polarization", "P", "--omega", "0.1", "--out", dw, "--json")

    with h5py.File(small_packing) as f:
        lx = float(f["cell/lengths"][0])
    with h5py.File(cw) as fc, h5py.File(dw) as fd:
        lc = float(fc["runs/0"].attrs["length"])
        ld = float(fd["runs/0"].attrs["length"])
    # the continuum sample is the packing's: the same length between the walls as the DEM's,
    # the cell length less the two walls (2 d_max each)
    assert lc == ld and math.isclose(lc, lx - 2 * 2.0, rel_tol=1e-12), (lc, ld, lx)

    oc = cli_json("compare", "observables", cw, "--json")
    od = cli_json("compare", "observables", dw, "--json")
    assert oc["model"].startswith("cosserat") and od["model"] == "dem-linear"
    vc, vd = oc["results"][0]["tof_velocity"], od["results"][0]["tof_velocity"]
    assert vc is not None and vd is not None
    # the continuum's 1 % front at ω = 0.1 travels at its C_p within 10 %
    assert abs(vc / rec["Cp"] - 1) < 0.10, (vc, rec["Cp"])
