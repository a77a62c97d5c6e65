"""Files: strict JSON, atomic writes, output paths checked before the work, checked reading
of TOML and HDF5 files (one-line :class:`~powderwaves.errors.InputError` on failure).

Output files are written atomically (:func:`atomic_path`) with the mode the user's umask
gives; an output into a directory that does not exist is refused (:func:`check_out`).
Library code and the command lines both use this module; it prints nothing.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from typing import Iterator

from .errors import InputError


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
    """Write ``text`` to ``path`` atomically (:func:`atomic_path`)."""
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
