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
  allocation thresholds (:func:`.worker._tune_malloc`); one that joins later does both
  on its first task.

Local workers are at most the cores (:func:`cores`) unless ``oversubscribe``.
A pool worker ignores SIGINT and ends with its parent (``prctl(PR_SET_PDEATHSIG)``
on Linux, else a thread watching ``os.getppid()``), so a sweep killed by any
signal leaves no process behind; a local cluster's workers do the same
through Dask's own parent pipe and :func:`.worker.dask_setup`.  A Dask run says at once
when it waits for workers and fails after ``wait_workers`` s without one
(:class:`ClusterError`, as when its scheduler goes away); the parts stored
stay, and a rerun resumes.

Points go out in batches of at least about half a second of work (a task
costs about a millisecond on Dask), and each finished batch becomes one
Parquet part in the parent (:class:`~.store.Store`).  A batch whose worker
dies (a memory limit, a crash, ``kill -9``) is run again point by point, on a
new pool if the pool broke; a point whose worker dies while it runs alone is
stored as a failed row, ``error = "worker died: ..."`` (:func:`_drive`).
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
import re
import signal
import sys
import time
import warnings
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from ..errors import SasakiError
from .point import columns, failed_row, one_line
from .spec import SweepSpec
from .store import FORMAT, Store, generated_digest
from .worker import (  # noqa: F401 - the tests and benchmarks read the thresholds here
    _MUTED,
    M_MMAP_THRESHOLD,
    M_TRIM_THRESHOLD,
    MALLOC_THRESHOLDS,
    _cluster_loggers,
    _in_dask_worker,
    _init_pool_worker,
    _init_worker,
    _tune_malloc,
    run_batch,
)

__all__ = ["run", "manifest", "batches", "check_options", "cores", "ClusterError",
           "DEFAULT_BATCH", "BLAS_ENV", "WAIT_WORKERS", "IN_FLIGHT"]

#: the sweep's own lines (progress, warnings); the solver's are on "sasaki.bvp"
log = logging.getLogger("sasaki.sweep")

#: points per task when the spec gives none: with the paper's two nominals a point
#: takes 7.5 ms on an AMD EPYC (2 cores) and 25 ms on a slower machine, so 64 points are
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
#: both busy, the defaults cost ~6 % of the throughput (Dask / pool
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

    from ..bvp.problems import get_problem
    from ..scenario import NOMINALS

    step_tol = {n: get_problem(NOMINALS[n][0], spec.group).step_tol for n in spec.nominals}
    if spec.bound:  # the bound's own (a spec without it keeps its manifest)
        step_tol["bound"] = get_problem("min_command", spec.group).step_tol
    return {
        "format": FORMAT,
        "fingerprint": spec.fingerprint,
        "spec": spec.doc,
        "sasaki": sasaki.__version__,
        "generated": generated_digest(),
        # solve_bvp's defaults (the sweep does not change them: the step test is each
        # nominal's problem's own) and the point budget; the CF4 step is the
        # scenario's T / ((samples - 1) steps_per_sample)
        "tolerances": {"bvp_tol": 1e-10,
                       "bvp_step_tol": step_tol,
                       "time_limit": spec.time_limit},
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


# ----------------------------------------------------------------- options
#: seconds a Dask run waits for a worker (at the start, or after every worker left)
WAIT_WORKERS = 60.0
#: a Dask scheduler's address: an optional protocol, a host, a port
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[\w.-]+):(\d{1,5})")


class ClusterError(SasakiError, RuntimeError):
    """The workers of a run became unavailable: no Dask worker joined in time, or the
    scheduler could not be reached or went away.  The parts stored so far are kept;
    the message says how to resume."""


def cores() -> int:
    """The cores this process may run on (its affinity mask, else ``os.cpu_count()``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def check_options(workers: int | None = None, scheduler: str | None = None,
                  wait_workers: float = WAIT_WORKERS, *, flags: bool = False) -> None:
    """Raise ``ValueError`` (one line, naming the value) for a bad option of :func:`run`;
    ``flags``: name them as the command line's ``--workers``, ``--scheduler``,
    ``--wait-workers``."""
    from ..validation import integer, positive

    dash = "--" if flags else ""
    if workers is not None:
        integer(workers, f"{dash}workers", 0)
    positive(wait_workers, "--wait-workers" if flags else "wait_workers")
    if scheduler is not None:
        m = _ADDRESS.fullmatch(scheduler) if isinstance(scheduler, str) else None
        if m is None or not 0 < int(m.group(1)) < 65536:
            raise ValueError(f"{dash}scheduler must be a Dask scheduler address "
                             f"tcp://HOST:PORT, got {scheduler!r}")


def _worker_count(workers: int | None, oversubscribe: bool) -> int:
    """Local worker processes: ``workers``, at most the cores unless ``oversubscribe``."""
    c = cores()
    if workers is None:
        return c
    if workers > c and not oversubscribe:
        log.warning("sweep: %d workers asked for on %d cores: starting %d "
                    "(--oversubscribe, or oversubscribe=True, starts them all)", workers, c, c)
        return c
    return workers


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


class _Runner:
    """What :func:`_drive` asks of an executor besides ``submit``."""

    #: whether a worker's death is reported for the task that caused it (Dask's
    #: KilledWorker, after its retries); a pool's break fails every task in flight
    names_culprit = False
    #: `` at ADDRESS`` of a cluster, for messages
    where = ""

    def window(self, n: int) -> float:
        """Tasks in flight at most, with ``n`` workers: each busy and one more queued,
        so that a broken pool takes down at most that many."""
        return 2 * n

    def died(self, e: BaseException) -> bool:
        """Whether ``e``, a task's exception, says its worker died."""
        return False

    def describe(self, e: BaseException) -> str:
        """``e``, a task's exception that says its worker died, in one line."""
        return one_line(e)

    def recover(self) -> None:
        """Make the executor usable again after a worker died."""

    def check(self) -> None:
        """Raise :class:`ClusterError` if the workers are gone (called while waiting)."""


class _Serial(cf.Executor, _Runner):
    """This process, one task at a time (``workers=0``)."""

    def window(self, n: int) -> float:
        return 1  # a task runs as it is submitted: store each before the next

    def submit(self, fn, /, *args, **kwargs):
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: B036 - delivered through result()
            fut.set_exception(e)
        return fut


class _Pool(_Runner):
    """A spawn process pool of ``n`` workers, started again when one dies (a broken pool)."""

    def __init__(self, spec: SweepSpec, backend: str, n: int):
        self.n, self._args = n, (spec, backend)
        self.renewed = 0
        self.pool = self._start()

    def _start(self) -> cf.ProcessPoolExecutor:
        with _blas_env():
            pool = cf.ProcessPoolExecutor(self.n, mp_context=mp.get_context("spawn"),
                                          initializer=_init_pool_worker,
                                          initargs=(*self._args, os.getpid()))
            # start them all now, while the environment is set
            list(pool.map(_noop, range(self.n)))
        return pool

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        try:
            return self.pool.submit(fn, *args, **kwargs)
        except BrokenProcessPool as e:  # broke since the last wait: fails as those in flight
            fut: cf.Future = cf.Future()
            fut.set_exception(e)
            return fut

    def died(self, e: BaseException) -> bool:
        return isinstance(e, BrokenProcessPool)

    def _processes(self) -> list:
        # the pool's own process table (Python 3.14 has terminate_workers())
        return list((getattr(self.pool, "_processes", None) or {}).values())

    def describe(self, e: BaseException) -> str:
        # the signal that ended a worker (SIGKILL: the OOM killer, most often); the
        # pool ends the others of a broken pool with SIGTERM
        from multiprocessing.connection import wait

        names = set()
        for p in self._processes():
            with contextlib.suppress(ValueError):
                # ended (its sentinel is ready) but perhaps not reaped yet: its exit code
                if wait([p.sentinel], timeout=0):
                    p.join(timeout=5)
                if p.exitcode is not None and p.exitcode < 0 and -p.exitcode != signal.SIGTERM:
                    names.add(signal.Signals(-p.exitcode).name)
        return one_line(e) + (f" (a worker ended by {', '.join(sorted(names))})" if names else "")

    def recover(self) -> None:
        try:
            self.pool.submit(_noop, 0)
        except BrokenProcessPool:  # the first of its failed tasks: a new pool
            self.close(abort=True)
            self.pool = self._start()
            self.renewed += 1

    def close(self, abort: bool) -> None:
        """Shut the pool down; ``abort``: kill its workers first (their batches are lost)."""
        if abort:
            for p in self._processes():
                with contextlib.suppress(OSError, ValueError):
                    p.kill()
        self.pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def executor(spec: SweepSpec, backend: str, workers: int | None, scheduler: str | None,
             dask_local: bool, *, oversubscribe: bool = False,
             wait_workers: float = WAIT_WORKERS) -> Iterator[tuple[Any, int]]:
    """The executor of a run (``submit`` and :class:`_Runner`) and its number of
    workers (see the module doc)."""
    if scheduler or dask_local:
        # a local cluster of 0 workers has the cores' (it is not a serial run)
        local = _worker_count(workers or None, oversubscribe) if not scheduler else 0
        with _dask(scheduler, local, spec, backend, wait_workers) as runner:
            yield runner, runner.n
        return
    if workers == 0:
        yield _Serial(), 1
        return
    pool = _Pool(spec, backend, _worker_count(workers, oversubscribe))
    try:
        yield pool, pool.n
    except BaseException:
        pool.close(abort=True)  # an interrupted or failed run: no batch is waited for
        raise
    pool.close(abort=False)


def _noop(_: int) -> None:
    return None


@contextlib.contextmanager
def _mute_cluster_logs() -> Iterator[None]:
    loggers = _cluster_loggers()
    old = [g.level for g in loggers]
    for g in loggers:
        g.setLevel(_MUTED)
    try:
        yield
    finally:
        for g, level in zip(loggers, old):
            g.setLevel(level)


class _Dask(_Runner):
    """A ``distributed.Client``'s executor, watched for its workers and its scheduler."""

    names_culprit = True

    def __init__(self, client: Any, address: str, wait: float):
        from distributed.scheduler import KilledWorker

        self.client, self.address, self.wait = client, address, wait
        self.where = f" at {address}"
        self.ex = client.get_executor()
        self._killed = KilledWorker
        self._since: float | None = None
        self.n = 0

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        return self.ex.submit(fn, *args, **kwargs)

    def window(self, n: int) -> float:
        # no limit of its own (a death fails only its own task, KilledWorker); _drive
        # still keeps at most IN_FLIGHT tasks a worker, so the points are made as needed
        return math.inf

    def died(self, e: BaseException) -> bool:
        return isinstance(e, self._killed)

    def threads(self) -> int:
        """Worker threads in the cluster now (0: no worker)."""
        self._alive()
        workers = self.client.scheduler_info()["workers"].values()
        return sum(w.get("nthreads", 1) for w in workers)

    def _alive(self) -> None:
        if self.client.status != "running":
            raise ClusterError(f"lost the Dask scheduler at {self.address}")

    def _none(self) -> str:
        return (f"no Dask worker at {self.address} for {self.wait:g} s; start some "
                f"(dask worker {self.address}) or wait longer (--wait-workers SECONDS)")

    def wait_for_workers(self) -> None:
        """Return once a worker is there; say so at once if there is none yet."""
        if self.threads():
            return
        log.warning("sweep: waiting for Dask workers at %s (%g s at most)", self.address,
                    self.wait)
        try:
            self.client.wait_for_workers(1, timeout=self.wait)
        except TimeoutError:
            raise ClusterError(self._none()) from None

    def check(self) -> None:
        if self.threads():
            self._since = None
            return
        now = time.monotonic()
        if self._since is None:
            self._since = now
            log.warning("sweep: every Dask worker left; waiting for workers at %s (%g s at most)",
                        self.address, self.wait)
        elif now - self._since > self.wait:
            raise ClusterError(self._none())


#: the module a local cluster's workers preload (:func:`sasaki.sweep.worker.dask_setup`)
_WORKER = "sasaki.sweep.worker"


@contextlib.contextmanager
def _local_cluster(n: int) -> Iterator[Any]:
    """A ``distributed.LocalCluster`` of ``n`` one-thread worker processes."""
    import dask
    from distributed import LocalCluster

    # a port in use and the like: the cluster takes another, a warning would only alarm
    with _blas_env(), dask.config.set(LOCAL_DASK_CONFIG), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, preload=[_WORKER])
    try:
        yield cluster
    finally:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cluster.close()


@contextlib.contextmanager
def _dask(scheduler: str | None, workers: int, spec: SweepSpec, backend: str,
          wait: float) -> Iterator[_Dask]:
    try:
        from distributed import Client
    except ImportError:
        raise ImportError("Dask needs the extra: pip install 'sasaki[sweep]'") from None
    with _mute_cluster_logs(), contextlib.ExitStack() as stack:
        address = scheduler or stack.enter_context(_local_cluster(workers)).scheduler_address
        try:
            client = Client(address)
        except (OSError, TimeoutError) as e:
            raise ClusterError(f"cannot reach the Dask scheduler at {address} ({e})") from None
        stack.callback(_close_client, client)
        runner = _Dask(client, address, wait)
        runner.wait_for_workers()
        runner.n = max(1, runner.threads())
        # every worker loads (or builds) the C libraries now, as the pool's
        # initializer does, not inside its first task; a worker that joins
        # later loads them on its first task (run_batch)
        # (the spec without its points: an empty list stands in for them)
        client.run(_init_worker, dataclasses.replace(spec, points=[]),  # type: ignore[arg-type]
                   backend)
        yield runner


def _close_client(client: Any) -> None:
    # a client whose scheduler is gone raises or waits on close: its run is over anyway
    with contextlib.suppress(Exception):
        client.close(timeout=5)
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
        backend: str = "auto", progress: bool | None = None, oversubscribe: bool = False,
        wait_workers: float = WAIT_WORKERS) -> dict:
    """Run the points of ``spec`` that ``out`` does not hold yet, and store them.

    A point whose worker dies (a memory limit, a crash, ``kill -9``) is run
    again alone; if its worker dies then too, its row is a failure
    (``error = "worker died: ..."``) and the sweep goes on (see :func:`_drive`).

    Parameters
    ----------
    spec : SweepSpec
    out : path
        The store (:mod:`sasaki.sweep.store`); created, resumed (damaged parts
        set aside and recomputed), or refused if another process writes it or
        it holds another sweep (unless ``force``).
    workers : int, optional
        Local processes (default: the cores, at most the cores unless
        ``oversubscribe``); 0 runs serially here.
    scheduler : str, optional
        A Dask scheduler address (``tcp://HOST:PORT``).
    dask_local : bool
        Run on a ``distributed.LocalCluster`` of ``workers`` processes (0: the cores).
    progress : bool, optional
        Force the tqdm bar on or off (default: on when stderr is a terminal).
    oversubscribe : bool
        Start ``workers`` processes even when they are more than the cores.
    wait_workers : float
        Seconds a Dask run waits for a worker, at the start or after every
        worker left, before it fails (:class:`ClusterError`).

    Returns
    -------
    dict
        ``points``, ``computed``, ``failed``, ``seconds`` (the whole call),
        ``running_seconds`` (from the first task's submission to the last
        result, with the workers started and their libraries loaded: the
        executors' throughput), ``workers``.

    Raises
    ------
    ValueError
        A bad option (:func:`check_options`).
    ClusterError
        The Dask workers or scheduler became unavailable; what is stored stays.
    """
    check_options(workers, scheduler, wait_workers)
    cols = columns(spec.axes, spec.nominals, group=spec.group, bound=spec.bound)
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
            try:
                with executor(spec, backend, workers, scheduler, dask_local,
                              oversubscribe=oversubscribe,
                              wait_workers=wait_workers) as (ex, n):
                    stats["workers"] = n
                    _drive(ex, n, spec, backend, (todo, left), store, stats, progress)
            except ClusterError as e:
                kept = stats["points"] - left + stats["computed"]
                raise ClusterError(f"{e}; the {kept} of {stats['points']} points done are kept "
                                   f"in {out}: rerun the same command to resume") from None
    stats["seconds"] = time.perf_counter() - t0
    return stats


#: seconds :func:`_drive` waits for a task before it checks on the workers
TICK = 1.0


@dataclasses.dataclass
class _Task:
    """Points run in one task; ``alone``: with no other task in flight, so that a
    worker's death names its point."""

    ids: list[int]
    alone: bool = False


def _drive(ex: Any, n: int, spec: SweepSpec, backend: str,
           todo: tuple[Iterator[int], int], store: Store, stats: dict, bar: bool | None) -> None:
    """Submit the batches of ``todo`` (the ids and their number), store each as it
    finishes, show progress.

    A pool has at most ``2 n`` tasks in flight (every worker busy, one more
    queued), so a break takes down at most that many; Dask has them all, the
    serial executor one.  A task whose worker died goes back to the front of
    the queue as its single points: in parallel on a pool
    (whose break fails every task in flight), alone on Dask (whose
    ``KilledWorker`` names the task, but not which of its points).  A single
    point whose worker dies goes back alone; alone, it is the culprit, and its
    row says so (:func:`sasaki.sweep.point.failed_row`).  Batches are made as
    they are submitted, never listed, and at most :data:`IN_FLIGHT` tasks a
    worker are in flight on any executor.
    """
    ids_left, left = todo
    # enough tasks to keep every worker busy to the end, none under DEFAULT_BATCH points
    # unless the sweep is small
    size = spec.batch or max(1, min(DEFAULT_BATCH, math.ceil(left / (2 * n))))
    progress = _Progress(len(spec.points), len(spec.points) - left, bar)
    fresh = batches(ids_left, size)
    queue: deque[_Task] = deque()  # points to run again, ahead of the fresh batches
    inflight: dict[cf.Future, _Task] = {}
    window = min(ex.window(n), IN_FLIGHT * n)
    # a task carries its own points only, not the sweep's (pickled once per task)
    light = dataclasses.replace(spec, points=[])  # type: ignore[arg-type]
    t0 = time.perf_counter()
    try:
        while True:
            _submit(ex, spec, light, backend, queue, fresh, inflight, window)
            if not inflight:
                break
            done, _ = cf.wait(inflight, timeout=TICK, return_when=cf.FIRST_COMPLETED)
            if not done:
                ex.check()
            for fut in done:
                rows = _rows(ex, fut, inflight.pop(fut), queue, spec)
                if rows:
                    store.write(rows)
                    stats["computed"] += len(rows)
                    stats["failed"] += sum(r["status"] != "ok" for r in rows)
                    progress.update(rows)
        stats["running_seconds"] = time.perf_counter() - t0
        log.info("%s", progress.line())
    finally:
        progress.close()


def _submit(ex: Any, spec: SweepSpec, light: SweepSpec, backend: str, queue: deque,
            fresh: Iterator[list[int]], inflight: dict, window: float) -> None:
    """Submit tasks from the front of ``queue``, then from ``fresh``, while fewer than
    ``window`` are in flight; a task to run alone only when none is, and none beside it."""
    while len(inflight) < window:
        if not queue:
            ids = next(fresh, None)
            if ids is None:
                return
            queue.append(_Task(ids))
        if inflight and (queue[0].alone or next(iter(inflight.values())).alone):
            return
        task = queue.popleft()
        items = spec.points.items(task.ids)
        inflight[ex.submit(run_batch, light, items, backend)] = task


def _rows(ex: Any, fut: cf.Future, task: _Task, queue: deque, spec: SweepSpec) -> list | None:
    """The rows of a finished task, or ``None`` when its worker died and its points
    went back to the queue (see :func:`_drive`)."""
    try:
        return fut.result()
    except cf.CancelledError:  # Dask's client cancels every task when its scheduler goes
        raise ClusterError(f"lost the Dask scheduler{ex.where}: it cancelled the tasks") from None
    except Exception as e:
        if not ex.died(e):
            raise
        why = ex.describe(e)
        ex.recover()
        if task.alone:
            return [failed_row(spec, task.ids[0], spec.points[task.ids[0]], f"worker died: {why}")]
        alone = len(task.ids) == 1 or ex.names_culprit
        queue.extendleft(_Task([i], alone) for i in reversed(task.ids))
        return None
