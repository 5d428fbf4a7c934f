"""Running a sweep: batches of points on a ``concurrent.futures`` executor, parts as they finish.

Executors (:func:`executor`):

* ``workers=0``: this process, serially (what tests compare against);
* default: a local :class:`~concurrent.futures.ProcessPoolExecutor`, one
  worker per core, started with the ``spawn`` context and
  ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1`` in their
  environment, so BLAS reads it before numpy loads (OpenBLAS's thread pool
  made the solver's small LAPACK calls 10-100x slower on a loaded machine);
  each worker loads the C libraries once, in its initializer;
* ``scheduler="tcp://HOST:PORT"``: a running Dask cluster, through the
  ``concurrent.futures`` interface of ``distributed.Client.get_executor``;
  ``dask_local=True``: a ``distributed.LocalCluster`` of ``workers``
  single-threaded worker processes, with :data:`LOCAL_DASK_CONFIG`.  Dask's
  nannies start their workers with the same one-thread BLAS environment
  (``distributed.nanny.pre-spawn-environ``).  Every worker loads the C
  libraries before the first task (``Client.run``), building them from the
  shipped source if its file system has no cache, and raises glibc's
  allocation thresholds (:func:`_tune_malloc`); one that joins later does both
  on its first task.

Points go out in batches of at least about half a second of work (a task
costs about a millisecond on Dask), and each finished batch becomes one
Parquet part in the parent (:class:`~.store.Store`).
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import itertools
import logging
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from .point import columns, run_point
from .spec import SweepSpec
from .store import FORMAT, Store, generated_digest

__all__ = ["run", "manifest", "batches", "DEFAULT_BATCH", "BLAS_ENV", "IN_FLIGHT"]

log = logging.getLogger("sasaki")

#: points per task when the spec gives none: with the paper's two nominals a point
#: takes 7.5 ms on session 10's machine and 25 ms on session 9's, so 64 points are
#: 0.5-1.6 s of work (16, at 0.12 s a task there, gave pool / one worker 1.85-1.87
#: and Dask / pool 0.955-0.968; 64 gave 1.95-1.97 and 0.969-0.978, bench_sweep)
DEFAULT_BATCH = 64
#: tasks submitted per worker and not yet stored: the queue that keeps each busy, while
#: the points of the rest of the sweep are not made yet
IN_FLIGHT = 4
#: the environment every worker process starts with
BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: seconds between two progress lines when stderr is not a terminal
LOG_EVERY = 60.0
#: the Dask configuration of a local cluster (``dask_local=True``): no statistical
#: profiler (a thread that takes the GIL every 10 ms to sample the task's stack),
#: and the event loops' periodic checks at 1-5 s, not 20-500 ms.  On 2 cores with
#: both busy, the defaults cost ~6 % of the throughput (session 9: Dask / pool
#: 0.90 -> 0.96, medians of 5 rounds); there is no dashboard to show the profiles.
LOCAL_DASK_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


def manifest(spec: SweepSpec) -> dict:
    """The store manifest of ``spec`` (:mod:`sasaki.sweep.store`)."""
    import sasaki

    return {
        "format": FORMAT,
        "fingerprint": spec.fingerprint,
        "spec": spec.doc,
        "sasaki": sasaki.__version__,
        "generated": generated_digest(),
        # solve_bvp's defaults (the sweep does not change them) and the point budget;
        # the CF4 step is the scenario's T / ((samples - 1) steps_per_sample)
        "tolerances": {"bvp_tol": 1e-10, "bvp_step_tol": 1e-12, "time_limit": spec.time_limit},
        "points": len(spec.points),
    }


def axis_types(spec: SweepSpec) -> dict[str, str]:
    """Axis -> ``"float"`` if every value is a number, else ``"str"`` (JSON)."""
    return spec.axis_types()


def batches(ids: Iterable[int], size: int) -> Iterator[list[int]]:
    """``ids`` in consecutive chunks of ``size``, taken as they are needed."""
    it = iter(ids)
    while chunk := list(itertools.islice(it, size)):
        yield chunk


# ----------------------------------------------------------------- worker side
_READY: dict[str, Any] = {}


def _worker_ready(spec: SweepSpec, backend: str) -> str:
    """Resolve the backend and load every system the sweep uses, once per process."""
    key = f"{spec.fingerprint} {backend}"
    if key not in _READY:
        from ..backends import resolve_backend
        from ..bvp.problems import get_problem
        from ..dynamics import load_system
        from ..layouts import PLANT_OF
        from ..scenario import NOMINALS
        from ..tracking import tracking_system

        b = resolve_backend(backend)
        for n in spec.nominals:
            load_system(get_problem(NOMINALS[n][0]).system, b)
            load_system(tracking_system(spec.base, n), b)
            if _axes_model_error(spec):  # a point's axes may add a plant model
                load_system(PLANT_OF[NOMINALS[n][1]], b)
        _READY[key] = b
    return _READY[key]


def _axes_model_error(spec: SweepSpec) -> bool:
    """Whether an axis gives the plant a model of its own (so the variant is needed)."""
    return any(a.startswith(("plant", "disturbance")) for a in spec.axes)


#: glibc ``mallopt`` parameters and the values a worker sets (:func:`_tune_malloc`)
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MALLOC_THRESHOLDS = {M_TRIM_THRESHOLD: 64 << 20, M_MMAP_THRESHOLD: 32 << 20}
_MALLOC_TUNED: bool | None = None


def _tune_malloc() -> bool:
    """Raise glibc's trim and mmap thresholds in this worker process, once; ``False``
    where the C library is not glibc (nothing to tune).

    Why: a Dask worker runs its tasks in a thread, so their memory comes from a
    thread arena, and Dask starts workers with ``MALLOC_TRIM_THRESHOLD_=65536``,
    which also fixes the mmap threshold at 128 KiB.  A point's arrays (a
    tracking run's states are ~0.7 MB) were then mapped and unmapped, or
    trimmed off the arena, on every call: 1,450 page faults a point against 2
    in a pool worker, and 10-40 % more CPU time a point (session 9).  These
    values are glibc's own dynamic ceilings; a sweep worker's memory is small.
    """
    global _MALLOC_TUNED
    if _MALLOC_TUNED is None:
        import ctypes

        try:
            mallopt = ctypes.CDLL("libc.so.6").mallopt
        except (OSError, AttributeError):
            _MALLOC_TUNED = False
        else:
            _MALLOC_TUNED = all(mallopt(k, v) == 1 for k, v in MALLOC_THRESHOLDS.items())
    return _MALLOC_TUNED


def _in_dask_worker() -> bool:
    """Whether this is a task of a Dask worker (never imports ``distributed``)."""
    mod = sys.modules.get("distributed")
    if mod is None:
        return False
    try:
        mod.get_worker()
    except ValueError:
        return False
    return True


def _init_worker(spec: SweepSpec, backend: str) -> None:
    _tune_malloc()
    _worker_ready(spec, backend)


def run_batch(spec: SweepSpec, items: list[tuple[int, dict]], backend: str = "auto") -> list[dict]:
    """The rows of the points ``items`` (``(id, axes)`` pairs; the task each worker runs)."""
    if _in_dask_worker():
        _tune_malloc()  # a Dask worker that joined after the start (see _tune_malloc)
    b = _worker_ready(spec, backend)
    return [run_point(spec, i, b, p) for i, p in items]


# ----------------------------------------------------------------- driver side
@contextlib.contextmanager
def _blas_env() -> Iterator[None]:
    """:data:`BLAS_ENV` in ``os.environ`` while workers start (they inherit it)."""
    old = {k: os.environ.get(k) for k in BLAS_ENV}
    os.environ.update(BLAS_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class _Serial(cf.Executor):
    """This process, one task at a time (``workers=0``)."""

    def submit(self, fn, /, *args, **kwargs):
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: B036 - delivered through result()
            fut.set_exception(e)
        return fut


@contextlib.contextmanager
def executor(spec: SweepSpec, backend: str, workers: int | None, scheduler: str | None,
             dask_local: bool) -> Iterator[tuple[cf.Executor, int]]:
    """The executor of a run and its number of workers (see the module doc)."""
    if scheduler or dask_local:
        with _dask(scheduler, workers, spec, backend) as pair:
            yield pair
        return
    if workers == 0:
        yield _Serial(), 1
        return
    n = workers or os.cpu_count() or 1
    with _blas_env():
        pool = cf.ProcessPoolExecutor(n, mp_context=mp.get_context("spawn"),
                                      initializer=_init_worker, initargs=(spec, backend))
        # start them all now, while the environment is set
        list(pool.map(_noop, range(n)))
    try:
        yield pool, n
    finally:
        pool.shutdown(cancel_futures=True)


def _noop(_: int) -> None:
    return None


@contextlib.contextmanager
def _dask(scheduler: str | None, workers: int | None, spec: SweepSpec,
          backend: str) -> Iterator[tuple[cf.Executor, int]]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ImportError("Dask needs the extra: pip install 'sasaki[sweep]'") from None
    cluster = None
    if scheduler is None:
        import dask

        with _blas_env(), dask.config.set(LOCAL_DASK_CONFIG):
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
    client = Client(scheduler or cluster)
    try:
        n = max(1, sum(w.get("nthreads", 1)
                       for w in client.scheduler_info()["workers"].values()))
        # every worker loads (or builds) the C libraries now, as the pool's
        # initializer does, not inside its first task; a worker that joins
        # later loads them on its first task (run_batch)
        client.run(_init_worker, dataclasses.replace(spec, points=[]), backend)
        yield client.get_executor(), n
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


class _Progress:
    """tqdm on a terminal; otherwise one ``sasaki`` log line every :data:`LOG_EVERY` s."""

    def __init__(self, total: int, done: int, bar: bool | None):
        self.total, self.done, self.failed = total, done, 0
        self.t0, self.start, self.last = time.monotonic(), done, time.monotonic()
        self.bar = None
        if bar if bar is not None else sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="pt", dynamic_ncols=True)

    def update(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.failed += sum(r["status"] != "ok" for r in rows)
        if self.bar is not None:
            self.bar.update(len(rows))
            self.bar.set_postfix(failed=self.failed)
        elif time.monotonic() - self.last >= LOG_EVERY:
            self.last = time.monotonic()
            log.info("%s", self.line())

    def line(self) -> str:
        dt = time.monotonic() - self.t0
        rate = (self.done - self.start) / dt if dt > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        return (f"sweep: {self.done}/{self.total} points, {rate:.3g} points/s, "
                f"ETA {eta:.0f} s, {self.failed} failed")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(spec: SweepSpec, out: str | Path, *, workers: int | None = None,
        scheduler: str | None = None, dask_local: bool = False, force: bool = False,
        backend: str = "auto", progress: bool | None = None) -> dict:
    """Run the points of ``spec`` that ``out`` does not hold yet, and store them.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        The store (:mod:`sasaki.sweep.store`); created, resumed (damaged parts
        set aside and recomputed), or refused if another process writes it or
        it holds another sweep (unless ``force``).
    workers : int, optional
        Local processes (default: the cores); 0 runs serially here.
    scheduler : str, optional
        A Dask scheduler address (``tcp://HOST:PORT``).
    dask_local : bool
        Run on a ``distributed.LocalCluster`` of ``workers`` processes.
    progress : bool, optional
        Force the tqdm bar on or off (default: on when stderr is a terminal).

    Returns
    -------
    dict
        ``points``, ``computed``, ``failed``, ``seconds`` (the whole call),
        ``running_seconds`` (from the first task's submission to the last
        result, with the workers started and their libraries loaded: the
        executors' throughput), ``workers``.
    """
    cols = columns(spec.axes, spec.nominals)
    t0 = time.perf_counter()
    stats = {"points": len(spec.points), "computed": 0, "failed": 0, "workers": 0,
             "running_seconds": 0.0}
    # the store's lock is held to the end: a second writer is refused, not interleaved
    with Store(out, manifest(spec), cols, axis_types(spec), force=force) as store:
        done = store.done()
        # the ids still to run, in order, never listed (a sweep may have 10^8 points)
        todo = (i for i in range(len(spec.points)) if i not in done)
        left = len(spec.points) - len(done)
        if left:
            with executor(spec, backend, workers, scheduler, dask_local) as (ex, n):
                stats["workers"] = n
                _drive(ex, n, spec, backend, (todo, left), store, stats, progress)
    stats["seconds"] = time.perf_counter() - t0
    return stats


def _drive(ex: cf.Executor, n: int, spec: SweepSpec, backend: str,
           todo: tuple[Iterator[int], int], store: Store, stats: dict, bar: bool | None) -> None:
    """Submit the batches of ``todo`` (the ids and their number), at most
    :data:`IN_FLIGHT` tasks a worker at a time, store each as it finishes, show progress."""
    ids_left, left = todo
    # enough tasks to keep every worker busy to the end, none under DEFAULT_BATCH points
    # unless the sweep is small
    size = spec.batch or max(1, min(DEFAULT_BATCH, math.ceil(left / (2 * n))))
    progress = _Progress(len(spec.points), len(spec.points) - left, bar)
    t0 = time.perf_counter()
    try:
        # a task carries its own points only, not the sweep's (pickled once per task)
        light = dataclasses.replace(spec, points=[])
        for fut in _submitted(ex, n, light, spec, batches(ids_left, size), backend):
            rows = fut.result()
            store.write(rows)
            stats["computed"] += len(rows)
            stats["failed"] += sum(r["status"] != "ok" for r in rows)
            progress.update(rows)
        stats["running_seconds"] = time.perf_counter() - t0
    finally:
        progress.close()
        log.info("%s", progress.line())


def _submitted(ex: cf.Executor, n: int, light: SweepSpec, spec: SweepSpec,
               chunks: Iterator[list[int]], backend: str) -> Iterator[cf.Future]:
    """The tasks of ``chunks`` as they finish, each batch's points made when it is
    submitted, with at most ``IN_FLIGHT * n`` tasks submitted and not yet yielded."""
    pending: set[cf.Future] = set()
    for ids in chunks:
        pending.add(ex.submit(run_batch, light, spec.points.items(ids), backend))
        if len(pending) >= IN_FLIGHT * n:
            finished, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            yield from finished
    yield from cf.as_completed(pending)
