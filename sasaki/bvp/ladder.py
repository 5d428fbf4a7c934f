"""The rescue ladder of :func:`sasaki.solve_bvp`: named steps, tried in order until one solves.

Each step takes the :class:`~sasaki.bvp.level.Context` and the current
:class:`Rung` (segments, the flat guess on them, coarse steps per segment)
and returns an :class:`Outcome`: the solution if it found one, and the rung
the next step starts from.  :func:`ladder` lists the steps;
:func:`walk` runs them, records each as a
:class:`~sasaki.bvp.stages.StageRecord`, and asks a
:class:`~sasaki.bvp.budget.Deadline` between steps whether to go on.
"""
from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from .budget import NO_DEADLINE, BudgetSpent, Deadline, TooLarge
from .level import Context, LevelResult, solve_level
from .shooting import Iterate
from .stages import Stage, StageRecord

__all__ = ["NO_DEADLINE", "Deadline", "Outcome", "Rung", "Step", "ladder", "walk"]

# smallest continuation step in the data parameter s before a path is abandoned, and the
# number of failed steps after which it is abandoned anyway (a fold of the path: steps
# shrink to nothing against it)
_DS_MIN = 1.0 / 1024
_MAX_FAILS = 6
# a continuation step that needs more than this many Newton iterations is too long
_CONTINUATION_ITERS = 12

_log = logging.getLogger("sasaki.bvp")

# continuation paths s in [0, 1] -> (rotation scale, velocity-data scale, inertia
# parameter): data alone; data and inertia (J(s) from isotropic tr(J)/3 I to J); the
# rotation first, then the velocities; the velocities first, then the rotation.  A
# fold of one path (the s = 1 solution on another branch of its family) is often
# absent from the others.
PATHS = {
    Stage.CONTINUATION_DATA: lambda s: (s, s, 1.0),
    Stage.CONTINUATION_DATA_INERTIA: lambda s: (s, s, s),
    Stage.CONTINUATION_ROTATION_VELOCITY: lambda s: (min(1.0, 2.0 * s), max(0.0, 2.0 * s - 1.0),
                                                     1.0),
    Stage.CONTINUATION_VELOCITY_ROTATION: lambda s: (max(0.0, 2.0 * s - 1.0), min(1.0, 2.0 * s),
                                                     1.0),
}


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
        return cls(M, it, n)


class Outcome(NamedTuple):  # as Rung
    """What a step did: ``solution`` (``None``: none found), the rung the next step
    starts from, and for its record the segments and coarse steps it used."""

    solution: LevelResult | None
    rung: Rung
    segments: int
    coarse_steps: int
    winding: int = 0
    s_reached: float = 0.0


class Step(Protocol):
    """A ladder step: its name, and ``run`` from the current rung."""

    stage: Stage

    def run(self, ctx: Context, rung: Rung) -> Outcome: ...


def _solved(res: LevelResult) -> LevelResult | None:
    return res if res.ok else None


@dataclass(frozen=True)
class FromGuess:
    """Coarse Newton from a flat guess, then the final level (:func:`solve_level`).

    ``more_steps``: the rung's coarse steps times this, kept for the steps after
    (the guess's time scale ignores the inertia: with a strongly anisotropic J
    the coarse level can be too coarse for the dynamics).  ``winding`` ``+1`` /
    ``-1``: the guess through another preimage of ``R0^T R1``, turning once more
    the way the velocities prefer / the other way (long horizons with fast data
    wind the curve around, and the flat guess through ``log(R0^T R1)`` is then
    far from every solution; any solution of the boundary-value problem is one:
    it is stationary and meets the data).
    """

    stage: Stage
    more_steps: int = 1
    winding: int = 0

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        k = 0
        if self.winding == 0:
            if self.more_steps != 1:
                rung = Rung(rung.M, rung.guess, self.more_steps * rung.n)
            it, n = rung.guess, rung.n
        else:
            _, sign = ctx.full.lifted(1)
            k = self.winding * int(sign)
            it, jets = ctx.guess(ctx.full.lifted(k)[0], rung.M)
            n = max(rung.n, ctx.coarse_steps(jets, rung.M))
        res = solve_level(ctx, ctx.full, it, rung.M, n, final=True)
        return Outcome(_solved(res), rung, rung.M, n, winding=k)


@dataclass(frozen=True)
class LevenbergMarquardt:
    """Levenberg-Marquardt on the coarse level with twice the segments and steps, then
    the final level: monotone in ``|F|_2`` where damped Newton wanders from the flat
    guess."""

    stage: Stage = Stage.LEVENBERG_MARQUARDT

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        M2, n2 = 2 * rung.M, 2 * rung.n
        it, _ = ctx.guess(ctx.full, M2)
        sh = ctx.shooter(ctx.full, M2, n2)
        ok, it, k = sh.levenberg_marquardt(it, ctx.opts.coarse_tol, history=ctx.history,
                                           best=ctx.best)
        ctx.iterations += k
        if not ok:
            return Outcome(None, rung, M2, n2)
        return Outcome(_solved(solve_level(ctx, ctx.full, it, M2, n2, final=True)), rung, M2, n2)


@dataclass(frozen=True)
class Continuation:
    """Natural-parameter continuation along ``PATHS[stage]``, ``s -> (s_rot, s_vel, s_J)``,
    from the flat guess of the scaled data; steps in ``s`` adaptive (doubled to 1/2 on
    success, halved on failure; the path is abandoned below ``1/1024`` or after 6
    failed steps)."""

    stage: Stage

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        s, ds, it_s, fails = 0.0, 0.25, None, 0
        iters = min(ctx.opts.max_iter, _CONTINUATION_ITERS)
        while s < 1.0 and ds >= _DS_MIN and fails < _MAX_FAILS:
            ctx.budget.check()
            s_try = min(1.0, s + ds)
            inst = ctx.instance(*PATHS[self.stage](s_try))
            start = it_s if it_s is not None else ctx.guess(inst, rung.M)[0]
            final = s_try == 1.0
            res = solve_level(ctx, inst, start, rung.M, rung.n, final, iters=iters)
            if res.ok:
                s, it_s = s_try, res.iterate
                ds = min(2 * ds, 0.5)
                if final:
                    return Outcome(res, rung, rung.M, rung.n, s_reached=s)
            else:
                fails += 1
                # a failed step to s = 1 was clipped: halve the step actually tried
                ds = 0.5 * min(ds, 1.0 - s)
        return Outcome(None, rung, rung.M, rung.n, s_reached=s)


@dataclass(frozen=True)
class MoreSegments:
    """A new rung: the flat guess on ``factor`` times the segments (its nodes then
    hold the iterates near the flat curve)."""

    factor: int
    stage: Stage = Stage.MORE_SEGMENTS

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        new = Rung.at(ctx, self.factor * rung.M)
        return Outcome(None, new, new.M, new.n)


@functools.cache  # the steps are immutable: built once, not per solve
def ladder(continuation: bool = True) -> tuple[Step, ...]:
    """The steps of :func:`sasaki.solve_bvp`, in order (``continuation=False``: Newton only).

    Per rung: Newton from the flat guess; with 4x the coarse steps; the guess
    wound once more either way; Levenberg-Marquardt; the continuation paths
    (``PATHS``: the data, the data and the inertia, the rotation then the
    velocities, the reverse).  Then all of it on 4x the segments (hard cubics with
    anisotropic J needed 4x), then on 2x those.
    """
    if not continuation:
        return (FromGuess(Stage.NEWTON),)
    per_rung = (
        FromGuess(Stage.NEWTON),
        FromGuess(Stage.MORE_STEPS, more_steps=4),
        FromGuess(Stage.LIFT, winding=1),
        FromGuess(Stage.LIFT, winding=-1),
        LevenbergMarquardt(),
        *(Continuation(stage) for stage in PATHS),
    )
    return per_rung + (MoreSegments(4),) + per_rung + (MoreSegments(2),) + per_rung


def walk(ctx: Context, steps: tuple[Step, ...], rung: Rung, records: list[StageRecord],
         deadline: Deadline = NO_DEADLINE) -> LevelResult | None:
    """Run ``steps`` from ``rung`` until one returns a solution (else ``None``).

    Appends a :class:`StageRecord` per step run to ``records`` and logs it at INFO
    on the ``sasaki.bvp`` logger.  ``deadline`` and ``ctx.budget`` are asked before
    each step; the budget also inside the steps (:mod:`sasaki.bvp.budget`): once it
    is spent the step stops, and ``ctx.spent`` says why.  A step that would
    allocate more than ``MEMORY_LIMIT`` fails, and the next one runs.
    """
    for step in steps:
        if deadline.expired():
            ctx.spent = "the deadline expired"
            return None
        if ctx.budget.expired():
            ctx.spent = f"time limit of {ctx.budget.seconds:g} s spent"
            return None
        t0, h0, k0 = time.perf_counter(), len(ctx.history), ctx.iterations
        ctx.c_status.clear()
        out = None
        try:
            out = step.run(ctx, rung)
        except BudgetSpent as e:
            ctx.spent = str(e)
        except TooLarge as e:
            ctx.too_large = str(e)
        segments, coarse = (out.segments, out.coarse_steps) if out else (rung.M, rung.n)
        rec = StageRecord(
            step.stage, time.perf_counter() - t0,
            float(ctx.history[-1]) if len(ctx.history) > h0 else math.nan,
            out is not None and out.solution is not None, segments, coarse,
            ctx.iterations - k0, tuple(ctx.c_status),
            out.winding if out else 0, out.s_reached if out else 0.0,
        )
        records.append(rec)
        _log.info("%s", rec)
        if ctx.spent:
            return None
        if out is not None and out.solution is not None:
            return out.solution
        if out is not None:
            rung = out.rung
    return None
