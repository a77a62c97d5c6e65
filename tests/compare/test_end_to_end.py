"""The whole data flow on a small packing, through the command lines a user types:

dem pack → dem moduli --out moduli.json → cosserat dispersion / waves --from-moduli →
dem waves → compare observables, on both waves files.

Physics asserted on the way: the continuum's long-wave velocities are √(C11/ρ), √(G/ρ) of the
packing's moduli; the continuum sample is the packing's (same length); both waves files are
read by the same observables code; at ω = 0.1 ω*, far below the band gap, the continuum's
front travels at its C_p, and the DEM's is bounded about it.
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

    k = 0.01  # [1/d_max]: k ℓ ≪ 1 for the medium's length ℓ = C_s/ω0 (≈ 0.1-0.3 d_max)
    disp = cli_json("cosserat", "dispersion", "--from-moduli", mod, "--k", k, "--json")
    # the long-wave branches of the medium built from the record are the packing's C_p, C_s:
    # L is non-dispersive in the reduced medium (exact), T_acoustic bends as (k C_s/ω0)²
    # (measured relative deviation ~1e-6 at k = 0.01)
    assert math.isclose(disp["L"][0] / k, rec["Cp"], rel_tol=1e-9), (disp["L"][0] / k, rec["Cp"])
    assert math.isclose(disp["T_acoustic"][0] / k, rec["Cs"], rel_tol=1e-4), (disp["T_acoustic"][0] / k, rec["Cs"])
    # the optical cut-off is √(4α/J) of the static α and J of the record (seed Eq. for ω0)
    w0 = math.sqrt(4 * rec["alpha"] / rec["J"])
    assert math.isclose(disp["omega0"], w0, rel_tol=1e-9), (disp["omega0"], w0)
    assert math.isclose(m["omega0_from_alpha"], w0, rel_tol=1e-9)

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
    # far below the band gap (ω = 0.1 ω*, ω0 ≈ 1 here) the continuum's front travels at its
    # C_p: measured +1.4 % at the 1 % threshold (the front of a one-period drive on a 1D FE
    # mesh), asserted within 4 %
    assert abs(vc / rec["Cp"] - 1) < 0.04, (vc, rec["Cp"])
    # the DEM's arrival on the same packing is bounded by the same physics: a long wave that
    # cannot lag C_p by much, nor outrun it by the network's dispersion (measured +19.5 % at the
    # 1 % threshold on this 160-grain packing, where the first arrival rides a precursor)
    assert 0.8 * rec["Cp"] < vd < 1.5 * rec["Cp"], (vd, rec["Cp"])
