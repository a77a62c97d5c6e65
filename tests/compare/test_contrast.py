"""The contrast measures every model with the same observables on the same sample."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from compare.contrast import Contrast
from cosserat.fem1d import Model1D
from cosserat.material import make_material, seed_material
from cosserat.waves import default_resolution, run_waves
from powderwaves.wavefile import read_waves, write_waves

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _runs(mat, omegas, length=30.0):
    out = []
    for pol in ("P", "S"):
        for w in omegas:
            model = Model1D(mat, length, n_per_slice=default_resolution(mat, w, 1))
            run, _ = run_waves(model, pol, w, amplitude=1e-6)
            out.append(run)
    return out


@pytest.fixture(scope="module")
def cosserat_runs():
    # seed material: omega0 = 2.73, transverse band gap (1.94, 2.73) omega*
    return _runs(seed_material(), (0.05, 2.2))


def test_contrast_of_a_file_with_itself_is_zero(cosserat_runs, tmp_path):
    path = str(tmp_path / "w.h5")
    write_waves(path, cosserat_runs, model="cosserat-1d", config={})
    c = Contrast().compute(path, models={"self": path})
    for row in c.rows:
        e = row["errors"]["self"]
        for q, v in e.items():
            if q != "_missing":
                assert v == 0 or np.isnan(v), (row["polarization"], row["omega"], q, v)
        assert not any(e["_missing"].values())
    # the low-frequency arrivals exist, so the zero is not only NaN
    assert c.errors["self"]["all"]["arrival_0.3"]["n"] >= 3
    assert c.errors["self"]["all"]["arrival_0.3"]["rms_relative_error"] == 0


def test_classical_and_cosserat_agree_far_below_the_gap_and_differ_in_it(cosserat_runs):
    mat = seed_material()
    classical = make_material(mat.C11, mat.G, 1e-9 * mat.G, mat.rho, mat.J)
    c = Contrast().compute(cosserat_runs, models={"classical": classical})
    for row in c.rows:
        e = row["errors"]["classical"]
        if row["omega"] == 0.05:  # 0.026 of the gap's lower edge
            for r in ("0.05", "0.1", "0.3", "0.5"):
                assert abs(e[f"arrival_{r}"]) < 0.01, (row["polarization"], r, e[f"arrival_{r}"])
            assert abs(e["arrival_0.01"]) < 0.03
            assert e["energy_fraction"] < 0.02
        elif row["polarization"] == "S":  # inside the transverse gap: the energy stays at the wall
            assert e["energy_fraction"] > 0.2
            # at the end of the run, timed by C_s (the classical S front has crossed the
            # sample): the gap keeps about a third of the energy at the wall (the part of the
            # drive's spectrum outside the gap travels), the classical medium keeps none
            f_coss = row["dem"]["fraction"][-1]
            f_cl = row["models"]["classical"]["fraction"][-1]
            assert f_coss > 0.25 and f_cl < 0.01 and f_coss > 30 * f_cl
    # the classical run travels at C_s = sqrt(G / rho) at 30 % of the amplitude
    s = [r for r in c.rows if r["polarization"] == "S" and r["omega"] == 0.05][0]
    assert abs(s["models"]["classical"]["arrival"]["0.3"] / mat.Cs - 1) < 0.02


def test_cli_contrast_and_bad_input(tmp_path):
    mat = seed_material()
    runs = _runs(mat, (0.5,), length=20.0)
    waves = str(tmp_path / "w.h5")
    write_waves(waves, runs, model="cosserat-1d", config={})
    mod = {"C11": mat.C11, "G": mat.G, "alpha": mat.alpha, "rho": mat.rho, "J": mat.J, "Cp": mat.Cp, "Cs": mat.Cs}
    mpath = tmp_path / "moduli.json"
    mpath.write_text(json.dumps(mod))
    fpath = tmp_path / "fit.json"
    fpath.write_text(json.dumps({"material": {**mod, "alpha": 0.4, "beta": 0.0, "gamma": 0.0}}))
    env = {**os.environ, "PYTHONPATH": ROOT, "MPLBACKEND": "Agg"}
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "compare", "contrast", waves, "--moduli", str(mpath), "--fit",
                        str(fpath), "--out", str(out), "--json"], capture_output=True, text=True, env=env, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout.strip().splitlines()[-1])
    assert set(res["errors"]) == {"classical", "cosserat-static", "cosserat-fit"}  # no omega0 in the moduli
    # the reference is the static medium itself, run with the same code on the same sample
    st = res["errors"]["cosserat-static"]["all"]
    assert st["arrival_0.3"]["rms_relative_error"] < 1e-9
    assert st["energy_fraction"]["rms_l2"] < 1e-9
    for f in res["figures"]:
        assert os.path.getsize(f) > 0
    assert any(f.endswith(".pdf") for f in res["figures"])
    assert read_waves(waves)[1][0].omega == 0.5
    bad = subprocess.run([sys.executable, "-m", "compare", "contrast", str(tmp_path / "nope.h5"), "--moduli",
                          str(mpath), "--out", str(out)], capture_output=True, text=True, env=env, cwd=ROOT)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
