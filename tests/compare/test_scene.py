"""Study scenes (compare.scene): every key optional with the documented defaults, an unknown
table or key or a bad value refused in one line that names it, the command line on top."""
import pytest

from compare.scene import MODELS, STUDY_TABLES, Scene, from_dict, load_scene
from powderwaves.errors import InputError


def _refused(scene, *words, where="s.toml"):
    with pytest.raises(InputError) as e:
        from_dict(scene, where=where)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(where), msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


def test_empty_scene_is_the_defaults():
    sc = from_dict({})
    assert isinstance(sc, Scene)
    assert sc.experiment.polarizations == ["P", "S"] and sc.experiment.omegas == [0.1, 1.0]
    assert sc.models == ["classical", "cosserat-static"] and sc.continuum.dim == 1
    assert set(sc.as_dict()) >= {"contact", "sizes", "assembly", *STUDY_TABLES, "source"}


def test_unknown_tables_and_keys_are_refused_by_name():
    _refused({"experimnet": {}}, "unknown table [experimnet]", "experiment")
    _refused({"experiment": {"omega": [1.0]}}, "unknown key 'omega'", "[experiment]", "omegas")
    _refused({"report": {"titel": "x"}}, "unknown key 'titel'", "[report]")
    _refused({"assembly": {"nn": 3}}, "nn")
    _refused({"experiment": 3}, "[experiment] must be a table")


def test_bad_values_are_refused_by_name():
    _refused({"experiment": {"omegas": [1.0, -2.0]}}, "[experiment] omegas", "positive", "-2.0")
    _refused({"experiment": {"polarizations": ["P", "X"]}}, "[experiment] polarizations", "'X'")
    _refused({"experiment": {"polarizations": ["P", "p"]}}, "repeated")
    _refused({"experiment": {"samples": [1, 1]}}, "repeated seed")
    _refused({"experiment": {"safety": 1.0}}, "[experiment] safety", "below 1")
    _refused({"experiment": {"records": True}}, "[experiment] records", "integer")
    _refused({"report": {"formats": ["pdf"]}}, "png")
    _refused({"study": {"force_model": "cosserat-full"}}, "[study] force_model", "cosserat-full")
    _refused({"sizes": {"d_max": 2.0}}, "d_max")


def test_cross_table_rules():
    _refused({"continuum": {"models": ["cosserat-fit"]}, "fit": {"enabled": False}}, "cosserat-fit", "[fit]")
    _refused({"assembly": {"seed": 3}, "experiment": {"samples": [1, 2]}}, "seed", "samples")
    # a packing scene's one seed is the study's one sample
    assert from_dict({"assembly": {"seed": 3}}).experiment.samples == [3]
    assert from_dict({"study": {"force_model": "classical"}}).models == ["classical"]
    assert set(MODELS) >= set(from_dict({}).models)


def test_overrides_go_on_top_and_none_is_not_an_override():
    sc = from_dict({"assembly": {"n": 400}, "experiment": {"omegas": [0.25]}},
                   overrides={"assembly": {"n": 100}, "experiment": {"omegas": None}})
    assert sc.assembly.n == 100 and sc.experiment.omegas == [0.25]
    with pytest.raises(InputError, match="omegas"):
        from_dict({}, overrides={"experiment": {"omegas": [0.0]}})


def test_load_scene_files(tmp_path):
    good = tmp_path / "s.toml"
    good.write_text('[experiment]\nomegas = [0.5]\n[report]\ntitle = "t"\n')
    sc = load_scene(good)
    assert sc.experiment.omegas == [0.5] and sc.report.title == "t" and sc.source == str(good)
    bad = tmp_path / "b.toml"
    bad.write_text("[experiment\nomegas = 1\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_scene(bad)
    with pytest.raises(InputError, match="not found"):
        load_scene(tmp_path / "missing.toml")


def test_the_repository_scenes_load():
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2] / "scenes"
    study_scenes = [p for p in root.glob("*.toml") if "[experiment]" in p.read_text()]
    assert study_scenes
    for p in study_scenes:
        load_scene(p)
