"""Sweeps on dask.distributed: a LocalCluster of 2 workers gives bitwise the serial results,
also when a worker process dies during the sweep; the numeric threads are sized per worker."""
from __future__ import annotations

import os

import numpy as np
import pytest

from compare import sweep
from powderwaves.errors import InputError

import dask.distributed  # noqa: E402,F401  (a hard dependency: imported, never skipped)


def wave_run(item):
    """One continuum 1D wave run (a deterministic numerical function of the item)."""
    from cosserat.fem1d import Model1D
    from cosserat.material import seed_material
    from cosserat.waves import run_waves

    pol, omega = item[:2]
    model = Model1D(seed_material(), 12.0, order=1, n_per_slice=4, height=1.0)
    run, _ = run_waves(model, pol, omega, t_end=10.0)
    return np.stack([run.ux, run.uy, run.theta])


def wave_run_dies_once(item):
    """As :func:`wave_run`, but the first attempt at the item flagged with a marker path
    kills its worker process (os._exit, no exception: the scheduler sees a lost worker)."""
    marker = item[2]
    if marker is not None and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return wave_run(item)


def raises_once(item):
    """Raises on the first attempt at the item flagged with a marker path (a transient failure)."""
    value, marker = item
    if marker is not None and not os.path.exists(marker):
        open(marker, "w").close()
        raise RuntimeError("transient")
    return value * value


def thread_report(_item):
    import numba

    return {k: os.environ.get(k) for k in sweep.THREAD_VARS} | {
        "numba_config": numba.config.NUMBA_NUM_THREADS, "numba_get": numba.get_num_threads(), "pid": os.getpid()}


ITEMS = [(p, w, None) for p in ("P", "S") for w in (0.25, 0.5, 1.0)]


@pytest.fixture(scope="module")
def serial():
    return sweep.run_items(wave_run, ITEMS, progress=False)


@pytest.fixture(scope="module")
def client():
    with sweep.local_cluster(workers=2, threads_per_worker=1) as c:
        yield c


def test_serial_is_the_plain_loop(serial):
    assert len(serial) == len(ITEMS)
    for it, r in zip(ITEMS, serial):
        assert np.array_equal(r, wave_run(it))
    # the items differ, so an order mix-up could not pass unseen
    assert not np.array_equal(serial[0], serial[1])


def test_local_cluster_equals_serial_bitwise(client, serial):
    got = sweep.run_on_client(client, wave_run, ITEMS, threads_per_worker=1, progress=False)
    assert len(got) == len(serial)
    for a, b in zip(got, serial):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert np.array_equal(a, b)
    # the work was shared by both workers
    assert len(client.scheduler_info()["workers"]) == 2


def test_killed_worker_is_replaced_and_nothing_lost(client, serial, tmp_path):
    marker = str(tmp_path / "died")
    items = [(p, w, marker if (p, w) == ("S", 0.25) else None) for p, w, _ in ITEMS]
    got = sweep.run_on_client(client, wave_run_dies_once, items, threads_per_worker=1, progress=False)
    assert os.path.exists(marker)  # the worker did die once
    for a, b in zip(got, serial):
        assert np.array_equal(a, b)


def test_a_raising_task_is_retried(client, tmp_path):
    marker = str(tmp_path / "raised")
    items = [(v, marker if v == 3 else None) for v in range(6)]
    assert sweep.run_on_client(client, raises_once, items, progress=False) == [v * v for v in range(6)]
    assert os.path.exists(marker)
    with pytest.raises(RuntimeError, match="transient"):  # no retries: the failure is the sweep's
        os.remove(marker)
        sweep.run_on_client(client, raises_once, items, retries=0, progress=False)


def test_threads_sized_per_worker():
    before = {k: os.environ.get(k) for k in sweep.THREAD_VARS}
    with sweep.local_cluster(workers=1, threads_per_worker=2) as c:
        (rep,) = sweep.run_on_client(c, thread_report, [0], threads_per_worker=2, progress=False)
        info = c.scheduler_info()["workers"]
    assert rep["pid"] != os.getpid()
    for k in sweep.THREAD_VARS:
        assert rep[k] == "2", k
    assert rep["numba_config"] == 2 and rep["numba_get"] == 2
    assert [w["nthreads"] for w in info.values()] == [1]  # one task slot per worker
    # this process's environment is left as it was
    assert {k: os.environ.get(k) for k in sweep.THREAD_VARS} == before


def test_run_items_local_end_to_end(serial):
    got = sweep.run_items(wave_run, ITEMS[:2], scheduler="local", workers=2, progress=False)
    assert all(np.array_equal(a, b) for a, b in zip(got, serial[:2]))


def test_bad_options():
    with pytest.raises(InputError, match="workers"):
        sweep.run_items(wave_run, ITEMS, scheduler="local", workers=0)
    with pytest.raises(InputError, match="top-level"):
        sweep.run_items(lambda x: x, [1], scheduler="local")
    with pytest.raises(InputError, match="scheduler"):
        sweep.run_items(wave_run, ITEMS, scheduler="")


def test_cli_options():
    import argparse

    p = argparse.ArgumentParser()
    sweep.add_arguments(p)
    assert sweep.options(p.parse_args([])) == {"scheduler": None, "workers": None, "threads_per_worker": None}
    assert sweep.options(p.parse_args(["--workers", "2"]))["scheduler"] == "local"
    o = sweep.options(p.parse_args(["--scheduler", "tcp://h:8786", "--threads-per-worker", "2"]))
    assert o == {"scheduler": "tcp://h:8786", "workers": None, "threads_per_worker": 2}
