"""The cache of a study: entries keyed by a hash of a stage's inputs and code version.

An entry is the folder ``DIR/cache/<stage>-<key>/``; ``key`` hashes the stage's resolved
parameters, the keys of the entries it reads and :func:`code_version` (the package version
and a hash of the source files of the packages the stage runs, their docstrings, comments and
command-line modules left out). It is complete when its
``entry.json`` exists (written atomically, after the entry's own files).
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass

from powderwaves.files import dumps, write_text_atomic

# the packages (folders, or files) whose source files make the code version of each stage: the
# models' packages and every compare module that runs the stage (its compare.stages module and
# what that imports), so that a change of the code that computes a stage changes its key. The
# orchestration (compare.study) passes everything a stage computes from through the entry's
# parameters and dependencies, which the key hashes as well.
STAGE_CODE = {"packing": ("dem", "powderwaves", "compare/stages/packing.py"),
              "moduli": ("dem", "powderwaves", "compare/stages/moduli.py"),
              "waves": ("dem", "powderwaves", "compare/stages/waves.py"),
              "continuum": ("cosserat", "powderwaves", "compare/stages/continuum.py", "compare/media.py"),
              "grid": ("dem", "powderwaves", "compare/stages/grid.py"),
              "field": ("cosserat", "powderwaves", "compare/stages/field.py", "compare/field.py", "compare/media.py"),
              "dispersion": ("dem", "powderwaves", "compare/dispersion.py", "compare/stages/dispersion.py"),
              "fit": ("cosserat", "powderwaves", "compare/fit.py", "compare/dispersion.py", "dem/dispersion.py",
                      "compare/stages/fit.py"),
              "contrast": ("cosserat", "powderwaves", "compare/contrast.py", "compare/media.py", "compare/fit.py",
                           "compare/field.py", "compare/stages/contrast.py"),
              # the report makes the before-the-runs model choices from the shipped chart
              "report": ("compare", "dem", "cosserat", "powderwaves", "compare/model_levels.json")}
# figure code, and the stages that draw no figure: an edit of a plot's style recomputes only
# the stages that draw (contrast, report), not the packings and wave runs
PLOT_ONLY = ("dem/plot.py", "powderwaves/style.py")
NO_FIGURES = ("packing", "moduli", "waves", "continuum", "grid", "field", "dispersion", "fit")
ENTRY = "entry.json"

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_code_cache: dict = {}


def code_version(stage: str) -> str:
    """The package version and a hash of the source files the stage runs (module doc)."""
    if stage in _code_cache:
        return _code_cache[stage]
    __version__ = package_version()
    h = hashlib.sha256(str(__version__).encode())
    for part in STAGE_CODE[stage]:
        p = os.path.join(_ROOT, part)
        files = [p] if os.path.isfile(p) or p.endswith(".py") else sorted(
            os.path.join(d, f) for d, _, fs in os.walk(p) for f in fs if f.endswith(".py"))
        for f in files:
            rel = os.path.relpath(f, _ROOT).replace(os.sep, "/")
            if (stage in NO_FIGURES and rel in PLOT_ONLY) or _command_line(rel):
                continue
            h.update(rel.encode())
            h.update(_source_digest(f))
    _code_cache[stage] = f"{__version__}+{h.hexdigest()[:12]}"
    return _code_cache[stage]


def _command_line(rel: str) -> bool:
    """Whether a source file is command-line code (a package's ``commands/``, ``cli.py`` or
    ``__main__.py``): no stage runs it, because no library module may import it (the
    import-linter ``forbidden`` contract in pyproject.toml), so it is not part of any stage's
    code version and an edit of a command's options recomputes nothing."""
    parts = rel.split("/")
    return "commands" in parts[:-1] or parts[-1] in ("cli.py", "__main__.py")


def _source_digest(path: str) -> bytes:
    """Digest of what a source file computes: its syntax tree without docstrings (comments
    are not in the tree), so that an edit of the documentation alone recomputes no stage; the
    raw bytes for a file that does not parse."""
    import ast

    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        tree = ast.parse(raw)
    except (SyntaxError, ValueError):
        return hashlib.sha256(raw).digest()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).digest()


def package_version() -> str:
    """The installed powderwaves version ("unknown" when run from a checkout not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("powderwaves")
    except PackageNotFoundError:
        return "unknown"


def _key(stage: str, params: dict, deps: list) -> str:
    text = json.dumps({"stage": stage, "params": params, "deps": list(deps), "code": code_version(stage)},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class Entry:
    """One cache entry: a stage's result for one set of inputs (module doc)."""

    stage: str
    params: dict
    deps: list
    root: str  # DIR/cache
    key: str = ""

    def __post_init__(self):
        self.key = _key(self.stage, self.params, self.deps)

    @property
    def dir(self) -> str:
        return os.path.join(self.root, f"{self.stage}-{self.key}")

    def path(self, name: str) -> str:
        return os.path.join(self.dir, name)

    @property
    def done(self) -> bool:
        return os.path.exists(self.path(ENTRY))

    def load(self) -> dict:
        with open(self.path(ENTRY)) as f:
            return json.load(f)["result"]

    def save(self, result: dict, seconds: float) -> dict:
        """Mark the entry complete (``entry.json``: its inputs, code version, result, time)."""
        rec = {"stage": self.stage, "key": self.key, "params": self.params, "deps": self.deps,
               "code": code_version(self.stage), "seconds": seconds, "result": result}
        write_text_atomic(self.path(ENTRY), dumps(rec) + "\n")
        return json.loads(dumps(result))

    def seconds(self) -> float:
        with open(self.path(ENTRY)) as f:
            return float(json.load(f).get("seconds") or 0.0)


