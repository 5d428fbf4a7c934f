"""Pseudo-arclength continuation: a ladder step that follows a path through its folds.

Natural-parameter continuation (:class:`~sasaki.bvp.ladder.Continuation`)
solves ``F(z; s) = 0`` at increasing ``s`` and stops where the branch it
follows turns back (a fold: ``dF/dz`` singular, the branch exists only for
``s`` below the fold).  Keller's pseudo-arclength method parametrises the
branch by its arclength instead: from a point ``(z, s)`` with unit tangent
``tau`` it predicts ``(z, s) + h tau`` and corrects with Newton on the
bordered system

    [ dF/dz  dF/ds ] [dz]   [-F]
    [ tau_z  tau_s ] [ds] = [ 0]

(corrections orthogonal to the tangent), which stays regular at a fold.  The
branch can turn back through ``s`` and, at a second fold, forward again: an
S-shaped branch reaches ``s = 1`` where natural continuation stalls.  When a
corrected point passes ``s = 1``, the point at ``s = 1`` on the secant is the
start of the final level (:func:`~sasaki.bvp.level.solve_level`).

Everything runs on the rung's coarse level: ``dF/dz`` is the shooting
Jacobian (the generated C kernel), ``dF/ds`` a forward difference of two
plain residuals.  ``z`` lives on the group; steps are applied by the shooter's
retraction, and a tangent is carried to the next point unchanged (a
predictor only needs to be close).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .budget import STEP_SHARE
from .level import Context, solve_level
from .natural import follow
from .paths import ARCLENGTH_PATHS, Family, FreeMotionPath
from .rung import Outcome, Rung
from .shooting import Iterate
from .stages import Stage

__all__ = ["Arclength"]

_H0 = 0.1  # first arclength step (the tangent is a unit vector)
_H_MIN = 1.0 / 512  # below this the branch is abandoned
_H_MAX = 1.0
_MAX_POINTS = 2000  # corrected points before the branch is abandoned (the budget ends it first)
_STALL = 150  # points without a new largest s before the branch is abandoned (it circles)
_MAX_CORRECTOR = 6  # Newton iterations of one corrector
_DELTA = 1e-6  # forward-difference step of dF/ds
_MOVE = 0.5  # the largest predicted change of any coordinate of z (radians, rad/s^k)
_S_MIN = -0.5  # a branch that turns this far back from s = 0 is abandoned


@dataclass(frozen=True)
class Arclength:
    """Pseudo-arclength continuation along ``ARCLENGTH_PATHS[stage]``, then the final
    level at ``s = 1``."""

    stage: Stage

    def run(self, ctx: Context, rung: Rung) -> Outcome:
        fam = ARCLENGTH_PATHS[self.stage].begin(ctx, rung)
        done = Outcome(None, rung, rung.M, rung.n)
        if fam is None:
            return done
        branch = _Branch(ctx, fam, rung.M, rung.n)
        start = _start(ctx, fam, rung.M, rung.n)
        if start is None:
            return done
        found, s_max = branch.follow(start)
        if found is None:
            return done._replace(s_reached=s_max)
        res = solve_level(ctx, ctx.full, found, rung.M, rung.n, True)
        return Outcome(res if res.ok else None, rung, rung.M, rung.n, s_reached=1.0)


def _start(ctx: Context, fam: Family, M: int, n: int) -> Iterate | None:
    """The branch's point at ``s = 0`` on the coarse level: Newton from the family's
    start (or the flat guess), else natural continuation from the free motion."""
    inst = fam.instance(0.0)
    it = fam.start if fam.start is not None else ctx.guess(inst, M)[0]
    res = solve_level(ctx, inst, it, M, n, False, iters=12)
    if res.ok:
        return res.iterate
    if fam.start is not None:
        return None
    free = FreeMotionPath.of(inst, M, n, ctx.opts.method)
    if free is None:
        return None
    got, _ = follow(ctx, free, M, n, final=False)
    return None if got is None else got.iterate


class _Branch:
    """The solution branch ``F(z; s) = 0`` of one family on ``M`` segments, ``n`` steps."""

    def __init__(self, ctx: Context, fam: Family, M: int, n: int) -> None:
        self.ctx, self.fam, self.M, self.n = ctx, fam, M, n
        self.until = time.perf_counter() + STEP_SHARE * ctx.budget.remaining()
        self.tol = min(ctx.opts.coarse_tol, 1e-6)  # close to the branch: tangents stay true

    def _shooter(self, s: float):
        return self.ctx.shooter(self.fam.instance(s), self.M, self.n, keep=False)

    def parts(self, z: Iterate, s: float):
        """``(F, dF/dz, dF/ds, shooter)`` at ``(z, s)``."""
        sh = self._shooter(s)
        F, Jz, _ = sh.residual(z, jac=True)
        Fd, _, _ = self._shooter(s + _DELTA).residual(z, jac=False)
        return F, Jz, (Fd - F) / _DELTA, sh

    def follow(self, z: Iterate) -> tuple[Iterate | None, float]:
        """From ``(z, 0)`` along the branch until it passes ``s = 1``: ``(iterate at s = 1
        from the secant, None when the branch was abandoned; the largest s reached)``."""
        s, h, s_max, since = 0.0, _H0, 0.0, 0
        F, Jz, Fs, sh = self.parts(z, s)
        tau = _tangent(Jz, Fs, np.r_[np.zeros(Fs.size), 1.0])
        if tau is None:
            return None, s_max
        for _ in range(_MAX_POINTS):
            self.ctx.budget.check()
            if time.perf_counter() > self.until:
                return None, s_max
            move = h * float(np.abs(tau[:-1]).max())
            hh = h if move <= _MOVE else h * _MOVE / move
            got = self._correct(z, s, tau, hh, sh)
            if got is None:
                h *= 0.5
                if h < _H_MIN:
                    return None, s_max
                continue
            z_n, s_n, step, F, Jz, Fs, sh_n = got
            if s_n >= 1.0:
                theta = (1.0 - s) / (s_n - s)
                return sh.apply(z, theta * step), 1.0
            t_n = _tangent(Jz, Fs, tau)
            if t_n is None or s_n < _S_MIN:
                return None, s_max
            z, s, tau, sh = z_n, s_n, t_n, sh_n
            since = 0 if s > s_max else since + 1
            if since > _STALL:
                return None, s_max
            s_max = max(s_max, s)
            h = min(2.0 * h, _H_MAX)
        return None, s_max

    def _correct(self, z: Iterate, s: float, tau: np.ndarray, h: float, sh):
        """Predictor ``h tau`` from ``(z, s)`` and Newton on the bordered system; ``None``
        when it does not converge to ``|F|_inf <= tol``."""
        step = h * tau
        z_k, s_k = sh.apply(z, step[:-1]), s + float(step[-1])
        fn_prev = math.inf
        for _ in range(_MAX_CORRECTOR):
            F, Jz, Fs, sh_k = self.parts(z_k, s_k)
            if not (np.isfinite(F).all() and np.isfinite(Jz).all()):
                return None
            fn = sh_k.norm(F, z_k)
            self.ctx.history.append(fn)
            if fn <= self.tol:
                return z_k, s_k, step, F, Jz, Fs, sh_k
            if not fn < fn_prev:
                return None
            fn_prev = fn
            A = np.block([[Jz, Fs[:, None]], [tau[None, :]]])
            try:
                d = np.linalg.solve(A, np.r_[-F, 0.0])
            except np.linalg.LinAlgError:
                return None
            if not np.isfinite(d).all():
                return None
            z_k, s_k = sh_k.apply(z_k, d[:-1]), s_k + float(d[-1])
            step = step + d
        return None


def _tangent(Jz: np.ndarray, Fs: np.ndarray, prev: np.ndarray) -> np.ndarray | None:
    """The unit tangent of the branch, ``[dF/dz dF/ds] tau = 0``, oriented along ``prev``."""
    A = np.block([[Jz, Fs[:, None]], [prev[None, :]]])
    try:
        t = np.linalg.solve(A, np.r_[np.zeros(Fs.size), 1.0])
    except np.linalg.LinAlgError:
        return None
    norm = float(np.linalg.norm(t))
    if not (math.isfinite(norm) and norm > 0.0):
        return None
    t /= norm
    return t if float(t @ prev) >= 0.0 else -t
