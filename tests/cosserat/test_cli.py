"""python -m cosserat: JSON last line, one-line errors with exit status 2, instant --help."""
import json
import subprocess
import sys

import pytest

MAT = ["--C11", "0.46", "--G", "0.16", "--alpha", "0.158", "--rho", "1.0186", "--J", "0.0846"]


def cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "cosserat", *args], capture_output=True, text=True, timeout=timeout)


def test_help_imports_no_numerics():
    # --help is instant because the subcommands import their numerics lazily: asserted on the
    # modules loaded, not on the wall clock (bench/bench_wallclock.py times it)
    r = cli("--help")
    assert r.returncode == 0 and "dispersion" in r.stdout
    probe = ("import runpy, sys\nsys.argv = ['cosserat', '--help']\ntry:\n"
             "    runpy.run_module('cosserat', run_name='__main__')\nexcept SystemExit:\n    pass\n"
             "print('LOADED', sorted(m for m in ('skfem', 'numba', 'scipy', 'h5py', 'matplotlib') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "LOADED []", r.stdout[-500:]
    r = cli("waves", "--help")
    assert r.returncode == 0 and "--polarization" in r.stdout


def test_dispersion_json():
    r = cli("dispersion", *MAT, "--k", "0.1,1,3", "--omega", "2.3", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("omega0", "band_gap", "Cp", "Cs", "k", "L", "T_acoustic", "T_optical"):
        assert key in d
    assert len(d["k"]) == len(d["L"]) == 3
    assert d["band_gap"][0] < 2.3 < d["band_gap"][1] and d["wavenumbers"][0]["in_gap"]
    r = cli("dispersion", *MAT, "--method", "fem", "--order", "2", "--elements", "20", "--json")
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(d["k"]) == 200 and max(d["max_rel_error"].values()) < 1e-4


def test_from_moduli_file(tmp_path):
    p = tmp_path / "moduli.txt"
    p.write_text("measuring...\n" + json.dumps({"C11": 0.46, "G": 0.16, "alpha": 0.158, "rho": 1.02, "J": 0.03}) + "\n")
    r = cli("dispersion", "--from-moduli", str(p), "--k", "1", "--json")
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert d["omega0"] == pytest.approx((4 * 0.158 / 0.03) ** 0.5)


def test_waves_json_and_file(tmp_path):
    out = tmp_path / "w.h5"
    r = cli("waves", *MAT, "--polarization", "P", "--omega", "0.2,0.5", "--length", "30", "--height", "2",
            "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert [x["omega"] for x in d["results"]] == [0.2, 0.5]
    for x in d["results"]:
        assert {"tof_velocity", "energy_velocity", "energy_fraction_near_wall", "energy_drift"} <= set(x)
        assert x["tof_velocity"] == pytest.approx((0.46 / 1.0186) ** 0.5, rel=0.02)
    from powderwaves.wavefile import read_waves

    attrs, runs = read_waves(out)
    assert attrs["model"] == "cosserat-1d" and len(runs) == 2 and attrs["config"]["length"] == 30


def test_waves_2d_with_xdmf(tmp_path):
    out = tmp_path / "w2.h5"
    r = cli("waves", *MAT, "--polarization", "S", "--omega", "0.5", "--length", "10", "--height", "2", "--dim", "2",
            "--elements-per-slice", "2", "--out", str(out), "--xdmf", str(tmp_path / "f.xdmf"), "--json")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "f.xdmf").exists() and (tmp_path / "f.h5").exists()


@pytest.mark.parametrize("args, word", [
    (["dispersion", *MAT[:-2], "--J", "0"], "J"),
    (["dispersion", "--C11", "0.46", "--G", "0.16", "--alpha", "0.158", "--rho", "-1", "--J", "0.08"], "rho"),
    (["dispersion", "--C11", "0.46", "--G", "0", "--alpha", "0.158", "--rho", "1", "--J", "0.08"], "G"),
    (["dispersion", "--C11", "0.1", "--G", "0.16", "--alpha", "0.158", "--rho", "1", "--J", "0.08"], "C11"),
    (["dispersion", *MAT, "--beta", "1.0"], "positive definite"),
    (["dispersion", "--C11", "0.46"], "missing"),
    (["dispersion", "--from-moduli", "/nonexistent/m.json"], "not found"),
    (["dispersion", *MAT, "--k", "a,b"], "--k"),
    (["waves", *MAT, "--polarization", "P", "--omega", "0.5", "--length", "20", "--dt", "5", "--out", "never_written.h5"],
     "CFL"),
    (["waves", *MAT, "--polarization", "P", "--omega", "-1", "--out", "never_written.h5"], "omega"),
])
def test_bad_input_one_line_exit_2(args, word):
    r = cli(*args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr and word in lines[0], r.stderr


def test_forced_unstable_step_reported(tmp_path):
    # four elements per d_max: the P step limit is then h/C_p = 0.37 t0 (by default a P drive
    # gets one element per d_max, stepped exactly at h/C_p = 1.49 t0)
    r = cli("waves", *MAT, "--polarization", "P", "--omega", "0.5", "--length", "20", "--dt", "0.5", "--force",
            "--elements-per-slice", "4",
            "--t-end", "200", "--out", str(tmp_path / "x.h5"))
    assert r.returncode == 2 and "blew up" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.h5").exists()


def test_plot(tmp_path):
    out = tmp_path / "d.png"
    r = cli("plot", *MAT, "--fem", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10000 and json.loads(r.stdout.splitlines()[-1])["out"] == str(out)
