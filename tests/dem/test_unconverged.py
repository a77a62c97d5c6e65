"""A pack whose first rung hits its step cap: the packing is written and records it, the
summary line and one stderr line say so, exit status 3; --accept-unconverged exits 0 with
a warning line."""
import json
import os
import subprocess
import sys

import h5py

SCENE = """[assembly]
n = 30
seed = 3
pressures = [0.01, 0.1]
rung_max_steps = 1000
"""


def _pack(tmp_path, *extra):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ, NUMBA_NUM_THREADS="1", PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "dem", "pack", "--config", str(scene), "--out", str(tmp_path / "p.h5"), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)


def test_unconverged_rung_exit_3_and_accepted(tmp_path):
    r = _pack(tmp_path)
    assert r.returncode == 3, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("unconverged: ") and "rung 0 (P*=0.01)" in err[0], r.stderr
    assert "rung 1" not in err[0]  # the second rung converges
    assert r.stdout.strip().endswith("converged=False")
    with h5py.File(tmp_path / "p.h5") as f:  # written, and its history says which rung failed
        hist = json.loads(f.attrs["config"])["history"]
    assert [h["converged"] for h in hist if h["stage"] == "ladder"] == [False, True]
    assert not os.path.exists(tmp_path / "p.h5.ckpt.h5")

    r = _pack(tmp_path, "--accept-unconverged", "--json")
    assert r.returncode == 0, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: ") and "accepted" in err[0]
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["converged"] is False and s["rungs_converged"] == [False, True] and s["rung_steps"][0] == 1000
