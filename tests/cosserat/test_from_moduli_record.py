"""``cosserat … --from-moduli`` on the record that ``dem moduli --out`` writes for a packing:
the continuum has the packing's material and, for ``waves``, the packing's sample (the length
between the DEM's walls, the height of its cell)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from powderwaves.moduli import ModuliRecord
from powderwaves.wavefile import read_waves


def _run(mod, *args):
    return subprocess.run([sys.executable, "-m", mod, *map(str, args)], capture_output=True, text=True)


def _cosserat(*args):
    """``python -m cosserat ARGS`` in this process (the exit-status tests use :func:`_run`)."""
    from cosserat.cli import main

    assert main([str(a) for a in args]) == 0


@pytest.fixture(scope="module")
def packing(tmp_path_factory):
    """A 192-grain disordered packing file and its moduli record (dem moduli --out)."""
    from dem import linear
    from dem.io import write_packing

    d = tmp_path_factory.mktemp("rec")
    pk = linear.disordered_test_packing(24, 8, np.random.default_rng(3))
    f = d / "pack.h5"
    write_packing(f, pk)
    rec = d / "moduli.json"
    r = _run("dem", "moduli", f, "--out", rec, "--json")
    assert r.returncode == 0, r.stderr
    legacy = d / "legacy.json"
    legacy.write_text(r.stdout.strip().splitlines()[-1] + "\n")  # dem moduli --json | tail -1
    return pk, f, rec, legacy, json.loads(r.stdout.strip().splitlines()[-1])


def test_record_carries_the_cell_and_the_json_line_moduli(packing):
    pk, f, rec, _, js = packing
    r = ModuliRecord.read(rec)
    assert (r.L_x, r.L_y) == (float(pk.lengths[0]), float(pk.lengths[1]))
    assert r.n_grains == pk.n == js["n_grains"] and r.phi == js["phi"] and r.source == str(f)
    for k in ("C11", "C22", "C12", "G", "B", "alpha", "alpha_affine", "omega0", "rho", "J", "Cp", "Cs"):
        assert getattr(r, k) == js[k], k
    assert r.area == pytest.approx(js["area"], rel=1e-14)
    # ρ of the record is the packing's mass per cell area (disks of density 4/π: m = d²)
    assert r.rho == pytest.approx(pk.mass.sum() / (r.L_x * r.L_y), rel=1e-14)


def test_waves_from_record_uses_the_packings_length(packing, tmp_path):
    """The DEM's free sample runs between its two wall strips (default width 2 d_max): the
    continuum from the record has that length, the one dem waves writes, and L_y as height."""
    from dem import waves

    pk, f, rec, _, _ = packing
    out = tmp_path / "c.h5"
    _cosserat("waves", "--from-moduli", rec, "--dim", "1", "--polarization", "P", "--omega", "0.5", "--out", out)
    attrs, runs = read_waves(out)
    Lx, Ly = pk.lengths
    assert runs[0].length == pytest.approx(Lx - 2 * 2.0, rel=1e-14)
    assert attrs["config"]["height"] == pytest.approx(Ly, rel=1e-14)
    assert attrs["config"]["sample_size_from"].startswith("moduli record")
    assert runs[0].x.size == int(np.ceil(runs[0].length - 1e-9))  # one slice per d_max over the sample
    dem_run = waves.run_wave(waves.WaveSetup(pk), "P", 0.5, t_end=1.0, n_records=2)
    assert runs[0].length == pytest.approx(dem_run.length, rel=1e-14)
    # the material is the record's
    rec_obj = ModuliRecord.read(rec)
    m = attrs["config"]["material"]
    assert (m["C11"], m["G"], m["alpha"], m["rho"], m["J"]) == (rec_obj.C11, rec_obj.G, rec_obj.alpha,
                                                                 rec_obj.rho, rec_obj.J)
    # wider walls leave less between them; an explicit --length wins
    out3 = tmp_path / "c3.h5"
    _cosserat("waves", "--from-moduli", rec, "--polarization", "P", "--omega", "0.5", "--wall-width", "3",
              "--out", out3)
    assert read_waves(out3)[1][0].length == pytest.approx(Lx - 6.0, rel=1e-14)
    out2 = tmp_path / "c2.h5"
    _cosserat("waves", "--from-moduli", rec, "--polarization", "P", "--omega", "0.5", "--length", "7", "--out", out2)
    a2, runs2 = read_waves(out2)
    assert runs2[0].length == 7 and a2["config"]["sample_size_from"] == "--length"
    r = _run("cosserat", "waves", "--from-moduli", rec, "--polarization", "P", "--omega", "0.5",
             "--wall-width", "11", "--out", tmp_path / "never.h5")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--length" in r.stderr


def test_dispersion_from_record_and_from_the_json_line_agree(packing):
    _, _, rec, legacy, js = packing
    a = _run("cosserat", "dispersion", "--from-moduli", rec, "--k", "0.5", "--json")
    b = _run("cosserat", "dispersion", "--from-moduli", legacy, "--k", "0.5", "--json")
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    da, db = (json.loads(x.stdout.strip().splitlines()[-1]) for x in (a, b))
    assert da["Cp"] == db["Cp"] == pytest.approx(js["Cp"], rel=1e-14)
    assert da["L"] == db["L"] and da["omega0"] == pytest.approx(np.sqrt(4 * js["alpha"] / js["J"]), rel=1e-14)
