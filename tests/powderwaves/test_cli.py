"""Shared plumbing: atomic writes keep old files on failure; CLI errors are one line, exit 2."""
import os
import subprocess
import sys

import numpy as np
import pytest

from powderwaves.files import atomic_path, dumps

from powderwaves.errors import InputError


def test_atomic_path_keeps_old_file_on_failure(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(p) as tmp:
            with open(tmp, "w") as f:
                f.write("new")
            raise RuntimeError("boom")
    assert p.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.txt"]
    with atomic_path(p) as tmp:
        with open(tmp, "w") as f:
            f.write("new")
    assert p.read_text() == "new"


def test_dumps_strict_json():
    s = dumps({"a": np.float64(np.nan), "b": np.arange(2), "c": float("inf")})
    assert s == '{"a": null, "b": [0, 1], "c": null}'


def test_waves_file_wrong_schema_one_line(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    r = subprocess.run([sys.executable, "-m", "compare", "observables", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_atomic_files_follow_the_umask(tmp_path):
    from powderwaves.files import write_text_atomic

    old = os.umask(0o027)
    try:
        write_text_atomic(tmp_path / "a.txt", "x")
        assert (os.stat(tmp_path / "a.txt").st_mode & 0o777) == 0o640
        os.umask(0o022)
        write_text_atomic(tmp_path / "b.txt", "x")
        assert (os.stat(tmp_path / "b.txt").st_mode & 0o777) == 0o644
    finally:
        os.umask(old)


def test_output_into_missing_directory_is_refused(tmp_path):
    from powderwaves.files import check_out, write_text_atomic

    with pytest.raises(InputError, match="does not exist"):
        write_text_atomic(tmp_path / "no" / "a.txt", "x")
    assert os.listdir(tmp_path) == []
    with pytest.raises(InputError, match="is a directory"):
        check_out(tmp_path)
    check_out(tmp_path / "figs", folder=True)  # a folder output: created by the command, parent exists
    with pytest.raises(InputError, match="does not exist"):
        check_out(tmp_path / "no" / "figs", folder=True)


def test_interrupt_inside_compiled_call_is_recognised():
    """numba reports a Ctrl-C inside a kernel as SystemError with the KeyboardInterrupt as its
    context: run_cli gives the registered hint and exit 130, anything else stays a bug."""
    from powderwaves.cli import interrupt_hint, run_cli

    def main(argv):
        interrupt_hint(lambda: "checkpoint kept in X; resume with: Y --resume")
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(<function step>) returned a result with an exception set")

    with pytest.raises(SystemExit) as e:
        run_cli(main, [])
    assert e.value.code == 130

    def bug(argv):
        raise SystemError("something else")

    with pytest.raises(SystemError):
        run_cli(bug, [])


def test_unconverged_exit_3(capsys):
    from powderwaves.cli import check_converged, run_cli

    def main(argv):
        check_converged(["rung 0 (P*=0.01)"], accept="--accept-unconverged" in argv, what="test")
        return 0

    assert run_cli(main, ["--accept-unconverged"]) == 0
    assert capsys.readouterr().err.startswith("warning: test: rung 0 (P*=0.01) ended unconverged")
    with pytest.raises(SystemExit) as e:
        run_cli(main, [])
    assert e.value.code == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("unconverged: test: rung 0")


def test_sniff_kinds(tmp_path):
    import h5py

    from powderwaves.inputs import expect, sniff

    (tmp_path / "e").write_bytes(b"")
    (tmp_path / "t").write_text("hello\n")
    (tmp_path / "j").write_text('{"a": 1}\n')
    (tmp_path / "l").write_text("[1]\n")
    (tmp_path / "s").write_text('progress line\n{"C11": 1}\n')  # a --json command's stdout
    with h5py.File(tmp_path / "p.h5", "w") as f:
        f.attrs["format"] = "powderwaves-packing"
    with h5py.File(tmp_path / "w.h5", "w") as f:
        f.attrs["format"] = "powderwaves-waves"
    with h5py.File(tmp_path / "o.h5", "w") as f:
        f.attrs["format"] = "elsewhere"
    raw = (tmp_path / "p.h5").read_bytes()
    (tmp_path / "c.h5").write_bytes(raw[:100])
    kinds = {n: sniff(tmp_path / n).kind for n in ("e", "t", "j", "l", "s", "p.h5", "w.h5", "o.h5", "c.h5", "nope")}
    assert kinds == {"e": "empty", "t": "text", "j": "json-object", "l": "json-other", "s": "json-object",
                     "p.h5": "hdf5-packing", "w.h5": "hdf5-waves", "o.h5": "hdf5-other", "c.h5": "hdf5-truncated",
                     "nope": "missing"}
    assert "'elsewhere'" in sniff(tmp_path / "o.h5").describe()
    with pytest.raises(InputError, match="HDF5 packing file.*not a moduli JSON.*dem moduli .*p.h5 --out"):
        expect(tmp_path / "p.h5", "moduli-json", option="--from-moduli")
    with pytest.raises(InputError, match="waves file.*not a packing.*dem pack"):
        expect(tmp_path / "w.h5", "packing")
    assert expect(tmp_path / "s", "moduli-json").kind == "json-object"


def test_swallowed_ctrl_c_is_raised_again_at_the_next_progress_update(capsys):
    """A Ctrl-C that a C library swallows (numba's cache loading through a ctypes callback
    prints it as "Exception ignored" and goes on) stops the command at its next progress
    update instead of being lost."""
    import signal

    from powderwaves.cli import run_cli
    from powderwaves.progress import StageProgress

    steps = []

    def main(argv):
        try:
            # raised in this (the main) thread and handled before raise_signal returns: a
            # process-directed kill() may land on a worker thread (numba's pool, dask's) and
            # reach the Python handler only later
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass  # what the C callback does with it
        with StageProgress(["a", "b"], disable=True) as bar:
            for _ in range(3):
                bar.update(10)
                steps.append(1)
        return 0

    # a command started in the foreground has Python's default SIGINT handler; a job started in
    # the background of a non-interactive shell inherits SIGINT ignored, which run_cli leaves
    # alone: the test sets the foreground's state it is about
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(SystemExit) as e:
            run_cli(main, [])
    finally:
        after = signal.signal(signal.SIGINT, before)
    assert e.value.code == 130 and steps == []
    assert capsys.readouterr().err == "interrupted: Ctrl-C, no output written\n"
    assert after is signal.default_int_handler  # run_cli put the default handler back
