"""Mutation testing of the physics modules against a targeted fast test subset per module.

    python bench/mutation.py MODULE [MODULE ...] [--budget-min 60] [--timeout 300] [--out DIR]
    python bench/mutation.py --all --budget-min 240 --out mutation-out
    python bench/mutation.py --summary DIR          # the score table of finished runs
    python bench/mutation.py MODULE --recheck DIR --out DIR2   # DIR's survivors against today's tests
    python bench/mutation.py --all --sample 15 --seed 1 --budget-min 10 --out DIR   # a sample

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

Sampling (``--sample K --seed S``): a full run of every module (~1900 mutants) takes hours on two
cores, so K mutants per module are drawn, reproducibly, with ``numpy.random.default_rng(S)``,
stratified by operator family (arithmetic, comparison, unary, boolean, constant, call): every
family present gets at least one mutant, the rest of K is shared in proportion to the families'
sizes (largest remainder), and each family's mutants are drawn without replacement. The same
K, S and module source give the same sample (recorded in ``DIR/<module>.sample``), so a run
resumes and a ``--recheck`` reruns exactly its survivors. ``--summary`` then reports the
sampled score as such: killed/(killed + survived) of the n mutants run out of the module's
total, with its exact (Clopper–Pearson) 95 % binomial interval, and beside it the family-
weighted estimate Σ_f (N_f/N)·score_f (the allocation is nearly proportional, so the two
agree to within a few %).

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

# module → (test subset: pytest arguments, node ids and -k allowed; whether the tests must run
# with the JIT off because the module holds Numba kernels; the functions mutated: None for all,
# otherwise the physics functions the subset is meant to guard — plotting, file and table output
# are left to other tests). Each subset is the fastest set of tests that still checks the
# module's physics: the CLI round trips, the second parametrization of a slow test and the
# packings of hundreds of grains are left to the full suite (subset times in BENCHMARKS.md).
SUBSETS = {
    "powderwaves/observables.py": (["tests/powderwaves/test_observables.py", "tests/powderwaves/test_reflection_cut.py"],
                                   False, None),
    "compare/contrast.py": (["tests/compare/test_contrast_signed.py"], False,
                            ("measure", "_rel", "_l2", "compute", "_summarize")),
    "dem/contact.py": (["tests/dem/test_contact_reference.py", "tests/dem/test_contact_rolling.py",
                        "tests/dem/test_contact.py"], True,
                       ("normal_force", "contact_energy", "pair_law", "pair_mass_factor", "contact_table")),
    "dem/moduli.py": (["tests/dem/test_tensor_summary.py", "tests/dem/test_static_solver.py", "tests/dem/test_bloch_long_wave.py",
                       "tests/dem/test_moduli_lattice.py", "-k", "not 11 and not 1.0-"], False,
                      ("stiffness_tensor", "tensor_summary", "couple_modulus", "affine_couple_modulus")),
    "dem/linear.py": (["tests/dem/test_static_solver.py", "tests/dem/test_bloch_long_wave.py",
                       "tests/dem/test_linear_network.py", "-k", "not 11"], False,
                      ("StaticSolver", "deformation_operator", "contact_matrices", "stiffness", "strain_operator")),
    "cosserat/dispersion.py": (["tests/cosserat/test_dispersion.py", "tests/cosserat/test_dispersion_exact.py"], False,
                               None),
    "compare/fit.py": (["tests/compare/test_fit.py", "tests/compare/test_fit_lattice.py", "-k", "not cli"], False,
                       None),
    # timestep.py holds no kernel (cosserat/kernels.py does): the JIT stays on, its cache kept
    "cosserat/timestep.py": (["tests/cosserat/test_timestep.py", "tests/cosserat/test_drive_envelope.py", "-k",
                              "not dense_eigenvalues[2]"], False, None),
    # the nonlinear cross-check (compare_nonlinear and its helpers) is left to
    # tests/dem/test_linear_nonlinear.py: it runs the nonlinear DEM, too slow with the JIT off
    "dem/waves.py": (["tests/dem/test_waves_integrator.py", "-k",
                      "kernels or free_run or blowup_of_either or timed_by or energy_conserved or tof_matches or "
                      "batched_recording_same_bits_as_per_interval_calls[P or resolve_dt or lanczos_omega or wall_slices_move or "
                      "mirror_run or shorter_than or step_time"], True,
                     ("_leapfrog", "_leapfrog_serial", "_leapfrog_snapshots", "_leapfrog_snapshots_serial",
                      "_leapfrog_record", "_leapfrog_record_serial", "triad", "omega_max_gershgorin",
                      "omega_max_lanczos", "LinearSystem", "WaveSetup", "run_wave", "_record_one", "_run_wave")),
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


FAMILIES = ("arith", "cmp", "unary", "bool", "const", "call")


def family(desc: str) -> str:
    """The operator family of a mutant's description (module doc)."""
    head = desc.split(" -> ")[0]
    if desc.startswith("drop abs") or head in ("min", "max"):
        return "call"
    if desc.startswith("drop "):
        return "unary"
    if head in ("Add", "Sub", "Mult", "Div", "Pow"):
        return "arith"
    if head in ("Lt", "LtE", "Gt", "GtE", "Eq", "NotEq"):
        return "cmp"
    if head in ("And", "Or"):
        return "bool"
    return "const"


def sample(allm, k: int, seed: int):
    """K mutants of ``allm`` (the list of :func:`mutants`), stratified by family (module doc), in
    the order of ``allm``. Every family present gets one; K smaller than the number of families
    present gives one per family."""
    import numpy as np

    rng = np.random.default_rng(seed)
    groups = {}
    for i, m in enumerate(allm):
        groups.setdefault(family(m[2]), []).append(i)
    fams = [f for f in FAMILIES if f in groups]
    n = len(allm)
    if k >= n:
        return list(allm)
    alloc = {f: 1 for f in fams}
    rest = k - len(fams)
    if rest > 0:
        # the remaining K − (families) shared in proportion to the sizes left after the first
        left = {f: len(groups[f]) - 1 for f in fams}
        tot = sum(left.values())
        quota = {f: rest * left[f] / tot for f in fams}
        for f in fams:
            alloc[f] += int(quota[f])
        short = rest - sum(int(quota[f]) for f in fams)
        for f in sorted(fams, key=lambda f: -(quota[f] - int(quota[f])))[:short]:
            alloc[f] += 1
    pick = []
    for f in fams:
        g = groups[f]
        pick.extend(int(x) for x in rng.choice(g, size=min(alloc[f], len(g)), replace=False))
    return [allm[i] for i in sorted(pick)]


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact binomial interval of a proportion k/n."""
    from scipy.stats import beta

    if n == 0:
        return (0.0, 1.0)
    a = (1 - level) / 2
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a, k + 1, n - k))
    return lo, hi


def _run_tests(tree_dir, tests, jit_off, timeout):
    env = dict(os.environ, PYTHONPATH=tree_dir, MPLBACKEND="Agg", NUMBA_NUM_THREADS="1")
    if jit_off:
        env["NUMBA_DISABLE_JIT"] = "1"
    else:
        # outside the scratch tree, so that a resumed run reuses the kernels compiled before
        # (copytree keeps the sources' times, so the cache stays valid)
        env["NUMBA_CACHE_DIR"] = os.path.join(os.path.dirname(tree_dir), "numba_cache")
    # a fixed Hypothesis seed and no example database carried from one mutant to the next: a
    # failing example saved by one mutant would otherwise be replayed on every later one
    shutil.rmtree(os.path.join(tree_dir, ".hypothesis"), ignore_errors=True)
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-p", "no:randomly",
           "--hypothesis-seed=0", *tests]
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


def run_module(module, out_dir, budget_end, timeout, recheck=None, k=None, seed=0):
    tests, jit_off, functions = SUBSETS[module]
    with open(os.path.join(ROOT, module)) as f:
        src = f.read()
    stem = os.path.join(out_dir, module.replace("/", "__"))
    log = stem + ".jsonl"
    allm = list(mutants(src, functions))
    if not recheck:
        with open(stem + ".count", "w") as f:
            f.write(str(len(allm)))
    if k is not None:
        allm = sample(allm, k, seed)
        with open(stem + ".sample", "w") as f:
            json.dump({"k": k, "seed": seed, "ids": [f"{m[0]}:{m[1]}:{m[2]}" for m in allm]}, f)
    if recheck:
        # only the survivors of an earlier run, against today's tests
        ids = {r["id"] for r in _records(recheck, module) if r["outcome"] == "survived"}
        allm = [m for m in allm if f"{m[0]}:{m[1]}:{m[2]}" in ids]
    done = {r["id"] for r in _records(out_dir, module)}
    todo = [m for m in allm if f"{m[0]}:{m[1]}:{m[2]}" not in done]
    if not todo:
        print(f"{module}: nothing left to run ({len(allm)} recorded)", flush=True)
        return
    if time.time() > budget_end:
        print(f"{module}: budget spent", flush=True)
        return
    scratch = os.path.join(out_dir, "scratch")
    if os.path.exists(scratch):
        shutil.rmtree(scratch)
    shutil.copytree(ROOT, scratch, ignore=shutil.ignore_patterns(".git", "__pycache__", "*.egg-info", "mutation_results",
                                                                  "mutants", ".numba_cache"))
    path = os.path.join(scratch, module)
    rc, tail, secs = _run_tests(scratch, tests, jit_off, max(timeout, 1200))
    if rc != 0:
        print(f"{module}: the unmutated subset fails ({tail}); not scored", flush=True)
        return
    per = min(timeout, max(60.0, 3 * secs))
    print(f"{module}: baseline {secs:.0f} s, per-mutant timeout {per:.0f} s, {len(todo)} mutants to run", flush=True)
    for idx, line, desc, text in todo:
        if time.time() > budget_end:
            print(f"{module}: budget spent", flush=True)
            break
        with open(path, "w") as f:
            f.write(text)
        rc, tail, secs = _run_tests(scratch, tests, jit_off, per)
        outcome = "timeout" if rc is None else ("survived" if rc == 0 else "killed")
        rec = {"id": f"{idx}:{line}:{desc}", "line": line, "mutation": desc, "family": family(desc),
               "outcome": outcome, "seconds": round(secs, 1), "tests": tail}
        with open(log, "a") as f:
            f.write(json.dumps(rec) + "\n")
        print(f"{module}:{line} {desc}: {outcome} ({secs:.0f} s)", flush=True)
    with open(path, "w") as f:
        f.write(src)


def summary(out_dir):
    """The score table of DIR: per module the mutants run out of the total, the outcomes and the
    score with its 95 % Clopper–Pearson interval (and, for a sample, the family-weighted score)."""
    rows = []
    for module in SUBSETS:
        stem = os.path.join(out_dir, module.replace("/", "__"))
        if not os.path.exists(stem + ".jsonl"):
            continue
        with open(stem + ".jsonl") as f:
            recs = [json.loads(x) for x in f if x.strip()]
        total = int(open(stem + ".count").read()) if os.path.exists(stem + ".count") else len(recs)
        sampled = os.path.exists(stem + ".sample")
        if sampled:
            with open(stem + ".sample") as f:
                meta = json.load(f)
            ids = set(meta["ids"])
            recs = [r for r in recs if r["id"] in ids]
        k = sum(r["outcome"] == "killed" for r in recs)
        to = sum(r["outcome"] == "timeout" for r in recs)
        s = sum(r["outcome"] == "survived" for r in recs)
        lo, hi = clopper_pearson(k, k + s)
        weighted = ""
        if sampled:
            with open(os.path.join(ROOT, module)) as f:
                sizes = {}
                for m in mutants(f.read(), SUBSETS[module][2]):
                    sizes[family(m[2])] = sizes.get(family(m[2]), 0) + 1
            num = den = 0.0
            for fam, size in sizes.items():
                kf = sum(r["outcome"] == "killed" and family(r["mutation"]) == fam for r in recs)
                sf = sum(r["outcome"] == "survived" and family(r["mutation"]) == fam for r in recs)
                if kf + sf:
                    num += size * kf / (kf + sf)
                    den += size
            weighted = f"{100 * num / den:.0f} %" if den else "–"
        how = f"sample K={meta['k']} seed={meta['seed']}" if sampled else "all"
        rows.append((module, how, len(recs), total, k, to, s, k / max(k + s, 1), lo, hi, weighted))
        for r in recs:
            if r["outcome"] == "survived":
                print(f"  survived {module}:{r['line']} {r['mutation']}")
    print("| module | mutants | run / generated | killed | timeout | survived | score killed/(killed + survived) "
          "[95 % interval] | family-weighted |")
    print("|---|---|---|---|---|---|---|---|")
    for m, how, n, tot, k, to, s, sc, lo, hi, w in rows:
        print(f"| {m} | {how} | {n} / {tot} | {k} | {to} | {s} | {100 * sc:.0f} % [{100 * lo:.0f}–{100 * hi:.0f} %] "
              f"| {w or '–'} |")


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
    ap.add_argument("--sample", type=int, metavar="K", help="K mutants per module, stratified by family (module doc)")
    ap.add_argument("--seed", type=int, default=0, help="numpy Generator seed of --sample")
    a = ap.parse_args()
    if a.summary:
        summary(a.summary)
        return
    mods = list(SUBSETS) if a.all else a.modules
    bad = [m for m in mods if m not in SUBSETS]
    if bad or not mods:
        print(f"error: modules must be among {', '.join(SUBSETS)}", file=sys.stderr)
        sys.exit(2)
    if a.sample is not None and a.sample < 1:
        print("error: --sample must be a positive number of mutants", file=sys.stderr)
        sys.exit(2)
    if a.list:
        for m in mods:
            with open(os.path.join(ROOT, m)) as f:
                allm = list(mutants(f.read(), SUBSETS[m][2]))
            for idx, line, desc, _ in (sample(allm, a.sample, a.seed) if a.sample else allm):
                print(f"{m}:{line} {desc} [{family(desc)}]")
        return
    os.makedirs(a.out, exist_ok=True)
    end = time.time() + 60 * a.budget_min
    for m in mods:
        run_module(m, a.out, end, a.timeout, a.recheck, a.sample, a.seed)
    summary(a.out)


if __name__ == "__main__":
    main()
