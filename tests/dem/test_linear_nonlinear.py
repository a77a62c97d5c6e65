"""Linear dynamics (dem.waves) against the nonlinear DEM (dem.simulate.run).

Default: the perfect cohesive triangular lattice at zero load (an exact equilibrium of the
nonlinear contact law, every N = 0 and T = 0) perturbed by a random velocity field: at amplitude
1e-6 d_max the two agree to 1 % (in fact to ~1e-6, the geometric nonlinearity ∝ amplitude); at
1e-4 d_max they have parted (contacts slide at |δ_t| > μ F0/K_t = 3e-6 d_max and open at
|δ_n| > F0/K_n = 1e-5 d_max), so the amplitude scan shows where linearization fails.
Slow: the same on a real cohesive packing at P* = 1 from ``dem pack`` (there the contacts near
the Coulomb limit slide already at 1e-6 d_max: the agreement to 1 % holds at 1e-7).
"""
import numpy as np
import pytest

from dem import linear, waves


def test_lattice_linear_equals_nonlinear_at_small_amplitude():
    pk = linear.triangular_lattice(8, 8)
    errs = {}
    for A in (1e-6, 1e-4):
        r = waves.compare_nonlinear(pk, A, duration=15.0, rng=np.random.default_rng(3))
        errs[A] = r["max_error"]
        if A == 1e-6:
            assert r["n_changed_contacts"] == 0
    assert errs[1e-6] < 0.01
    assert errs[1e-4] > 0.05  # the linearization has failed: the amplitude where they part


@pytest.mark.slow
def test_real_packing_linear_vs_nonlinear(tmp_path):
    import subprocess
    import sys

    from dem.io import read_packing

    f = tmp_path / "p.h5"
    r = subprocess.run([sys.executable, "-m", "dem", "pack", "--n", "300", "--seed", "2", "--out", str(f)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    pk = read_packing(f)
    res = {A: waves.compare_nonlinear(pk, A, duration=20.0, rng=np.random.default_rng(1)) for A in (1e-7, 1e-6, 1e-4)}
    # measured on a 1000-grain P* = 1 packing: 0.6 % at 1e-7, 95 % at 1e-6 (23 of 1603 contacts
    # slid): in a real packing some contacts are close to the Coulomb limit, so the linear regime
    # of a random (all-mode) perturbation ends below 1e-6 d_max
    assert res[1e-7]["max_error"] < 0.01
    assert res[1e-4]["max_error"] > res[1e-7]["max_error"]
