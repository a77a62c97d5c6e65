"""Ctrl-C during ``dem pack``: one line naming the checkpoint and the command that resumes,
exit status 130, the checkpoint intact, and the resumed run ends bitwise where an
uninterrupted run (same seed) ends."""
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

SCENE = """[assembly]
n = 80
seed = 3
pressures = [0.01, 0.03, 0.1, 0.3, 1.0]   # a ladder long enough for the signal to land inside it
checkpoint_steps = 5000
"""


def _env():
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _pack(scene, out, *extra, **kw):
    cmd = [sys.executable, "-m", "dem", "pack", "--config", str(scene), "--out", str(out), "--threads", "1", *extra]
    # SIGINT back to its default in the child: a test run started in the background of a
    # non-interactive shell passes SIGINT down ignored, and the pack would never see the signal
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


def _arrays(path):
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
    return out


def test_sigint_keeps_checkpoint_and_resume_is_bitwise(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    # uninterrupted reference (also compiles the kernels into the cache for the runs below)
    ref = _pack(scene, tmp_path / "a.h5")
    out_a, err_a = ref.communicate(timeout=300)
    assert ref.returncode == 0, err_a

    out = tmp_path / "b.h5"
    ckpt = str(out) + ".ckpt.h5"
    p = _pack(scene, out)
    t0 = time.monotonic()
    while not os.path.exists(ckpt):  # the first checkpoint: the end of the aggregation
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 120
        time.sleep(0.05)
    time.sleep(0.2)  # inside the ladder, between checkpoints
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    # a pack that finished before the signal landed never reached the state under test: fail
    # (a skip would hide it); the ladder is long enough for that not to happen on a 2-core machine
    assert p.returncode != 0, ("the pack ended before SIGINT arrived: lengthen the ladder in SCENE so the "
                               "signal lands inside it")
    assert p.returncode == 130, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert lines[0].startswith("interrupted: checkpoint kept in " + ckpt)
    assert "resume with: python -m dem pack" in lines[0] and lines[0].endswith("--resume")
    assert not os.path.exists(out)
    with h5py.File(ckpt, "r") as f:  # intact, and a checkpoint of the pack
        assert f.attrs["format"] == "powderwaves-packing" and "assembly_state" in f.attrs

    r = _pack(scene, out, "--resume")
    stdout, stderr = r.communicate(timeout=300)
    assert r.returncode == 0, stderr
    assert not os.path.exists(ckpt)
    a, b = _arrays(tmp_path / "a.h5"), _arrays(out)
    assert a.keys() == b.keys() and "ladder/1/grains/position" in a
    for k in a:
        assert np.array_equal(a[k], b[k]), k
