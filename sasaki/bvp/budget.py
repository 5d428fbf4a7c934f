"""The time and memory budget of one :func:`sasaki.solve_bvp`.

A :class:`TimeBudget` is the solve's deadline: the rescue ladder
(:func:`sasaki.bvp.ladder.walk`) asks it between steps, the continuation
between its ``s``-steps, and the :class:`History` of residuals after every
residual the Python iterations evaluate, so no Python-level iteration starts
once it has expired.  A generated C level solve cannot be interrupted: before
one is called, :func:`c_level_caps` limits its iterations and step counts to
what the remaining budget can pay for, from :func:`seconds_per_jacobian`.

:func:`memory_bytes` estimates what one shooter at ``M`` segments and ``n``
steps per segment allocates (segment states and the dense Jacobian with its
LU factors), checked against ``MEMORY_LIMIT`` before anything is allocated.
"""
from __future__ import annotations

import math
import time
from typing import Protocol

from sasaki import validation

__all__ = [
    "DEFAULT_TIME_LIMIT", "MEMORY_LIMIT", "NO_DEADLINE", "BudgetSpent", "Deadline", "History",
    "TimeBudget", "TooLarge", "c_iterations", "c_level_caps", "memory_bytes",
    "seconds_per_jacobian", "time_limit",
]

# The default budget of one solve.  The battery's successes take well under a second
# and its slowest (rescued) successes a few seconds; its failures walked the whole
# ladder for one to four minutes.  20 s is far above every success and bounds a
# failure to a third of a minute; sweeps pass their own per-point budget.
DEFAULT_TIME_LIMIT = 20.0
# What one shooter may allocate (states, dense Jacobian and its LU factors): a tenth
# of a small machine's memory; a problem needing more is refused before the allocation
# (a dense Jacobian grows with the square of the segments).
MEMORY_LIMIT = 2 * 1024**3
# Seconds per integrator step per segment of one residual with its Jacobian, measured
# on the cubic (N = 18, RKMK8, one core, with the other core busy) and rounded up:
# generated C kernel, numpy.  ``_FLOP`` seconds per floating-point operation of the
# dense LU (numpy/LAPACK, ~1 GFLOP/s, rounded up).
_STEP_SECONDS = {"c": 4e-6, "numpy": 6e-4}
_FLOP = 1e-9


class Deadline(Protocol):
    """When the ladder must stop: :func:`sasaki.bvp.ladder.walk` asks ``expired()``
    before every step."""

    def expired(self) -> bool: ...


class _NoDeadline:
    """A deadline that never expires (no time budget)."""

    def expired(self) -> bool:
        return False


NO_DEADLINE: Deadline = _NoDeadline()


class BudgetSpent(Exception):
    """The solve's time budget is spent (internal: ends the ladder)."""


class TooLarge(Exception):
    """One ladder step would allocate more than ``MEMORY_LIMIT`` (internal: fails the step)."""


def time_limit(value: float | None) -> float:
    """``time_limit`` of :func:`sasaki.solve_bvp` in seconds: a finite number ``> 0``, or
    ``None`` for no limit (``math.inf``)."""
    return math.inf if value is None else validation.positive(value, "time_limit")


class TimeBudget:
    """A deadline ``seconds`` from now (``math.inf``: never)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.start = time.perf_counter()
        self.end = self.start + seconds

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        return self.end - time.perf_counter()

    def expired(self) -> bool:
        return time.perf_counter() >= self.end

    def check(self) -> None:
        """Raise :class:`BudgetSpent` once the deadline has passed."""
        if time.perf_counter() >= self.end:
            raise BudgetSpent(f"time limit of {self.seconds:g} s spent")


class History(list):
    """The ``|F|_inf`` of every residual of a solve; every append asks the budget.

    Every Python-level Newton, chord and Levenberg-Marquardt iteration, and every C
    call, records its residuals here: checking the deadline on append stops each of
    them at its next residual.
    """

    def __init__(self, budget: TimeBudget) -> None:
        super().__init__()
        self.budget = budget

    def append(self, v) -> None:
        super().append(v)
        self.budget.check()

    def extend(self, vs) -> None:
        super().extend(vs)
        self.budget.check()


def memory_bytes(M: int, n: int, N: int, NT: int) -> float:
    """Bytes one shooter allocates at ``M`` segments of ``n`` steps, state size ``N`` and
    ``NT`` trivialised coordinates: ``M (n + 1) N`` states (twice: the C level keeps a
    scratch copy) and the dense ``nu x nu`` Jacobian, its LU and one copy
    (``nu ~ M NT``)."""
    nu = M * NT
    return 8.0 * (2.0 * M * (n + 1.0) * N + 3.0 * float(nu) ** 2)


def seconds_per_jacobian(M: int, n: int, NT: int, backend: str) -> float:
    """Estimated seconds of one residual with its Jacobian and one LU solve."""
    per_step = _STEP_SECONDS["c" if backend == "c" else "numpy"]
    return M * n * per_step * NT / 18.0 + _FLOP * (M * NT) ** 3 / 3.0


def c_iterations(budget: TimeBudget, M: int, n: int, NT: int, max_iter: int) -> int:
    """Newton iterations (``>= 1``, ``<= max_iter``) of one C call at ``M`` segments of
    ``n`` steps that fit the remaining budget (each ~2 Jacobians' cost: the Jacobian
    and the line search's residuals)."""
    left = budget.remaining()
    if math.isinf(left):
        return max_iter
    return max(1, min(max_iter, int(left / (2.0 * seconds_per_jacobian(M, n, NT, "c")))))


def c_level_caps(budget: TimeBudget, M: int, n_c: int, n_cap: int, max_iter: int,
                 NT: int) -> tuple[int, int] | None:
    """``(max_iter, n_cap)`` for one C level solve that fits the remaining budget, or
    ``None`` when not even one coarse iteration does.

    A C level solve runs up to ``max_iter`` coarse Newton iterations (each a
    Jacobian and a few line-search residuals, ~2 Jacobians' cost) and then
    chord and Newton rounds at up to ``n_cap`` steps; both are capped so that
    each part alone fits the remaining time.
    """
    left = budget.remaining()
    if math.isinf(left):
        return max_iter, n_cap
    if 2.0 * seconds_per_jacobian(M, n_c, NT, "c") > left:
        return None
    iters = c_iterations(budget, M, n_c, NT, max_iter)
    # ~10 residuals (chord, verification) at the fine step count, per round
    per_step = 10.0 * seconds_per_jacobian(M, 1, NT, "c")
    cap = min(n_cap, int(left / max(per_step, 1e-300)))
    return iters, cap
