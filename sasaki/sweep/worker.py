"""The worker side of a sweep: what a pool or Dask worker process runs.

:func:`run_batch` is the task; :func:`_init_pool_worker` a pool worker's
initializer (SIGINT ignored, bound to its parent's life, the C libraries
loaded); :func:`_init_worker` what every Dask worker runs first
(``Client.run``); :func:`dask_setup` the preload hook of a local cluster's
workers.  Nothing here imports ``distributed``, the store or the driver
(:mod:`sasaki.sweep.run`).
"""
from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from typing import Any

from .point import run_point
from .spec import SweepSpec

__all__ = ["run_batch", "dask_setup", "MALLOC_THRESHOLDS"]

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
            load_system(get_problem(NOMINALS[n][0], spec.group).system, b)
            load_system(tracking_system(spec.base, n), b)
        if spec.bound:  # the bound's system: no closed loop, it is not tracked
            load_system(get_problem("min_command", spec.group).system, b)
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
    in a pool worker, and 10-40 % more CPU time a point (benchmarks/bench_sweep.py).  These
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


#: prctl(2) option: the signal the kernel sends this process when its parent ends
PR_SET_PDEATHSIG = 1
#: seconds between two looks at the parent's pid where prctl is missing
WATCH_EVERY = 1.0


def _init_pool_worker(spec: SweepSpec, backend: str, parent: int) -> None:
    """A pool worker's start: SIGINT ignored (a terminal's Ctrl-C reaches the whole
    process group; the sweep's process stops the pool), bound to the life of
    ``parent``, the C libraries loaded."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent)
    _init_worker(spec, backend)


def _die_with_parent(parent: int) -> None:
    """End this process when ``parent`` ends, however it ends (``kill -9`` too).

    On Linux the kernel sends SIGKILL (``prctl(PR_SET_PDEATHSIG)``; it follows the
    parent's thread that started this process, the thread that submits to the
    pool); elsewhere a daemon thread compares ``os.getppid()`` with ``parent``
    every :data:`WATCH_EVERY` s.  A parent that ended before this ran is seen at once.
    """
    if not _parent_death_signal():
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                         name="sasaki-watch-parent").start()
    if os.getppid() != parent:
        os._exit(1)


def _parent_death_signal() -> bool:
    """Ask Linux for SIGKILL when the parent ends; ``False`` where that is not possible."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return False
    return prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(WATCH_EVERY)
    os._exit(1)


def dask_setup(worker: Any) -> None:
    """Dask's preload hook, run by every worker of a local cluster as it starts.

    The worker ignores SIGINT: a terminal's Ctrl-C reaches the whole process
    group, and the sweep's process stops the cluster (one line, not a
    traceback per worker).  Its log lines are muted: what it would report (its
    tasks cancelled as the cluster closes) the sweep's process says.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    for g in _cluster_loggers():
        g.setLevel(_MUTED)


def run_batch(spec: SweepSpec, items: list[tuple[int, dict]], backend: str = "auto") -> list[dict]:
    """The rows of the points ``items`` (``(id, axes)`` pairs; the task each worker runs)."""
    if _in_dask_worker():
        _tune_malloc()  # a Dask worker that joined after the start (see _tune_malloc)
    b = _worker_ready(spec, backend)
    return [run_point(spec, i, b, p) for i, p in items]


#: loggers muted while a Dask run is open: what they report (a worker lost, the
#: scheduler gone, a port taken) the sweep says in one line of its own
_CLUSTER_LOGGERS = ("distributed", "tornado", "bokeh")


_MUTED = logging.CRITICAL + 1


def _cluster_loggers() -> list[logging.Logger]:
    """The loggers of :data:`_CLUSTER_LOGGERS` and every one below them that exists."""
    names = {n for n in logging.root.manager.loggerDict if n.split(".")[0] in _CLUSTER_LOGGERS}
    return [logging.getLogger(n) for n in sorted(names | set(_CLUSTER_LOGGERS))]
