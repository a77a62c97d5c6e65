"""The engine's spatial order (dem.integrate.sort_grains): the grains renumbered in list-cell
order at a rebuild when their order has decayed give the same dynamics up to the permutation
(to round-off: the pair sums are taken in another order), the same bits for any number of
threads, and a packing file of the sorted state continues bitwise."""
import json
import os
import subprocess
import sys

import numpy as np

from dem import contact, integrate
from dem.gas import make_gas
from dem.io import read_packing, write_packing
from dem.params import AssemblyParams, ContactParams, SizeParams
from dem.state import Sim


def _gas(n=300, seed=4):
    cp = ContactParams(Kr=2e3, mu_r=0.05, D0=0.02)
    return make_gas(AssemblyParams(n=n, phi_gas=0.45, v0=0.05, seed=seed), SizeParams(), cp,
                    np.random.default_rng(seed))


def _sim(pk, sort):
    sim = Sim.from_packing(pk)
    sim.sort = sort
    sim.par[contact.CN] = 0.3
    sim.par[contact.CT] = 0.2
    sim.set_barostat(0.5, inertial_number=0.05)
    return sim


def _decay(sim):
    key, _ = integrate.order_keys(sim.pos, sim.L, sim.cell_size, float(sim.tilt[0]))
    return integrate.order_decay(key)


def test_sorted_run_is_the_unsorted_run_permuted():
    gas = _gas()
    a, b = _sim(gas, False), _sim(gas, True)
    assert _decay(a) > 0.3  # the gas comes in random order
    a.step(400)
    b.step(400)
    assert a.sorts == 0 and b.sorts >= 1 and b.rebuilds > 3
    assert np.array_equal(np.sort(b.ids), np.arange(len(b.ids))) and not np.array_equal(b.ids, a.ids)
    assert _decay(b) <= integrate.SORT_DECAY < _decay(a)
    assert np.count_nonzero(b.act) > 100 and np.abs(b.psi).max() > 0  # contacts with rolling history
    for name in ("pos", "vel", "omega", "theta", "radius", "mass", "inertia", "force", "torque"):
        x, y = getattr(a, name), b.in_grain_order(getattr(b, name))
        scale = np.abs(x).max()
        assert scale > 0, name
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-9 * scale, err_msg=name)
    np.testing.assert_allclose(b.L, a.L, rtol=1e-12)
    np.testing.assert_allclose(b.stress, a.stress, rtol=0, atol=1e-9 * np.abs(a.stress).max())
    # the contact history, pair by pair in grain ids (the rolling spring flips with the pair)
    ca, cb = a.contact_arrays(), b.contact_arrays()

    def table(c, ids):
        i, j = ids[c["i"]], ids[c["j"]]
        sw = i > j
        key = np.where(sw, j, i) * 10**6 + np.where(sw, i, j)
        o = np.argsort(key)
        return key[o], c["tangential_spring"][o], np.where(sw, -1.0, 1.0)[o] * c["rolling_spring"][o]

    ka, xa, pa = table(ca, a.ids)
    kb, xb, pb = table(cb, b.ids)
    assert np.array_equal(ka, kb)
    np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-9 * np.abs(xa).max())
    np.testing.assert_allclose(pb, pa, rtol=0, atol=1e-9 * np.abs(pa).max())


def test_sorted_state_file_continues_bitwise(tmp_path):
    gas = _gas(seed=5)
    sim = _sim(gas, True)
    sim.step(300)
    assert sim.sorts >= 1
    pk = sim.to_packing()
    write_packing(tmp_path / "s.h5", pk)
    back = read_packing(tmp_path / "s.h5")
    assert np.array_equal(back.grain_id, sim.ids)
    # the file keeps the engine's order: its contacts index its own grain rows
    d = back.position[back.cj] - back.position[back.ci]
    d -= np.round(d / back.lengths) * back.lengths
    np.testing.assert_allclose(back.radius[back.ci] + back.radius[back.cj] - np.hypot(d[:, 0], d[:, 1]),
                               back.overlap, atol=1e-12)
    res = _sim(back, True)
    res.set_barostat(0.5, inertial_number=0.05)
    sim.step(300)
    res.step(300)
    assert res.sorts + sim.sorts >= 1
    for name in ("pos", "vel", "omega", "theta", "ids", "act", "xi", "psi", "L", "stress"):
        assert np.array_equal(getattr(sim, name), getattr(res, name)), name


_CHILD = r"""
import hashlib, json, sys
import numpy as np, numba
sys.path.insert(0, {tests!r})
from test_order import _gas, _sim
out = {{}}
for threads, serial in ((1, True), (2, False)):
    numba.set_num_threads(threads)
    sim = _sim(_gas(n=1200, seed=6), None)
    sim.serial = serial
    sim.step(300)
    h = [sim.sorts, sim.rebuilds, int(sim.nstripes)]
    for name in ("pos", "vel", "omega", "ids", "xi", "psi", "stress"):
        h.append(hashlib.sha256(np.ascontiguousarray(getattr(sim, name)).tobytes()).hexdigest())
    out[threads] = h
print(json.dumps(out))
"""


def test_sorting_is_bitwise_the_same_on_one_and_two_threads():
    """1200 grains (sorted by default, the parallel kernel on two threads), in a subprocess with
    two numba threads whatever the machine."""
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    r = subprocess.run([sys.executable, "-c", _CHILD.format(tests=here)], capture_output=True, text=True, env=env,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    one, two = out["1"], out["2"]
    assert one[0] >= 1 and one[2] >= 6
    assert one == two
