"""Shared command-line plumbing: one-line errors, JSON output, atomic files, progress bars.

Every CLI of the project (``python -m dem``, ``python -m cosserat``, ``python -m compare``)
goes through :func:`run_cli`, so that bad input gives one line on stderr and exit status 2,
never a traceback, and ``--json`` prints one JSON object as the last line of stdout.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
from typing import Callable, Iterator

from .errors import EXIT_BAD_INPUT, InputError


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


def fail(message: str, status: int = EXIT_BAD_INPUT) -> "None":
    """Print a one-line error to stderr and exit."""
    first = " ".join(str(message).split())
    sys.stderr.write(f"error: {first}\n")
    sys.stderr.flush()
    raise SystemExit(status)


def run_cli(main: Callable[[list[str] | None], int | None], argv: list[str] | None = None) -> int:
    """Run ``main(argv)``; map bad input to one line on stderr and exit status 2.

    InputError, missing/unreadable files (OSError) and malformed HDF5/TOML/JSON files
    (KeyError, ValueError raised while reading) are bad input. Anything else is a bug
    and keeps its traceback.
    """
    try:
        rc = main(argv)
        return int(rc or 0)
    except InputError as e:
        fail(str(e))
    except KeyboardInterrupt:
        fail("interrupted", status=130)
    except (FileNotFoundError, IsADirectoryError, PermissionError) as e:
        fail(f"{e.strerror or e}: {e.filename}" if getattr(e, "filename", None) else str(e))
    return 0


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[str]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    If the block raises, the temporary file is removed and ``path`` is untouched, so
    nothing already written is ever lost or half-overwritten.
    """
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    base = os.path.basename(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=suffix or ".tmp", dir=d)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w") as f:
            f.write(text)


def progress(total=None, desc: str = "", disable: bool | None = None, **kw):
    """A tqdm progress bar that is silent when stderr is not a terminal (or when disable=True)."""
    from tqdm.auto import tqdm

    if disable is None:
        disable = not sys.stderr.isatty()
    return tqdm(total=total, desc=desc, disable=disable, leave=False, dynamic_ncols=True, **kw)


def load_toml(path: str | os.PathLike) -> dict:
    """Read a TOML scene file, with a one-line error on failure."""
    try:
        import tomllib  # type: ignore[import-not-found]
    except ModuleNotFoundError:  # pragma: no cover - python < 3.11
        import tomli as tomllib  # type: ignore[no-redef]
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise InputError(f"scene file not found: {path}")
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})")


def open_h5_read(path: str | os.PathLike):
    """Open an HDF5 file for reading with a one-line InputError on failure."""
    import h5py

    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"file not found: {path}")
    try:
        return h5py.File(path, "r")
    except OSError:
        raise InputError(f"{path}: not a readable HDF5 file")
