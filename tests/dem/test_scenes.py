"""The shipped packing scenes are valid: every key is a known parameter and values pass validation.

A scene with tables beyond [contact], [sizes], [assembly] is a study scene (compare.scene),
checked by tests/compare/test_study.py."""
import argparse
import pathlib

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # python < 3.11
    import tomli as tomllib

from dem.commands import pack


def _packing_scene(path) -> bool:
    with open(path, "rb") as f:
        return set(tomllib.load(f)) <= {"contact", "sizes", "assembly"}


SCENES = sorted(s for s in (pathlib.Path(__file__).parents[2] / "scenes").glob("*.toml") if _packing_scene(s))


@pytest.mark.parametrize("scene", SCENES, ids=[s.name for s in SCENES])
def test_scene_resolves(scene):
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    args = p.parse_args(["--config", str(scene), "--out", "never_written.h5"])
    cp, sp, ap = pack.build_params(args)
    assert ap.n >= 2 and ap.pressures[-1] > 0 and sp.d_min <= 1.0 and cp.Kn > 0


def test_scenes_exist():
    assert {s.name for s in SCENES} >= {"small.toml", "seed_p1_6300.toml"}


def test_seed_preset_is_the_map_point_and_options_override_it():
    """scenes/seed.toml is the protocol map's point named by ``SEED_PRESET`` in
    bench/protocol_map.py, nothing else changed: the ladder of dem.params (drag only on grains
    that touch something, cell damping 0.5) with D0 = 1e-3, the ladder P* = 0.1, 0.3, 1,
    v0 = 0.05, the aspect held while compressing and released with the tilt at the final
    equilibrium (cell_shape = cell_shear = "release"), and the knobs of that point; ``--n`` and
    ``--seed`` on the command line override the scene."""
    import importlib.util
    from dataclasses import asdict

    from dem.params import AssemblyParams

    root = pathlib.Path(__file__).parents[2]
    spec = importlib.util.spec_from_file_location("protocol_map", root / "bench" / "protocol_map.py")
    pm = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pm)
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    args = p.parse_args(["--config", str(root / "scenes" / "seed.toml"), "--out", "x.h5", "--n", "1600",
                         "--seed", "2"])
    got = pack.build_params(args)
    assert got[2].n == 1600 and got[2].seed == 2
    want = pm.params_of(pm.SEED_PRESET, 1600, 2)
    for g, w in zip(got, want):
        assert asdict(g) == asdict(w)
    d = AssemblyParams()
    assert got[0].D0 == 1e-3 and got[2].cell_shape == "release" and got[2].cell_shear == "release"
    assert (got[2].drag, got[2].drag_relax, got[2].drag_spares_free, got[2].cell_damping) == (
        d.drag, d.drag_relax, d.drag_spares_free, d.cell_damping)


def test_seed_preset_packing_is_isotropic_at_aspect_two_and_touches_everything():
    """A cohesive packing of the seed preset at P* = 1 (N = 300): every rung converged, no
    grain without a contact (the ladder's drag spares free grains, which fly on to a wall),
    the stress isotropic — |σ_xx − σ_yy|/2P and |σ_xy|/P below 2 % (the release cell drives
    each to the ladder's tolerance; the aspect-holding cell left 0.133 P at N = 1600, seed 2) — at L_x/L_y within 10 % of 2 (the held aspect moved by an elastic strain,
    |γ| < 1e-4 for the tilt), the mean stress at P* = 1 within the ladder's tolerance, μ the
    contact law's in the file, and the stress it reports equal to the contact virial
    recomputed here from the packing's contact table, σ_ab = (1/A) Σ_c ℓ_a f_b
    (ℓ = (R_i + R_j − h) n, f = N n + T t, t = (n_y, −n_x))."""
    import numpy as np

    from dem import measure
    from dem.assemble import assemble
    from dem.packing import history_summary as _history_summary

    root = pathlib.Path(__file__).parents[2]
    p = argparse.ArgumentParser()
    pack.add_arguments(p)
    args = p.parse_args(["--config", str(root / "scenes" / "seed.toml"), "--out", "x.h5", "--n", "300",
                         "--seed", "1"])
    cp, sp, ap = pack.build_params(args)
    final, _, info = assemble(ap, cp, sp)
    s = measure.summary(final)
    assert _history_summary(info["history"])["converged"]
    assert s["contactless_fraction"] == 0.0
    assert s["aspect"] == pytest.approx(2.0, rel=0.1)
    assert abs(s["stress_xx"] - s["stress_yy"]) / (2 * s["pressure"]) < 0.02
    assert abs(s["stress_xy"]) / s["pressure"] < 0.02
    assert final.params["mu"] == cp.mu
    assert s["pressure"] == pytest.approx(ap.pressures[-1], rel=2 * ap.stress_tol)
    n = final.normal
    t = np.stack([n[:, 1], -n[:, 0]], 1)
    ell = (final.radius[final.ci] + final.radius[final.cj] - final.overlap)[:, None] * n
    f = final.normal_force[:, None] * n + final.tangential_force[:, None] * t
    sig = (ell[:, :, None] * f[:, None, :]).sum(0) / final.area
    assert [s["stress_xx"], s["stress_yy"], s["stress_xy"]] == pytest.approx(
        [sig[0, 0], sig[1, 1], 0.5 * (sig[0, 1] + sig[1, 0])], rel=1e-6, abs=1e-9)
    assert s["shear_stress_ratio"] < 1e-2
    assert 0.0 < abs(s["shear_strain"]) < 1e-4
