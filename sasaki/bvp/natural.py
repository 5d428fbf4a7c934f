"""Natural-parameter continuation of a family of boundary data (:mod:`sasaki.bvp.paths`).

The family's instances are solved at increasing ``s`` from ``s = 0``, each
from the previous solution extrapolated along the secant through the two
before (where the solution moves fast with ``s`` the previous solution alone
is too far from the next); steps in ``s`` adaptive (doubled to 1/2 on
success, halved on failure; the family is abandoned below ``1/1024`` or after
6 failed steps: a fold, against which the steps shrink to nothing).
"""
from __future__ import annotations

from .level import Context, LevelResult, solve_level
from .paths import Family
from .shooting import Iterate

__all__ = ["follow"]

_DS_MIN = 1.0 / 1024
_MAX_FAILS = 6
# a continuation step that needs more than this many Newton iterations is too long
_ITERS = 12


def follow(ctx: Context, fam: Family, M: int, n: int,
           final: bool) -> tuple[LevelResult | None, float]:
    """Follow ``fam`` from ``s = 0`` to ``s = 1`` on ``M`` segments, ``n`` coarse steps:
    ``(the solution at s = 1 or None, the largest s solved)``.  ``final``: the
    ``s = 1`` instance is solved to the final level (:func:`solve_level`), else
    only on the coarse one."""
    s, ds, it_s, fails = 0.0, 0.25, fam.start, 0
    prev = None  # the solution before it_s, and its s
    iters = min(ctx.opts.max_iter, _ITERS)
    while s < 1.0 and ds >= _DS_MIN and fails < _MAX_FAILS:
        ctx.budget.check()
        s_try = min(1.0, s + ds)
        inst = fam.instance(s_try)
        if it_s is None:
            start = ctx.guess(inst, M)[0]
        elif prev is None:
            start = it_s
        else:
            start = _secant(ctx, M, n, prev, (s, it_s), s_try)
        res = solve_level(ctx, inst, start, M, n, final and s_try == 1.0, iters=iters)
        if res.ok:
            if it_s is not None:
                prev = (s, it_s)
            s, it_s = s_try, res.iterate
            ds = min(2 * ds, 0.5)
            if s_try == 1.0:
                return res, s
        else:
            fails += 1
            # a failed step to s = 1 was clipped: halve the step actually tried
            ds = 0.5 * min(ds, 1.0 - s)
    return None, s


def _secant(ctx: Context, M: int, n: int, a: tuple, b: tuple, s_try: float) -> Iterate:
    """The start at ``s_try`` extrapolated from the solutions ``a = (s_a, z_a)`` and
    ``b = (s_b, z_b)``."""
    (s_a, z_a), (s_b, z_b) = a, b
    sh = ctx.shooter(ctx.full, M, n)
    return sh.apply(z_b, sh.difference(z_a, z_b), (s_try - s_b) / (s_b - s_a))
