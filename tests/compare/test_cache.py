"""The study's cache (compare.cache): an entry's key changes when one of its inputs changes
(a parameter, an entry it reads, the source of the code the stage runs) and not otherwise;
an entry is complete only once entry.json is written, and it gives back what was saved."""
import json
import os
import shutil

import numpy as np
import pytest

from compare import cache


def test_key_changes_with_each_input_and_only_with_them(tmp_path):
    root = str(tmp_path / "cache")
    p = {"n": 400, "omega": [0.25, 1.0], "table": {"Kn": 1e5}}
    e = cache.Entry("moduli", p, ["packing-abc"], root)
    same = cache.Entry("moduli", json.loads(json.dumps(p)), ["packing-abc"], root)
    assert e.key == same.key and e.dir == same.dir
    # key order in a dict is not an input
    assert cache.Entry("moduli", {"table": {"Kn": 1e5}, "omega": [0.25, 1.0], "n": 400}, ["packing-abc"], root).key == e.key
    changed = [cache.Entry("moduli", dict(p, n=401), ["packing-abc"], root),
               cache.Entry("moduli", dict(p, omega=[0.25, 1.0, 4.0]), ["packing-abc"], root),
               cache.Entry("moduli", dict(p, table={"Kn": 2e5}), ["packing-abc"], root),
               cache.Entry("moduli", p, ["packing-abd"], root),
               cache.Entry("moduli", p, [], root),
               cache.Entry("waves", p, ["packing-abc"], root)]
    keys = {c.key for c in changed}
    assert e.key not in keys and len(keys) == len(changed)
    assert os.path.basename(e.dir) == f"moduli-{e.key}" and os.path.dirname(e.dir) == root


def test_save_then_load_and_completeness(tmp_path):
    e = cache.Entry("fit", {"free": ["alpha"]}, [], str(tmp_path / "cache"))
    assert not e.done
    os.makedirs(e.dir)
    (tmp_path / "cache" / os.path.basename(e.dir) / "fit.json").write_text("{}")
    assert not e.done  # files of its own without entry.json: not complete, recomputed
    result = {"alpha": np.float64(0.25), "k": np.arange(3), "bad": float("nan")}
    back = e.save(result, seconds=1.5)
    assert e.done and back == {"alpha": 0.25, "k": [0, 1, 2], "bad": None}
    assert e.load() == back and e.seconds() == 1.5
    rec = json.loads(open(e.path(cache.ENTRY)).read())
    assert rec["stage"] == "fit" and rec["key"] == e.key and rec["code"] == cache.code_version("fit")


def _tree(root, files):
    for rel, text in files.items():
        path = os.path.join(root, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as f:
            f.write(text)


def test_code_version_follows_the_stage_sources_only(tmp_path, monkeypatch):
    """Each stage's code version hashes the source files of its packages: an edit of one of
    them changes it, an edit elsewhere (or of a figure module, for a stage that draws none)
    does not."""
    files = {"dem/a.py": "x = 1\n", "dem/plot.py": "style = 1\n", "powderwaves/b.py": "y = 1\n",
             "powderwaves/style.py": "z = 1\n", "cosserat/c.py": "w = 1\n", "compare/fit.py": "f = 1\n",
             "compare/dispersion.py": "d = 1\n", "dem/dispersion.py": "dd = 1\n",
             "compare/contrast.py": "c = 1\n", "compare/study.py": "s = 1\n", "compare/media.py": "m = 1\n",
             "compare/field.py": "fm = 1\n"}
    files.update({f"compare/stages/{st}.py": f"{st} = 1\n"
                  for st in ("packing", "moduli", "waves", "continuum", "grid", "field", "dispersion", "fit", "contrast")})
    _tree(str(tmp_path), files)
    monkeypatch.setattr(cache, "_ROOT", str(tmp_path))

    def versions():
        monkeypatch.setattr(cache, "_code_cache", {})
        return {s: cache.code_version(s) for s in cache.STAGE_CODE}

    v0 = versions()
    assert versions() == v0  # deterministic
    # stages whose packages differ have different versions
    assert v0["packing"] != v0["continuum"] and v0["fit"] != v0["dispersion"]

    def after(rel, text="edited = 1\n"):
        _tree(str(tmp_path), {rel: files[rel] + text} if rel in files else {rel: text})
        v = versions()
        _tree(str(tmp_path), {rel: files[rel]} if rel in files else {})
        if rel not in files:
            os.remove(os.path.join(str(tmp_path), rel))
        return {s for s in v if v[s] != v0[s]}

    assert after("cosserat/c.py") == {"continuum", "field", "fit", "contrast", "report"}
    assert after("dem/a.py") == {"packing", "moduli", "waves", "grid", "dispersion", "report"}
    # a figure module changes only the stages that draw
    assert after("dem/plot.py") == {"report"}
    assert after("powderwaves/style.py") == {"contrast", "report"}
    assert after("dem/dispersion.py") == {"packing", "moduli", "waves", "grid", "dispersion", "fit", "report"}
    assert after("compare/fit.py") == {"fit", "contrast", "report"}
    # the compare module that runs a stage is part of its code
    assert after("compare/stages/packing.py") == {"packing", "report"}
    assert after("compare/media.py") == {"continuum", "field", "contrast", "report"}
    # the field medium's runs and their reading: its stage and the contrast, not the 1D media
    assert after("compare/field.py") == {"field", "contrast", "report"}
    assert after("compare/stages/grid.py") == {"grid", "report"}
    # a new source file in a package counts; a non-source file does not
    assert after("cosserat/new.py") == {"continuum", "field", "fit", "contrast", "report"}
    assert after("cosserat/notes.txt") == set()
    # what a stage computes, not its documentation: a comment or a docstring changes nothing
    assert after("cosserat/c.py", "# a comment\n") == set()
    assert after("dem/a.py", "def g():\n    \"\"\"A docstring.\"\"\"\n    return 1\n") == after(
        "dem/a.py", "def g():\n    return 1\n") == {"packing", "moduli", "waves", "grid", "dispersion", "report"}
    # command-line modules run no stage (no library module may import them)
    assert after("dem/commands/pack.py") == set()
    assert after("compare/cli.py") == set()
    # the shipped model-level chart is an input of the report's model choices
    assert after("compare/model_levels.json", '{"rows": []}') == {"report"}
    assert versions() == v0
