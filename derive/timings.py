"""Where the CPU time of ``python -m sasaki.derive`` goes (``--timings``).

Each unit of :mod:`sasaki.derive.driver` runs under :func:`timed`, which
measures its CPU time (:func:`time.process_time`, the process that ran it)
and how much of it went to each *phase*: the stretches of the derivation
marked with :func:`phase` (the variational derivation, the fit and
verification of normal forms, the first-order system, Jacobians, CSE,
printing, templates, ...).  Phases are exclusive: a phase inside another is
not counted twice, and what no phase covers is ``other``, so a unit's phases
sum to its CPU time.

:func:`table` is the Markdown table of every unit, one row each, plus the
driver's own row (planning, the cache, assembly and the manifest in the
main process); the rows sum to the ``total`` row.  A unit's time depends on
what its lane's sympy cache already holds, so it is a measure of this run's
schedule, not of the unit alone.
"""

from __future__ import annotations

import functools
import os
import resource
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

#: The phase columns, in the order of the table (``print_other``: the printing of a
#: target registered beside numpy and C, :func:`print_phase`).
PHASES = (
    "derivation",
    "fit",
    "verify",
    "first_order",
    "jacobians",
    "cse",
    "print_numpy",
    "print_c",
    "print_other",
    "templates",
    "other",
)

_totals: dict[str, float] = {}
# the open phases, innermost last: [name, start, CPU of the phases inside it]
_stack: list[list] = []


def print_phase(target: str) -> str:
    """The phase that counts the printing of code generation target ``target``."""
    name = f"print_{target}"
    return name if name in PHASES else "print_other"


@contextmanager
def phase(name: str) -> Iterator[None]:
    """Count the CPU time of the block to phase ``name`` (one of :data:`PHASES`).

    The time of a phase opened inside it counts to the inner one only.
    """
    if name not in PHASES:
        raise ValueError(f"unknown phase {name!r}: use one of {', '.join(PHASES)}")
    entry = [name, time.process_time(), 0.0]
    _stack.append(entry)
    try:
        yield
    finally:
        _stack.pop()
        spent = time.process_time() - entry[1]
        _totals[name] = _totals.get(name, 0.0) + spent - entry[2]
        if _stack:
            _stack[-1][2] += spent


@dataclass
class Timing:
    """The CPU seconds of one unit by phase, its total CPU and wall seconds."""

    phases: dict[str, float] = field(default_factory=dict)
    cpu: float = 0.0
    wall: float = 0.0
    pid: int = 0  # the process that ran it


def timed(fn: Callable, *args) -> tuple[object, Timing]:
    """``(fn(*args), its Timing)``, measured in the process that runs it."""
    _totals.clear()
    w0, c0 = time.perf_counter(), time.process_time()
    value = fn(*args)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    phases = {k: v for k, v in _totals.items() if k != "other"}
    phases["other"] = _totals.get("other", 0.0) + cpu - sum(_totals.values())
    _totals.clear()
    return value, Timing(phases, cpu, wall, os.getpid())


def children_cpu() -> float:
    """CPU seconds (user + system) of this process's finished, waited-for children."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


DRIVER = "driver (main process)"
LANES = "lane processes, outside units"


def account(rows: dict[str, Timing], main_cpu: float, lanes_cpu: float, wall: float) -> None:
    """Add to ``rows`` the CPU time no unit accounts for, so that they sum to the run's.

    ``main_cpu``: this process's CPU time over the run; ``lanes_cpu``: that of
    the lane processes (:func:`children_cpu`, after they exited); ``wall``:
    the run's wall time (the driver row's).  Rows :data:`DRIVER` (planning,
    the cache, assembly, the manifest, writing) and, with lane processes,
    :data:`LANES` (starting them, passing values to and fro).
    """
    here = sum(t.cpu for t in rows.values() if t.pid == os.getpid())
    away = sum(t.cpu for t in rows.values() if t.pid != os.getpid())
    rows[DRIVER] = Timing({"other": main_cpu - here}, main_cpu - here, wall, os.getpid())
    if lanes_cpu > 0 or away > 0:
        rows[LANES] = Timing({"other": lanes_cpu - away}, lanes_cpu - away, 0.0)


def _row(name: str, t: Timing) -> str:
    cells = [f"{t.phases.get(p, 0.0):.2f}" for p in PHASES]
    return f"| {name} | " + " | ".join(cells) + f" | {t.cpu:.2f} | {t.wall:.2f} |"


def total(rows: dict[str, Timing]) -> Timing:
    """The sum of ``rows``, phase by phase; wall: that of :data:`DRIVER`, the run's."""
    out = Timing()
    for t in rows.values():
        for p in PHASES:
            out.phases[p] = out.phases.get(p, 0.0) + t.phases.get(p, 0.0)
        out.cpu += t.cpu
    out.wall = rows[DRIVER].wall if DRIVER in rows else max((t.wall for t in rows.values()),
                                                              default=0.0)
    return out


def machine() -> str:
    """One line: the date (UTC), the host, its CPUs and its load average now."""
    import platform

    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    return (f"{when}, {platform.node()} ({platform.machine()}, {os.cpu_count()} CPUs), "
            f"load average {load}")


def table(rows: dict[str, Timing], header: str = "") -> str:
    """Markdown: ``header``, then one row per unit (costliest first), then ``total``.

    Columns: ``unit``, every phase of :data:`PHASES` (CPU seconds),
    ``cpu_s`` (the unit's CPU seconds, the sum of its phases) and ``wall_s``
    (from its start to its end, on its lane; for ``total``, the run's).
    """
    lines = [header, ""] if header else []
    lines.append("| unit | " + " | ".join(PHASES) + " | cpu_s | wall_s |")
    lines.append("|" + "---|" * (len(PHASES) + 3))
    for name, t in sorted(rows.items(), key=lambda kv: (-kv[1].cpu, kv[0])):
        lines.append(_row(name, t))
    lines.append(_row("total", total(rows)))
    return "\n".join(lines) + "\n"


def counted(name: str) -> Callable[[Callable], Callable]:
    """Decorator: every call of the function counts to phase ``name``."""

    def decorate(fn: Callable) -> Callable:
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            with phase(name):
                return fn(*args, **kwargs)

        return wrapper

    return decorate
