"""The field medium's reading (compare.field.recovery) and its scene keys."""
import numpy as np
import pytest

from compare.field import recovery
from powderwaves.errors import InputError


def _obs(t, f, inc=float("nan"), coh=1.0):
    return {"fraction_time": t, "fraction": f, "rotation_incoherent_max": inc, "rotation_coherent_max": coh}


def test_recovered_localization_is_the_share_of_the_area_between_the_curves():
    """The DEM's own curve recovers all of it, the homogeneous one none, the mean of the two
    half; the field level's times need not be the DEM's (interpolated)."""
    t = np.linspace(0, 100, 201)
    fd = np.exp(-t / 80)  # the DEM keeps its energy near the wall
    fh = np.exp(-t / 10)  # the homogeneous medium lets it go
    t2 = np.linspace(0, 100, 57)
    row = {"dem": _obs(t, fd, inc=4.0, coh=0.5), "models": {
        "cosserat-static": _obs(t, fh, inc=float("nan"), coh=1e-15),
        "cosserat-field-w4": _obs(t, fd, inc=2.0, coh=0.25),
        "cosserat-field-w8": _obs(t2, 0.5 * (np.exp(-t2 / 80) + np.exp(-t2 / 10)), inc=0.4, coh=0.1),
        "cosserat-field-w16": _obs(t, fh, inc=0.0, coh=0.1)}}
    r = recovery(row)
    assert set(r) == {"cosserat-field-w4", "cosserat-field-w8", "cosserat-field-w16"}
    assert r["cosserat-field-w4"]["localization"] == pytest.approx(1.0, abs=1e-12)
    assert r["cosserat-field-w8"]["localization"] == pytest.approx(0.5, abs=2e-3)
    assert r["cosserat-field-w16"]["localization"] == pytest.approx(0.0, abs=1e-12)
    assert r["cosserat-field-w4"]["incoherent"] == pytest.approx(0.5)
    assert r["cosserat-field-w8"]["incoherent_over_coherent"] == pytest.approx(4.0)
    assert r["cosserat-field-w8"]["incoherent_over_coherent_dem"] == pytest.approx(8.0)
    a = np.trapezoid(fd - fh, t)
    assert r["cosserat-field-w8"]["area_dem"] == pytest.approx(a)


@pytest.mark.parametrize("extra, msg", [
    ({"models": ["classical", "cosserat-field"]}, "needs 'cosserat-static'"),
    ({"models": ["cosserat-static", "cosserat-field"], "field_omegas": [0.7]}, "not among [experiment] omegas"),
    ({"models": ["cosserat-static", "cosserat-field"], "field_window": -4}, "field_window must be a positive"),
    ({"models": ["cosserat-static", "cosserat-field"], "field_window": [4, 4]}, "repeated width"),
    ({"models": ["cosserat-static", "cosserat-field"], "field_polarizations": ["Q"]}, "field_polarizations"),
])
def test_bad_field_keys_are_refused_in_one_line(extra, msg):
    from compare.scene import from_dict

    with pytest.raises(InputError) as e:
        from_dict({"experiment": {"omegas": [0.2]}, "continuum": extra})
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_field_levels_and_their_runs_from_the_scene():
    from compare.scene import from_dict

    sc = from_dict({"experiment": {"omegas": [0.05, 0.25], "polarizations": ["P", "S"]},
                    "continuum": {"models": ["classical", "cosserat-static", "cosserat-field"], "field_window": 8,
                                  "field_omegas": [0.25]}})
    assert sc.models == ["classical", "cosserat-static"] and sc.field_windows == [8.0]
    assert sc.field_runs() == [("P", 0.25), ("S", 0.25)]
    sc = from_dict({"continuum": {"models": ["classical", "cosserat-static"]}, "study": {"force_model": "cosserat-field"}})
    assert sc.models == ["cosserat-static"] and sc.field_windows == [8.0]
