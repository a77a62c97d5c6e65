"""Dispersion estimators against the exact Bloch dispersion of a triangular lattice, their sum
rule, and their agreement on a disordered network."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from compare.dispersion import POLS, Dispersion
from dem import linear

NX, NY = 16, 16


def bloch(pk, k_vec):
    """Exact Bloch frequencies and mass-weighted eigenvectors (x, y, θ) of the one-grain-per-cell
    triangular lattice, from the contact law of seed Eq. (1) written out here: for each of the
    three contacts per cell (branch b = a(1, 0), a(½, √3/2), a(−½, √3/2)) the deformation
    e = (n·Δ, t·Δ, −R(θ_i + θ_j)) of the Bloch wave is (B_i + B_j e^{ik·b}) (U, Θ), the energy
    ½[k_n e1² + k_t (e2 + e3)²], so D(k) = Σ_b (B_i + B_j e^{ik·b})^H Q (B_i + B_j e^{ik·b})."""
    a = float(np.hypot(*(pk.position[1] - pk.position[0])))
    R = float(pk.radius[0])
    m, inertia = float(pk.mass[0]), float(pk.inertia[0])
    kt = pk.params["Kt"] / pk.params["Kn"]
    Q = np.array([[1.0, 0, 0], [0, kt, kt], [0, kt, kt]])
    D = np.zeros((3, 3), complex)
    for ang in (0.0, np.pi / 3, 2 * np.pi / 3):
        n = np.array([np.cos(ang), np.sin(ang)])
        t = np.array([-n[1], n[0]])
        Bi = np.array([[-n[0], -n[1], 0], [-t[0], -t[1], 0], [0, 0, -R]])
        Bj = np.array([[n[0], n[1], 0], [t[0], t[1], 0], [0, 0, -R]])
        B = Bi + Bj * np.exp(1j * a * (k_vec @ n))
        D += B.conj().T @ Q @ B
    s = 1 / np.sqrt([m, m, inertia])
    w2, v = np.linalg.eigh(s[:, None] * D * s[None, :])
    return np.sqrt(np.maximum(w2, 0)), v


@pytest.fixture(scope="module")
def lattice():
    return linear.triangular_lattice(NX, NY)


@pytest.fixture(scope="module")
def lattice_results(lattice):
    out = {m: Dispersion(direction="x", kmax=2.0, method=m).compute(lattice) for m in ("modes", "time")}
    out |= {m + "_y": Dispersion(direction="y", kmax=2.0, method=m).compute(lattice) for m in ("modes", "time")}
    return out


def _expected(lattice, d):
    """Bloch branch frequencies and weights of each polarization at the cell's allowed k."""
    ax = 0 if d.direction == "x" else 1
    out = []
    for k in d.k:
        kv = np.zeros(2)
        kv[ax] = k
        w, v = bloch(lattice, kv)
        khat = kv / k
        that = np.array([-khat[1], khat[0]])
        wts = {"L": np.abs(khat[0] * v[0] + khat[1] * v[1]) ** 2,
               "T": np.abs(that[0] * v[0] + that[1] * v[1]) ** 2, "R": np.abs(v[2]) ** 2}
        out.append((w, wts))
    return out


def test_lattice_allowed_k(lattice, lattice_results):
    d = lattice_results["modes"]
    Lx = lattice.lengths[0]
    n = np.arange(1, len(d.k) + 1)
    assert np.allclose(d.k, 2 * np.pi * n / Lx)
    assert d.k[-1] <= 2.0 < d.k[-1] + 2 * np.pi / Lx


@pytest.mark.parametrize("key", ["modes", "time", "modes_y", "time_y"])
def test_lattice_peaks_are_bloch_branches(lattice, lattice_results, key):
    """The peak of S_p at each allowed k is the Bloch branch carrying most of p: the acoustic
    L and T branches and the optical (rotational) branch."""
    d = lattice_results[key]
    for ik, (w, wts) in enumerate(_expected(lattice, d)):
        for p in POLS:
            wb = w[np.argmax(wts[p])]
            assert abs(d.omega[p][ik] - wb) < 2e-4 * wb, (key, p, d.k[ik], d.omega[p][ik], wb)
            # a single line: its half width is the Lorentzian broadening
            eta = d.eta[p][ik]
            assert abs(d.width[p][ik] - eta) < 0.05 * eta, (key, p, d.width[p][ik], eta)
    # the rotational branch is optical: finite as k → 0, far above the acoustic ones
    assert d.omega["R"][0] > 10 * d.omega["T"][0] and np.all(d.omega["R"] > 1.5 * d.omega["L"])


def test_lattice_mode_weights_match_bloch_eigenvectors(lattice, lattice_results):
    """The modes estimator puts the weight |v_b·ê_p|² of each Bloch eigenvector at its frequency."""
    d = lattice_results["modes"]
    for ik, (w, wts) in enumerate(_expected(lattice, d)):
        for p in POLS:
            for b in range(3):
                near = np.abs(d.mode_omega - w[b]) < 1e-7 * max(w[b], 1)
                assert abs(d.weights[p][ik][near].sum() - wts[p][b]) < 1e-8, (p, b, ik)


@pytest.mark.parametrize("method", ["modes", "time"])
def test_sum_rule(method):
    """∫_0^∞ S_p(k, ω) dω + zero_weight = 1 (completeness of the modes; for the time estimator
    C(0) = 1), on a grid reaching past the spectrum (modes: far past it; time: up to the
    leapfrog's highest frequency 2/dt), allowing for the Lorentzian tail beyond the grid."""
    lat = linear.triangular_lattice(10, 10)
    top = 30.0 if method == "modes" else 0.999 * 2 / (0.8 * 2 / np.sqrt(24.0))  # ω_max² = 24 (uniform rotation)
    d = Dispersion(kmax=1.9, method=method, n_omega=2500, omega_top=top).compute(lat)
    assert abs(d.omega_max - np.sqrt(24.0)) < 1e-6
    for p in POLS:
        integral = np.trapezoid(d.S[p], d.omega_grid, axis=1) + d.zero_weight[p]
        tail = 2 * d.eta_map[p] / (np.pi * (d.omega_grid[-1] - d.omega_max))
        assert np.all(np.abs(integral - 1) < tail + 1e-3), (method, p, integral, tail)
        if method == "modes":
            assert np.allclose(d.captured[p], 1.0, atol=1e-10)
    if method == "time":
        assert np.allclose(d.signals[0][0], 1.0 - np.array([d.zero_weight[q][0] for q in POLS]), atol=1e-12)


@pytest.fixture(scope="module")
def disordered():
    rng = np.random.default_rng(7)
    return linear.disordered_test_packing(14, 12, rng)


def test_estimators_agree_on_disordered_network(disordered):
    """The two estimators measure the same S (module doc): peaks agree within the widths and
    the maps agree point by point."""
    dm = Dispersion(kmax=2.5, method="modes").compute(disordered)
    dt = Dispersion(kmax=2.5, method="time").compute(disordered)
    # the exact null space of the time estimator (translations + dangling grains' mechanisms,
    # built from local pieces) has the dimension of the dense zero eigenspace
    assert dt.info["n_floppy_backbone"] == 0 and dt.info["n_dangling"] > 0
    assert dm.info["n_zero_modes"] == dt.info["n_zero_modes"] > 2
    assert len(dm.k) >= 4
    for p in POLS:
        tol = np.maximum(dm.width[p], dt.width[p])
        assert np.all(np.abs(dm.omega[p] - dt.omega[p]) <= tol), (p, dm.omega[p], dt.omega[p], tol)
        scale = dm.S[p].max(axis=1, keepdims=True)
        assert np.max(np.abs(dm.S[p] - dt.S[p]) / scale) < 0.02, p
        assert np.allclose(dm.zero_weight[p], dt.zero_weight[p], atol=1e-10)
    # disorder broadens the lines beyond the instrumental η at the largest k
    assert dm.width["T"][-1] > 1.5 * dm.eta["T"][-1]
    # participation: a plane-wave-like lowest mode is extended
    assert 0 < dm.participation.min() and dm.participation.max() <= 1 + 1e-12
    assert dm.participation[0] > 0.3


def test_cli_json_and_bad_input(tmp_path, capsys):
    from compare.cli import main
    from dem.io import write_packing
    from powderwaves.cli import run_cli

    f = tmp_path / "lat.h5"
    write_packing(f, linear.triangular_lattice(8, 8))
    out = tmp_path / "out"
    rc = run_cli(main, ["dispersion", str(f), "--kmax", "1.6", "--method", "modes", "--out", str(out), "--json"])
    assert rc == 0
    obj = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert isinstance(obj["k"], list) and len(obj["k"]) == 2
    for p in POLS:
        assert len(obj[p]["omega"]) == len(obj["k"]) == len(obj[p]["width"])
        assert all(isinstance(v, float) for v in obj[p]["omega"] + obj[p]["width"])
    for name in ("dispersion.json", "dispersion_map.png", "dispersion_map.pdf"):
        assert (out / name).stat().st_size > 0
    full = json.loads((out / "dispersion.json").read_text())
    assert np.allclose(full["L"]["omega"], obj["L"]["omega"])
    # kmax below the lowest allowed wave number, a missing file: one line, exit 2
    for argv, word in ((["dispersion", str(f), "--kmax", "0.01", "--out", str(out)], "kmax"),
                       (["dispersion", str(tmp_path / "missing.h5"), "--out", str(out)], "missing.h5")):
        with pytest.raises(SystemExit) as e:
            run_cli(main, argv)
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0]


def test_cli_subprocess_exit_status(tmp_path):
    """Through ``python -m compare``: bad input is one line on stderr and exit status 2."""
    env = dict(os.environ, PYTHONPATH=os.getcwd(), MPLBACKEND="Agg", NUMBA_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-m", "compare", "dispersion", str(tmp_path / "nope.h5"), "--out",
                        str(tmp_path)], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_backbone_network_option(disordered):
    """network="backbone" drops the dangling grains: the estimators still agree on it, and the
    mass it leaves out raises the lowest acoustic frequencies."""
    dm = Dispersion(kmax=1.0, method="modes", network="backbone").compute(disordered)
    dt = Dispersion(kmax=1.0, method="time", network="backbone").compute(disordered)
    full = Dispersion(kmax=1.0, method="modes").compute(disordered)
    assert dm.info["n_network"] < full.info["n_network"] and dm.info["n_zero_modes"] == dt.info["n_zero_modes"] == 2
    for p in ("L", "T"):
        assert np.all(np.abs(dm.omega[p] - dt.omega[p]) <= np.maximum(dm.width[p], dt.width[p]))
    assert dm.omega["L"][0] > full.omega["L"][0]


def test_shift_invert_windows_match_dense(disordered):
    """Above ``dense_max`` the modes come from shift-invert windows: below the window's top
    they are the same modes with the same plane-wave weights as the dense route."""
    d = Dispersion(kmax=1.5, method="modes").compute(disordered)
    e = Dispersion(kmax=1.5, method="modes", dense_max=0, omega_window=1.0).compute(disordered)
    assert e.info["eigen"].startswith("shift-invert")
    n = int(np.sum(d.mode_omega <= 1.0))
    assert len(e.mode_omega) == n
    assert np.allclose(e.mode_omega, d.mode_omega[:n], rtol=1e-9)
    for p in ("L", "T"):
        assert np.allclose(e.weights[p], d.weights[p][:, :n], atol=1e-9)
        assert np.allclose(e.zero_weight[p], d.zero_weight[p], atol=1e-12)
        assert np.all(e.captured[p] < 1) and np.all(e.captured[p] > 0.5)
        assert abs(e.omega[p][0] - d.omega[p][0]) < 0.1 * d.width[p][0]
