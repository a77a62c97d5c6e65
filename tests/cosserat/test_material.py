"""Reduced Cosserat material: positive definiteness, units, DEM moduli JSON, seed helpers."""
import json
import math

import pytest

from powderwaves.errors import InputError
from cosserat.material import (Material, make_material, material_from_moduli, seed_density, seed_material,
                               seed_sample_size)

GOOD = dict(C11=0.46, G=0.16, alpha=0.158, rho=1.0186, J=0.0846)


@pytest.mark.parametrize("bad, word", [
    (dict(rho=0.0), "rho"), (dict(rho=-1.0), "rho"), (dict(J=0.0), "J"), (dict(G=0.0), "G"),
    (dict(C11=0.15), "C11"), (dict(C11=0.16), "C11"), (dict(alpha=0.0), "alpha"),
    (dict(beta=0.6), "beta"), (dict(gamma=-1.0), "gamma"), (dict(C11=float("nan")), "C11"),
])
def test_invalid_materials_are_refused_in_one_line(bad, word):
    with pytest.raises(InputError) as e:
        make_material(**{**GOOD, **bad})
    msg = str(e.value)
    assert word in msg and "\n" not in msg


def test_positive_definiteness_boundary_in_beta():
    # beta^2 < 4 alpha (C11 - G): just inside accepted, just outside refused
    bmax = math.sqrt(4 * GOOD["alpha"] * (GOOD["C11"] - GOOD["G"]))
    make_material(**GOOD, beta=0.999 * bmax)
    with pytest.raises(InputError):
        make_material(**GOOD, beta=1.001 * bmax)


def test_derived_quantities_and_units():
    m = make_material(**GOOD)
    assert m.omega0 == pytest.approx(math.sqrt(4 * 0.158 / 0.0846))
    lo, hi = m.band_gap
    assert hi == m.omega0 and lo == pytest.approx(m.omega0 * math.sqrt(0.16 / 0.318))
    assert m.Cp == pytest.approx(math.sqrt(0.46 / 1.0186)) and m.Cs == pytest.approx(math.sqrt(0.16 / 1.0186))
    assert m.lam == pytest.approx(0.46 - 0.32) and m.bulk == pytest.approx(0.30)
    # front speed: the faster of sqrt(C11/rho) and sqrt((mu+alpha)/rho)
    assert m.front_speed == pytest.approx(max(m.Cp, math.sqrt(0.318 / 1.0186)))


def test_seed_helpers():
    rho, J = seed_density(0.8)
    assert rho == pytest.approx(0.8 * 4 / math.pi)
    # <d^2> = 0.75^2 + 0.25^2/3 (uniform diameters on [0.5, 1]); <d^4> by direct integration
    d2 = 0.75**2 + 0.25**2 / 3
    d4 = (1 - 0.5**5) / (5 * 0.5)
    assert J == pytest.approx(rho * d4 / (8 * d2))
    Lx, Ly = seed_sample_size()
    assert Lx / Ly == pytest.approx(2.0)
    assert Lx * Ly == pytest.approx(6300 * math.pi * d2 / 4 / 0.8)
    assert 84 < Lx < 86
    assert seed_material().omega0 == pytest.approx(math.sqrt(4 * 0.158 / J))


def test_material_from_dem_moduli_stdout(tmp_path):
    p = tmp_path / "moduli.json"
    obj = {"C11": 0.46, "G": 0.16, "alpha": 0.158, "rho": 1.02, "J": 0.03, "C22": 0.45, "C12": 0.14, "B": 0.3,
           "omega0": 4.7, "units": {"C11": "K_N"}}
    p.write_text("progress...\nsome log line\n" + json.dumps(obj) + "\n")
    m = material_from_moduli(p)
    assert isinstance(m, Material) and m.C11 == 0.46 and m.J == 0.03 and m.beta == 0.0
    m2 = material_from_moduli(p, J=0.05)
    assert m2.J == 0.05
    q = tmp_path / "bad.json"
    q.write_text(json.dumps({"C11": 0.46, "G": 0.16}))
    with pytest.raises(InputError, match="alpha"):
        material_from_moduli(q)
    with pytest.raises(InputError, match="not found"):
        material_from_moduli(tmp_path / "nope.json")
