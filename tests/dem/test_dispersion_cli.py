"""``python -m dem dispersion``: the measurement of ``compare dispersion`` without its figures,
the same numbers from either entry point; bad input one line, exit 2."""
import json

import numpy as np
import pytest

from dem import linear


def test_dem_and_compare_dispersion_write_the_same_numbers(tmp_path, capsys):
    from compare.cli import main as compare_main
    from dem.cli import main as dem_main
    from dem.io import write_packing
    from powderwaves.cli import run_cli

    f = tmp_path / "lat.h5"
    write_packing(f, linear.triangular_lattice(8, 8))
    args = [str(f), "--kmax", "1.6", "--method", "modes", "--json"]
    assert run_cli(dem_main, ["dispersion", *args, "--out", str(tmp_path / "d")]) == 0
    obj = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert run_cli(compare_main, ["dispersion", *args, "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == ["dispersion.json"]  # no figures
    a = json.loads((tmp_path / "d" / "dispersion.json").read_text())
    b = json.loads((tmp_path / "c" / "dispersion.json").read_text())
    for p in ("L", "T", "R"):
        for q in ("omega", "width", "velocity", "zero_weight"):
            assert np.array_equal(a[p][q], b[p][q]), (p, q)
        assert np.array_equal(a["S"][p], b["S"][p])
        assert np.allclose(obj[p]["omega"], a[p]["omega"])
    assert a["k"] == b["k"] and len(a["k"]) == 2
    for argv, word in ((["dispersion", str(f), "--kmax", "0.01", "--out", str(tmp_path / "e")], "kmax"),
                       (["dispersion", str(tmp_path / "missing.h5"), "--out", str(tmp_path / "e")], "missing.h5"),
                       (["dispersion", str(f), "--moduli", str(f), "--out", str(tmp_path / "e")], "--moduli")):
        with pytest.raises(SystemExit) as e:
            run_cli(dem_main, argv)
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0], err
