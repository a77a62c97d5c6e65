"""The shipped TOML scenes are valid: every key is a known parameter and values pass validation."""
import argparse
import pathlib

import pytest

from dem.commands import pack

SCENES = sorted((pathlib.Path(__file__).parents[2] / "scenes").glob("*.toml"))


@pytest.mark.parametrize("scene", SCENES, ids=[s.name for s in SCENES])
def test_scene_resolves(scene):
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    args = p.parse_args(["--config", str(scene), "--out", "never_written.h5"])
    cp, sp, ap = pack.build_params(args)
    assert ap.n >= 2 and ap.pressures[-1] > 0 and sp.d_min <= 1.0 and cp.Kn > 0


def test_scenes_exist():
    assert {s.name for s in SCENES} >= {"small.toml", "seed_p1_6300.toml"}
