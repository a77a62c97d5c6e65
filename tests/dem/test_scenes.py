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


def test_seed_preset_is_the_map_point_and_options_override_it():
    """scenes/seed.toml is the protocol map's point drag0_D0 (bench/protocol_map.py): the
    map's base ladder with the drag off and D0 = 1e-3, nothing else changed; ``--n`` and
    ``--seed`` on the command line override the scene."""
    import importlib.util
    from dataclasses import asdict

    root = pathlib.Path(__file__).parents[2]
    spec = importlib.util.spec_from_file_location("protocol_map", root / "bench" / "protocol_map.py")
    pm = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pm)
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    args = p.parse_args(["--config", str(root / "scenes" / "seed.toml"), "--out", "x.h5", "--n", "1600",
                         "--seed", "2"])
    got = pack.build_params(args)
    assert got[2].n == 1600 and got[2].seed == 2
    want = pm.params_of("drag0_D0", 1600, 2)
    for g, w in zip(got, want):
        assert asdict(g) == asdict(w)
    assert got[0].D0 == 1e-3 and got[2].drag == 0 and got[2].drag_relax == 0
