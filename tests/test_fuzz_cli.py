"""Every subcommand of ``python -m dem``, ``python -m cosserat`` and ``python -m compare``
against bad input: missing, empty, text-as-HDF5, HDF5 of the other kind, truncated and
wrong-shape JSON files; zero, negative, NaN, inf and huge numbers; unknown TOML keys and
wrong types; outputs into missing directories. Each must end with exit status 2, exactly
one error line on stderr (after argparse's usage lines when argparse refuses an option), no
traceback and no output file left behind.

Each case runs in its own process, forked from this one after the packages are imported (a
fresh ``python -m`` start costs about a second, the table has a hundred cases): the child
runs the command's ``main`` through :func:`powderwaves.cli.run_cli` exactly as
``__main__`` does, with its stdout and stderr file descriptors redirected to files, and an
exception escaping ``run_cli`` is printed as the interpreter prints it (a traceback, exit
status 1). A few cases also run as real ``python -m`` subprocesses, so that the
``__main__`` modules are covered too.
"""
from __future__ import annotations

import importlib
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

MAINS = {"dem": "dem.cli", "cosserat": "cosserat.cli", "compare": "compare.cli"}
TIMEOUT = 20.0  # per case [s]; a bad input must be refused before any long computation

# ---- fixture files ------------------------------------------------------------------------
MOD = {"C11": 0.9, "G": 0.3, "alpha": 0.05, "rho": 1.1, "J": 0.1}


def _lattice_data(path, nx=6, ny=4, a=1.0 - 1e-5):
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    x = a * (i + 0.5 * (j % 2)) + 0.3
    y = a * np.sqrt(3) / 2 * j + 0.2
    Lx, Ly = float(nx * a), float(ny * a * np.sqrt(3) / 2)
    lines = ["lattice", "", f"{nx * ny} atoms", "1 atom types", "", f"0.0 {Lx!r} xlo xhi",
             f"0.0 {Ly!r} ylo yhi", "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    for k, (xx, yy) in enumerate(zip(x.ravel().tolist(), y.ravel().tolist())):
        lines.append(f"{k + 1} 1 1.0 {4 / np.pi!r} {xx!r} {yy!r} 0.0")
    path.write_text("\n".join(lines) + "\n")


def _make_inputs(d):
    import h5py

    from dem.io import write_packing
    from dem.lammps import read_lammps_data
    from powderwaves.wavefile import WaveRun, write_waves

    _lattice_data(d / "lattice.data")
    pk = read_lammps_data(d / "lattice.data", {"Kn": 1e5, "Kt": 1e5, "mu": 0.3, "D0": 0.0})
    write_packing(d / "pack.h5", pk)
    t, x = np.linspace(0, 10, 6), np.arange(4.0)
    z = np.zeros((6, 4))
    write_waves(d / "waves.h5", [WaveRun("P", 0.5, 1e-6, x, t, z, z, z, z, z)], model="test", config={})
    (d / "empty.h5").write_bytes(b"")
    (d / "text.h5").write_text("this is not HDF5\n")
    raw = (d / "pack.h5").read_bytes()
    (d / "trunc.h5").write_bytes(raw[: len(raw) // 3])
    with h5py.File(d / "other.h5", "w") as f:  # a format attribute of someone else
        f.attrs["format"] = "someone-else"
        f.create_group("data").create_dataset("v", data=np.arange(3.0))
    (d / "list.json").write_text("[1, 2, 3]\n")
    (d / "nokeys.json").write_text('{"C11": 1.0}\n')
    (d / "strvals.json").write_text(json.dumps(dict(MOD, C11="abc")) + "\n")
    (d / "nanvals.json").write_text(json.dumps(dict(MOD, G=-1.0)) + "\n")
    (d / "moduli.json").write_text(json.dumps(MOD) + "\n")
    (d / "garbage.json").write_text("{not json\n")
    (d / "binary.bin").write_bytes(bytes(range(256)) * 4)
    grid = {"x": np.array([0.0, 40.0, 85.0]), "y": np.array([0.0, 42.5]),
            **{k: np.full((3, 2), v) for k, v in MOD.items()}}
    np.savez(d / "grid.npz", **grid)
    grid["G"][1, 1] = -0.3
    np.savez(d / "grid_bad.npz", **grid)
    scenes = {
        "unknown_table": "[foo]\nx = 1\n",
        "unknown_contact_key": "[contact]\nKx = 1.0\n",
        "unknown_assembly_key": "[assembly]\nnn = 3\n",
        "kn_string": '[contact]\nKn = "abc"\n',
        "kn_list": "[contact]\nKn = [1, 2]\n",
        "n_string": '[assembly]\nn = "abc"\n',
        "n_zero": "[assembly]\nn = 0\n",
        "seed_float": "[assembly]\nn = 10\nseed = 1.5\n",
        "seed_negative": "[assembly]\nn = 10\nseed = -1\n",
        "pressures_number": "[assembly]\npressures = 5\n",
        "pressures_strings": '[assembly]\npressures = ["a"]\n',
        "pressures_nan": "[assembly]\npressures = [nan]\n",
        "phi_inf": "[assembly]\nphi_gas = inf\n",
        "cell_shape_int": "[assembly]\ncell_shape = 3\n",
        "bad_toml": "[contact\nKn = \n",
        "sizes_top_level": "n = 10\n",
    }
    for k, v in scenes.items():
        (d / f"{k}.toml").write_text(v)
    (d / "ckpt_text").mkdir()
    (d / "ckpt_text" / "p.h5.ckpt.h5").write_text("not a checkpoint\n")
    (d / "ckpt_waves").mkdir()
    (d / "ckpt_waves" / "p.h5.ckpt.h5").write_bytes((d / "waves.h5").read_bytes())
    (d / "adir").mkdir()
    (d / "afile.txt").write_text("x\n")


# ---- the cases ----------------------------------------------------------------------------
# (id, argv with {i} = the inputs folder and {o} = this case's output folder[, xfail reason])
BAD_FILES = ["missing.h5", "empty.h5", "text.h5", "trunc.h5", "other.h5", "binary.bin", "list.json", "adir"]
CASES = []


def case(id_, *argv, xfail=None):
    CASES.append((id_, list(argv), xfail))


# dem pack: parameters (all refused before any step), scenes, resume, outputs
for opt, vals in {"--n": ["0", "-3", "nan", "1e3"], "--pressure": ["0", "-1", "nan", "inf", "", "a,b"],
                  "--Kn": ["0", "-1", "nan", "inf", "1e400"], "--Kt": ["0"], "--mu": ["-1", "nan"],
                  "--D0": ["-0.1", "inf"], "--d-min": ["0", "2", "nan"], "--d-max": ["2"],
                  "--phi-gas": ["0", "0.9", "nan"], "--aspect": ["0", "-2", "inf"], "--v0": ["-1", "nan"],
                  "--threads": ["0", "-1"], "--seed": ["x"]}.items():
    for v in vals:
        case(f"pack {opt}={v}", "dem", "pack", "--n", "10", opt, v, "--out", "{o}/p.h5")
case("pack --seed=-1", "dem", "pack", "--n", "10", "--seed", "-1", "--out", "{o}/p.h5")
case("pack --seed=1.5", "dem", "pack", "--n", "10", "--seed", "1.5", "--out", "{o}/p.h5")
case("pack --n huge", "dem", "pack", "--n", str(10**13), "--out", "{o}/p.h5")
for sc in ["unknown_table", "unknown_contact_key", "unknown_assembly_key", "n_zero", "pressures_number",
           "pressures_nan", "phi_inf", "cell_shape_int", "bad_toml", "sizes_top_level", "kn_list"]:
    case(f"pack scene {sc}", "dem", "pack", "--config", f"{{i}}/{sc}.toml", "--out", "{o}/p.h5")
for sc in ["kn_string", "n_string", "seed_float", "seed_negative", "pressures_strings"]:
    case(f"pack scene {sc}", "dem", "pack", "--config", f"{{i}}/{sc}.toml", "--out", "{o}/p.h5")
for f in ["missing.h5", "empty.h5", "pack.h5", "binary.bin"]:
    case(f"pack --config {f}", "dem", "pack", "--config", f"{{i}}/{f}", "--out", "{o}/p.h5")
case("pack --resume, no checkpoint", "dem", "pack", "--n", "10", "--resume", "--out", "{o}/p.h5")
case("pack --resume, text checkpoint", "dem", "pack", "--n", "10", "--resume", "--out", "{i}/ckpt_text/p.h5")
case("pack --resume, waves checkpoint", "dem", "pack", "--n", "10", "--resume", "--out", "{i}/ckpt_waves/p.h5")
case("pack --out missing dir", "dem", "pack", "--n", "10", "--out", "{o}/no/such/p.h5")
case("pack --out a dir", "dem", "pack", "--n", "10", "--out", "{i}/adir")
case("pack no --out", "dem", "pack", "--n", "10")
case("dem no command", "dem")
case("dem unknown command", "dem", "fly")
case("dem plot-waves (moved to compare)", "dem", "plot-waves", "{i}/waves.h5", "--out", "{o}/figs")

# dem import
for f in ["missing.h5", "empty.h5", "text.h5", "pack.h5", "binary.bin"]:
    case(f"import {f}", "dem", "import", f"{{i}}/{f}", "--out", "{o}/p.h5")
for opt, v in [("--Kn", "0"), ("--Kn", "nan"), ("--mu", "-1"), ("--D0", "inf"), ("--Kt", "-1")]:
    case(f"import {opt}={v}", "dem", "import", "{i}/lattice.data", opt, v, "--out", "{o}/p.h5")
case("import --out missing dir", "dem", "import", "{i}/lattice.data", "--out", "{o}/no/p.h5")

# dem plot, moduli, waves: packing readers
for f in BAD_FILES + ["waves.h5", "moduli.json"]:
    case(f"plot {f}", "dem", "plot", f"{{i}}/{f}", "--out", "{o}/f.png")
    case(f"moduli {f}", "dem", "moduli", f"{{i}}/{f}", "--no-omega0")
    case(f"waves {f}", "dem", "waves", f"{{i}}/{f}", "--polarization", "P", "--omega", "0.5", "--out", "{o}/w.h5")
case("plot --rung 99", "dem", "plot", "{i}/pack.h5", "--rung", "99", "--out", "{o}/f.png")
case("plot --out missing dir", "dem", "plot", "{i}/pack.h5", "--out", "{o}/no/f.png")
case("moduli --rung -1", "dem", "moduli", "{i}/pack.h5", "--rung", "-1")
for v in ["0", "-1", "nan", "inf"]:
    case(f"moduli --omega0-duration={v}", "dem", "moduli", "{i}/pack.h5", "--omega0-duration", v)
case("moduli --out missing dir", "dem", "moduli", "{i}/pack.h5", "--out", "{o}/no/m.json")
for v in ["0", "-1", "nan", "inf"]:
    case(f"moduli --grid={v}", "dem", "moduli", "{i}/pack.h5", "--grid", v)
case("moduli --overlap without --grid", "dem", "moduli", "{i}/pack.h5", "--overlap")
case("moduli --grid --out missing dir", "dem", "moduli", "{i}/pack.h5", "--grid", "4", "--out", "{o}/no/g.h5")
for opt, v in [("--omega", "0"), ("--omega", "-1"), ("--omega", "nan"), ("--omega", "inf"), ("--omega", ""),
               ("--omega", "a"), ("--amplitude", "0"), ("--amplitude", "nan"), ("--records", "1"),
               ("--t-end", "0"), ("--t-end", "nan"), ("--polarization", "X")]:
    case(f"waves {opt}={v}", "dem", "waves", "{i}/pack.h5", "--polarization", "P", "--omega", "0.5",
         opt, v, "--out", "{o}/w.h5")
for opt, v in [("--dt", "-1"), ("--safety", "0"), ("--wall-width", "0"), ("--near-wall", "nan"),
               ("--near-wall", "-1")]:
    case(f"waves {opt}={v}", "dem", "waves", "{i}/pack.h5", "--polarization", "P", "--omega", "0.5",
         opt, v, "--out", "{o}/w.h5")
case("waves --out missing dir", "dem", "waves", "{i}/pack.h5", "--polarization", "P", "--omega", "0.5",
     "--out", "{o}/no/w.h5")

# cosserat: the moduli JSON reader, material numbers, grids, outputs
COS = ["dispersion", "waves", "plot"]
WAVE_ARGS = ["--polarization", "P", "--omega", "0.5", "--out", "{o}/w.h5"]


def cos_args(sub):
    return WAVE_ARGS if sub == "waves" else (["--out", "{o}/d.png"] if sub == "plot" else [])


for sub in COS:
    for f in ["missing.h5", "empty.h5", "text.h5", "pack.h5", "waves.h5", "trunc.h5", "list.json", "nokeys.json",
              "garbage.json", "nanvals.json"]:
        case(f"cosserat {sub} --from-moduli {f}", "cosserat", sub, "--from-moduli", f"{{i}}/{f}", *cos_args(sub))
    case(f"cosserat {sub} no material", "cosserat", sub, *cos_args(sub))
case("cosserat dispersion --from-moduli strvals.json", "cosserat", "dispersion", "--from-moduli", "{i}/strvals.json")
MAT = [f"--{k}={v}" for k, v in MOD.items()]
for k in MOD:
    for v in ["0", "-1", "nan", "inf"]:
        case(f"cosserat dispersion --{k}={v}", "cosserat", "dispersion", *[m for m in MAT if not m.startswith(f"--{k}=")],
             f"--{k}={v}")
for opt, v in [("--k", "a"), ("--k", "-1"), ("--k", "nan"), ("--n", "1"), ("--kmax", "0"), ("--kmax", "nan"),
               ("--omega", "-1"), ("--omega", "nan")]:
    case(f"cosserat dispersion {opt}={v}", "cosserat", "dispersion", *MAT, opt, v)
for opt, v in [("--elements", "0"), ("--h", "-1")]:
    case(f"cosserat dispersion fem {opt}={v}", "cosserat", "dispersion", *MAT, "--method", "fem", "--k", "0.5",
         opt, v)
for opt, v in [("--omega", "0"), ("--omega", "nan"), ("--omega", "inf"), ("--length", "0"), ("--length", "1"),
               ("--length", "nan"), ("--height", "0"), ("--amplitude", "0"), ("--dt", "0"), ("--dt", "nan"),
               ("--t-end", "-1"), ("--elements-per-slice", "0"), ("--dt-out", "0"), ("--dt-out", "nan"),
               ("--near-wall", "-1")]:
    argv = list(WAVE_ARGS)
    if opt == "--omega":
        argv[3] = v
        case(f"cosserat waves {opt}={v}", "cosserat", "waves", *MAT, *argv)
    else:
        case(f"cosserat waves {opt}={v}", "cosserat", "waves", *MAT, *argv, opt, v)
for f in ["pack.h5", "waves.h5", "text.h5", "missing.h5", "empty.h5", "trunc.h5", "other.h5"]:
    case(f"cosserat waves --moduli-grid {f}", "cosserat", "waves", *MAT, *WAVE_ARGS, "--dim", "2", "--moduli-grid",
         f"{{i}}/{f}")
case("cosserat waves --moduli-grid with --dim 1", "cosserat", "waves", *MAT, *WAVE_ARGS, "--moduli-grid",
     "{i}/grid.npz")
case("cosserat waves --moduli-grid negative G", "cosserat", "waves", *MAT, *WAVE_ARGS, "--dim", "2", "--moduli-grid",
     "{i}/grid_bad.npz")
case("cosserat waves --ny 0", "cosserat", "waves", *MAT, *WAVE_ARGS, "--dim", "2", "--ny", "0")
case("cosserat waves --out missing dir", "cosserat", "waves", *MAT, "--polarization", "P", "--omega", "0.5",
     "--out", "{o}/no/w.h5")
case("cosserat waves --xdmf missing dir", "cosserat", "waves", *MAT, *WAVE_ARGS, "--dim", "2", "--xdmf",
     "{o}/no/w.xdmf")
case("cosserat plot --out missing dir", "cosserat", "plot", *MAT, "--out", "{o}/no/d.png")
case("cosserat plot --kmax=0", "cosserat", "plot", *MAT, "--kmax", "0", "--out", "{o}/d.png")
case("cosserat unknown option", "cosserat", "dispersion", "--C12", "1")

# compare: waves readers
for f in BAD_FILES + ["pack.h5", "moduli.json"]:
    case(f"compare observables {f}", "compare", "observables", f"{{i}}/{f}")
    case(f"compare plot-waves {f}", "compare", "plot-waves", f"{{i}}/{f}", "--out", "{o}/figs")
case("compare plot-waves --out missing parent", "compare", "plot-waves", "{i}/waves.h5", "--out", "{o}/no/figs")
case("compare plot-waves --out a file", "compare", "plot-waves", "{i}/waves.h5", "--out", "{i}/afile.txt")
for v in ["0", "-1", "nan", "inf"]:
    case(f"compare observables --width={v}", "compare", "observables", "{i}/waves.h5", "--width", v)

# compare: dispersion (a packing), fit (dispersion JSON + moduli), contrast (DEM waves + moduli)
for f in BAD_FILES + ["waves.h5", "moduli.json"]:
    case(f"compare dispersion {f}", "compare", "dispersion", f"{{i}}/{f}", "--out", "{o}/d")
    case(f"compare contrast {f}", "compare", "contrast", f"{{i}}/{f}", "--moduli", "{i}/moduli.json", "--out", "{o}/c")
for f in BAD_FILES + ["pack.h5", "nokeys.json", "strvals.json", "garbage.json"]:
    case(f"compare contrast --moduli {f}", "compare", "contrast", "{i}/waves.h5", "--moduli", f"{{i}}/{f}",
         "--out", "{o}/c")
    case(f"compare dispersion --moduli {f}", "compare", "dispersion", "{i}/pack.h5", "--moduli", f"{{i}}/{f}",
         "--out", "{o}/d")
for f in BAD_FILES + ["pack.h5", "waves.h5", "nokeys.json"]:
    case(f"compare fit {f}", "compare", "fit", f"{{i}}/{f}", "--moduli", "{i}/moduli.json", "--out", "{o}/f")
for v in ["0", "-1", "nan", "inf"]:
    case(f"compare dispersion --kmax={v}", "compare", "dispersion", "{i}/pack.h5", "--kmax", v, "--out", "{o}/d")
    case(f"compare dispersion --broadening={v}", "compare", "dispersion", "{i}/pack.h5", "--broadening", v,
         "--out", "{o}/d")
case("compare dispersion --out missing parent", "compare", "dispersion", "{i}/pack.h5", "--out", "{o}/no/d")
case("compare contrast --out a file", "compare", "contrast", "{i}/waves.h5", "--moduli", "{i}/moduli.json",
     "--out", "{i}/afile.txt")
# compare study: the packing scenes' refusals apply to a study scene, and its own tables and options
for sc in ["n_string", "n_zero", "seed_float", "seed_negative", "pressures_number", "pressures_nan", "kn_list",
           "bad_toml", "sizes_top_level"]:
    case(f"compare study scene {sc}", "compare", "study", f"{{i}}/{sc}.toml", "--out", "{o}/s")
for f in ["missing.h5", "empty.h5", "pack.h5", "binary.bin", "adir"]:
    case(f"compare study {f}", "compare", "study", f"{{i}}/{f}", "--out", "{o}/s")
case("compare study --out missing parent", "compare", "study", "{i}/n_zero.toml", "--out", "{o}/no/s")
case("compare study --out a file", "compare", "study", "{i}/n_zero.toml", "--out", "{i}/afile.txt")
for opt, v in [("--n", "0"), ("--n", "-1"), ("--omega", "0"), ("--omega", "nan"), ("--omega", "a"),
               ("--seeds", "x"), ("--seeds", "-1"), ("--polarization", "Q"), ("--force-model", "elastic")]:
    case(f"compare study {opt}={v}", "compare", "study",
         os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scenes", "quick.toml"),
         opt, v, "--out", "{o}/s")

SUBPROCESS_CASES = ["pack --config pack.h5", "cosserat dispersion --from-moduli pack.h5",
                    "compare observables pack.h5"]


# ---- the runner ---------------------------------------------------------------------------
def _fork_run(argv, out_dir):
    """Run one command in a forked child; returns (exit status, stdout, stderr)."""
    so, se = out_dir / ".stdout", out_dir / ".stderr"
    pid = os.fork()
    if pid == 0:  # child
        code = 1
        try:
            fo = os.open(so, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            fe = os.open(se, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
            os.dup2(fo, 1)
            os.dup2(fe, 2)
            sys.stdout = open(1, "w", closefd=False)
            sys.stderr = open(2, "w", closefd=False)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            from powderwaves.cli import run_cli

            sys.argv = [f"{argv[0]}/__main__.py", *argv[1:]]
            main = importlib.import_module(MAINS[argv[0]]).main
            code = run_cli(main, argv[1:])
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except BaseException:  # what the interpreter does with an uncaught exception
            import traceback

            traceback.print_exc()
            code = 1
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    t0 = time.monotonic()
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - t0 > TIMEOUT:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            status = None
            break
        time.sleep(0.005)
    out, err = so.read_text(), se.read_text()
    so.unlink()
    se.unlink()
    if status is None:
        return None, out, err + f"\n(timed out after {TIMEOUT} s)"
    return os.waitstatus_to_exitcode(status), out, err


def _error_lines(err: str) -> list[str]:
    """stderr without argparse's usage block (the lines before its 'PROG: error:' line)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if lines and lines[0].startswith("usage:"):
        k = next((n for n, ln in enumerate(lines) if ": error:" in ln), len(lines))
        lines = lines[k:]
    return lines


def _listing(d):
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_inputs")
    _make_inputs(d)
    for m in MAINS.values():  # imported once here, so that every forked case starts warm
        importlib.import_module(m)
    import h5py  # noqa: F401
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401
    return d


def _check(argv, out_dir, inputs_dir, before_inputs, code, out, err):
    shown = " ".join(argv)
    assert code == 2, f"{shown}: exit {code}\n{err}"
    assert "Traceback" not in err, f"{shown}:\n{err}"
    lines = _error_lines(err)
    assert len(lines) == 1 and ("error:" in lines[0]), f"{shown}: stderr is not one error line:\n{err}"
    assert _listing(out_dir) == [], f"{shown}: left {_listing(out_dir)}"
    assert _listing(inputs_dir) == before_inputs, f"{shown}: changed the inputs folder"


@pytest.mark.parametrize("id_,argv,xfail", [pytest.param(*c, id=c[0], marks=[pytest.mark.xfail(
    strict=True, reason=c[2])] if c[2] else []) for c in CASES])
def test_bad_input(inputs, tmp_path, id_, argv, xfail):
    before = _listing(inputs)
    argv = [a.replace("{i}", str(inputs)).replace("{o}", str(tmp_path)) for a in argv]
    code, out, err = _fork_run(argv, tmp_path)
    _check(argv, tmp_path, inputs, before, code, out, err)


@pytest.mark.parametrize("id_", SUBPROCESS_CASES)
def test_bad_input_real_process(inputs, tmp_path, id_):
    """The same through ``python -m`` (the __main__ modules and a cold start)."""
    argv = next(c[1] for c in CASES if c[0] == id_)
    argv = [a.replace("{i}", str(inputs)).replace("{o}", str(tmp_path)) for a in argv]
    before = _listing(inputs)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, env=env, timeout=120)
    _check(argv, tmp_path, inputs, before, r.returncode, r.stdout, r.stderr)


def test_help_texts_plain_and_complete():
    """--help of every command: no reST markup, nothing promised for later, every option explained."""
    import argparse

    for prog, mod in MAINS.items():
        p = importlib.import_module(mod).build_parser()
        texts = [p.format_help()]
        sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
        for name, sp in sub.choices.items():
            texts.append(sp.format_help())
            for a in sp._actions:
                assert a.help, f"{prog} {name} {a.option_strings or a.dest}: no help text"
        for t in texts:
            assert "``" not in t and ":func:" not in t and ":mod:" not in t, t
            assert "later" not in t.lower(), t
