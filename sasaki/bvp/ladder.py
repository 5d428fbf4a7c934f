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

import dataclasses
import functools
import logging
import math
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import direct, least_cost, select
from .arclength import Arclength
from .budget import (
    NO_DEADLINE,
    STEP_SHARE,
    BudgetSpent,
    Deadline,
    TooLarge,
    seconds_per_residual,
)
from .instance import frequency
from .level import Context, LevelResult, initial_guess, solve_level
from .natural import follow
from .paths import ARCLENGTH_PATHS, PATHS
from .product import ProductPath
from .rung import Outcome, Rung
from .stages import Stage, StageRecord

_LM_ITERS = 150  # Levenberg-Marquardt iterations without a time limit
# The lifted guess ends at x = X + 2 pi k X / |X| in the exponential chart at R0, where
# the end velocity is J_r(x)^-1 Omega1: J_r is singular at |x| = 2 pi, so for |X|
# below this (rad) the lifted guess is meaningless (its jets ran to 2e3 rad/s and its
# coarse level took the whole time budget, seed 7 #44 of the battery) and is skipped.
_LIFT_MIN_ANGLE = 0.25
_LIFT_MAX_STEPS = 4  # the lifted guess's coarse steps at most this times the rung's
# The direct rung hands its optimum to these multiples of the rung's segments in turn: a
# Newton costs little beside IPOPT, and on long segments of fast data the shooting's
# sensitivities grow too much for it (seed 90210 #33 cubic: no convergence on the 3
# segments of T = 5.1 s from an optimum it polished in 12 ms on 6)
_DIRECT_SEGMENTS = (1, 2, 4)
# The minimum-command problems: (segments, coarse steps) multiples in turn.  Their
# coarse level needs more steps: from the optimum of seed 2024 #22 (J ratio 20) Newton
# fails on the rung's 2-3 steps per segment (|F| 6 to 36 on 4 to 16 segments) and
# converges on 4x those (|F| 1e-9, the rounding floor of those data)
_COMMAND_ATTEMPTS = ((1, 1), (1, 4), (2, 4), (4, 4))
# ... and on segments short against the free body's nutation: the minimum command's
# Euler-Lagrange flow turns at the rate of instance.frequency (up to 70 1/s on the
# battery's inertia ratios near 30), and from the optimum its shooting Newton converged
# only on segments of at most ~8 rad of it (battery seed 7 #182, T = 4.1 s at 46 1/s:
# not on 5, 10 or 20 segments, in 2 s on 40; #178, T = 9.7 s at 57 1/s: not on 10 to
# 40, in 0.6 s on 80).  Those segments come right after the first attempt, each
# attempt's Newton capped (a failing one ran 40 to 60 iterations, 2 to 8 s: more than
# every converging one, which took at most 23 with its chord steps).
_COMMAND_TURNS = 8.0
_COMMAND_MAX_SEGMENTS = 160
_COMMAND_ITERS = 20
# ... and 4 on the other groups, whose attempts from the optimum converge in one to
# three Newton steps when they do (SE(3) battery seed 2024: #1, #4, #9, #15), while a
# failing one crawls at 3 to 5 s a Jacobian on its short segments (#5 on 48 segments:
# 20 iterations from |F| 8e-4 to 1e-5 in 73 s, then 2 s on 96 segments to the floor)
_GROUP_COMMAND_ITERS = 4
# ... and when no attempt converges from the optimum, IPOPT once more from it on 4x the
# intervals (the optimum's higher jets W3, W4 at the nodes, the covariant derivatives
# of its control polynomial, start Newton; seed 7 #36: on 100 intervals Newton
# stalled at |F| 5e-3 on every attempt, on 390 it converged on 80 segments)
_REFINE = 4
# ... and first, before any attempt, when the segments it needs are this many times the
# rung's or more: the optimum on the rung's intervals then resolves the flow too coarsely
_REFINE_FIRST = 4

__all__ = ["NO_DEADLINE", "Deadline", "Outcome", "Rung", "Step", "ladder", "walk"]


_log = logging.getLogger("sasaki.bvp")

class Step(Protocol):
    """A ladder step: its name, and ``run`` from the current rung."""

    @property
    def stage(self) -> Stage: ...

    def run(self, ctx: Context, rung: Rung) -> Outcome: ...


def _solved(res: LevelResult) -> LevelResult | None:
    return res if res.ok else None


@dataclass(frozen=True)
class FromGuess:
    """Coarse Newton from a flat guess, then the final level (:func:`solve_level`).

    ``more_steps``: the rung's coarse steps times this, for this step only (the
    time scale of :func:`~sasaki.bvp.instance.frequency` can still be too long).
    ``winding`` ``+1`` / ``-1``: the guess through another preimage of
    ``R0^T R1``, turning once more the way the velocities prefer / the other
    way (long horizons with fast data wind the curve around, and the flat guess
    through ``log(R0^T R1)`` is then far from every solution; any solution of
    the boundary-value problem is one: it is stationary and meets the data).
    """

    stage: Stage
    more_steps: int = 1
    winding: int = 0

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        k = 0
        if self.winding == 0:
            it, n = rung.guess, self.more_steps * rung.n
        else:
            if float(np.linalg.norm(ctx.full.X)) < _LIFT_MIN_ANGLE:
                return Outcome(None, rung, rung.M, rung.n)
            _, sign = ctx.full.lifted(1)
            k = self.winding * int(sign)
            it, jets = ctx.guess(ctx.full.lifted(k)[0], rung.M)
            n = min(max(rung.n, ctx.coarse_steps(jets, rung.M)), _LIFT_MAX_STEPS * rung.n)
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
        # each iteration costs at least one residual with its Jacobian: at most
        # STEP_SHARE of the remaining time, at least a few iterations
        one = seconds_per_residual(M2, n2, ctx.spec.n_triv, sh.backend)
        iters = int(min(_LM_ITERS, max(4, STEP_SHARE * ctx.budget.remaining() / one)))
        r = sh.levenberg_marquardt(it, ctx.opts.coarse_tol, max_iter=iters,
                                   history=ctx.state.history, best=ctx.state.best)
        ctx.state.iterations += r.iterations
        if not r.ok:
            return Outcome(None, rung, M2, n2)
        res = solve_level(ctx, ctx.full, r.iterate, M2, n2, final=True)
        return Outcome(_solved(res), rung, M2, n2)


@dataclass(frozen=True)
class Continuation:
    """Natural-parameter continuation along ``PATHS[stage]`` (:mod:`sasaki.bvp.paths`,
    :func:`~sasaki.bvp.natural.follow`), then the final level at ``s = 1``."""

    stage: Stage

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        fam = PATHS[self.stage].begin(ctx, rung)
        if fam is None:
            return Outcome(None, rung, rung.M, rung.n)
        res, s = follow(ctx, fam, rung.M, rung.n, final=True)
        return Outcome(res, rung, rung.M, rung.n, s_reached=s)


@dataclass(frozen=True)
class FromProduct:
    """SE(3): natural continuation in the metric from its product part to the metric,
    from the product solution (:class:`~sasaki.bvp.product.ProductPath`), then the
    final level at ``s = 1``; only where the solve has a product guess.  On
    ``_PRODUCT_SEGMENTS`` times the rung's segments in turn, until one reaches
    ``s = 1``."""

    stage: Stage = Stage.CONTINUATION_PRODUCT

    def applies(self, ctx: Context, rung: Rung) -> bool:
        return ctx.problem.product is not None

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        res, s, M, n = None, 0.0, rung.M, rung.n
        product = ctx.problem.product
        assert product is not None  # applies() asked for it
        for f in _PRODUCT_SEGMENTS:
            M, n = f * rung.M, rung.n
            if f != 1:  # the coarse steps of the product guess on these segments
                n = ctx.coarse_steps(initial_guess(ctx.spec, ctx.full, product, M)[1], M)
                if ctx.opts.steps is not None:
                    n = min(n, int(ctx.opts.steps))
            family = ProductPath().begin(ctx, Rung(M, rung.guess, n))
            assert family is not None  # applies() asked for the product guess
            res, s = follow(ctx, family, M, n, final=True)
            if res is not None:
                break
        return Outcome(res, rung, M, n, s_reached=s)


# The product continuation's segments, multiples of the rung's: on the SE(3) battery the
# continuation from the product solution stalled on the rung's segments of 1.4 to 2.8 s
# (seed 2026 #3 and #4 quintic in tension at s = 0.56 and 0.69) and reached s = 1 on
# twice as many
_PRODUCT_SEGMENTS = (2, 4)


@dataclass(frozen=True)
class Direct:
    """Newton from the optimum of the problem's functional (:mod:`sasaki.bvp.direct`:
    collocation and IPOPT, which meet no folds), then the final level: the answer is
    the shooting solution, the optimum only its first iterate.

    ``early``: the step applies only to data that look hard
    (:func:`~sasaki.bvp.direct.looks_hard`), else only to the others (a later
    place in the ladder); for the minimum-command problems, which compare every
    solution with the direct route's (:func:`~sasaki.bvp.direct.compares`), always
    early, from the ``initial`` curve when given.  On groups other than SO(3) always
    early too: there the continuations that follow it failed where the rung solved
    (SE(3) battery, seed 2026: the rung solved 16 of 40 problems, 0.8 to 9.7 s CPU,
    4 of them failures within 20 s without it).  IPOPT runs once per solve, with
    ``share`` of the remaining time (the rest is the shooting's); later rungs hand
    the same optimum to their segments.  A feasible optimum's cost bounds the
    answer's (:mod:`sasaki.bvp.select`).  Without CasADi the step does nothing (one
    INFO line).  On SE(3) and SE(2) the collocation is :mod:`sasaki.ocp.rigid`'s, from
    the ``initial`` curve (on SE(3) the product first guess unless the user gave one),
    and the record's note gives the optimum's cost; on a user's group the step is
    skipped with a note.
    """

    early: bool
    #: hard data rarely solve without the optimum (the battery's failures before this
    #: step), so IPOPT may take most of their time
    share: float = 0.75
    stage: Stage = Stage.DIRECT

    def applies(self, ctx: Context, rung: Rung) -> bool:
        if direct.compares(ctx.spec) or ctx.spec.group != "SO3":
            return self.early
        return direct.looks_hard(ctx.spec, ctx.params, ctx.full, rung.M) == self.early

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        st = ctx.state
        if ctx.spec.group not in direct.GROUPS:
            st.tried_direct = True
            _log.info("direct rung skipped: %s", _DIRECT_GROUPS_ONLY)
            return Outcome(None, rung, rung.M, rung.n, note=f"skipped: {_DIRECT_GROUPS_ONLY}")
        if not st.tried_direct:
            st.tried_direct = True
            st.optimum = direct.minimise(ctx.spec, ctx.params, ctx.full, rung.M,
                                         self.share * ctx.budget.remaining(),
                                         start=ctx.initial)
            if direct.compares(ctx.spec) and st.optimum is not None and st.optimum.feasible:
                # the NLP's cost is that of K = 1 (sasaki.bvp.direct.transcription)
                select.see(ctx, st.optimum.cost / ctx.K**2, _DIRECT_OPTIMUM)
        if st.optimum is None:
            return Outcome(None, rung, rung.M, rung.n)
        command = direct.compares(ctx.spec)
        # the minimum command, and the jet problems on SE(3) and SE(2), whose coupled
        # metrics turn the flow faster than the rung's segments (battery seed 2026 #22,
        # T = 1.2 s: an optimum on 8 intervals of 1 segment, 1.5e5 its cost)
        refines = command or ctx.spec.group != "SO3"
        f = _short_factor(ctx, rung, st.optimum.curve) if refines else 1
        if f >= _REFINE_FIRST:
            # shooting needs segments far shorter than the optimum's intervals: from
            # the coarse optimum every attempt there crawls (seed 7 #58: 33 s on 96
            # segments, then 4 s from the refined one), so refine it first
            self._refine(ctx, rung, _refined_segments(ctx, rung, f))
        res, M, n = self._from(ctx, rung, st.optimum.curve, command)
        if not res.ok and refines and self._refine(ctx, rung):
            # every attempt failed from the optimum: once per solve, the attempts from
            # the optimum on _REFINE times the intervals
            res, M, n = self._from(ctx, rung, st.optimum.curve, command)
        note = _optimum_note(ctx)
        if res.ok and res.floor is not None:  # sasaki.bvp.floor: say where it was accepted
            note = f"{note}; {res.floor.note()}" if note else res.floor.note()
        return Outcome(_solved(res), rung, M, n, note=note)

    def _refine(self, ctx: Context, rung: Rung, segments: int = 0) -> bool:
        """Once per solve, IPOPT again from the optimum on the intervals of ``segments``
        (default ``_REFINE`` times the rung's), which then replaces it; whether a
        refined optimum was found."""
        st = ctx.state
        if st.refined_direct or st.optimum is None:
            return False
        st.refined_direct = True
        # the minimum command off SO(3) from its optimum without the coarse run: on
        # battery seed 2024 #14 that run (256 intervals from the optimum on 128) spent
        # its 48 s share in 12 iterations, and the solve's time ran out at its floor
        finer = direct.minimise(ctx.spec, ctx.params, ctx.full, segments or _REFINE * rung.M,
                                self.share * ctx.budget.remaining(), start=st.optimum.curve,
                                coarse=not ctx.spec.group_command)
        if finer is None:
            return False
        if finer.feasible:
            select.see(ctx, finer.cost / ctx.K**2, "the refined direct optimum",
                       supersedes=_DIRECT_OPTIMUM)
        st.optimum = finer
        return True

    @staticmethod
    def _from(ctx: Context, rung: Rung, curve, command: bool) -> tuple[LevelResult, int, int]:
        """The final level from the optimum ``curve`` on each attempt's segments and
        coarse steps, until one solves: ``(result, segments, steps)`` of the last."""
        if command:
            attempts = _attempts(ctx, rung, curve, _COMMAND_ATTEMPTS, 4, 4)
        elif ctx.spec.group != "SO3":
            attempts = _attempts(ctx, rung, curve, tuple((g, 1) for g in _DIRECT_SEGMENTS), 1,
                                 _DIRECT_SEGMENTS[0])
        else:
            attempts = tuple((f, 1) for f in _DIRECT_SEGMENTS)
        for f, more in attempts:
            M = rung.M * f
            it, jets = initial_guess(ctx.spec, ctx.full, curve, M)
            n = more * ctx.coarse_steps(jets, M)
            res = solve_level(ctx, ctx.full, it, M, n, final=True,
                              iters=_command_iters(ctx) if command else None)
            if res.ok:
                break
        return res, M, n


def _refined_segments(ctx: Context, rung: Rung, f: int) -> int:
    """The segments whose intervals the first refinement of the optimum is on:
    ``_REFINE`` times the rung's, and for the minimum command on a group other than
    SO(3) at least half the short attempts' ``f`` times the rung's (at least 4
    intervals per segment of them, :func:`sasaki.bvp.direct.intervals`).  SE(3) battery
    seed 2024 #14 (T = 3.3 s, 4 segments, short attempts on 128): from the optimum on
    128 intervals Newton on 128 segments stalled at |F| 2e-5, from the one on 512 it
    reached its rounding floor of 1e-9 in two steps."""
    segments = _REFINE * rung.M
    if ctx.spec.group_command:
        segments = max(segments, f * rung.M // 2)
    return segments


def _command_iters(ctx: Context) -> int:
    """The Newton iterations of a minimum-command attempt from the optimum."""
    return _GROUP_COMMAND_ITERS if ctx.spec.group_command else _COMMAND_ITERS


def _optimum_note(ctx: Context) -> str:
    """The record's note on a group other than SO(3): the optimum's cost (the jet
    problems' records carry no cost, :func:`sasaki.bvp.select.offer`) and grid; SO(3)'s
    records stay as they were."""
    opt = ctx.state.optimum
    if ctx.spec.group == "SO3" or opt is None:
        return ""
    note = f"optimum cost {opt.cost:.10g} on {opt.stats['intervals']} intervals"
    coarse = opt.stats.get("coarse")
    if coarse:  # sasaki.bvp.direct: IPOPT first on fewer intervals, from its optimum
        note += (f" in {opt.stats['iterations']} IPOPT iterations from the optimum on "
                 f"{coarse['intervals']} ({coarse['iterations']} iterations)")
    return note


#: the name of the direct route's optimum as a cost ceiling (sasaki.bvp.select)
_DIRECT_OPTIMUM = "the direct route's optimum"
#: why the direct rung does not run on a user's group: its transcriptions
#: (sasaki.ocp.collocation, sasaki.ocp.rigid) need the group's node chart
_DIRECT_GROUPS_ONLY = "the collocation of the direct rung is on SO(3), SE(3) and SE(2) only"


def _short_factor(ctx: Context, rung: Rung, curve) -> int:
    """The power of 2 times the rung's segments that makes them at most ``_COMMAND_TURNS``
    rad of the optimum ``curve``'s :func:`~sasaki.bvp.instance.frequency` (at most
    ``_COMMAND_MAX_SEGMENTS`` segments)."""
    _, jets = initial_guess(ctx.spec, ctx.full, curve, rung.M)
    needed = ctx.data[0] * frequency(ctx.spec, ctx.params, jets) / _COMMAND_TURNS
    f = 1
    while rung.M * f < needed and rung.M * 2 * f <= _COMMAND_MAX_SEGMENTS:
        f *= 2
    return f


def _attempts(ctx: Context, rung: Rung, curve, base: tuple[tuple[int, int], ...], more: int,
              above: int) -> tuple[tuple[int, int], ...]:
    """The ``(segments, coarse steps)`` multiples of the final level from the optimum
    ``curve``: ``base``'s first, then the segments of :func:`_short_factor` and twice
    those (over ``above`` times the rung's and at most ``_COMMAND_MAX_SEGMENTS``, on
    ``more`` times the coarse steps), then the rest of ``base``; each once.

    The minimum command's ``base`` is ``_COMMAND_ATTEMPTS`` (short segments on 4 times
    the steps, over 4), the jet problems' on SE(3) and SE(2) ``_DIRECT_SEGMENTS`` on
    the level's own steps."""
    f = _short_factor(ctx, rung, curve)
    first, *rest = base
    short = [(g, more) for g in (f, 2 * f) if g > above and rung.M * g <= _COMMAND_MAX_SEGMENTS]
    return tuple(dict.fromkeys([first, *short, *rest]))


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

    Per rung, cheapest and most often successful first: Newton from the flat
    guess; for data that look hard (long, fast, anisotropic:
    :func:`~sasaki.bvp.direct.looks_hard`) Newton from the optimum of the
    functional (:class:`Direct`); natural continuation from the free motion and
    in the inertia; Newton with 4x the coarse steps; the guess wound once more
    either way; for the other data :class:`Direct` here; the other
    natural continuation paths (``PATHS``: the data, the data and the inertia,
    the rotation then the velocities, the reverse); pseudo-arclength
    continuation (``ARCLENGTH_PATHS``); Levenberg-Marquardt.  Then all of it on
    4x the segments, then on 2x those.
    """
    if not continuation:
        return (FromGuess(Stage.NEWTON),)
    first = (Stage.CONTINUATION_FREE_MOTION, Stage.CONTINUATION_INERTIA)
    per_rung: tuple[Step, ...] = (
        FromGuess(Stage.NEWTON),
        Direct(early=True),
        FromProduct(),
        *(Continuation(stage) for stage in first),
        FromGuess(Stage.MORE_STEPS, more_steps=4),
        FromGuess(Stage.LIFT, winding=1),
        FromGuess(Stage.LIFT, winding=-1),
        Direct(early=False),
        *(Continuation(stage) for stage in PATHS if stage not in first),
        *(Arclength(stage) for stage in ARCLENGTH_PATHS),
        LevenbergMarquardt(),
    )
    return per_rung + (MoreSegments(4),) + per_rung + (MoreSegments(2),) + per_rung


def _always(ctx: Context, rung: Rung) -> bool:
    return True


def walk(ctx: Context, steps: tuple[Step, ...], rung: Rung, records: list[StageRecord],
         deadline: Deadline = NO_DEADLINE) -> LevelResult | None:
    """Run ``steps`` from ``rung`` until the solution is settled (else ``None``).

    The jet problems stop at the first step that returns a solution (the SE(3)
    cubics from the product guess, if it costs more than that guess, once the
    direct rung has run too, with the cheapest: :mod:`sasaki.bvp.least_cost`); the
    minimum-command problems once the direct rung has run too, with the
    cheapest solution found that costs no more than a feasible curve seen
    (:mod:`sasaki.bvp.select`; its record is marked ``chosen``).  Appends a
    :class:`StageRecord` per step run to ``records`` and logs it at INFO on the
    ``sasaki.bvp`` logger.  ``deadline`` and ``ctx.budget`` are asked before each
    step; the budget also inside the steps (:mod:`sasaki.bvp.budget`): once it is
    spent the step stops, ``ctx.state.spent`` says why, and the cheapest solution found
    by then is returned if there is one within the ceiling.  A step that would
    allocate more than ``MEMORY_LIMIT`` fails, and the next one runs.
    """
    for step in steps:
        if not getattr(step, "applies", _always)(ctx, rung):
            continue  # not for these data: no record
        if deadline.expired():
            ctx.state.spent = "the deadline expired"
            return _chosen(ctx, records)
        if ctx.budget.expired():
            ctx.state.spent = f"time limit of {ctx.budget.seconds:g} s spent"
            return _chosen(ctx, records)
        t0, h0, k0 = time.perf_counter(), len(ctx.state.history), ctx.state.iterations
        ctx.state.c_status.clear()
        out = None
        try:
            out = step.run(ctx, rung)
        except BudgetSpent as e:
            ctx.state.spent = str(e)
        except TooLarge as e:
            ctx.state.too_large = str(e)
        segments, coarse = (out.segments, out.coarse_steps) if out else (rung.M, rung.n)
        rec = StageRecord(
            step.stage, time.perf_counter() - t0,
            float(ctx.state.history[-1]) if len(ctx.state.history) > h0 else math.nan,
            out is not None and out.solution is not None, segments, coarse,
            ctx.state.iterations - k0, tuple(ctx.state.c_status),
            out.winding if out else 0, out.s_reached if out else 0.0,
            note=out.note if out else "",
        )
        if out is not None and out.solution is not None:
            rec = dataclasses.replace(rec, cost=select.offer(ctx, out.solution, len(records)))
        records.append(rec)
        _log.info("%s", rec)
        if ctx.state.spent or (select.settled(ctx) and not least_cost.goes_on(ctx)):
            return _chosen(ctx, records)
        if out is not None:
            rung = out.rung
    return _chosen(ctx, records)


def _chosen(ctx: Context, records: list[StageRecord]) -> LevelResult | None:
    """The winner's level (:func:`sasaki.bvp.least_cost.winner`, else
    :func:`sasaki.bvp.select.winner`), its record marked."""
    w = least_cost.winner(ctx)
    if w is None:
        w = select.winner(ctx)
    if w is None:
        return None
    records[w.record] = dataclasses.replace(records[w.record], chosen=True)
    return w.result
