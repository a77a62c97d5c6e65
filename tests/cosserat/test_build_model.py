"""The library under the command line: cosserat.waves.sample_size (the continuum sample from a
moduli record), build_model (the FE sample the CLI, the study and the contrast run) and
cosserat.material.fitted_material (the medium of a fit, from a path, a dict or an object)."""
import json
from types import SimpleNamespace

import numpy as np
import pytest

from cosserat.material import Material, fitted_material, make_material, seed_sample_size
from cosserat.waves import build_model, default_resolution, sample_size
from powderwaves.errors import InputError

MAT = make_material(C11=1.0, G=0.4, alpha=0.05, rho=1.2, J=0.1)


def test_sample_size_from_a_record_the_seed_and_the_options():
    rec = SimpleNamespace(L_x=35.2, L_y=8.8)
    L, H, by = sample_size(rec, None, None, 2.0)
    assert (L, H) == pytest.approx((35.2 - 4.0, 8.8)) and "moduli record" in by
    assert sample_size(rec, 20.0, 3.0, 2.0)[:2] == (20.0, 3.0)
    Lx, Ly = seed_sample_size()
    assert sample_size(None, None, None, 2.0)[:2] == (float(round(Lx)), Ly)
    with pytest.raises(InputError, match="give --length"):
        sample_size(SimpleNamespace(L_x=5.0, L_y=2.0), None, None, 2.0)
    with pytest.raises(InputError, match="at least 2"):
        sample_size(None, 1.5, None, 2.0)


def test_build_model_is_the_direct_construction():
    from cosserat.fem1d import Model1D
    from cosserat.fem2d import Model2D

    w = 1.0
    nps = default_resolution(MAT, w, 1)
    a = build_model(MAT, 12.0, 3.0, w)
    b = Model1D(MAT, 12.0, order=1, n_per_slice=nps, height=3.0)
    assert a.n_per_slice == nps and (a.K != b.K).nnz == 0 and (a.M != b.M).nnz == 0
    a = build_model(MAT, 6.0, 1.5, w, dim=2, order=2, n_per_slice=3, shape="quad")
    # a uniform medium: elements 1 d_max high (cosserat.waves.default_ny)
    b = Model2D(MAT, 6.0, 1.5, order=2, n_per_slice=3, ny=2, shape="quad")
    assert a.ny == 2 and a.shape == "quad" and (a.K != b.K).nnz == 0
    assert build_model(MAT, 6.0, 1.5, w, dim=2, n_per_slice=3, ny=2).ny == 2
    assert build_model(MAT, 6.0, 1.5, w, dim=2, n_per_slice=3).shape == "tri"


def test_fitted_material_from_each_form(tmp_path):
    assert fitted_material(MAT) is MAT
    assert fitted_material(SimpleNamespace(material=MAT)) is MAT
    d = {"C11": 1.0, "G": 0.4, "alpha": 0.05, "rho": 1.2, "J": 0.1, "beta": None}
    assert fitted_material({"material": d}) == MAT == fitted_material(d)
    f = tmp_path / "fit.json"
    f.write_text("note line\n" + json.dumps({"material": MAT.to_dict(), "cost": 1.0}) + "\n")
    m = fitted_material(str(f))
    assert isinstance(m, Material) and m == MAT
    for bad, word in ((tmp_path / "missing.json", "not found"), ({"C11": 1.0}, "lacks"), (3, "int")):
        with pytest.raises(InputError, match=word):
            fitted_material(str(bad) if not isinstance(bad, (dict, int)) else bad)
    (tmp_path / "text.json").write_text("not json\n")
    with pytest.raises(InputError, match="not a fit JSON"):
        fitted_material(str(tmp_path / "text.json"))
    # the study's media take it too
    from compare.media import fitted_material as media_fitted

    assert media_fitted(str(f)) == m
