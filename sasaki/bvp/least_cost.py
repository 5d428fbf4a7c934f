"""The least-cost check of the SE(3) cubics: the answer no dearer than the product guess.

Newton from the product first guess (:mod:`sasaki.bvp.product`) converges to a
stationary curve of the cost, not always to its minimum: on 3 of the 100 pairs of
``benchmarks/bench_se3.py --parts cubic`` it found a cubic that turns 4 to 38 rad
where the product curve turns 0.9 to 1.4 rad, at 1.26 to 3.3 times the product
curve's own cost, dearer than Belta and Kumar's projected cubic too.  The product
curve meets every boundary datum of the problem in the true metric (its end poses,
and its end twists are the data's), so its cost in the true metric bounds the
least cost from above: a solution that costs more is no minimiser.  Then the
ladder goes on to the direct rung (IPOPT's minimiser from the first guess, then
Newton from its optimum, :class:`sasaki.bvp.ladder.Direct`) and the cheapest
solution found is returned (from it: 0.36 to 0.82 times the product curve's cost
on those pairs).

The cost is the problem's ``1/2 int w0 |W0|_I^2 + w1 |W1|_I^2``
(:meth:`~sasaki.bvp.problems.ProblemSpec.cost_weights`): the cubic and the cubic
in tension, whose costs need no jet above ``W1``.  The product curve carries the
jets of its product metric ``P`` (:class:`~sasaki.bvp.product.ProductCurve`); its
body twist ``W0`` is the curve's own whatever the metric, and ``W1 = W0' +
nabla_{W0} W0`` in either, so the true metric's ``W1`` is the product's plus
``nabla^I_{W0} W0 - nabla^P_{W0} W0`` of the algebra's connections,
``nabla_X X = -I^-1 ad_X^T I X``.  Not applied when the solve starts
from the user's ``initial=`` (the user chose the branch) or on SO(3) (no product
guess), so SO(3) solves are unchanged.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.integrate

from ..connection import self_nabla
from ..tableaux import gauss_legendre
from . import direct, select
from .level import Context, LevelResult
from .product import ProductCurve

__all__ = ["MARGIN", "PRODUCT_GUESS", "applies", "curve_cost", "goes_on", "solution_cost", "winner"]

#: the name of the product guess's cost among the feasible curves seen (sasaki.bvp.select)
PRODUCT_GUESS = "the product guess"
#: the Gauss-Legendre points per piece, and the pieces per second (at least 4), of the
#: product curve's cost: evaluating the product curve is most of the check's time
_POINTS, _PIECES_PER_SECOND = 6, 2.0
#: a solution "costs more" than the product guess when above it by this much (relative):
#: far above both quadratures' error, far below the dearer cubics' excess (26 % to 3.3x
#: on the bench), so the check never fires where the product guess is the solution
MARGIN = 1e-3


def applies(ctx: Context) -> bool:
    """Whether the solve checks its first solution against the product guess: an
    SE(3) cubic or cubic in tension started from the product first guess, unless the
    guess is exact (its product metric is the metric to rounding: Newton's solution is
    then the guess itself, of the same cost, so the check cannot fire; it would cost
    a third of such a solve)."""
    if ctx.spec.name not in ("cubic", "cubic_tension") or direct.compares(ctx.spec):
        return False  # before the product: reading it makes a deferred one
    product = ctx.problem.product
    return (isinstance(product, ProductCurve) and isinstance(ctx.initial, ProductCurve)
            and not _close(product.metric, ctx.params["I"]))


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.allclose(a, b, rtol=1e-12, atol=0)`` of two arrays of one shape, without its
    dispatch (a tenth of the small check's time): ``|a - b| <= 1e-12 |b|`` or equal
    (equal infinities, as ``isclose``)."""
    return bool(((np.abs(a - b) <= 1e-12 * np.abs(b)) | (a == b)).all())


def _density(spec, params: dict, W0: np.ndarray, W1: np.ndarray) -> np.ndarray:
    """``w0 |W0|_I^2 + w1 |W1|_I^2`` at every row (without the 1/2)."""
    I = np.asarray(params["I"], float)  # noqa: E741
    w0, w1, _ = spec.cost_weights(params)
    return (w0 * np.einsum("mi,ij,mj->m", W0, I, W0)
            + w1 * np.einsum("mi,ij,mj->m", W1, I, W1))


def curve_cost(spec, params: dict, curve: ProductCurve, T: float) -> float:
    """``1/2 int_0^T w0 |W0|_I^2 + w1 |W1|_I^2`` of the product ``curve`` in the metric
    ``params["I"]`` (module docstring), by Gauss-Legendre on equal pieces."""
    pieces = max(4, int(math.ceil(_PIECES_PER_SECOND * T)))
    x, w = gauss_legendre(_POINTS)
    h = T / pieces
    t = ((np.arange(pieces)[:, None] + x[None, :]) * h).ravel()
    Y = np.asarray(curve.stacked(t), float)
    W0, W1 = Y[:, spec.state["W0"]], Y[:, spec.state["W1"]]
    W1 = W1 + self_nabla(spec.G, params["I"], W0) - self_nabla(spec.G, curve.metric, W0)
    return 0.5 * h * float(np.tile(w, pieces) @ _density(spec, params, W0, W1))


def solution_cost(ctx: Context, res: LevelResult) -> float:
    """The cost of a converged level's curve, by Simpson's rule on each segment's steps
    (scipy's, with its end correction on an odd count): the states there are at hand,
    where the Gauss points of :attr:`sasaki.bvp.BVPSolution.cost` need a partial step
    each (1 ms of the 15 ms of an easy solve's CPU), and its error, O(h^4), is far
    inside :data:`MARGIN`."""
    sh, s0, s1 = res.shooter, ctx.spec.state["W0"], ctx.spec.state["W1"]
    assert res.outs is not None  # a converged level keeps its segments' states
    total = 0.0
    for i in range(sh.M):
        Y = res.outs[i][0]
        total += scipy.integrate.simpson(_density(ctx.spec, ctx.params, Y[:, s0], Y[:, s1]),
                                         x=sh.segment_times(i, res.steps))
    return 0.5 * total


def _ceiling(ctx: Context) -> float:
    """The product guess's cost, computed once per solve and kept among the feasible
    curves seen."""
    if PRODUCT_GUESS not in ctx.state.seen:
        product = ctx.problem.product
        assert isinstance(product, ProductCurve)  # applies() asked for it
        select.see(ctx, curve_cost(ctx.spec, ctx.params, product, ctx.data[0]),
                   PRODUCT_GUESS)
    return ctx.state.seen.get(PRODUCT_GUESS, math.inf)


def _cheapest(ctx: Context) -> tuple[select.Candidate, float]:
    costs = [solution_cost(ctx, c.result) for c in ctx.found]
    k = int(np.argmin(costs))
    return ctx.found[k], costs[k]


def goes_on(ctx: Context) -> bool:
    """Whether the ladder goes on past its solutions: the check applies, the direct
    rung has not run yet, and every solution found costs more than the product guess
    (by more than :data:`MARGIN`)."""
    if not ctx.found or ctx.tried_direct or not applies(ctx):
        return False
    return _cheapest(ctx)[1] > _ceiling(ctx) * (1.0 + MARGIN)


def winner(ctx: Context) -> select.Candidate | None:
    """The cheapest solution found where the check applies and found more than one,
    else ``None`` (:func:`sasaki.bvp.select.winner` decides)."""
    if len(ctx.found) < 2 or not applies(ctx):
        return None
    return _cheapest(ctx)[0]
