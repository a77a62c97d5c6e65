"""Slow physics checks on a real cohesive packing (``dem pack``, seed protocol, P* = 1):
the spectrum of the longest Bloch waves against the static tensor, the low-frequency time of flight, energy localized near the driven wall
at high frequency (seed Fig. 13), energy conserved after the drive. Set PW_PACKING to an
existing packing file to skip the (long) packing stage."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from powderwaves import observables as obs
from powderwaves.wavefile import read_waves


def _dem(*args):
    r = subprocess.run([sys.executable, "-m", "dem", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_real_packing_waves(tmp_path):
    f = os.environ.get("PW_PACKING")
    if not f:
        f = tmp_path / "p.h5"
        # N = 1600: the smallest cell whose longest waves (18-50 d_max) are long against the
        # grain and the disorder's correlation length (measured ratios below)
        _dem("pack", "--n", "1600", "--seed", "1", "--out", f, "--json")
    m = _dem("moduli", f, "--json")
    assert 0 < m["alpha"] <= m["alpha_affine"]
    # independent check of the static moduli by the longest Bloch waves of the periodic
    # packing. One mode per wave is not an observable of a disordered packing: at N = 1600
    # the shear wave at k = 2π/L_x splits into modes at −19.8 % and +31 % of C_s (seed 1). So
    # each of five wavevectors (2π/L_x, 4π/L_x, 2π/L_y and the two diagonals) and each
    # polarization of the static tensor along it is measured by the weighted median frequency
    # of its spectral weight over the lowest modes (dem.moduli.bloch_spectrum), and the mean
    # over the k of median/static is compared. The centroid is not: the shear weight has a
    # high-frequency tail (centroid +10 % at N = 6300 where the median is +1 %).
    # Measured (median/static, mean over the k): N = 1600 seed 1 T +8.8 %, L +4.4 % (today's
    # default ladder; with the drag on every grain T +12.4 %, per k +3 … +22 %, L +7.5 %); N = 6300 seed 1 T +1.4 %, L +1.1 %; the N = 1600 seed-1 packing of
    # the drag-free D0 = 1e-3 protocol (protocol map point drag0_D0, z 3.38) T −3.8 %, L −0.7 %. The finite-k waves of the default N = 1600
    # cell are stiffer than the static response (the non-affine relaxation is not complete over
    # a wavelength of 18-50 d_max in a backbone near isostaticity, z_bb 3.18).
    # A wrong modulus, G or C11 off by 1.5×, moves every ratio by the factor 1.22 or 0.82:
    # bounds 0.95 … 1.15 reject it in both directions on these packings (default 1600: 1.37 or
    # 0.92; 6300: 1.24 or 0.83; drag0_D0: 1.17 or 0.79).
    from dem.io import read_packing
    from dem.moduli import bloch_spectrum

    # 400 modes: on the default packing (free grains spared by the ladder's drag) the lowest
    # 250 held only 0.845 of the diagonal compressional wave; 400 hold > 0.92 of every wave
    bs = bloch_spectrum(read_packing(f), n_modes=400)
    for wv in bs["waves"]:
        assert wv["weight"] > 0.85, wv  # the modes found hold the wave
    for pol in "TL":
        assert 0.95 < bs[f"{pol}_median_ratio"] < 1.15, (pol, bs[f"{pol}_median_ratio"])
    out = tmp_path / "w.h5"
    w = _dem("waves", f, "--polarization", "P,S", "--omega", "0.1,8", "--out", out, "--json")
    res = {(r["polarization"], r["omega"]): r for r in w["results"]}
    # the first arrival (1 % of A) is faster than the static velocities in these heterogeneous
    # samples (measured +14 % P, +25 % S at N = 6300, up to +36 % S at N = 1600): the seed's
    # agreement is not reproduced; asserted: faster than static, and within 35 % for P
    assert m["Cp"] < res[("P", 0.1)]["tof_velocity"] < 1.35 * m["Cp"]
    assert m["Cs"] < res[("S", 0.1)]["tof_velocity"]
    for r in w["results"]:
        assert not r["blew_up"] and r["shadow_energy_drift"] < 1e-9
    _, runs = read_waves(out)
    for pol in "PS":
        lo = next(r for r in runs if r.polarization == pol and r.omega == 0.1)
        hi = next(r for r in runs if r.polarization == pol and r.omega == 8)
        # at the end of the run, more of the energy stays near the wall at high frequency
        assert obs.energy_fraction_near_wall(hi)[-1] > obs.energy_fraction_near_wall(lo)[-1]
