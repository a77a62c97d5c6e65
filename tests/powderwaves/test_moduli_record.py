"""The moduli record (powderwaves.moduli): write/read round trip with its units, and a one-line
refusal of every file that is not a record."""
import json
import math
import subprocess
import sys

import pytest

from powderwaves import units
from powderwaves.errors import InputError
from powderwaves.moduli import FORMAT, ModuliRecord, read_moduli


def _moduli():
    """A dem.moduli-like dict (values of a small packing; extra keys go to ``extra``)."""
    C11, G, rho = 0.27, 0.037, 1.003
    return {"C11": C11, "C22": 0.28, "C12": 0.21, "G": G, "B": 0.24, "alpha": 0.0018, "alpha_affine": 0.35,
            "omega0": 5.15, "rho": rho, "J": 0.082, "Cp": math.sqrt(C11 / rho), "Cs": math.sqrt(G / rho),
            "n_grains": 160, "phi": 0.788, "z": 2.85, "n_rattlers": 9, "C_tensor": [[1.0, 2.0], [3.0, 4.0]],
            "omega0_from_alpha": float("nan"), "units": {"C11": "K_N"}}


def test_round_trip_with_units(tmp_path):
    rec = ModuliRecord.from_moduli(_moduli(), [14.1475915, 6.578319894], source="pack.h5")
    p = tmp_path / "m.json"
    rec.write(p)
    text = p.read_text()
    assert text.count("\n") == 1  # one JSON line: also the "last line" of a --json output
    obj = json.loads(text)
    assert obj["format"] == FORMAT and obj["units"] == units.MODULI
    assert obj["units"]["C11"] == units.MODULUS == "K_N" and obj["units"]["L_x"] == units.LENGTH
    assert obj["units"]["Cp"] == units.VELOCITY and obj["units"]["rho"] == units.DENSITY
    back = ModuliRecord.read(p)
    assert back == rec
    assert back.L_x == 14.1475915 and back.area == pytest.approx(14.1475915 * 6.578319894, rel=1e-15)
    assert back.extra["n_rattlers"] == 9 and back.extra["C_tensor"] == [[1.0, 2.0], [3.0, 4.0]]
    assert back.extra["omega0_from_alpha"] is None  # non-finite values are strict-JSON nulls
    assert back.Cp == pytest.approx(math.sqrt(back.C11 / back.rho), rel=1e-15)
    assert isinstance(read_moduli(p), ModuliRecord)
    # an unmeasured omega0 (dem moduli --no-omega0) is null, and reads back as None
    d = _moduli()
    del d["omega0"]
    rec2 = ModuliRecord.from_moduli(d, [10.0, 5.0])
    rec2.write(p)
    assert ModuliRecord.read(p).omega0 is None


def _write(tmp_path, obj):
    p = tmp_path / "r.json"
    p.write_text(json.dumps(obj) + "\n")
    return p


@pytest.mark.parametrize("change, word", [
    (lambda o: o.pop("L_x"), "'L_x'"),
    (lambda o: o.pop("rho"), "'rho'"),
    (lambda o: o.update(C11="0.27"), "'C11' must be a finite number"),
    (lambda o: o.update(n_grains=True), "'n_grains'"),
    (lambda o: o.update(n_grains=160.5), "'n_grains'"),
    (lambda o: o.update(L_y=-3.0), "'L_y' must be positive"),
    (lambda o: o.update(G=None), "'G' must be a finite number"),
    (lambda o: o.update(extra=[1, 2]), "'extra'"),
    (lambda o: o["units"].update(C11="F0/d_max"), "expected 'K_N'"),
    (lambda o: o.update(format_version=7), "format_version"),
    (lambda o: o.update(format="powderwaves-waves"), "not a moduli record"),
])
def test_wrong_record_refused_in_one_line(tmp_path, change, word):
    obj = ModuliRecord.from_moduli(_moduli(), [14.0, 6.5]).to_dict()
    change(obj)
    with pytest.raises(InputError, match=word) as e:
        ModuliRecord.read(_write(tmp_path, obj))
    assert "\n" not in str(e.value)


def test_wrong_file_kind_refused(tmp_path):
    import h5py

    h5 = tmp_path / "pack.h5"
    with h5py.File(h5, "w") as f:
        f.attrs["format"] = "powderwaves-packing"
    for path, word in ((h5, "an HDF5 file"), (tmp_path / "none.json", "not found")):
        with pytest.raises(InputError, match=word):
            ModuliRecord.read(path)
        with pytest.raises(InputError, match=word):
            read_moduli(path)
    txt = tmp_path / "log.txt"
    txt.write_text("no json here\n")
    with pytest.raises(InputError, match="no JSON object"):
        ModuliRecord.read(txt)
    legacy = _write(tmp_path, {"C11": 0.46, "G": 0.16, "alpha": 0.158, "rho": 1.0, "J": 0.08})
    with pytest.raises(InputError, match="not a moduli record"):
        ModuliRecord.read(legacy)  # the record reader is strict ...
    assert read_moduli(legacy)["C11"] == 0.46  # ... read_moduli also takes the dem moduli --json line


def test_cosserat_refuses_a_packing_file_in_one_line(tmp_path):
    import h5py

    h5 = tmp_path / "pack.h5"
    with h5py.File(h5, "w") as f:
        f.attrs["format"] = "powderwaves-packing"
    for cmd in (["dispersion", "--k", "1"], ["plot", "--out", str(tmp_path / "x.png")],
                ["waves", "--polarization", "P", "--omega", "1", "--out", str(tmp_path / "w.h5")]):
        r = subprocess.run([sys.executable, "-m", "cosserat", *cmd, "--from-moduli", str(h5)],
                           capture_output=True, text=True)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "HDF5" in lines[0] and "dem moduli" in lines[0], r.stderr
        assert not (tmp_path / "w.h5").exists()
