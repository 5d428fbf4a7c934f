"""A clock for tests of time limits: time passes when the test says, not with the machine.

:mod:`sasaki.bvp.budget` reads its clock through its module attribute ``time``
(``time.perf_counter`` for a solve's :class:`~sasaki.bvp.budget.TimeBudget`,
``time.clock_gettime(CLOCK_MONOTONIC)`` for a C run's deadline).  A test
replaces that attribute with a :class:`JumpClock`: it stands still, and jumps
forward by ``jump`` seconds at its ``jump_at``-th reading, so a limit is spent
at a point of the computation the test chooses, on any machine.
"""
from __future__ import annotations

import time


class JumpClock:
    """A frozen ``perf_counter`` that jumps once; the real ``CLOCK_MONOTONIC`` beside it.

    Parameters
    ----------
    jump_at : int
        The reading (1-based) of :meth:`perf_counter` that first sees the jump.
    jump : float
        Seconds added at that reading.

    Attributes
    ----------
    reads : int
        Readings of :meth:`perf_counter` so far.
    reads_at_jump : int or None
        ``reads`` when the jump happened (None before it).

    Notes
    -----
    ``clock_gettime`` is the real clock: a C run's deadline is then the real now
    plus the budget's (frozen) remaining time, so no C call outlives that much
    real time, while the budget itself ends only at the jump.
    """

    CLOCK_MONOTONIC = time.CLOCK_MONOTONIC

    def __init__(self, jump_at: int, jump: float) -> None:
        self.jump_at, self.jump = jump_at, jump
        self.now = 1000.0
        self.reads = 0
        self.reads_at_jump: int | None = None

    def perf_counter(self) -> float:
        self.reads += 1
        if self.reads == self.jump_at:
            self.now += self.jump
            self.reads_at_jump = self.reads
        return self.now

    @staticmethod
    def clock_gettime(clock: int) -> float:
        return time.clock_gettime(clock)

    @property
    def reads_after_jump(self) -> int:
        """Readings after the one that saw the jump (0 before it)."""
        return 0 if self.reads_at_jump is None else self.reads - self.reads_at_jump
