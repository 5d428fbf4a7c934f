"""Which solution :func:`sasaki.solve_bvp` returns.

The jet problems (cubic, quintics) return the first solution the rescue
ladder finds, as they always have.  The minimum-command problems
(:func:`sasaki.bvp.direct.compares`) do not stop there: Newton finds
stationary curves, and on long horizons or anisotropic inertias those are
often not minimal (the paper's data at ``T = 20``: 4.4x the optimum from every
start).  So their ladder goes on until the direct rung has run, every solution
found is a :class:`Candidate` with its cost, and the answer is the cheapest
one, provided it costs no more than any feasible curve the solve has seen
(:data:`COST_RTOL`): the direct route's optimum, and a nominal ``initial``
with the problem's end data (its feed-forward command flies it exactly).
Costs here are :attr:`sasaki.bvp.BVPSolution.cost`'s, ``1/2 int |M|_J^2``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sasaki import so3
from sasaki.command import command

from . import direct
from .level import Context, LevelResult, trajectory
from .problems import STATE

__all__ = ["COST_RTOL", "Candidate", "above_ceiling", "cost", "offer", "settled", "see",
           "see_nominal", "winner"]

#: a curve "costs more" than a feasible one when above it by this much (relative): the
#: direct route's optimum differs from the shooting solution it starts by the
#: collocation error and IPOPT's tolerance (2e-7 relative on the paper's data at T = 20)
COST_RTOL = 1e-5
#: how closely a nominal's curve must meet the problem's end data to count as feasible
_ENDS_TOL = 1e-8


class Candidate(NamedTuple):
    """A solution found: the converged level, its cost (nan for the jet
    problems, which do not compare) and the index of its stage record."""

    result: LevelResult
    cost: float
    record: int


def cost(ctx: Context, res: LevelResult) -> float:
    """``1/2 int |M|_J^2`` of a converged level's curve, by the quadrature of
    :attr:`sasaki.bvp.BVPSolution.cost` (on SE(3) and SE(2) ``1/2 int |M|_I^2``,
    :meth:`~sasaki.bvp.problems.ProblemSpec.command_density`)."""
    if ctx.spec.group != "SO3":
        def density(Y):
            return ctx.spec.command_density(ctx.params, ctx.K, Y)
    else:
        J, C = np.asarray(ctx.params["J"], float), float(ctx.params["C"])

        def density(Y):
            M = command(J, C, ctx.K, *(Y[:, 9 + 3 * k : 12 + 3 * k] for k in range(3)))
            return np.einsum("mi,ij,mj->m", M, J, M)

    points = 4 if ctx.opts.method == "rk8" else 2
    return 0.5 * float(trajectory(ctx, res).quad(density, order=points))


def see(ctx: Context, value: float, what: str, supersedes: str = "") -> None:
    """A feasible curve of cost ``value`` was seen: the answer may not cost more.

    ``supersedes`` names an earlier estimate of the same curve's cost that this one
    replaces: the direct optimum on finer intervals (ladder.Direct) is the same
    optimum with less collocation error, and the coarse one's cost can sit below every
    solution of the continuous problem (seed 7 #58 of the battery: 6.5e-4 relative
    below the shooting solution on 12 intervals, 1e-7 on 48), so it must not stay
    the ceiling."""
    seen = ctx.state.seen
    seen.pop(supersedes, None)
    if math.isfinite(value):
        seen[what] = float(value)
    ctx.ceiling = min(((v, k) for k, v in seen.items()), default=(math.inf, ""))


def see_nominal(ctx: Context, initial) -> None:
    """``initial`` (a :class:`~sasaki.bvp.BVPSolution`) counts as a feasible curve when it
    meets the problem's end data: ``R``, ``Omega`` and the given torques."""
    from .solution import BVPSolution

    if not direct.compares(ctx.spec) or not isinstance(initial, BVPSolution):
        return
    inst = ctx.full
    Y = np.asarray(initial(np.array([0.0, inst.T])), float)
    ok = _ends_met(ctx.spec, Y, inst)
    for row, jets in ((0, inst.jets0), (1, inst.jetsT)):
        if "W1" in jets:
            ok = ok and np.abs(Y[row, ctx.spec.state["W1"]] - jets["W1"]).max() <= _ENDS_TOL
    if ok:
        see(ctx, initial.feedforward_cost(ctx.params["C"], ctx.K),
            "the feed-forward cost of initial")


def _ends_met(spec, Y, inst) -> bool:
    """The states ``Y`` at ``t = 0, T`` meet ``inst``'s element and velocity data."""
    if spec.group == "SO3":
        return bool(so3.distance(Y[0, :9].reshape(3, 3), inst.R0) <= _ENDS_TOL
                    and so3.distance(Y[1, :9].reshape(3, 3), inst.R1) <= _ENDS_TOL
                    and np.abs(Y[0, STATE["W0"]] - inst.Om0).max() <= _ENDS_TOL
                    and np.abs(Y[1, STATE["W0"]] - inst.Om1).max() <= _ENDS_TOL)
    G, W0 = spec.G, spec.state["W0"]
    return all(np.abs(G.log(G.between(g, G.element(Y[row])))).max() <= _ENDS_TOL
               and np.abs(Y[row, W0] - w).max() <= _ENDS_TOL
               for row, g, w in ((0, inst.R0, inst.Om0), (1, inst.R1, inst.Om1)))


def offer(ctx: Context, res: LevelResult, record: int) -> float:
    """Keep a solution the ladder found; its cost (nan for the jet problems)."""
    c = cost(ctx, res) if direct.compares(ctx.spec) else math.nan
    ctx.found.append(Candidate(res, c, record))
    return c


def winner(ctx: Context) -> Candidate | None:
    """The solution to return: the first (jet problems), or the cheapest if it costs no
    more than every feasible curve seen (``None``: none found, or all cost more)."""
    if not ctx.found:
        return None
    if not direct.compares(ctx.spec):
        return ctx.found[0]
    best = min(ctx.found, key=lambda c: c.cost)
    if best.cost > ctx.ceiling[0] * (1.0 + COST_RTOL):
        return None
    return best


def settled(ctx: Context) -> bool:
    """The ladder may stop: a solution is found and, for the problems that compare, the
    direct rung has run and the cheapest solution is within the ceiling."""
    if not direct.compares(ctx.spec):
        return bool(ctx.found)
    return ctx.tried_direct and winner(ctx) is not None


def above_ceiling(ctx: Context) -> str:
    """Why the solutions found were refused (``""``: none was)."""
    if not ctx.found or winner(ctx) is not None:
        return ""
    best = min(c.cost for c in ctx.found)
    return (f"the cheapest stationary curve found costs {best:.6g}, above "
            f"{ctx.ceiling[1]} ({ctx.ceiling[0]:.6g})")
