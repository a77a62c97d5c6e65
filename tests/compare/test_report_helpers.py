"""The report's helpers that need no study: the energy-velocity drop, the note on the
packings' distance from the seed's state, and the study's own model choice checked against the one made before the runs."""
import math

from compare.report import SEED, energy_drop, seed_note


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


def _row(level, medium, err, cost, value=1.0, pol="P", omega=0.05, obs="tof_velocity"):
    return {"polarization": pol, "branch": None, "omega": omega, "k": None, "observable": obs,
            "level": level, "medium": medium, "cost_s": cost, "error": err, "value": value, "dem": 1.0}


def test_own_choice_is_the_cheapest_level_within_the_tolerance_and_the_check_says_what_held():
    from compare.choice import check, own_choice

    rows = [_row("dem", "dem", 0.0, 5.0),
            _row("analytic", "classical", 0.20, 1e-3), _row("analytic", "cosserat-fit", 0.05, 1e-3),
            _row("fem1d", "classical", 0.02, 0.5),
            # a second question: no continuum within 10 %: the DEM
            _row("dem", "dem", 0.0, 5.0, omega=2.0), _row("analytic", "classical", 0.5, 1e-3, omega=2.0),
            _row("fem1d", "classical", 0.3, 0.5, omega=2.0),
            # a third: the DEM measured nothing (no arrival): not a question
            _row("dem", "dem", None, 5.0, value=None, omega=8.0), _row("analytic", "classical", 0.01, 1e-3, omega=8.0)]
    own = own_choice(rows, 0.1)
    assert len(own) == 2
    a, b = (own[k] for k in sorted(own, key=lambda k: k[2]))
    # analytic is the cheapest level; within it only the fitted medium is within 10 %
    assert (a["level"], a["medium"]) == ("analytic", "cosserat-fit")
    assert (b["level"], b["medium"]) == ("dem", "dem")
    q = {"polarization": "P", "branch": None, "k": None, "observable": "tof_velocity"}
    before = [dict(q, omega=0.05, level="analytic", medium="classical"),  # 20 % off: did not hold
              dict(q, omega=2.0, level="dem", medium="dem"),  # no continuum within: held
              dict(q, omega=8.0, level="analytic", medium="classical")]  # unchecked
    c = check(before, rows, 0.1)
    assert [x["held"] for x in c["checked"]] == [False, True, None]
    assert c["checked"][0]["measured_error"] == 0.20
    assert (c["held"], c["n"], c["share_held"]) == (1, 2, 0.5)
    # with a tolerance of 25 % the classical choice holds, and the cheapest medium within it is classical
    assert check(before, rows, 0.25)["share_held"] == 1.0
    assert own_choice(rows, 0.25)[("P", None, 0.05, "tof_velocity", None)]["medium"] == "classical"
