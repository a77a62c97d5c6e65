"""Model choice: the cheapest level that answers a question within the tolerance, and why."""
from __future__ import annotations

import math

import numpy as np
import pytest

from compare import select
from compare.select import Question, choose
from cosserat import dispersion
from cosserat.material import seed_material
from powderwaves.errors import InputError

MAT = seed_material()
GAP = dispersion.band_gap(MAT)  # (ω_g, ω0) = (1.94, 2.73) ω* for the seed's moduli


def branch_group_velocity(omega):
    """dω/dk of the transverse branch through ω, by central differences of the closed-form
    branches at the closed-form k(ω) (independent of select's eigenvector formula)."""
    k = math.sqrt(dispersion.transverse_k2(MAT, omega))
    name = "T_acoustic" if omega < GAP[0] else "T_optical"
    h = 1e-6 * k
    w = dispersion.branches(MAT, [k - h, k + h])[name]
    return (w[1] - w[0]) / (2 * h)


@pytest.mark.parametrize("omega", [0.05, 0.5, 1.5, 3.5])
def test_cosserat_velocity_is_the_branch_group_velocity(omega):
    assert select.cosserat_velocity(MAT, "S", omega) == pytest.approx(branch_group_velocity(omega), rel=1e-6)
    # the longitudinal wave of the reduced medium (β = 0) is not dispersive
    assert select.cosserat_velocity(MAT, "P", omega) == pytest.approx(MAT.Cp, rel=1e-12)


def test_no_propagating_transverse_wave_in_the_gap():
    assert math.isnan(select.cosserat_velocity(MAT, "S", 0.5 * (GAP[0] + GAP[1])))


def test_far_below_the_gap_classical_is_chosen_and_agrees_with_cosserat():
    tol = 0.01
    q = Question("S", 0.05)
    c = choose(q, MAT, tol)
    assert c.model == "classical"
    assert c.estimate["error"] <= tol
    assert "below the band gap" in c.reason and "C_s" in c.reason
    v = select.cosserat_velocity(MAT, "S", 0.05)
    assert abs(MAT.Cs - v) / v <= tol
    assert choose(Question("P", 0.05), MAT, tol).model == "classical"


def test_near_and_inside_the_gap_a_cosserat_or_fe_model_is_chosen():
    for omega in (0.9 * GAP[0], 0.5 * (GAP[0] + GAP[1])):
        c = choose(Question("S", omega), MAT, 0.05)
        assert c.model in ("cosserat", "fem1d", "fem2d"), (omega, c)
        assert c.estimate["levels"]["classical"]["error"] > 0.05
    # a moderate frequency where the dispersion is weak across the drive's band: the analytic Cosserat
    # (classical 3 %, the Cosserat group velocity's spread over [ω/2, 3ω/2] 1.6 % at ω = 0.25)
    c = choose(Question("S", 0.25), MAT, 0.02)
    assert c.model == "cosserat", c.reason
    # inside the gap the analytic levels cannot answer at all
    c = choose(Question("S", 0.5 * (GAP[0] + GAP[1])), MAT, 0.5)
    assert c.model == "fem1d" and "band gap" in c.reason


def test_a_tighter_tolerance_never_picks_a_cheaper_model():
    for omega in (0.05, 0.2, 0.5, 1.0, 1.5):
        q = Question("S", omega)
        picks = [select.LEVELS.index(choose(q, MAT, tol).model) for tol in (0.5, 0.1, 0.03, 0.01, 0.001)]
        assert picks == sorted(picks), (omega, picks)


def test_energy_fraction_and_heterogeneity_need_fe():
    assert choose(Question("S", 0.05, "energy_fraction"), MAT, 0.05).model == "fem1d"
    c = choose(Question("S", 0.05, "energy_fraction", heterogeneous=True), MAT, 0.05)
    assert c.model == "fem2d" and "heterogeneous" in c.reason


def test_observable_names_of_powderwaves_observables():
    assert Question("P", 1.0, "tof_velocity", threshold=0.01).observable == "velocity"
    assert Question("P", 1.0, "energy_fraction_near_wall").observable == "energy_fraction"


def test_force():
    c = choose(Question("S", 0.05), MAT, 0.01, force="dem")
    assert c.model == "dem" and "forced" in c.reason and c.estimate["forced"]
    assert choose(Question("S", 0.05), MAT, 0.01, force="fem2d").model == "fem2d"
    with pytest.raises(InputError, match="force_model"):
        choose(Question("S", 0.05), MAT, 0.01, force="fem3d")


def _chart(classical_error, omega_over_gap, dem_cost=None):
    """A measured chart on a material whose gap starts at 1.0 ω* (the DEM's cost if given)."""
    levels = [("classical", 1e-5, classical_error), ("cosserat", 1e-3, classical_error),
              ("fem1d", 0.2, 0.004), ("fem2d", 3.0, 0.004)]
    if dem_cost is not None:
        levels.append(("dem", dem_cost, 0.0))
    rows = [{"model": m, "polarization": "P", "omega": omega_over_gap, "cost_s": c,
             "errors": {"velocity_0.3": e}} for m, c, e in levels]
    return {"gap_edge": 1.0, "rows": rows}


def test_a_measured_chart_raises_the_level_where_the_dem_departs():
    q = Question("P", 0.1 * GAP[0])  # read at ω/ω_g = 0.1 in the chart
    assert choose(q, MAT, 0.05).model == "classical"  # the continuum alone says: classical
    c = choose(q, MAT, 0.05, chart=_chart(0.2, 0.1))
    assert c.model == "fem1d" and "measured" in c.reason
    assert c.estimate["cost_s"] == 0.2
    assert c.estimate["levels"]["classical"]["basis"] == "measured against the DEM"
    # nothing answers within 0.1 %: the DEM
    assert choose(q, MAT, 0.001, chart=_chart(0.2, 0.1)).model == "dem"
    # a chart that agrees keeps classical; a row at another ω/ω_g is the nearest one only
    assert choose(q, MAT, 0.05, chart=_chart(0.01, 0.1)).model == "classical"
    chart = _chart(0.01, 0.1)
    chart["rows"] += [dict(r, omega=1.2, errors={"velocity_0.3": None}) for r in _chart(0, 1.2)["rows"][:2]]
    assert choose(q, MAT, 0.05, chart=chart).model == "classical"
    # above the gap edge a level the chart did not measure there is not trusted: the 1D FE has no
    # row at 1.2 ω_g, the analytic levels measured no arrival, so the DEM
    c = choose(Question("P", 1.2 * GAP[0]), MAT, 0.05, chart=chart)
    assert c.model == "dem" and "outside the chart's measured range" in c.reason


def test_above_the_gap_an_unmeasured_continuum_is_not_trusted():
    """Far above the gap a chart measured only below it: no continuum level is chosen (the DEM
    localizes the energy there, which the analytic estimate cannot know); below the gap the same
    chart leaves the analytic choice; without a chart the analytic rule alone decides."""
    q_hi, q_lo = Question("S", 4.0 * GAP[1]), Question("S", 0.05 * GAP[0])
    chart = _chart(0.01, 0.05)
    assert choose(q_hi, MAT, 0.1, chart=chart).model == "dem"
    assert choose(q_lo, MAT, 0.1, chart=chart).model == "classical"
    assert choose(q_hi, MAT, 0.1).model != "dem"


def test_uniform_2d_fe_inherits_the_1d_error():
    chart = _chart(0.2, 0.1, dem_cost=10.0)
    chart["rows"] = [r for r in chart["rows"] if r["model"] != "fem2d"]  # 2D not measured
    for r in chart["rows"]:
        if r["model"] == "fem1d":
            r["errors"]["velocity_0.3"] = 0.3
    c = choose(Question("P", 0.1 * GAP[0]), MAT, 0.05, chart=chart)
    assert c.model == "dem", c.reason
    assert c.estimate["levels"]["fem2d"]["error"] == 0.3


def test_measured_costs_rank_the_levels():
    q = Question("P", 0.1 * GAP[0])
    # a DEM cheaper than the 1D FE run (a small packing): the DEM itself answers
    c = choose(q, MAT, 0.05, chart=_chart(0.2, 0.1, dem_cost=0.05))
    assert c.model == "dem" and c.estimate["order"] == ["classical", "cosserat", "dem", "fem1d", "fem2d"]
    assert "measured cost" in c.reason
    assert choose(q, MAT, 0.05, chart=_chart(0.2, 0.1, dem_cost=10.0)).model == "fem1d"
    assert choose(q, MAT, 0.05, chart=_chart(0.01, 0.1, dem_cost=0.05)).model == "classical"


def test_bad_questions():
    for kw in ({"polarization": "X", "omega": 1}, {"polarization": "P", "omega": -1},
               {"polarization": "P", "omega": 1, "observable": "speed"},
               {"polarization": "P", "omega": 1, "threshold": 1.5}):
        with pytest.raises(InputError):
            Question(**kw)
    with pytest.raises(InputError, match="tolerance"):
        choose(Question("P", 1.0), MAT, 0)


def test_choices_for_is_json_ready():
    import json

    out = select.choices_for([Question("P", 0.05), Question("S", 2.2)], MAT, 0.05)
    json.dumps(out, allow_nan=True)
    assert [o["model"] for o in out] == ["classical", "fem1d"]
    assert np.all([o["label"] for o in out])


def test_load_chart(tmp_path):
    import json

    p = tmp_path / "chart.json"
    p.write_text(json.dumps(_chart(0.2, 0.1)))
    assert select.load_chart(p)["gap_edge"] == 1.0
    p.write_text("{}")
    with pytest.raises(InputError, match="not a model-level chart"):
        select.load_chart(p)
    with pytest.raises(InputError, match="cannot read"):
        select.load_chart(tmp_path / "missing.json")


def test_the_shipped_chart_backs_the_rule():
    """The chart measured on the seed-sized packing: classical far below the gap, not near it."""
    chart = select.default_chart()
    assert chart["rows"] and math.isfinite(chart["gap_edge"])
    rec = {"C11": 0.317, "G": 0.061, "alpha": 0.0378, "rho": 1.009, "J": 0.084}  # that packing's moduli
    from cosserat.material import material_from_record

    mat = material_from_record(rec)
    assert choose(Question("P", 0.05), mat, 0.05, chart=chart).model == "classical"
    assert choose(Question("S", 0.05), mat, 0.05, chart=chart).model == "classical"
    # at the gap edge the DEM's displacement does not arrive at 30 %: no continuum answers
    assert choose(Question("P", 1.0), mat, 0.05, chart=chart).model == "dem"
    # the 2D FE, measured at 0.05 and 0.25 only, is not read at 2 (it inherits the 1D FE's error)
    c = choose(Question("P", 2.0), mat, 0.05, chart=chart)
    assert c.model == "dem" and "measured_error" not in c.estimate["levels"]["fem2d"]
