"""The report's helpers that need no study: the energy-velocity drop, the note on the
packings' distance from the seed's state, and the after-the-run model selection."""
import math

from compare.report import SEED, energy_drop, model_selection, seed_note


def test_energy_drop_is_the_first_frequency_below_half():
    w = [0.25, 1.0, 4.0, 8.0]
    assert energy_drop(w, [0.6, 0.5, 0.29, 0.1]) == 4.0
    assert energy_drop(w, [0.6, 0.5, 0.31, 0.31]) is None  # 0.31 > 0.3: no drop in the sweep
    assert energy_drop(w, [0.6, None, 0.5, 0.5]) == 1.0  # not measured: the energy stays at the wall
    assert energy_drop(w, [0.6, math.nan, 0.5, 0.5]) == 1.0
    assert energy_drop(w, [None, 0.1, 0.1, 0.1]) is None  # nothing at the lowest omega to compare with
    assert energy_drop(w[:1], [0.6]) is None


def test_seed_note_says_when_the_state_is_not_the_seeds():
    near = seed_note({"phi": {"mean": SEED["phi"] * 1.01}, "z": {"mean": SEED["z"] * 0.99}})
    assert "+1.0 %" in near and "-1.0 %" in near and "provisional" not in near
    far = seed_note({"phi": {"mean": 0.80}, "z": {"mean": 3.0}})
    assert "provisional" in far and "-14.3 %" in far
    assert seed_note({}) == "no packing measured"


def test_model_selection_answers_each_question_and_checks_the_run():
    from compare.scene import from_dict
    from cosserat.material import make_material

    mat = make_material(C11=0.46, G=0.16, alpha=0.158, rho=1.17, J=0.0287)
    sc = from_dict({"experiment": {"polarizations": ["P", "S"], "omegas": [0.05, 1.0]},
                    "observables": {"which": ["tof_velocity", "first_signal_velocity"], "tolerance": 0.1}})
    assert model_selection(sc, None, {}) == []
    unchecked = model_selection(sc, mat, {})
    # first_signal_velocity has no model level: 2 polarizations x 2 omegas x 1 observable
    assert [(r["polarization"], r["omega"]) for r in unchecked] == [("P", 0.05), ("P", 1.0), ("S", 0.05), ("S", 1.0)]
    runs = [r for r in unchecked if r["run"] != "dem"]
    assert runs  # at 0.05 omega* a continuum answers
    for r in unchecked:
        assert r["observable"] == "tof_velocity" and r["reason"]
        if r["run"] == "dem":
            assert r["measured_error"] == 0.0 and r["within_tolerance"]
        else:  # chosen within the tolerance, not measured yet: no verdict
            assert r["estimated_error"] <= 0.1 and r["measured_error"] is None and r["within_tolerance"] is None
    # the measured error of the run that stands for the level decides the verdict
    errs = [0.02, 0.4]
    checked = {f"{r['polarization']}|{r['omega']:g}": {"tof_velocity": {"relative_error": {r["run"]: e}}}
               for r, e in zip(runs, errs * len(runs))}
    for r in model_selection(sc, mat, checked):
        if r["run"] != "dem":
            want = checked[f"{r['polarization']}|{r['omega']:g}"]["tof_velocity"]["relative_error"][r["run"]]
            assert r["measured_error"] == want and r["within_tolerance"] == (want <= 0.1)
    forced = model_selection(from_dict({"study": {"force_model": "classical"}}), mat, {})
    assert forced and all(r["level"] == "classical" and r["run"] == "classical" for r in forced)
