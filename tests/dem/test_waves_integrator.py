"""The linear wave integrator (dem.waves): kernels against a numpy reference, energy
conservation after the drive, the stable-step limit (refused when asked for, blow-up detected
when forced), the time of flight against √(C11/ρ), and one-line errors of ``dem waves``."""
import json
import subprocess
import sys

import numpy as np
import pytest

from powderwaves import observables as obs
from powderwaves.errors import InputError
from dem import linear, moduli, waves
from dem.io import write_packing


@pytest.fixture(scope="module")
def setup():
    pk = linear.disordered_test_packing(36, 8, np.random.default_rng(11))
    return pk, waves.WaveSetup(pk)


def test_kernels_match_numpy_reference(setup):
    pk, s = setup
    sysm = s.system("P")
    dt = 0.5 * sysm.dt_stable
    amp, om = 1e-6, 0.9
    tdrive = 2 * np.pi / om
    nsteps = 37
    # numpy reference leapfrog
    q = np.zeros(sysm.n)
    v = np.zeros(sysm.n)
    for k in range(nsteps):
        t = k * dt
        u = amp * np.sin(om * t) if t < tdrive else 0.0
        v = v + dt * sysm.accel(q, u)
        q = q + dt * v
    for par in (False, True):
        sysm._parallel = par
        qq, qn, vv = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
        qq, qn = sysm.step(qq, qn, vv, dt, 20, t0=0.0, amp=amp, omega=om)
        qq, qn = sysm.step(qq, qn, vv, dt, nsteps - 20, t0=20 * dt, amp=amp, omega=om)
        np.testing.assert_allclose(qq, q, rtol=1e-12, atol=1e-12 * np.abs(q).max())
        np.testing.assert_allclose(vv, v, rtol=1e-12, atol=1e-12 * np.abs(v).max())
    sysm._parallel = None


def test_block_kernels_are_the_scalar_csr_loop_to_the_bit(setup):
    """The kernels step over K's 3 × 3 blocks; each row must still sum its terms in the column
    order of the CSR rows, so a plain scalar loop over the CSR entries gives the same bits."""
    pk, s = setup
    sysm = s.system("S")
    dt, amp, om, nsteps = 0.5 * sysm.dt_stable, 1e-6, 0.7, 6
    q, v = np.zeros(sysm.n), np.zeros(sysm.n)
    for k in range(nsteps):
        u = waves.drive.sine_drive(k * dt, amp, om)
        for b, r in enumerate(sysm.bidx):
            v[r] -= dt * sysm.minv[r] * sysm.bval[b] * u
        acc = np.zeros(sysm.n)
        for r in range(sysm.n):
            a = 0.0
            for p in range(sysm.indptr[r], sysm.indptr[r + 1]):
                a += sysm.data[p] * q[sysm.indices[p]]
            acc[r] = a
        v = v - dt * sysm.minv * acc
        q = q + dt * v
    assert np.abs(q).max() > 0
    for par in (False, True):
        sysm._parallel = par
        qq, qn, vv = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
        qq, qn = sysm.step(qq, qn, vv, dt, nsteps, amp=amp, omega=om)
        np.testing.assert_array_equal(qq, q)
        np.testing.assert_array_equal(vv, v)
    sysm._parallel = None


def test_free_run_records_the_weighted_sum_of_the_numpy_leapfrog(setup):
    # the recording kernel (ω0 of dem moduli is measured from it) against the same leapfrog in
    # numpy: v_{-1/2} = (dt/2) M⁻¹K q0, then v −= dt M⁻¹K q, q += dt v, recording Σ w q
    pk, s = setup
    sysm = s.system("S")
    rng = np.random.default_rng(5)
    q0 = rng.normal(0.0, 1e-6, sysm.n)
    w = rng.uniform(0.0, 1.0, sysm.n)
    dt, nsteps = 0.5 * sysm.dt_stable, 23
    q = q0.copy()
    v = 0.5 * dt * sysm.minv * (sysm.K @ q)
    ref = [float(w @ q0)]
    for _ in range(nsteps):
        v = v - dt * sysm.minv * (sysm.K @ q)
        q = q + dt * v
        ref.append(float(w @ q))
    for par in (False, True):
        sysm._parallel = par
        t, series = sysm.free_run(q0, dt, nsteps, w)
        np.testing.assert_allclose(t, dt * np.arange(nsteps + 1), rtol=1e-15)
        np.testing.assert_allclose(series, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    sysm._parallel = None


def test_kernels_are_linear_in_the_drive_amplitude(setup):
    # the linear system driven at amplitude 1 is 10⁶ × the one driven at 1e-6 (serial and
    # parallel kernels, stepping and snapshot variants)
    pk, s = setup
    sysm = s.system("P")
    dt, om, nsteps = 0.5 * sysm.dt_stable, 0.9, 31
    for par in (False, True):
        sysm._parallel = par
        out = {}
        for amp in (1e-6, 1.0):
            q, qn, v = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
            q, qn = sysm.step(q, qn, v, dt, nsteps, t0=0.0, amp=amp, omega=om)
            qs, vs = np.zeros((2, sysm.n)), np.zeros((2, sysm.n))
            q2, qn2, v2 = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
            sysm.step_records(q2, qn2, v2, dt, 0, [nsteps // 2, nsteps], qs, vs, amp=amp, omega=om)
            out[amp] = (q, v, qs)
        assert np.abs(out[1.0][0]).max() > 0
        for a, b in zip(out[1.0], out[1e-6]):
            np.testing.assert_allclose(a, 1e6 * b, rtol=1e-9, atol=1e-12 * np.abs(a).max())
    sysm._parallel = None


def test_snapshots_stop_at_a_blowup_of_either_sign(setup):
    # |q| ≥ limit stops the stepping after that record, whichever the sign of q (a step so
    # short that the displaced dof stays near ±10 and its neighbours far below the limit)
    pk, s = setup
    sysm = s.system("S")
    dt = 1e-3 * sysm.dt_stable
    for par in (False, True):
        sysm._parallel = par
        for sign in (1.0, -1.0):
            q, qn, v = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
            q[5] = sign * 10.0
            qs, vs = np.zeros((3, sysm.n)), np.zeros((3, sysm.n))
            done, q, qn = sysm.step_records(q, qn, v, dt, 0, [1, 2, 3], qs, vs, limit=1.0)
            assert done == 1, (par, sign)
        q, qn, v = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
        q[5] = 1e-3
        done, q, qn = sysm.step_records(q, qn, v, dt, 0, [1, 2, 3], qs, vs, limit=1.0)
        assert done == 3
    sysm._parallel = None


def test_a_shear_run_is_timed_by_the_shear_velocity(setup):
    # drive.run_length with C_s for S (a front at C_s must cross the free length), C_p for P
    from powderwaves import drive

    pk, s = setup
    free = s.Lx - 2 * s.wall_width
    cp, cs, om = 0.6, 0.35, 2.0  # short periods: the front's crossing sets the length
    assert s.default_t_end(om, cp, cs, "S") == pytest.approx(drive.run_length(free, cs, om))
    assert s.default_t_end(om, cp, cs, "P") == pytest.approx(drive.run_length(free, cp, om))
    assert s.default_t_end(om, cp, cs, "S") == pytest.approx(free / cs)
    with pytest.raises(InputError):
        s.default_t_end(om, cp, None, "S")


def test_energy_conserved_after_drive(setup):
    """Stated tolerances: the leapfrog shadow energy is conserved to 1e-10 (round-off); the
    physical energy ½vᵀMv + ½qᵀKq oscillates by less than 1e-2 at the default step (0.5 × 2/ω_max)."""
    pk, s = setup
    r = waves.run_wave(s, "S", 1.0, amplitude=1e-6, t_end=4 * 2 * np.pi)
    assert not r.extra["blew_up"]
    after = r.time > r.drive_duration
    E = r.total_energy
    assert E[after].min() > 0
    assert r.extra["shadow_energy_drift"] < 1e-10
    assert obs.energy_drift(r) < 1e-2
    # energy scales with the amplitude squared (linearity)
    r2 = waves.run_wave(s, "S", 1.0, amplitude=2e-6, t_end=4 * 2 * np.pi)
    np.testing.assert_allclose(r2.total_energy, 4 * E, rtol=1e-9)


def test_unstable_step_refused_and_blowup_detected(setup):
    pk, s = setup
    sysm = s.system("P")
    lim = sysm.dt_stable
    with pytest.raises(InputError, match="stable limit"):
        waves.run_wave(s, "P", 1.0, t_end=10.0, dt=1.02 * lim)
    bad = waves.run_wave(s, "P", 1.0, t_end=3000 * lim, dt=1.02 * lim, force=True, n_records=50)
    assert bad.extra["blew_up"]
    ok = waves.run_wave(s, "P", 1.0, t_end=3000 * lim, dt=0.98 * lim, n_records=50)
    assert not ok.extra["blew_up"]
    assert np.isfinite(ok.total_energy).all()


def test_tof_matches_static_velocity_on_lattice():
    """Non-dispersive limit: on a long triangular lattice at ω = 0.1 ω* the time of flight
    (shared observable, 1 % threshold) gives C_p = √(C11/ρ) and C_s = √(G/ρ) within 3 %; the P
    wave carries no rotation, the S wave the rotation ½ curl u of the displacement field."""
    pk = linear.triangular_lattice(90, 4)
    m = moduli.compute_moduli(pk, with_omega0=False)
    s = waves.WaveSetup(pk)
    for pol, c in (("P", m["Cp"]), ("S", m["Cs"])):
        r = waves.run_wave(s, pol, 0.1, cp=m["Cp"], cs=m["Cs"], n_records=300)
        assert obs.tof_velocity(r, skip=10) == pytest.approx(c, rel=0.03)
        if pol == "P":  # curl u = 0: no rotation
            assert np.abs(r.theta).max() < 1e-9 * r.amplitude
        else:  # the grains follow the local rotation ½ ∂u_y/∂x (seed §3.2: shear-rotational wave)
            half_curl = 0.5 * np.gradient(r.uy, r.x, axis=1)
            inner = (r.x > 5) & (r.x < r.x.max() - 5)
            a, b = half_curl[:, inner].ravel(), r.theta[:, inner].ravel()
            assert (a @ b) / (a @ a) == pytest.approx(1.0, rel=0.05)


def _dem(*args):
    return subprocess.run([sys.executable, "-m", "dem", *map(str, args)], capture_output=True, text=True)


def test_cli_waves_json_and_bad_input(tmp_path, setup):
    pk, s = setup
    f = tmp_path / "pk.h5"
    write_packing(f, pk)
    out = tmp_path / "w.h5"
    r = _dem("waves", f, "--polarization", "P,S", "--omega", "0.5,2", "--out", out, "--json", "--records", "40")
    assert r.returncode == 0, r.stderr
    js = json.loads(r.stdout.strip().splitlines()[-1])
    assert [x["polarization"] for x in js["results"]] == ["P", "P", "S", "S"]
    for x in js["results"]:
        assert {"omega", "tof_velocity", "energy_velocity", "energy_fraction_near_wall", "energy_drift"} <= set(x)
    from powderwaves.wavefile import read_waves

    attrs, runs = read_waves(out)
    assert attrs["model"] == "dem-linear" and len(runs) == 4 and runs[0].theta_rms is not None
    assert attrs["config"]["amplitude"] == 1e-6
    figs = tmp_path / "figs"
    r = subprocess.run([sys.executable, "-m", "compare", "plot-waves", str(out), "--out", str(figs), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout.strip().splitlines()[-1])["figures"]) >= 4 + 4 + 1
    for bad, msg in ((["--omega", "0"], "positive"), (["--omega", "-1"], "positive"),
                     (["--polarization", "X"], "polarization"), (["--dt", "10"], "stable limit")):
        args = {"--polarization": "P", "--omega": "1"}
        args.update(dict(zip(bad[::2], bad[1::2])))
        flat = [a for kv in args.items() for a in kv]
        r = _dem("waves", f, *flat, "--out", tmp_path / "x.h5")
        assert r.returncode == 2, (bad, r.stderr)
        assert r.stderr.count("\n") == 1 and msg in r.stderr and "Traceback" not in r.stderr


def test_cli_waves_resume(tmp_path, setup):
    """Runs already in OUT.partial.h5 with the same settings are reused, not recomputed."""
    import shutil

    from powderwaves.wavefile import read_waves

    pk, s = setup
    f = tmp_path / "pk.h5"
    write_packing(f, pk)
    a = tmp_path / "a.h5"
    assert _dem("waves", f, "--polarization", "P", "--omega", "0.5", "--out", a, "--records", "20").returncode == 0
    b = tmp_path / "b.h5"
    shutil.copy(a, str(b) + ".partial.h5")
    r = _dem("waves", f, "--polarization", "P", "--omega", "0.5,2", "--out", b, "--records", "20", "--resume")
    assert r.returncode == 0, r.stderr
    _, ra = read_waves(a)
    _, rb = read_waves(b)
    assert len(rb) == 2 and not (tmp_path / "b.h5.partial.h5").exists()
    assert rb[0].extra["step_seconds"] == ra[0].extra["step_seconds"]  # reused, bit for bit
    np.testing.assert_array_equal(rb[0].ux, ra[0].ux)


def test_serial_and_parallel_twins(setup, two_threads):
    """The twins differ only in speed for the driven step: the same bits on one and on two
    threads. The recording twin's weighted sum is a reduction whose order follows the threads:
    equal to round-off."""
    import numba

    if not two_threads:
        return  # run, and passed, in a subprocess with two Numba threads
    pk, s = setup
    sysm = s.system("S")
    dt = 0.5 * sysm.dt_stable
    w = np.random.default_rng(0).random(sysm.n)
    q0 = 1e-6 * np.random.default_rng(1).standard_normal(sysm.n)
    n0 = numba.get_num_threads()
    out = {}
    try:
        for par, threads in ((False, 1), (True, 1), (True, 2)):
            numba.set_num_threads(threads)
            sysm._parallel = par
            q, qn, v = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
            q, qn = sysm.step(q, qn, v, dt, 41, amp=1e-6, omega=1.3)
            out[par, threads] = (q.copy(), v.copy(), sysm.free_run(q0, dt, 40, w)[1])
    finally:
        numba.set_num_threads(n0)
        sysm._parallel = None
    ref = out[False, 1]
    assert np.abs(ref[0]).max() > 0
    for key, (q, v, series) in out.items():
        np.testing.assert_array_equal(q, ref[0])
        np.testing.assert_array_equal(v, ref[1])
        np.testing.assert_allclose(series, ref[2], rtol=1e-13, atol=1e-13 * np.abs(ref[2]).max())


def _run_wave_per_interval(s, pol, omega, amplitude, t_end, n_records):
    """The recording loop as it was before the batched kernel: one kernel call per record
    interval, the recording between calls (the reference the batched run must reproduce)."""
    sysm = s.system(pol)
    dt = sysm.resolve_dt(None)
    nsteps = int(np.ceil(t_end / dt))
    rec = np.unique(np.round(np.linspace(0, nsteps, n_records)).astype(np.int64))
    comp = {"P": 0, "S": 1}[pol]
    left = 3 * np.nonzero(s.left)[0] + comp
    q, qn, v = np.zeros(sysm.n), np.zeros(sysm.n), np.zeros(sysm.n)
    now, out = 0, []
    for rs in rec:
        if rs > now:
            q, qn = sysm.step(q, qn, v, dt, rs - now, t0=now * dt, amp=amplitude, omega=omega)
            now = rs
        t = now * dt
        u = waves.drive.sine_drive(t, amplitude, omega)
        a = sysm.accel(q, u)
        qf, vf = np.zeros(3 * s.net.n), np.zeros(3 * s.net.n)
        qf[s.fd], vf[s.fd] = q, v + 0.5 * dt * a
        qf[left], vf[left] = u, waves.drive.sine_drive_velocity(t, amplitude, omega)
        out.append(s.record(qf, vf))
    return {k: np.array([r[k] for r in out]) for k in out[0]}


@pytest.mark.parametrize("pol,omega", [("P", 1.3), ("S", 0.4)])
def test_batched_recording_same_bits_as_per_interval_calls(setup, pol, omega):
    """run_wave steps through many records per kernel call (snapshots, recorded afterwards);
    the waves are those of one kernel call per record interval, to the bit, with the serial and
    the parallel kernel, in one batch and in batches of 7 records."""
    pk, s = setup
    ref = _run_wave_per_interval(s, pol, omega, 1e-6, 30.0, 50)
    assert np.abs(ref["ux" if pol == "P" else "uy"]).max() > 1e-8
    sysm = s.system(pol)
    old = waves.SNAPSHOT_BYTES
    try:
        for par in (False, True):
            for budget in (old, 7 * 16 * sysm.n):
                sysm._parallel, waves.SNAPSHOT_BYTES = par, budget
                r = waves.run_wave(s, pol, omega, amplitude=1e-6, t_end=30.0, n_records=50)
                assert len(r.time) == len(ref["ux"]) and not r.extra["blew_up"]
                for k in ("ux", "uy", "theta", "theta_rms", "kinetic", "elastic"):
                    np.testing.assert_array_equal(getattr(r, k), ref[k])
    finally:
        sysm._parallel, waves.SNAPSHOT_BYTES = None, old


def test_resolve_dt_refuses_a_step_at_or_above_the_stable_limit_unless_forced(setup):
    # the leapfrog is stable iff ω_max Δt < 2: Δt ≥ 2/ω_max is refused, or taken with force
    pk, s = setup
    sysm = s.system("P")
    lim = sysm.dt_stable
    for f in (1.0, 1.02):
        with pytest.raises(InputError, match="stable limit"):
            sysm.resolve_dt(f * lim)
        assert sysm.resolve_dt(f * lim, force=True) == f * lim
    assert sysm.resolve_dt(0.98 * lim) == 0.98 * lim


def test_lanczos_omega_max_is_the_largest_eigenvalue():
    # against the dense spectrum of M^{-1/2} K M^{-1/2} of a random SPD system (distinct eigenvalues)
    import scipy.sparse as sp

    rng = np.random.default_rng(5)
    n = 40
    A = sp.random(n, n, density=0.2, random_state=rng)
    K = (A @ A.T + sp.identity(n)).tocsr()
    m = rng.uniform(0.5, 2.0, n)
    s = 1 / np.sqrt(m)
    lam = np.linalg.eigvalsh(s[:, None] * K.toarray() * s[None, :])
    assert lam[-1] - lam[-2] > 1e-3 * lam[-1]
    assert waves.omega_max_lanczos(K, m) == pytest.approx(np.sqrt(lam[-1]), rel=1e-7)


@pytest.mark.parametrize("pol", ["P", "S"])
def test_the_wall_slices_move_with_the_drive(setup, pol):
    """The grains of the driven wall follow u(t) = A sin(ωt) along the drive: a slice holding
    only wall grains records exactly that displacement, and nothing across it."""
    from powderwaves.drive import sine_drive

    pk, s = setup
    r = waves.run_wave(s, pol, 1.0, amplitude=1e-6, t_end=3.0, n_records=7)
    wall = [k for k in range(s.n_slices) if s.smass[k] > 0 and np.all(s.left[s.slice_of == k])]
    assert wall
    u = np.array([sine_drive(t, 1e-6, 1.0) for t in r.time])
    along, across = (r.ux, r.uy) if pol == "P" else (r.uy, r.ux)
    for k in wall:
        np.testing.assert_allclose(along[:, k], u, rtol=1e-12, atol=1e-24)
        assert np.all(across[:, k] == 0) and np.all(r.theta[:, k] == 0)


def test_a_drive_of_negative_sign_gives_the_mirror_run(setup):
    # linear system: u → −u mirrors every displacement; the blow-up bound is |q| < 10⁴ |A|
    pk, s = setup
    a = waves.run_wave(s, "P", 1.0, amplitude=1e-6, t_end=3.0, n_records=5)
    b = waves.run_wave(s, "P", 1.0, amplitude=-1e-6, t_end=3.0, n_records=5)
    assert not a.extra["blew_up"] and not b.extra["blew_up"]
    assert len(b.time) == len(a.time) == 5
    np.testing.assert_allclose(b.ux, -a.ux, rtol=0, atol=1e-12 * np.max(np.abs(a.ux)))


def test_a_run_shorter_than_one_time_unit_is_allowed_and_one_of_zero_refused(setup):
    pk, s = setup
    r = waves.run_wave(s, "P", 1.0, t_end=0.5, n_records=3)
    assert r.time[-1] >= 0.5 - 1e-12 and len(r.time) >= 2
    with pytest.raises(InputError, match="t_end"):
        waves.run_wave(s, "P", 1.0, t_end=0.0)


def test_the_reported_step_time_is_part_of_the_call(setup):
    import time

    pk, s = setup
    t0 = time.perf_counter()
    r = waves.run_wave(s, "P", 1.0, t_end=2.0, n_records=3)
    elapsed = time.perf_counter() - t0
    assert 0 < r.extra["step_seconds"] <= elapsed
