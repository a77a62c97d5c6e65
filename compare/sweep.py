"""Sweeps (frequency × polarization × sample × pressure) as dask.distributed tasks.

:func:`run_items` maps a picklable top-level function over a list of picklable items and
returns the results in the order of the items:

* ``scheduler=None``: serial, in this process (the reference);
* ``scheduler="local"``: a :class:`dask.distributed.LocalCluster` on this machine, one
  worker process per ``threads_per_worker`` cores;
* ``scheduler="tcp://host:8786"`` (any other string): ``Client(address)``, an existing cluster.

**Threads.** Each worker runs one task at a time (one dask thread per worker) and that task
may use ``threads_per_worker`` numeric threads (Numba's prange, OpenMP/OpenBLAS/MKL), so
``n_workers × threads_per_worker`` = the cores and nothing is oversubscribed. On a
LocalCluster, NUMBA_NUM_THREADS, OMP_NUM_THREADS, OPENBLAS_NUM_THREADS and MKL_NUM_THREADS
are set in the worker's environment before it is spawned (``distributed.nanny.pre-spawn-environ``
and the Nanny's ``env=``), so Numba and the BLAS read them when they load. On an existing
cluster the environment is the one its workers were started with; every task then also caps
its threads at run time (``numba.set_num_threads``, ``threadpoolctl``), which can lower the
count but not raise it past what the worker loaded with. Start such workers with, e.g.::

    NUMBA_NUM_THREADS=2 OMP_NUM_THREADS=2 dask worker tcp://host:8786 --nworkers 8 --nthreads 1

**Lost workers.** When a worker dies its tasks are rerun on the others (the nanny restarts it):
the scheduler tolerates ``distributed.scheduler.allowed-failures`` deaths per task (3 by
default); a task that *raises* is retried ``retries`` times before the sweep fails. A task
may therefore run more than once: a ``fn`` that writes files must write them atomically
(:func:`powderwaves.files.atomic_path`) so that a killed attempt leaves no partial file.

**Results** are the objects ``fn`` returns, pickled back: identical (bitwise) to the serial
run's for a deterministic ``fn`` (Numba reductions that depend on the thread count aside).

**Command-line hook** (for ``python -m compare study``)::

    from compare import sweep
    sweep.add_arguments(parser)              # --scheduler ADDRESS|local, --workers N, --threads-per-worker T
    ...
    results = sweep.run_items(fn, items, **sweep.options(args))

``options(args)`` returns the three keys, None where an option is not given (``--workers N``
alone means ``--scheduler local``), so a scene's
value can fill them first: ``{**scene_sweep_options, **{k: v for k, v in sweep.options(args).items() if v is not None}}``.
The study's serial ``run_items(fn, items, desc=...)`` takes the same first arguments, so it becomes
``sweep.run_items(fn, items, desc=desc, **opts)``; its items (dicts with a ``"label"``, shown by
the bar) each write their own cache entry atomically, so an item rerun after a lost worker is safe.
"""
from __future__ import annotations

import contextlib
import os
import pickle
import time

from powderwaves.errors import InputError

THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
DEFAULT_RETRIES = 2


def cores() -> int:
    """CPU cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def thread_env(threads: int) -> dict[str, str]:
    """The environment that sizes Numba and the BLAS to ``threads`` threads."""
    return {k: str(int(threads)) for k in THREAD_VARS}


def _check_positive(name, v):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise InputError(f"{name} must be a positive integer, got {v!r}")
    return v


def _call(fn, item, threads):
    """Run ``fn(item)`` with the numeric threads capped at ``threads`` (None: as loaded)."""
    if threads is None:
        return fn(item)
    import numba
    from threadpoolctl import threadpool_limits

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    with threadpool_limits(limits=int(threads)):
        return fn(item)


def _bar(total, desc, progress):
    from powderwaves.progress import progress as make_bar

    return make_bar(total=total, desc=desc, disable=None if progress else True, unit="item")


def _label(item) -> str:
    """What the bar shows of an item: its "label" if it is a dict with one, else str(item)."""
    s = item.get("label", "") if isinstance(item, dict) else str(item)
    return s if len(s) <= 60 else s[:57] + "..."


def _serial(fn, items, threads, desc, progress):
    out = []
    with _bar(len(items), desc, progress) as bar:
        for it in items:
            bar.set_postfix_str(_label(it))
            out.append(_call(fn, it, threads))
            bar.update(1)
    return out


@contextlib.contextmanager
def _environ(env: dict[str, str]):
    """Set ``env`` in os.environ for the block (the spawned workers inherit it), then restore."""
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def local_cluster(workers: int | None = None, threads_per_worker: int | None = None):
    """A LocalCluster of ``workers`` processes (default cores // threads_per_worker), each with
    one task slot and ``threads_per_worker`` numeric threads (default 1), and its Client."""
    import dask
    from dask.distributed import Client, LocalCluster

    tpw = threads_per_worker or 1
    n = workers or max(1, cores() // tpw)
    env = thread_env(tpw)
    pre = dict(dask.config.get("distributed.nanny.pre-spawn-environ") or {})
    # The environment of this process is set too while the nannies are made and the workers
    # spawned (a variable already in os.environ overrides the dask config), and restored after;
    # a nanny that restarts a dead worker sets its pre-spawn values again before spawning it.
    with _environ(env), dask.config.set({"distributed.nanny.pre-spawn-environ": {**pre, **env}}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, env=env,
                               dashboard_address=":0")  # any free port: clusters side by side
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


@contextlib.contextmanager
def _client(scheduler, workers, threads_per_worker):
    if scheduler == "local":
        with local_cluster(workers, threads_per_worker) as c:
            yield c
        return
    from dask.distributed import Client

    try:
        client = Client(scheduler, timeout="30s")
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError(f"cannot reach the dask scheduler at {scheduler!r}: {e}") from None
    try:
        yield client
    finally:
        client.close()


def run_on_client(client, fn, items, threads_per_worker=None, retries: int = DEFAULT_RETRIES,
                  progress: bool = True, desc: str = "sweep") -> list:
    """Map ``fn`` over ``items`` on an open :class:`dask.distributed.Client`; results in item order."""
    from dask.distributed import as_completed

    futures = client.map(_call, [fn] * len(items), items, [threads_per_worker] * len(items),
                         pure=False, retries=retries)
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        with _bar(len(items), desc, progress) as bar:
            for f in as_completed(futures):
                bar.set_postfix_str("done: " + _label(items[index[f.key]]), refresh=False)
                bar.update(1)
        return client.gather(futures)
    finally:
        client.cancel(futures)


def run_items(fn, items, scheduler: str | None = None, workers: int | None = None,
              threads_per_worker: int | None = None, progress: bool = True, retries: int = DEFAULT_RETRIES,
              desc: str = "sweep") -> list:
    """``[fn(item) for item in items]``, serially (``scheduler=None``), on a LocalCluster
    (``"local"``) or on the cluster at the address ``scheduler``; see the module docstring.

    ``workers``: LocalCluster worker processes (default cores // threads_per_worker);
    ``threads_per_worker``: numeric threads per task (default 1 on a LocalCluster; serially,
    None leaves this process's threads as they are); ``retries``: reruns of a task that raises;
    ``progress``: a bar with counts and time left on a terminal (silent elsewhere)."""
    items = list(items)
    _check_positive("workers", workers)
    _check_positive("threads_per_worker", threads_per_worker)
    if scheduler is None:
        return _serial(fn, items, threads_per_worker, desc, progress)
    if not isinstance(scheduler, str) or not scheduler:
        raise InputError(f"scheduler must be 'local' or an address like tcp://host:8786, got {scheduler!r}")
    if workers is not None and scheduler != "local":
        raise InputError("--workers applies to a local cluster; an existing cluster has its own workers")
    try:
        pickle.dumps(fn)
    except Exception as e:  # noqa: BLE001 - any pickling failure means the same thing here
        raise InputError(f"the sweep function must be a top-level (picklable) function: {e}") from None
    if not items:
        return []
    tpw = threads_per_worker or (1 if scheduler == "local" else None)
    with _client(scheduler, workers, tpw) as client:
        return run_on_client(client, fn, items, tpw, retries=retries, progress=progress, desc=desc)


# ---- command-line hook ---------------------------------------------------------------
def add_arguments(parser) -> None:
    """Add --scheduler, --workers, --threads-per-worker to an argparse parser."""
    g = parser.add_argument_group("sweep")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS|local",
                   help="run the sweep on dask.distributed: 'local' (a LocalCluster here) or the address "
                        "of an existing scheduler (tcp://host:8786); default: serial")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster worker processes (default: cores // threads per worker)")
    g.add_argument("--threads-per-worker", type=int, default=None, metavar="T",
                   help="Numba/BLAS threads of each worker (default 1)")


def options(args) -> dict:
    """The keyword arguments of :func:`run_items` from parsed :func:`add_arguments` options."""
    scheduler = getattr(args, "scheduler", None)
    workers = getattr(args, "workers", None)
    if workers is not None and scheduler is None:
        scheduler = "local"  # --workers N alone asks for a local cluster of N workers
    return {"scheduler": scheduler, "workers": workers, "threads_per_worker": getattr(args, "threads_per_worker", None)}


def timed(fn, items, **kw) -> tuple[list, float]:
    """(results, wall seconds) of :func:`run_items`."""
    t = time.perf_counter()
    out = run_items(fn, items, **kw)
    return out, time.perf_counter() - t
