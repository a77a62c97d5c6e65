"""One checked path for every input file: what a file is, and a one-line refusal naming it.

:func:`sniff` looks at a file without trusting its name (the first bytes, then the HDF5
``format`` attribute or the JSON shape) and returns a :class:`Sniff`: one of the kinds

    missing, directory, empty, text, json-object, json-other, npz, binary,
    hdf5-packing  (root attribute format = "powderwaves-packing": dem pack, dem import),
    hdf5-waves    (format = "powderwaves-waves": dem waves, cosserat waves),
    hdf5-other    (an HDF5 file with another or no ``format`` attribute),
    hdf5-truncated (an HDF5 signature, but the library cannot open it: cut short or damaged),
    hdf5-locked   (an HDF5 file another process holds open for writing).

:func:`expect` checks that a file is of the kind a command reads, and otherwise raises
:class:`~powderwaves.errors.InputError` with one line saying what the file is and which
command makes the expected one. Every command calls it before reading a file, so a slip
(the ``.h5`` packing given where the moduli JSON is expected, a waves file for a packing)
is named as such instead of surfacing as a decoding error deep in a reader.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass

from .errors import InputError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
TEXT_READ_LIMIT = 64 << 20  # text files up to this size [bytes] are read whole to tell JSON from text
PACKING_FORMAT = "powderwaves-packing"
WAVES_FORMAT = "powderwaves-waves"

# how to get each expected kind (shown in the refusal)
MADE_BY = {
    "packing": "make one with: python -m dem pack --out PACK.h5 (or python -m dem import)",
    "waves": "make one with: python -m dem waves PACK.h5 ... --out WAVES.h5 or python -m cosserat waves ... --out WAVES.h5",
    "moduli-json": "make one with: python -m dem moduli PACK.h5 --out MODULI.json",
    "moduli-grid": "expected: datasets x, y, C11, G, alpha, rho, J on the (nx, ny) grid at the file's root",
    "dispersion-json": "make one with: python -m compare dispersion PACK.h5 --out DIR (writes DIR/dispersion.json)",
    "toml": "see scenes/small.toml",
    "text": "expected: a text file",
}

NAMES = {
    "packing": "a packing (HDF5, format 'powderwaves-packing')",
    "waves": "a waves file (HDF5, format 'powderwaves-waves')",
    "moduli-json": "a moduli JSON object",
    "dispersion-json": "a dispersion JSON object",
    "moduli-grid": "a moduli grid (HDF5 or NPZ)",
    "toml": "a TOML scene",
    "text": "a text file",
}

# which sniffed kinds each expected kind accepts (the reader then checks the content)
ACCEPTS = {
    "packing": ("hdf5-packing",),
    "waves": ("hdf5-waves",),
    "moduli-json": ("json-object",),
    "dispersion-json": ("json-object",),
    "moduli-grid": ("hdf5-other", "npz"),
    "toml": ("text", "json-object", "json-other"),
    "text": ("text", "json-object", "json-other"),
}


@dataclass
class Sniff:
    """What a file is: ``kind`` (see the module text) and a human ``detail``."""

    path: str
    kind: str
    detail: str = ""
    format: str | None = None  # the HDF5 root ``format`` attribute, when there is one
    checkpoint: bool = False  # an HDF5 packing written as a dem pack checkpoint
    groups: bool = False  # an HDF5 file with groups at its root (a grid file has datasets only)

    def describe(self) -> str:
        """The file's kind in words, e.g. "an HDF5 packing file (format 'powderwaves-packing')"."""
        k = self.kind
        if k == "missing":
            return "missing (no such file)"
        if k == "directory":
            return "a directory"
        if k == "empty":
            return "an empty file"
        if k == "hdf5-packing":
            return ("a dem pack checkpoint" if self.checkpoint else "an HDF5 packing file") \
                + f" (format {PACKING_FORMAT!r})"
        if k == "hdf5-waves":
            model = f", model {self.detail!r}" if self.detail else ""
            return f"an HDF5 waves file (format {WAVES_FORMAT!r}{model})"
        if k == "hdf5-other":
            return (f"an HDF5 file with format attribute {self.format!r}" if self.format is not None
                    else "an HDF5 file without a format attribute") + (f" ({self.detail})" if self.detail else "")
        if k == "hdf5-truncated":
            return "a truncated or damaged HDF5 file"
        if k == "hdf5-locked":
            return "an HDF5 file locked by another process (being written)"
        if k == "npz":
            return "a NumPy .npz archive"
        if k == "json-object":
            return "a JSON object"
        if k == "json-other":
            return f"JSON but not an object ({self.detail})"
        if k == "text":
            return "a text file" + (f" ({self.detail})" if self.detail else "")
        return "a binary file" + (f" ({self.detail})" if self.detail else "")


def _text_kind(path: str, data: bytes) -> tuple[str, str]:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return "binary", "not UTF-8 text"
    if "\x00" in text:
        return "binary", "contains NUL bytes"
    try:
        obj = json.loads(text)
    except ValueError:
        obj = None
    else:
        if isinstance(obj, dict):
            return "json-object", ""
        return "json-other", f"a JSON {type(obj).__name__}"
    # the stdout of a --json command: the last JSON line is the object
    for ln in reversed([ln.strip() for ln in text.splitlines() if ln.strip()]):
        if ln.startswith("{"):
            try:
                if isinstance(json.loads(ln), dict):
                    return "json-object", "last line"
            except ValueError:
                pass
        break
    first = next((ln.strip() for ln in text.splitlines() if ln.strip()), "")
    return "text", f"starting {first[:40]!r}" if first else "blank"


def _hdf5(path: str) -> Sniff:
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as e:
        if "unable to lock" in str(e).lower():
            return Sniff(path, "hdf5-locked", "open for writing by another process")
        return Sniff(path, "hdf5-truncated", str(e).split("(")[-1].rstrip(")"))
    with f:
        fmt = f.attrs.get("format")
        if isinstance(fmt, bytes):
            fmt = fmt.decode("utf-8", "replace")
        fmt = None if fmt is None else str(fmt)
        if fmt == PACKING_FORMAT:
            return Sniff(path, "hdf5-packing", format=fmt, checkpoint="assembly_state" in f.attrs)
        if fmt == WAVES_FORMAT:
            model = f.attrs.get("model", "")
            return Sniff(path, "hdf5-waves", str(model.decode() if isinstance(model, bytes) else model), format=fmt)
        keys = list(f.keys())
        groups = [k for k in keys if isinstance(f[k], h5py.Group)]
        detail = f"groups {', '.join(groups[:4])}" if groups else (f"datasets {', '.join(keys[:6])}" if keys else "")
        return Sniff(path, "hdf5-other", detail, format=fmt, groups=bool(groups))


def sniff(path: str | os.PathLike) -> Sniff:
    """What the file at ``path`` is (never raises for a readable path)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        return Sniff(path, "missing")
    if os.path.isdir(path):
        return Sniff(path, "directory")
    with open(path, "rb") as f:
        head = f.read(1 << 16)
    if not head:
        return Sniff(path, "empty")
    if head.startswith(HDF5_SIGNATURE) or any(head[o:o + 8] == HDF5_SIGNATURE for o in (512, 1024, 2048)):
        return _hdf5(path)
    if head.startswith(b"PK\x03\x04"):
        return Sniff(path, "npz")
    size = os.path.getsize(path)
    if size > len(head):
        try:
            head.decode("utf-8")
        except UnicodeDecodeError as e:
            if e.start < len(head) - 4:  # not just a multi-byte character cut at the end
                return Sniff(path, "binary", "not UTF-8 text")
        if size > TEXT_READ_LIMIT:  # a large text file: judged by its beginning only
            return Sniff(path, "text", f"{size} bytes")
        with open(path, "rb") as f:
            head = f.read()
    kind, detail = _text_kind(path, head)
    return Sniff(path, kind, detail)


def expect(path: str | os.PathLike, kind: str, made_by: str | None = None, option: str | None = None,
           name: str | None = None) -> Sniff:
    """Check that ``path`` is a file of ``kind`` (a key of :data:`ACCEPTS`); else InputError.

    The one-line message names the option (``option``, e.g. "--from-moduli"), the file,
    what it is, what was expected (``name``, default :data:`NAMES`) and how to get one
    (``made_by``, e.g. "make one with: python -m dem pack ...", default :data:`MADE_BY`).
    Returns the :class:`Sniff` of an accepted file.
    """
    if kind not in ACCEPTS:
        raise ValueError(f"unknown expected kind {kind!r}")
    s = sniff(path)
    if s.kind in ACCEPTS[kind] and not (kind == "moduli-grid" and s.groups):
        return s
    who = f"{option} {s.path}" if option else s.path
    want = name or NAMES[kind]
    made = made_by or MADE_BY[kind]
    if kind == "moduli-json" and s.kind == "hdf5-packing" and not made_by:
        made = f"make one with: python -m dem moduli {s.path} --out MODULI.json"
    if s.kind == "missing":
        raise InputError(f"{who}: file not found (expected {want}; {made})")
    raise InputError(f"{who}: this is {s.describe()}, not {want} ({made})")
