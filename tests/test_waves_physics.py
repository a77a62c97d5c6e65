"""Slow physics checks on a real cohesive packing (``dem pack``, seed protocol, P* = 1):
low-frequency time of flight against √(C11/ρ) and √(G/ρ), energy localized near the driven wall
at high frequency (seed Fig. 13), energy conserved after the drive. Set PW_PACKING to an
existing packing file to skip the (long) packing stage."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from compare import observables as obs
from compare.wavefile import read_waves


def _dem(*args):
    r = subprocess.run([sys.executable, "-m", "dem", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_real_packing_waves(tmp_path):
    f = os.environ.get("PW_PACKING")
    if not f:
        f = tmp_path / "p.h5"
        _dem("pack", "--n", "400", "--seed", "3", "--out", f, "--json")
    m = _dem("moduli", f, "--json")
    assert 0 < m["alpha"] <= m["alpha_affine"]
    out = tmp_path / "w.h5"
    w = _dem("waves", f, "--polarization", "P,S", "--omega", "0.1,8", "--out", out, "--json")
    res = {(r["polarization"], r["omega"]): r for r in w["results"]}
    assert res[("P", 0.1)]["tof_velocity"] == pytest.approx(m["Cp"], rel=0.15)
    assert res[("S", 0.1)]["tof_velocity"] == pytest.approx(m["Cs"], rel=0.15)
    for r in w["results"]:
        assert not r["blew_up"] and r["shadow_energy_drift"] < 1e-9
    _, runs = read_waves(out)
    for pol in "PS":
        lo = next(r for r in runs if r.polarization == pol and r.omega == 0.1)
        hi = next(r for r in runs if r.polarization == pol and r.omega == 8)
        # at the end of the run, more of the energy stays near the wall at high frequency
        assert obs.energy_fraction_near_wall(hi)[-1] > obs.energy_fraction_near_wall(lo)[-1]
