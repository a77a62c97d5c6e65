"""The shipped packing scenes are valid: every key is a known parameter and values pass validation.

A scene with tables beyond [contact], [sizes], [assembly] is a study scene (compare.scene),
checked by tests/compare/test_study.py."""
import argparse
import pathlib

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # python < 3.11
    import tomli as tomllib

from dem.commands import pack


def _packing_scene(path) -> bool:
    with open(path, "rb") as f:
        return set(tomllib.load(f)) <= {"contact", "sizes", "assembly"}


SCENES = sorted(s for s in (pathlib.Path(__file__).parents[2] / "scenes").glob("*.toml") if _packing_scene(s))


@pytest.mark.parametrize("scene", SCENES, ids=[s.name for s in SCENES])
def test_scene_resolves(scene):
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    args = p.parse_args(["--config", str(scene), "--out", "never_written.h5"])
    cp, sp, ap = pack.build_params(args)
    assert ap.n >= 2 and ap.pressures[-1] > 0 and sp.d_min <= 1.0 and cp.Kn > 0


def test_scenes_exist():
    assert {s.name for s in SCENES} >= {"small.toml", "seed_p1_6300.toml"}
