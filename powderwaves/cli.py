"""Shared command-line plumbing: one-line errors, exit statuses, JSON output, atomic files,
progress bars, checked reading of TOML and HDF5 files.

Every CLI of the project (``python -m dem``, ``python -m cosserat``, ``python -m compare``)
goes through :func:`run_cli`, so that

- bad input gives one line on stderr and exit status 2, never a traceback;
- a run that ends unconverged (:class:`~powderwaves.errors.Unconverged`) gives one line
  and exit status 3, unless the command was given ``--accept-unconverged``;
- Ctrl-C gives one line (what the command registered with :func:`interrupt_hint`: where
  its checkpoint is and the command that resumes) and exit status 130;
- ``--json`` prints one JSON object as the last line of stdout.

Output files are written atomically (:func:`atomic_path`) with the mode the user's umask
gives; an output into a directory that does not exist is refused (:func:`check_out`).
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
import time
from typing import Callable, Iterator

from .errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_UNCONVERGED, InputError, Unconverged


def plain(text: str) -> str:
    """Docstring text for ``--help``: reST markup removed (````x```` and :role:`x` become x)."""
    import re

    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", str(text))
    return text.replace("``", "").replace("`", "")


def _json_default(o):
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"not JSON serializable: {type(o)}")


def _clean(o):
    """Replace non-finite floats by None so the output is strict JSON."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def dumps(obj) -> str:
    """Strict JSON (NaN/inf become null), numpy scalars and arrays converted."""
    return json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), allow_nan=False)


def emit_json(obj) -> None:
    """Print ``obj`` as one JSON line on stdout (the last line of a ``--json`` command)."""
    sys.stdout.write(dumps(obj) + "\n")
    sys.stdout.flush()


def fail(message: str, status: int = EXIT_BAD_INPUT, prefix: str = "error") -> "None":
    """Print a one-line message (``prefix: message``) to stderr and exit with ``status``."""
    first = " ".join(str(message).split())
    sys.stderr.write(f"{prefix}: {first}\n")
    sys.stderr.flush()
    raise SystemExit(status)


def warn(message: str) -> None:
    """One ``warning: ...`` line on stderr."""
    sys.stderr.write("warning: " + " ".join(str(message).split()) + "\n")
    sys.stderr.flush()


_hint: "str | Callable[[], str] | None" = None


def interrupt_hint(hint: "str | Callable[[], str] | None") -> None:
    """Register what Ctrl-C prints (instead of a traceback) for the running command.

    ``hint`` is a text or a function returning it, evaluated at the interruption (so it can
    say whether a checkpoint exists yet), e.g. ``"checkpoint kept in X.ckpt.h5; resume with:
    python -m dem pack ... --resume"``. None clears it."""
    global _hint
    _hint = hint


def resume_hint(checkpoint: "str | os.PathLike", prog: str, flag: str = "--resume") -> "Callable[[], str]":
    """An :func:`interrupt_hint` for a command that keeps a checkpoint file: says where it is
    and repeats the command line (``prog`` + this process's arguments) with ``flag``."""
    import shlex

    argv = list(sys.argv[1:])
    cmd = " ".join([prog, shlex.join(argv)] + ([] if flag in argv else [flag]))

    def hint() -> str:
        if os.path.exists(checkpoint):
            return f"checkpoint kept in {checkpoint}; resume with: {cmd}"
        return f"no checkpoint written yet ({checkpoint}); nothing to resume"

    return hint


_pending = False


def _on_sigint(signum, frame):
    # remembered as well as raised: a KeyboardInterrupt raised while a C library calls back
    # into Python (numba loading its cache through llvmlite's ctypes callback) is printed and
    # dropped, and the run would go on; check_interrupt() raises it again at the next chance
    global _pending
    _pending = True
    raise KeyboardInterrupt


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C arrived that was swallowed on the way (called by
    the progress bars, so every long loop that reports progress checks it)."""
    if _pending:
        raise KeyboardInterrupt


def _interrupted() -> None:
    hint = _hint
    if callable(hint):
        try:
            hint = hint()
        except Exception:  # noqa: BLE001 - the hint must never hide the interruption
            hint = None
    # without a hint the command keeps nothing: every output is written atomically at the end
    fail(hint or "Ctrl-C, no output written", status=EXIT_INTERRUPTED, prefix="interrupted")


def _is_interrupt(e: BaseException) -> bool:
    """Ctrl-C, also when it arrived inside a compiled (numba) call, which then reports
    ``SystemError: ... returned a result with an exception set`` with the KeyboardInterrupt
    as its context."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def run_cli(main: Callable[[list[str] | None], int | None], argv: list[str] | None = None) -> int:
    """Run ``main(argv)``; map its endings to one line on stderr and an exit status.

    InputError and missing/unreadable files (OSError with a file name): exit 2;
    Unconverged: exit 3; Ctrl-C (KeyboardInterrupt, also wrapped in a SystemError by a
    compiled kernel): exit 130 with the registered :func:`interrupt_hint`. Anything else
    is a bug and keeps its traceback.
    """
    import signal

    global _pending
    _pending = False
    try:
        own = signal.getsignal(signal.SIGINT) is signal.default_int_handler
        if own:
            signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread: leave signals alone
        own = False
    unraisable = sys.unraisablehook

    def quiet_interrupt(u):  # a swallowed Ctrl-C (see _on_sigint) is raised again, not printed
        if not (u.exc_type is not None and issubclass(u.exc_type, KeyboardInterrupt)):
            unraisable(u)

    sys.unraisablehook = quiet_interrupt
    try:
        rc = main(argv)
        return int(rc or 0)
    except InputError as e:
        fail(str(e))
    except Unconverged as e:
        fail(str(e), status=EXIT_UNCONVERGED, prefix="unconverged")
    except KeyboardInterrupt:
        _interrupted()
    except SystemError as e:
        if not _is_interrupt(e):
            raise
        _interrupted()
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as e:
        fail(f"{e.strerror or e}: {e.filename}" if getattr(e, "filename", None) else str(e))
    finally:
        interrupt_hint(None)
        _pending = False
        sys.unraisablehook = unraisable
        if own:
            signal.signal(signal.SIGINT, signal.default_int_handler)
    return 0


def add_accept_unconverged(p) -> None:
    """The ``--accept-unconverged`` option of a command that can end unconverged."""
    p.add_argument("--accept-unconverged", action="store_true",
                   help="exit with status 0 when a stage, rung or sweep item ended unconverged at its "
                        "step cap (still reported in the summary and on stderr; default: exit status 3)")


def check_converged(unconverged: "list[str]", accept: bool, what: str) -> None:
    """End a run whose items ``unconverged`` (names, e.g. ["rung 0 (P*=0.01)"]) did not converge:
    raise :class:`Unconverged` (exit 3), or with ``accept`` only warn on stderr.
    Call it after the output is written and the summary printed."""
    if not unconverged:
        return
    msg = f"{what}: {', '.join(unconverged)} ended unconverged at the step cap"
    if accept:
        warn(msg + " (accepted: --accept-unconverged)")
        return
    raise Unconverged(msg + " (the output is written; --accept-unconverged exits 0)")


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


def check_out(path: "str | os.PathLike | None", folder: bool = False, option: str = "--out") -> None:
    """Refuse an output path early (before any work): its directory must exist, and it must
    not be an existing directory (``folder``: the output is a folder, which may exist or is
    created, but only inside an existing directory). None: nothing to check."""
    if path is None:
        return
    path = os.fspath(path)
    if not path:
        raise InputError(f"{option}: empty path")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise InputError(f"{option} {path}: directory {os.path.dirname(path) or parent} does not exist "
                         "(create it first)")
    if folder:
        if os.path.exists(path) and not os.path.isdir(path):
            raise InputError(f"{option} {path}: exists and is not a directory")
    elif os.path.isdir(path):
        raise InputError(f"{option} {path}: is a directory (give a file name)")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    If the block raises, the temporary file is removed and ``path`` is untouched, so
    nothing already written is ever lost or half-overwritten. The file gets the mode the
    user's umask gives a new file (0644 under umask 022), not mkstemp's private 0600. A
    directory that does not exist is refused (InputError), never created.
    """
    path = os.fspath(path)
    check_out(path, option="output")
    d = os.path.dirname(os.path.abspath(path))
    base = os.path.basename(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=suffix or ".tmp", dir=d)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            f.write(text)


def make_folder(path: str | os.PathLike, option: str = "--out") -> str:
    """Create an output folder that :func:`check_out` (``folder=True``) accepted before the
    work began; InputError (one line) if it cannot be made. Returns the path."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create {option} {path}: {e}")
    return os.fspath(path)


def write_json(folder: str | os.PathLike, name: str, obj) -> str:
    """Write ``obj`` as strict JSON to ``folder/name`` atomically; the path written."""
    path = os.path.join(os.fspath(folder), name)
    write_text_atomic(path, dumps(obj) + "\n")
    return path


def progress(total=None, desc: str = "", disable: bool | None = None, **kw):
    """A tqdm progress bar that is silent when stderr is not a terminal (or when disable=True).

    With a known ``total`` it shows the count, the percentage and the estimated time left."""
    from tqdm.auto import tqdm

    class _Bar(tqdm):
        def update(self, n=1):
            check_interrupt()
            return super().update(n)

    if disable is None:
        disable = not sys.stderr.isatty()
    return _Bar(total=total, desc=desc, disable=disable, leave=False, dynamic_ncols=True, **kw)


def progress_iter(items, desc: str = "", disable: bool | None = None):
    """Iterate over ``items`` (a sweep of known length) with a :func:`progress` bar: the
    item shown, k of n, the time left; checks for a swallowed Ctrl-C between items."""
    items = list(items)
    with progress(total=len(items), desc=desc, disable=disable) as bar:
        for it in items:
            bar.set_postfix_str(str(it))
            yield it
            bar.update(1)


class StageProgress:
    """Progress of a run made of a known list of stages of unknown length (a pressure ladder).

    The bar counts the stages (``stage_done``), so it shows stage k of n, the percentage and
    an estimate of the time left; the steps inside the stage (``update``) and the run's own
    status text (``set_postfix_str``) follow as the postfix. It has the ``update`` /
    ``set_postfix_str`` / ``close`` methods of a tqdm bar, so it can be passed where one is.
    Silent off a terminal, as :func:`progress`."""

    def __init__(self, stages: "list[str]", desc: str = "", disable: bool | None = None, interval: float = 0.5):
        self.stages = list(stages)
        self.bar = progress(total=len(self.stages), desc=desc, disable=disable, unit="stage")
        self.desc = desc
        self.steps = 0
        self.status = ""
        self.interval = interval
        self._shown = 0.0
        self._describe()

    def _describe(self) -> None:
        k = min(self.bar.n, len(self.stages) - 1)
        if self.stages:
            self.bar.set_description_str(f"{self.desc} {self.stages[k]}".strip(), refresh=False)

    def _refresh(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._shown >= self.interval:
            self.bar.set_postfix_str(f"steps={self.steps} {self.status}".strip(), refresh=True)
            self._shown = now

    def update(self, n: int = 1) -> None:
        """``n`` more steps inside the current stage."""
        check_interrupt()
        self.steps += int(n)
        self._refresh()

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        self.status = str(s)

    def stage_done(self, done: int | None = None) -> None:
        """A stage ended; ``done``: the number of stages now done (default one more)."""
        n = self.bar.n + 1 if done is None else int(done)
        self.bar.update(max(0, min(n, len(self.stages)) - self.bar.n))
        self._describe()
        self._refresh(force=True)

    def close(self) -> None:
        self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def load_toml(path: str | os.PathLike) -> dict:
    """Read a TOML scene file, with a one-line error on failure (a binary or HDF5 file is
    named as what it is)."""
    try:
        import tomllib  # type: ignore[import-not-found]
    except ModuleNotFoundError:  # pragma: no cover - python < 3.11
        import tomli as tomllib  # type: ignore[no-redef]
    from .inputs import expect, sniff

    if sniff(path).kind == "missing":
        raise InputError(f"scene file not found: {path}")
    expect(path, "toml")
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not valid TOML (not UTF-8 text)")


def open_h5_read(path: str | os.PathLike):
    """Open an HDF5 file for reading with a one-line InputError on failure (naming what the
    file is when it is not HDF5: empty, text, JSON, truncated)."""
    import h5py

    from .inputs import sniff

    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"file not found: {path}")
    try:
        return h5py.File(path, "r")
    except OSError:
        s = sniff(path)
        raise InputError(f"{path}: not a readable HDF5 file (this is {s.describe()})")
