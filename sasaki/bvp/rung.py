"""Where the rescue ladder stands (:class:`Rung`) and what a step did (:class:`Outcome`)."""
from __future__ import annotations

from typing import NamedTuple

from .level import Context, LevelResult
from .shooting import Iterate

__all__ = ["Outcome", "Rung"]


class Rung(NamedTuple):  # immutable, and cheaper to build than a frozen dataclass
    """Where the ladder stands: ``M`` segments, the flat guess on them, ``n`` coarse
    steps per segment."""

    M: int
    guess: Iterate
    n: int

    @classmethod
    def at(cls, ctx: Context, M: int) -> Rung:
        it, jets = ctx.guess(ctx.full, M)
        n = ctx.coarse_steps(jets, M)
        if ctx.opts.steps is not None:
            n = min(n, int(ctx.opts.steps))
        return cls(M, it, ctx.start_steps(it, M, n))


class Outcome(NamedTuple):  # as Rung
    """What a step did: ``solution`` (``None``: none found), the rung the next step
    starts from, and for its record the segments and coarse steps it used."""

    solution: LevelResult | None
    rung: Rung
    segments: int
    coarse_steps: int
    winding: int = 0
    s_reached: float = 0.0
    note: str = ""  # why the step did nothing (StageRecord.note)
