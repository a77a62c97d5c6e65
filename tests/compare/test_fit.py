"""The Cosserat fit recovers the parameters of dispersions made by the continuum itself."""
import json

import numpy as np
import pytest

from compare.fit import BRANCH_MAP, CosseratFit, load_dispersion, model_branches
from cosserat.dispersion import branches
from cosserat.material import seed_material
from powderwaves.errors import InputError

TRUE = dict(alpha=0.158, beta=0.2)
K = np.linspace(0.08, 2.4, 24)


def _material():
    return seed_material(**TRUE)


def _moduli(mat):
    # the static/affine/omega0 entries are only reported beside the fit, never used by it
    return {"C11": mat.C11, "G": mat.G, "alpha": 0.05, "alpha_affine": 0.4, "omega0": 5.0,
            "rho": mat.rho, "J": mat.J}


def _synthetic(mat, rel_noise=0.0, rng=None):
    """A dispersion dict made by cosserat.dispersion.branches; noise σ = rel_noise·ω,
    reported as the width (the fit's σ)."""
    b = branches(mat, K)
    d = {"k": K.tolist()}
    for key in ("L", "T", "R"):
        w = b[BRANCH_MAP[key]]
        sig = rel_noise * w
        noisy = w + (rng.normal(0.0, 1.0, w.size) * sig if rng is not None else 0.0)
        d[key] = {"omega": noisy.tolist(), "width": sig.tolist()}
    return d


def test_vectorized_branches_match_cosserat():
    mat = _material()
    b = branches(mat, K)
    w = model_branches(mat.C11, mat.G, mat.alpha, mat.rho, mat.J, mat.beta, mat.gamma, K)
    for name in ("L", "T_acoustic", "T_optical"):
        np.testing.assert_allclose(w[name], b[name], rtol=1e-9)


def test_noise_free_recovery_within_one_percent():
    mat = _material()
    fit = CosseratFit(n_boot=0, initial={"alpha": 0.08, "J": 1.3 * mat.J}).compute(_synthetic(mat), _moduli(mat))
    for p, v in (("alpha", mat.alpha), ("J", mat.J), ("beta", mat.beta)):
        assert abs(fit.params[p] / v - 1) < 0.01, (p, fit.params[p], v)
    assert fit.chi2 < 1e-8
    assert fit.positive_definite
    # C11 and G stay at the moduli's values unless freed
    assert fit.params["C11"] == mat.C11 and fit.params["G"] == mat.G


def test_noise_free_recovery_with_free_moduli():
    mat = _material()
    mod = _moduli(mat)
    mod.update(C11=0.9 * mat.C11, G=1.1 * mat.G)  # wrong static moduli: the fit must correct them
    fit = CosseratFit(free=("C11", "G", "alpha", "J", "beta"), n_boot=0).compute(_synthetic(mat), mod)
    for p in ("C11", "G", "alpha", "J", "beta"):
        assert abs(fit.params[p] / getattr(mat, p) - 1) < 0.01, (p, fit.params[p])


def test_noisy_recovery_within_stated_uncertainty_and_bootstrap_matches_covariance():
    mat = _material()
    rng = np.random.default_rng(12345)
    samples = [_synthetic(mat, rel_noise=0.03, rng=rng) for _ in range(10)]
    fit = CosseratFit(n_boot=100, seed=7).compute(samples, _moduli(mat))
    assert fit.bootstrap["method"] == "samples"
    for p in ("alpha", "J", "beta"):
        v = getattr(mat, p)
        se = fit.stderr[p]
        assert 0 < se < 0.1 * v, (p, se)  # informative: a few % at most
        assert abs(fit.params[p] - v) < 3 * se, (p, fit.params[p], v, se)
        ratio = fit.bootstrap["std"][p] / se
        assert 0.5 < ratio < 2.0, (p, ratio)
    # the noise is the stated width: reduced chi2 near 1
    assert 0.7 < fit.chi2_red < 1.3


def test_wrong_model_is_detected_by_chi2():
    """Data with β ≠ 0 fitted with β held at 0: the L branch is then mis-fitted, χ²_red ≫ 1."""
    mat = _material()
    rng = np.random.default_rng(3)
    d = _synthetic(mat, rel_noise=0.01, rng=rng)
    fit = CosseratFit(free=("alpha", "J"), n_boot=0).compute(d, _moduli(mat))
    assert fit.chi2_red > 10


def test_accepts_json_file_cli_stdout_and_object(tmp_path):
    mat = _material()
    d = _synthetic(mat)
    p = tmp_path / "disp.json"
    p.write_text("progress line\n" + json.dumps(d) + "\n")
    a = load_dispersion(str(p))
    np.testing.assert_allclose(a["T"]["omega"], d["T"]["omega"])

    class Obj:
        def as_dict(self):
            return d

    b = load_dispersion(Obj())
    np.testing.assert_allclose(b["R"]["omega"], d["R"]["omega"])
    # null (JSON NaN) points are dropped, not fitted
    d2 = json.loads(json.dumps(d))
    d2["R"]["omega"][3] = None
    fit = CosseratFit(n_boot=0).compute(d2, _moduli(mat))
    assert fit.n_points == 3 * K.size - 1


def test_bad_input():
    with pytest.raises(InputError):
        load_dispersion({"L": {"omega": [1.0]}})
    with pytest.raises(InputError):
        load_dispersion({"k": [1.0, 2.0], "L": {"omega": [1.0]}})
    with pytest.raises(InputError):
        CosseratFit(free=("delta",))


def test_alpha_report_both_conventions():
    mat = _material()
    fit = CosseratFit(n_boot=0).compute(_synthetic(mat), _moduli(mat))
    proj = fit.alphas["project (m = 4 alpha <theta>)"]
    seed = fit.alphas["seed (m = alpha <theta>)"]
    assert abs(proj["from_omega0"] - mat.J * 25.0 / 4) < 1e-12
    for key in ("fitted", "static", "affine", "from_omega0"):
        assert abs(seed[key] - 4 * proj[key]) < 1e-12
    assert abs(fit.alphas["omega0_fitted"] - mat.omega0) < 1e-3 * mat.omega0


def test_cli_fit_json_and_bad_input(tmp_path):
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    mat = _material()
    d = tmp_path / "d.json"
    d.write_text(json.dumps(_synthetic(mat)))
    m = tmp_path / "m.json"
    m.write_text("some log line\n" + json.dumps(_moduli(mat)) + "\n")
    env = {**os.environ, "PYTHONPATH": root, "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "compare", "fit", str(d), "--moduli", str(m), "--n-boot", "5",
           "--out", str(tmp_path / "out"), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=root)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout.strip().splitlines()[-1])
    assert abs(res["params"]["alpha"] / mat.alpha - 1) < 0.01
    assert json.loads((tmp_path / "out" / "fit.json").read_text())["material"]["J"] == res["material"]["J"]
    assert all(os.path.getsize(f) > 0 for f in res["figures"])
    bad = subprocess.run(cmd[:7] + ["--free", "alpha,omega", "--out", str(tmp_path / "o2")], capture_output=True,
                         text=True, env=env, cwd=root)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_reads_the_moduli_record(tmp_path):
    from compare.fit import load_moduli
    from powderwaves.moduli import ModuliRecord

    mat = _material()
    d = {**_moduli(mat), "C22": mat.C11, "C12": mat.C11 - 2 * mat.G, "B": mat.C11 - mat.G, "Cp": mat.Cp,
         "Cs": mat.Cs, "n_grains": 100, "phi": 0.8, "z": 3.1}
    rec = ModuliRecord.from_moduli(d, (20.0, 10.0), source="x.h5")
    p = tmp_path / "moduli.json"
    rec.write(p)
    m = load_moduli(str(p))
    assert m["area"] == 200.0 and m["J"] == mat.J and m["z"] == 3.1
    fit = CosseratFit(n_boot=0).compute(_synthetic(mat), str(p))
    assert abs(fit.params["alpha"] / mat.alpha - 1) < 0.01


def test_stderr_does_not_depend_on_the_scale_of_the_stated_widths():
    # the covariance is (JᵀWJ)⁻¹ scaled by χ²/(n − p): multiplying every σ by c scales JᵀWJ by
    # 1/c² and χ² by 1/c², so the parameters and their standard errors are unchanged (a fit
    # whose widths are all 3× too large reports the same uncertainty), while χ²_red is 1/c²
    mat = _material()
    d = _synthetic(mat, rel_noise=0.02, rng=np.random.default_rng(21))
    d3 = json.loads(json.dumps(d))
    for key in ("L", "T", "R"):
        d3[key]["width"] = [3 * s for s in d3[key]["width"]]
    a = CosseratFit(n_boot=0, floor=0.0).compute(d, _moduli(mat))
    b = CosseratFit(n_boot=0, floor=0.0).compute(d3, _moduli(mat))
    assert b.chi2_red == pytest.approx(a.chi2_red / 9, rel=1e-6)
    for p in ("alpha", "J", "beta"):
        assert b.params[p] == pytest.approx(a.params[p], rel=1e-6)
        assert b.stderr[p] == pytest.approx(a.stderr[p], rel=1e-4), p
        assert 0 < a.stderr[p] < 0.2 * a.params[p]


def test_alpha_closest_to_the_fit_is_nearest_in_ratio_either_way():
    # fitted α (≈ 0.158) is 0.95× the static α given and 1/3 of the affine: the static is the
    # closest, in either direction of the ratio
    mat = _material()
    mod = {**_moduli(mat), "alpha": 0.158 / 0.95, "alpha_affine": 3 * 0.158}
    mod.pop("omega0")
    fit = CosseratFit(n_boot=0).compute(_synthetic(mat), mod)
    assert fit.alphas["closest_to_fitted"] == "static"
    mod.update(alpha=0.158 * 3, alpha_affine=0.158 / 0.95)
    fit = CosseratFit(n_boot=0).compute(_synthetic(mat), mod)
    assert fit.alphas["closest_to_fitted"] == "affine"


def test_as_dict_is_plain_json_with_the_bootstrap_spread():
    mat = _material()
    fit = CosseratFit(n_boot=8, seed=1).compute(_synthetic(mat, rel_noise=0.01, rng=np.random.default_rng(2)),
                                                 _moduli(mat))
    d = json.loads(json.dumps(fit.as_dict()))
    assert d["bootstrap"]["method"] == "points" and d["bootstrap"]["n"] == 8
    assert set(d["bootstrap"]["std"]) == {"alpha", "J", "beta"} and "samples" not in d["bootstrap"]
    assert d["params"]["alpha"] == pytest.approx(fit.params["alpha"])


def test_static_material_is_the_moduli_medium():
    # the dashed reference of the plot: the medium of the moduli's own α; without an α the
    # moduli make no Cosserat medium (α = 0 is not positive definite)
    mat = _material()
    fit = CosseratFit(n_boot=0).compute(_synthetic(mat), _moduli(mat))
    sm = fit.static_material
    assert (sm.C11, sm.G, sm.alpha, sm.rho, sm.J) == (mat.C11, mat.G, 0.05, mat.rho, mat.J)
    mod = _moduli(mat)
    mod.pop("alpha")
    assert CosseratFit(n_boot=0).compute(_synthetic(mat), mod).static_material is None


def test_a_branch_without_omega_is_refused():
    for b in ({"width": [0.1]}, [1.0]):
        with pytest.raises(InputError, match="branch 'L'"):
            load_dispersion({"k": [1.0], "L": b})


def test_as_many_points_as_free_parameters_are_refused():
    # n points fix at most n − 1 parameters with an error estimate (χ²/dof needs dof ≥ 1)
    mat = _material()
    d = _synthetic(mat)
    three = {"k": d["k"][:3], "R": {"omega": d["R"]["omega"][:3], "width": d["R"]["width"][:3]}}
    with pytest.raises(InputError, match="cannot fix"):
        CosseratFit(free=("alpha", "J", "beta"), n_boot=0).compute(three, _moduli(mat))
    four = {"k": d["k"][:4], "R": {"omega": d["R"]["omega"][:4], "width": d["R"]["width"][:4]}}
    CosseratFit(free=("alpha", "J", "beta"), n_boot=0).compute(four, _moduli(mat))


def test_no_reference_alpha_has_no_closest():
    mat = _material()
    mod = {"C11": mat.C11, "G": mat.G, "rho": mat.rho, "J": mat.J}
    fit = CosseratFit(n_boot=0).compute(_synthetic(mat), mod)
    assert fit.alphas["closest_to_fitted"] is None
