"""The least-cost check of the SE(3) cubics: the answer no dearer than the product guess.

Newton from the product first guess (:mod:`sasaki.bvp.product`) converges to a
stationary curve of the cost, not always to its minimum: on 3 of the 100 pairs of
``benchmarks/bench_se3.py --parts cubic`` it found a cubic that turns 4 to 38 rad
where the product curve turns 0.9 to 1.4 rad, at 1.3 to 3.3 times the product
curve's own cost, dearer than Belta and Kumar's projected cubic too.  The product
curve meets every boundary datum of the problem in the true metric (its end poses,
and its end twists are the data's), so its cost in the true metric bounds the
least cost from above: a solution that costs more is no minimiser.  Then the
ladder goes on to the direct rung (IPOPT's minimiser from the first guess, then
Newton from its optimum, :class:`sasaki.bvp.ladder.Direct`) and the cheapest
solution found is returned (from it: 0.27 to 0.41 times the product curve's cost
on those pairs).

The cost is the problem's ``1/2 int w0 |W0|_I^2 + w1 |W1|_I^2``
(:meth:`~sasaki.bvp.problems.ProblemSpec.cost_weights`): the cubic and the cubic
in tension, whose costs need no jet above ``W1``.  The product curve carries the
jets of its product metric ``P`` (:class:`~sasaki.bvp.product.ProductCurve`); its
body twist ``W0`` is the curve's own whatever the metric, and ``W1 = W0' +
nabla_{W0} W0`` in either, so the true metric's ``W1`` is the product's plus
``(N_I - N_P)(W0, W0)``, ``N`` the algebra's connection
(:func:`~sasaki.bvp.direct.group_nabla_basis`).  Not applied when the solve starts
from the user's ``initial=`` (the user chose the branch) or on SO(3) (no product
guess), so SO(3) solves are unchanged.
"""
from __future__ import annotations

import math

import numpy as np

from ..tableaux import gauss_legendre
from . import direct, select
from .level import Context, LevelResult, trajectory
from .product import ProductCurve

__all__ = ["PRODUCT_GUESS", "applies", "curve_cost", "goes_on", "solution_cost", "winner"]

#: the name of the product guess's cost among the feasible curves seen (sasaki.bvp.select)
PRODUCT_GUESS = "the product guess"
#: the Gauss-Legendre points per piece, and the pieces per second, of the product
#: curve's cost (4 on 8 pieces agreed with 801 samples to 3e-9 relative on the bench)
_POINTS, _PIECES_PER_SECOND = 4, 4.0


def applies(ctx: Context) -> bool:
    """Whether the solve checks its first solution against the product guess: an
    SE(3) cubic or cubic in tension started from the product first guess."""
    return (ctx.spec.name in ("cubic", "cubic_tension") and not direct.compares(ctx.spec)
            and isinstance(ctx.problem.product, ProductCurve)
            and isinstance(ctx.initial, ProductCurve))


def curve_cost(spec, params: dict, curve: ProductCurve, T: float) -> float:
    """``1/2 int_0^T w0 |W0|_I^2 + w1 |W1|_I^2`` of the product ``curve`` in the metric
    ``params["I"]`` (module docstring), by Gauss-Legendre on equal pieces."""
    I = np.asarray(params["I"], float)  # noqa: E741
    pieces = max(8, int(math.ceil(_PIECES_PER_SECOND * T)))
    x, w = gauss_legendre(_POINTS)
    h = T / pieces
    t = ((np.arange(pieces)[:, None] + x[None, :]) * h).ravel()
    Y = np.asarray(curve(t), float)
    W0, W1 = Y[:, spec.state["W0"]], Y[:, spec.state["W1"]]
    dN = direct.group_nabla_basis(spec.G, I) - direct.group_nabla_basis(spec.G, curve.metric)
    W1 = W1 + np.einsum("mi,ijk,mk->mj", W0, dN, W0)
    w0, w1, _ = spec.cost_weights(params)
    dens = (w0 * np.einsum("mi,ij,mj->m", W0, I, W0)
            + w1 * np.einsum("mi,ij,mj->m", W1, I, W1))
    return 0.5 * h * float(np.tile(w, pieces) @ dens)


def solution_cost(ctx: Context, res: LevelResult) -> float:
    """The cost of a converged level's curve, by the quadrature of
    :attr:`sasaki.bvp.BVPSolution.cost`."""
    I = np.asarray(ctx.params["I"], float)  # noqa: E741
    w0, w1, _ = ctx.spec.cost_weights(ctx.params)
    s0, s1 = ctx.spec.state["W0"], ctx.spec.state["W1"]

    def density(Y):
        W0, W1 = Y[:, s0], Y[:, s1]
        return (w0 * np.einsum("mi,ij,mj->m", W0, I, W0)
                + w1 * np.einsum("mi,ij,mj->m", W1, I, W1))

    points = 4 if ctx.opts.method == "rk8" else 2
    return 0.5 * float(trajectory(ctx, res).quad(density, order=points))


def _ceiling(ctx: Context) -> float:
    """The product guess's cost, computed once per solve and kept among the feasible
    curves seen."""
    if PRODUCT_GUESS not in ctx.state.seen:
        select.see(ctx, curve_cost(ctx.spec, ctx.params, ctx.problem.product, ctx.data[0]),
                   PRODUCT_GUESS)
    return ctx.state.seen.get(PRODUCT_GUESS, math.inf)


def _cheapest(ctx: Context) -> tuple[select.Candidate, float]:
    costs = [solution_cost(ctx, c.result) for c in ctx.found]
    k = int(np.argmin(costs))
    return ctx.found[k], costs[k]


def goes_on(ctx: Context) -> bool:
    """Whether the ladder goes on past its solutions: the check applies, the direct
    rung has not run yet, and every solution found costs more than the product guess
    (by more than :data:`sasaki.bvp.select.COST_RTOL`)."""
    if not ctx.found or ctx.tried_direct or not applies(ctx):
        return False
    return _cheapest(ctx)[1] > _ceiling(ctx) * (1.0 + select.COST_RTOL)


def winner(ctx: Context) -> select.Candidate | None:
    """The cheapest solution found where the check applies and found more than one,
    else ``None`` (:func:`sasaki.bvp.select.winner` decides)."""
    if len(ctx.found) < 2 or not applies(ctx):
        return None
    return _cheapest(ctx)[0]
