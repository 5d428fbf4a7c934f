"""The time and memory budget of one :func:`sasaki.solve_bvp`.

A :class:`TimeBudget` is the solve's deadline (``time_limit`` seconds, checked
between steps, so a solve ends a little after it: measured <= 0.25 s past a 2 s
limit on an idle core): the rescue ladder
(:func:`sasaki.bvp.ladder.walk`) asks it between steps, the continuation
between its ``s``-steps, and every shooting residual before it is evaluated
(with the residual's estimated cost, :func:`seconds_per_residual`), so no
Python-level iteration starts once it has expired or would end after it.  A
generated C Newton or level solve cannot be interrupted: before one is
called, :func:`c_iterations` and :func:`c_level_caps` limit its iterations
and step counts to what the remaining budget can pay for.

:func:`memory_bytes` estimates what one shooter at ``M`` segments and ``n``
steps per segment allocates (segment states and the dense Jacobian with its
LU factors), checked against ``MEMORY_LIMIT`` before anything is allocated.

This module is the one home of both limits for every kind of work (boundary
solves, splines, tracking runs, plain integrations):

* memory: :func:`states_bytes` is the size of a run's stored states, and
  :func:`check_memory` refuses an allocation over :func:`memory_limit`
  (``MEMORY_LIMIT``, or ``$SASAKI_MEMORY_LIMIT`` bytes) with a
  :class:`sasaki.errors.MemoryLimitError` naming the quantity, its bytes,
  the limit and the fix, before anything is allocated;
* time inside one C call: a :class:`RunLimit` (a ``CLOCK_MONOTONIC``
  deadline, from a :class:`TimeBudget`, and/or a budget of integrator steps)
  is handed to the generated kernels (``lim_spent`` of
  ``templates/c/kernels/cf4.h``), which check it before every step (the clock
  every 64 steps) and stop; :meth:`RunLimit.raise_spent` turns their status
  into :class:`BudgetSpent`, a :class:`sasaki.errors.TimeLimitError`.
"""
from __future__ import annotations

import math
import os
import time
from typing import Protocol

import numpy as np

from sasaki import validation
from sasaki.defaults import TIME_LIMIT
from sasaki.errors import MemoryLimitError, TimeLimitError
from sasaki.status import Status

__all__ = [
    "DEFAULT_TIME_LIMIT", "LIMIT_STATUS", "MEMORY_LIMIT", "NO_DEADLINE", "STEP_SHARE",
    "BudgetSpent", "Deadline", "RunLimit", "TimeBudget", "TooLarge", "c_iterations",
    "c_level_caps", "check_memory", "memory_bytes", "memory_limit", "seconds_per_residual",
    "states_bytes", "time_limit",
]

# The default budget of one solve: tens of seconds at most, so that no failure hangs a
# user or a sweep (the battery's failures walked the whole ladder for one to four
# minutes).  Plain solves take well under a second; a few rescued successes of the
# battery took 15-55 s on a loaded machine (three jobs on two cores): they need
# ``time_limit=None`` until the ladder reaches them sooner.  Sweeps pass their own
# per-point budget.
DEFAULT_TIME_LIMIT = TIME_LIMIT
# What one shooter may allocate (states, dense Jacobian and its LU factors): a tenth
# of a small machine's memory; a problem needing more is refused before the allocation
# (a dense Jacobian grows with the square of the segments).
MEMORY_LIMIT = 2 * 1024**3
# The largest angle (radians) a boundary datum may turn the body through over the
# horizon: |Omega|_inf T, |W1|_inf T^2, and the tension rates eps T, eps2 T,
# sqrt(eps1) T.  1e6 rad is 160,000 turns, far past any manoeuvre; beyond it the
# flat guess and the integrator overflow double precision, so such data is refused
# with a ValueError instead of failing inside the arithmetic.
MAX_TURN = 1e6
# The shortest horizon (s): the flat guess solves for polynomial coefficients
# scaled by T^k up to k = 9, which underflow for T near 1e-35; a manoeuvre shorter
# than a microsecond is a unit error, not a problem to solve.
MIN_HORIZON = 1e-6
# The share of a solve's remaining time that one open-ended ladder step (a
# pseudo-arclength branch, Levenberg-Marquardt) may take: a step that crawls must
# leave time for the next paths and the next rung (more segments).
STEP_SHARE = 0.25
# Seconds per integrator step of one segment, measured (RKMK8, one core with the other
# busy, cubic NT = 12 and quintic NT = 18) and rounded up: a plain integration, and one
# with the NT sensitivity columns at NT = 18 (C: scaled by (NT / 18)^2 below, the
# cubic's cost 4.5 times less; numpy: 4.3e-3 and 6.0e-3, the Python overhead of a step
# dominates, not scaled).  ``_FLOP``: seconds per operation of a dense LU (measured
# 1.2e-9 with numpy at 1000 x 1000 under load; the C kernel's own LU is no faster).
_PLAIN_SECONDS = {"c": 5e-6, "numpy": 2.5e-3}
_SENS_SECONDS = {"c": 6e-5, "numpy": 6e-3}
# residuals of one damped Newton iteration besides its Jacobian: the line search halves
# the step down to 1/1024, 11 trials at most
_LINE_SEARCH = 11
_FLOP = 1.5e-9


class Deadline(Protocol):
    """When the ladder must stop: :func:`sasaki.bvp.ladder.walk` asks ``expired()``
    before every step."""

    def expired(self) -> bool: ...


class _NoDeadline:
    """A deadline that never expires (no time budget)."""

    def expired(self) -> bool:
        return False


NO_DEADLINE: Deadline = _NoDeadline()


class BudgetSpent(TimeLimitError):
    """The time budget is spent (in a solve: ends the ladder)."""


class TooLarge(Exception):
    """One ladder step would allocate more than ``MEMORY_LIMIT`` (internal: fails the step)."""


def memory_limit() -> float:
    """The memory limit in bytes: ``$SASAKI_MEMORY_LIMIT`` if set (a number of bytes
    ``> 0``), else ``MEMORY_LIMIT``."""
    env = os.environ.get("SASAKI_MEMORY_LIMIT")
    if env is None:
        return float(MEMORY_LIMIT)
    try:
        value = float(env)
    except ValueError:
        value = math.nan
    if not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"SASAKI_MEMORY_LIMIT must be a number of bytes > 0, got {env!r}")
    return value


def states_bytes(rows: float, n: int, copies: int = 1) -> float:
    """Bytes of ``copies`` arrays of ``rows`` states of size ``n`` (float64)."""
    return 8.0 * float(rows) * float(n) * copies


def check_memory(need: float, what: str, fix: str) -> None:
    """Refuse an allocation of ``need`` bytes over :func:`memory_limit`.

    Parameters
    ----------
    need : float
        The estimated bytes (:func:`states_bytes`, :func:`memory_bytes`).
    what : str
        The quantity, with the inputs it grows with ("the tracking run's states
        (2,000,000 steps)").
    fix : str
        How to need less ("fewer steps_per_sample").

    Raises
    ------
    sasaki.errors.MemoryLimitError
        A ``ValueError``: one line naming ``what``, the bytes, the limit, ``fix``
        and how to raise the limit.
    """
    limit = memory_limit()
    if need > limit:
        raise MemoryLimitError(
            f"{what} would need ~{need / 2**30:.3g} GiB ({need:.3g} bytes), over the memory "
            f"limit of {limit / 2**30:.3g} GiB: {fix}, or raise the limit with "
            "SASAKI_MEMORY_LIMIT=<bytes>", what, need, limit)


# what a generated C run returns once its RunLimit is spent
LIMIT_STATUS = Status.LIMIT_SPENT


def _monotonic() -> float:
    """``CLOCK_MONOTONIC`` seconds, the clock the C kernels read."""
    return time.clock_gettime(time.CLOCK_MONOTONIC)


class RunLimit:
    """What one or more C runs may spend: a deadline and a budget of steps.

    Parameters
    ----------
    seconds : float
        Seconds from now (``math.inf``: no deadline); ``deadline`` overrides it.
    max_steps : float
        Integrator steps, over every run handed this limit (``math.inf``: none).
    deadline : float, optional
        An absolute ``CLOCK_MONOTONIC`` time in seconds (one in the past stops a
        run before its first step).

    Attributes
    ----------
    array : ndarray, shape=[3]
        ``[deadline, max_steps, steps taken]``, what the kernels read and update;
        :attr:`ptr` is its address.
    """

    def __init__(self, seconds: float = math.inf, max_steps: float = math.inf,
                 deadline: float | None = None) -> None:
        self.seconds = seconds
        end = _monotonic() + seconds if deadline is None else float(deadline)
        self.array = np.array([end, float(max_steps), 0.0])
        self.ptr = self.array.ctypes.data

    @classmethod
    def of(cls, budget: TimeBudget | None, max_steps: float = math.inf) -> RunLimit:
        """The limit of ``budget``'s remaining time (``None``: no deadline)."""
        if budget is None:
            return cls(max_steps=max_steps)
        lim = cls(max(budget.remaining(), 0.0), max_steps)
        lim.seconds = budget.seconds
        return lim

    @property
    def steps(self) -> int:
        """Steps taken so far under this limit."""
        return int(self.array[2])

    def charge(self, steps: int, what: str = "a run") -> None:
        """The check of a run without the C kernel (numpy): :meth:`raise_spent` when the
        deadline has passed or ``steps`` more would exceed the step budget, else count
        them."""
        a = self.array
        if a[2] + steps > a[1]:
            self.raise_spent(what, steps=True)
        if _monotonic() >= a[0]:
            self.raise_spent(what, steps=False)
        a[2] += steps

    def check_status(self, rc: int, what: str) -> None:
        """:meth:`raise_spent` when a C run under this limit returned ``LIMIT_STATUS``."""
        if rc == LIMIT_STATUS:
            self.raise_spent(what)

    def raise_spent(self, what: str, steps: bool | None = None) -> None:
        """Raise :class:`BudgetSpent` for ``what``, a run stopped by this limit's step
        budget (``steps``; default: when it is reached) or its deadline."""
        a = self.array
        if a[2] >= a[1] if steps is None else steps:
            why = f"its budget of {a[1]:.0f} integrator steps"
        else:
            why = ("its time limit" if math.isinf(self.seconds)
                   else f"its time limit of {self.seconds:.3g} s")
        raise BudgetSpent(f"{what} stopped after {a[2]:.0f} steps: {why} is spent")


def now() -> float:
    """Seconds on the budget's clock (``time.perf_counter``, or what replaces it)."""
    return time.perf_counter()


def ipopt_limit(seconds: float) -> dict[str, float]:
    """IPOPT's time option for ``seconds`` on the budget's clock: ``max_wall_time``, or
    ``max_cpu_time`` when the budget counts the process's CPU seconds (``time`` of this
    module replaced by one whose ``perf_counter`` is ``process_time``, as the battery's
    ``--cpu`` does), so that the direct rung's limit is on the same clock as the rest."""
    key = "max_cpu_time" if time.perf_counter is time.process_time else "max_wall_time"
    return {key: min(max(seconds, 1e-3), 1e6)}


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

    def check(self, cost: float = 0.0) -> float:
        """Raise :class:`BudgetSpent` once the deadline has passed, or when work of
        ``cost`` seconds started now would end after it; else the seconds left (one
        reading of the clock: a caller that sizes its work by them reads no other)."""
        left = self.end - time.perf_counter()
        if left <= 0.0:
            raise BudgetSpent(f"time limit of {self.seconds:g} s spent")
        if cost > left:
            raise BudgetSpent(f"a residual estimated at {cost:.3g} s would outlast the "
                              f"time limit of {self.seconds:g} s")
        return left


def memory_bytes(M: int, n: int, N: int, NT: int) -> float:
    """Bytes one shooter allocates at ``M`` segments of ``n`` steps, state size ``N`` and
    ``NT`` trivialised coordinates: ``M (n + 1) N`` states (twice: the C level keeps a
    scratch copy), the dense ``nu x nu`` Jacobian and one copy (``nu ~ M NT``), and the
    band LU factors of the C kernel (``nu x 5 NT``, ``sh_band`` of
    ``templates/c/kernels/shoot.h``)."""
    nu = M * NT
    return 8.0 * (2.0 * M * (n + 1.0) * N + 2.0 * float(nu) * float(nu) + 5.0 * nu * NT)


def seconds_per_residual(M: int, n: int, NT: int, backend: str, jac: bool = True) -> float:
    """Estimated seconds of one residual at ``M`` segments of ``n`` steps, ``NT``
    trivialised coordinates; with ``jac`` its Jacobian and one dense LU (``nu ~ M NT``)."""
    if not jac:
        return M * n * _PLAIN_SECONDS[backend]
    nu = float(M * NT)
    # LAPACK's dense LU: nu^3 / 3; the C kernel's is banded (the shooting Jacobian's rows
    # span ~3 NT columns: nu kl (kl + ku) ~ 4.5 NT^2 nu) plus ~nu^2 to zero and fill the
    # dense Jacobian it hands back (measured, one core with the other busy: 18 ms for a
    # Newton iteration of the cubic at M = 200, nu = 2394; 40-50 ms for the quintic in
    # tension at M = 160, nu = 2871; 0.375 s for the cubic's with the dense LU before)
    lu = nu**3 / 3.0 if backend == "numpy" else nu * (4.5 * NT * NT + nu)
    scale = (NT / 18.0) ** 2 if backend == "c" else 1.0
    return M * n * _SENS_SECONDS[backend] * scale + _FLOP * lu


def _newton_seconds(M: int, n: int, NT: int) -> float:
    """Worst-case seconds of one C Newton iteration: its Jacobian and a full line search."""
    return (seconds_per_residual(M, n, NT, "c")
            + _LINE_SEARCH * seconds_per_residual(M, n, NT, "c", jac=False))


def c_iterations(budget: TimeBudget, M: int, n: int, NT: int, max_iter: int) -> int:
    """Newton iterations (``>= 1``, ``<= max_iter``) of one C call at ``M`` segments of
    ``n`` steps that fit the remaining budget (each a Jacobian and a full line
    search); raises :class:`BudgetSpent` when not even one does."""
    one = _newton_seconds(M, n, NT)
    # the seconds left from the same reading as the check: a second reading could fall
    # past the deadline and still be granted an iteration
    left = budget.check(one)
    if math.isinf(left):
        return max_iter
    return max(1, min(max_iter, int(left / one)))


def c_level_caps(budget: TimeBudget, M: int, n_c: int, n_cap: int, max_iter: int,
                 NT: int) -> tuple[int, int] | None:
    """``(max_iter, n_cap)`` for one C level solve that fits the remaining budget, or
    ``None`` when not even one coarse iteration does.

    A C level solve runs up to ``max_iter`` Newton iterations (each a Jacobian
    and a line search) at ``n_c`` steps, and as many again at up to ``n_cap``
    steps after chord iterations: the iterations are capped by the coarse
    cost, ``n_cap`` so that the fine ones fit the remaining time as well.
    """
    left = budget.remaining()
    if math.isinf(left):
        return max_iter, n_cap
    one = _newton_seconds(M, n_c, NT)
    # the coarse and fine Newton iterations and two more Jacobians with their LU
    # (step 2 and the chord's) must fit
    iters = min(max_iter, int((left / one - 2.0) / 2.0))
    if iters < 1:
        return None
    # the fine level's cost per step of n: its Newton iterations (the LU's share is in
    # the coarse cap) and ~10 chord and verification residuals
    per_step = (iters * (_SENS_SECONDS["c"] * (NT / 18.0) ** 2 + _LINE_SEARCH * _PLAIN_SECONDS["c"])
                + 10 * _PLAIN_SECONDS["c"]) * M
    return iters, min(n_cap, int(left / per_step))
