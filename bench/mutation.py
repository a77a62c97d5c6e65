"""Mutation testing of the physics modules against a targeted fast test subset per module.

    python bench/mutation.py MODULE [MODULE ...] [--budget-min 60] [--timeout 300] [--out DIR]
    python bench/mutation.py --all --budget-min 240 --out mutation-out
    python bench/mutation.py --summary DIR          # the score table of finished runs
    python bench/mutation.py MODULE --recheck DIR --out DIR2   # DIR's survivors against today's tests

Each mutant is one small change of the module's syntax tree (below), written into a scratch
copy of the repository; the module's test subset (``SUBSETS``) runs there with ``pytest -x``;
the mutant is *killed* when the tests fail (or exceed ``--timeout``: an infinite loop is
caught, counted apart as ``timeout``: on a loaded machine a slow run looks the same), *survived*
when they pass. Score = killed/(killed + survived), timeouts reported beside it. One JSON line per mutant goes to ``DIR/<module>.jsonl`` as it finishes, so an
interrupted or budget-limited run keeps its partial score; a rerun skips the mutants already
recorded. Survivors are either killed by a new test or listed in bench/mutation_equivalent.md
with why they are equivalent (or out of the subset's scope).

Operators (one change each, every occurrence in the module): arithmetic + ↔ −, * ↔ /,
** → *; augmented assignment += ↔ −=, *= ↔ /=; comparison < ↔ <=, > ↔ >=, == ↔ !=; unary
minus dropped; ``and`` ↔ ``or``; ``not x`` → x; numeric constants c → c + 1 (integers),
c → 2c (non-zero floats), 0.0 → 1.0; ``min`` ↔ ``max``; ``abs(x)`` → x. Docstrings and string
constants are not mutated, nor are the lines of ``raise`` statements (error messages) or the
unit tables.

Why not mutmut (installed): mutmut 3 does not mutate decorated functions (its trampolines
cannot wrap them), which leaves every ``@njit`` kernel — the contact law itself — unmutated.
This runner mutates the source text instead. Numba: the tests run with ``NUMBA_DISABLE_JIT=1``
so a mutant of a jitted kernel takes effect without a recompilation (minutes per mutant on two
cores) and no stale cache can hide it; the subsets for jitted modules are chosen small enough
to run interpreted. Run it ``nice``'d in the background on a shared machine.
"""
from __future__ import annotations

import argparse
import ast
import copy
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# module → (test subset, whether it holds Numba kernels that must run interpreted, the
# functions mutated: None for all; otherwise the physics functions the subset is meant to
# guard — plotting, file and table output are left to other tests)
SUBSETS = {
    "powderwaves/observables.py": (["tests/powderwaves/test_observables.py", "tests/compare/test_contrast_signed.py"],
                                   False, None),
    "compare/contrast.py": (["tests/compare/test_contrast_signed.py"], False,
                            ("measure", "_rel", "_l2", "compute", "_summarize")),
    "dem/contact.py": (["tests/dem/test_contact_reference.py", "tests/dem/test_contact_rolling.py",
                        "tests/dem/test_contact.py"], True,
                       ("normal_force", "contact_energy", "pair_law", "pair_mass_factor", "contact_table")),
    "dem/moduli.py": (["tests/dem/test_static_solver.py", "tests/dem/test_bloch_long_wave.py",
                       "tests/dem/test_moduli_lattice.py"], False,
                      ("stiffness_tensor", "tensor_summary", "couple_modulus", "affine_couple_modulus")),
    "dem/linear.py": (["tests/dem/test_static_solver.py", "tests/dem/test_bloch_long_wave.py",
                       "tests/dem/test_linear_network.py"], False,
                      ("StaticSolver", "deformation_operator", "contact_matrices", "stiffness", "strain_operator")),
    "cosserat/dispersion.py": (["tests/cosserat/test_dispersion.py"], False, None),
    "compare/fit.py": (["tests/compare/test_fit.py"], False, None),
    "cosserat/timestep.py": (["tests/cosserat/test_timestep.py"], True, None),
    "dem/waves.py": (["tests/dem/test_waves_integrator.py"], True, None),
}

SWAP_BIN = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.Pow: ast.Mult}
SWAP_CMP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
            ast.NotEq: ast.Eq}


def _skip_lines(tree) -> set[int]:
    """Lines never mutated: raise statements (messages), docstrings, module-level dicts of units."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise):
            skip.update(range(node.lineno, node.end_lineno + 1))
        if isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.Module)) and node.body:
            b = node.body[0]
            if isinstance(b, ast.Expr) and isinstance(getattr(b, "value", None), ast.Constant) \
                    and isinstance(b.value.value, str):
                skip.update(range(b.lineno, b.end_lineno + 1))
    return skip


def _function_lines(tree, names) -> set[int] | None:
    """Lines of the functions, methods or classes called ``names`` (None: every line)."""
    if names is None:
        return None
    keep = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name in names:
            keep.update(range(node.lineno, node.end_lineno + 1))
    return keep


def mutants(source: str, functions=None):
    """Yield (index, line, description, mutated source) for every mutant of the module (within
    ``functions`` when given)."""
    tree = ast.parse(source)
    skip = _skip_lines(tree)
    only = _function_lines(tree, functions)
    sites = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", None)
        if line is None or line in skip or (only is not None and line not in only):
            continue
        if isinstance(node, ast.BinOp) and type(node.op) in SWAP_BIN:
            sites.append((node, "op", SWAP_BIN[type(node.op)]))
        elif isinstance(node, ast.AugAssign) and type(node.op) in SWAP_BIN:
            sites.append((node, "op", SWAP_BIN[type(node.op)]))
        elif isinstance(node, ast.Compare):
            for k, op in enumerate(node.ops):
                if type(op) in SWAP_CMP:
                    sites.append((node, ("cmp", k), SWAP_CMP[type(op)]))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.Not)):
            sites.append((node, "unary", None))
        elif isinstance(node, ast.BoolOp):
            sites.append((node, "bool", ast.Or if isinstance(node.op, ast.And) else ast.And))
        elif isinstance(node, ast.Constant) and type(node.value) in (int, float) and not isinstance(node.value, bool):
            sites.append((node, "const", None))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("min", "max", "abs"):
            sites.append((node, "call", None))
    # a parent map, to replace a node by its operand
    parents = {}
    for p in ast.walk(tree):
        for child in ast.iter_child_nodes(p):
            parents[child] = p
    original = ast.unparse(tree)
    seen = set()
    for idx, (node, kind, new) in enumerate(sites):
        t2 = copy.deepcopy(tree)
        # find the same node in the copy by walking in the same order
        target = [n for n in ast.walk(t2)][[n for n in ast.walk(tree)].index(node)]
        desc = None
        if kind == "op":
            desc = f"{type(target.op).__name__} -> {new.__name__}"
            target.op = new()
        elif isinstance(kind, tuple):
            k = kind[1]
            desc = f"{type(target.ops[k]).__name__} -> {new.__name__}"
            target.ops[k] = new()
        elif kind == "bool":
            desc = f"{type(target.op).__name__} -> {new.__name__}"
            target.op = new()
        elif kind == "const":
            v = target.value
            nv = v + 1 if isinstance(v, int) else (2 * v if v != 0 else 1.0)
            desc = f"{v!r} -> {nv!r}"
            target.value = nv
        elif kind in ("unary", "call"):
            par = None
            for p in ast.walk(t2):
                for f, val in ast.iter_fields(p):
                    if val is target:
                        par = (p, f, None)
                    elif isinstance(val, list) and any(x is target for x in val):
                        par = (p, f, [i for i, x in enumerate(val) if x is target][0])
            if par is None:
                continue
            if kind == "unary":
                repl = target.operand
                desc = f"drop {type(target.op).__name__}"
            else:
                fn = target.func.id
                if fn in ("min", "max"):
                    repl = copy.deepcopy(target)
                    repl.func.id = "max" if fn == "min" else "min"
                    desc = f"{fn} -> {repl.func.id}"
                elif len(target.args) == 1:
                    repl = target.args[0]
                    desc = "drop abs"
                else:
                    continue
            p, f, i = par
            if i is None:
                setattr(p, f, repl)
            else:
                getattr(p, f)[i] = repl
        try:
            text = ast.unparse(ast.fix_missing_locations(t2))
        except Exception:
            continue
        if text == original or text in seen:
            continue
        seen.add(text)
        yield idx, node.lineno, desc, text


def _run_tests(tree_dir, tests, jit_off, timeout):
    env = dict(os.environ, PYTHONPATH=tree_dir, MPLBACKEND="Agg", NUMBA_NUM_THREADS="1")
    if jit_off:
        env["NUMBA_DISABLE_JIT"] = "1"
    else:
        env["NUMBA_CACHE_DIR"] = os.path.join(tree_dir, ".numba_cache")
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-p", "no:randomly", *tests]
    t = time.monotonic()
    try:
        r = subprocess.run(cmd, cwd=tree_dir, env=env, capture_output=True, text=True, timeout=timeout)
        rc = r.returncode
        tail = (r.stdout.strip().splitlines() or [""])[-1]
    except subprocess.TimeoutExpired:
        rc, tail = None, "timeout"
    return rc, tail, time.monotonic() - t


def _records(out_dir, module):
    log = os.path.join(out_dir, module.replace("/", "__") + ".jsonl")
    if not os.path.exists(log):
        return []
    with open(log) as f:
        return [json.loads(x) for x in f if x.strip()]


def run_module(module, out_dir, budget_end, timeout, recheck=None):
    tests, jit_off, functions = SUBSETS[module]
    scratch = os.path.join(out_dir, "scratch")
    if os.path.exists(scratch):
        shutil.rmtree(scratch)
    shutil.copytree(ROOT, scratch, ignore=shutil.ignore_patterns(".git", "__pycache__", "*.egg-info", "mutation_results",
                                                                  "mutants", ".numba_cache"))
    path = os.path.join(scratch, module)
    with open(path) as f:
        src = f.read()
    log = os.path.join(out_dir, module.replace("/", "__") + ".jsonl")
    done = set()
    if os.path.exists(log):
        with open(log) as f:
            done = {json.loads(x)["id"] for x in f if x.strip()}
    rc, tail, secs = _run_tests(scratch, tests, jit_off, max(timeout, 1200))
    if rc != 0:
        print(f"{module}: the unmutated subset fails ({tail}); not scored", flush=True)
        return
    per = min(timeout, max(60.0, 3 * secs))
    print(f"{module}: baseline {secs:.0f} s, per-mutant timeout {per:.0f} s", flush=True)
    allm = list(mutants(src, functions))
    if recheck:
        # only the survivors of an earlier run, against today's tests
        ids = {r["id"] for r in _records(recheck, module) if r["outcome"] == "survived"}
        allm = [m for m in allm if f"{m[0]}:{m[1]}:{m[2]}" in ids]
    if not recheck:
        with open(os.path.join(out_dir, module.replace("/", "__") + ".count"), "w") as f:
            f.write(str(len(allm)))
    for idx, line, desc, text in allm:
        mid = f"{idx}:{line}:{desc}"
        if mid in done:
            continue
        if time.time() > budget_end:
            print(f"{module}: budget spent", flush=True)
            return
        with open(path, "w") as f:
            f.write(text)
        rc, tail, secs = _run_tests(scratch, tests, jit_off, per)
        outcome = "timeout" if rc is None else ("survived" if rc == 0 else "killed")
        rec = {"id": mid, "line": line, "mutation": desc, "outcome": outcome, "seconds": round(secs, 1),
               "tests": tail}
        with open(log, "a") as f:
            f.write(json.dumps(rec) + "\n")
        print(f"{module}:{line} {desc}: {outcome}", flush=True)
    with open(path, "w") as f:
        f.write(src)


def summary(out_dir):
    rows = []
    for module in SUBSETS:
        stem = os.path.join(out_dir, module.replace("/", "__"))
        if not os.path.exists(stem + ".jsonl"):
            continue
        with open(stem + ".jsonl") as f:
            recs = [json.loads(x) for x in f if x.strip()]
        total = int(open(stem + ".count").read()) if os.path.exists(stem + ".count") else len(recs)
        k = sum(r["outcome"] == "killed" for r in recs)
        to = sum(r["outcome"] == "timeout" for r in recs)
        s = sum(r["outcome"] == "survived" for r in recs)
        rows.append((module, len(recs), total, k, to, s, k / max(k + s, 1)))
        for r in recs:
            if r["outcome"] == "survived":
                print(f"  survived {module}:{r['line']} {r['mutation']}")
    print("| module | mutants run / generated | killed | timeout | survived | score killed/(killed + survived) |")
    print("|---|---|---|---|---|---|")
    for m, n, tot, k, to, s, sc in rows:
        print(f"| {m} | {n} / {tot} | {k} | {to} | {s} | {100 * sc:.0f} % |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modules", nargs="*")
    ap.add_argument("--all", action="store_true", help="every module of SUBSETS, in order")
    ap.add_argument("--budget-min", type=float, default=60.0, help="wall-clock budget of the whole run [min]")
    ap.add_argument("--timeout", type=float, default=300.0, help="largest per-mutant test time [s]")
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "powderwaves_mutation"),
                    help="results and the scratch copy of the repository (default: in the temporary folder)")
    ap.add_argument("--summary", metavar="DIR")
    ap.add_argument("--list", action="store_true", help="print the mutants of the modules and exit")
    ap.add_argument("--recheck", metavar="DIR", help="run only the mutants that survived in DIR (after new tests)")
    a = ap.parse_args()
    if a.summary:
        summary(a.summary)
        return
    mods = list(SUBSETS) if a.all else a.modules
    bad = [m for m in mods if m not in SUBSETS]
    if bad or not mods:
        print(f"error: modules must be among {', '.join(SUBSETS)}", file=sys.stderr)
        sys.exit(2)
    if a.list:
        for m in mods:
            with open(os.path.join(ROOT, m)) as f:
                for idx, line, desc, _ in mutants(f.read(), SUBSETS[m][2]):
                    print(f"{m}:{line} {desc}")
        return
    os.makedirs(a.out, exist_ok=True)
    end = time.time() + 60 * a.budget_min
    for m in mods:
        run_module(m, a.out, end, a.timeout, a.recheck)
    summary(a.out)


if __name__ == "__main__":
    main()
