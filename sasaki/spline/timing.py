"""Knot times that minimise a spline's cost for a given total duration.

With only the duration ``T`` given, the interior knot times are free: the spline's
optimal cost ``V(t_1, .., t_(N-1))`` is minimised over them.  Each evaluation of
``V`` is an exact spline solve (:func:`sasaki.spline.solve_spline`), so ``V`` is
smooth where the solves stay on one branch; L-BFGS-B from uniform times, on the
segment durations ``d = T softmax(y)`` (positive, summing to ``T``), L-BFGS-B
with ``|y| <= 2`` and central differences of the exact solves as the gradient.  (The
derivative could also come from the jump of the Hamiltonian at each knot; the
differences need no more theory and cost ``2 (N - 1)`` solves a gradient, a few
milliseconds each.)
"""
from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import minimize  # type: ignore[import-untyped]

from sasaki import validation
from sasaki.bvp.budget import TimeBudget
from sasaki.defaults import OPTIMAL_TIMES_TIME_LIMIT, OPTIMAL_TIMES_TOL
from sasaki.errors import BVPConvergenceError

from . import lie
from .solution import SplineSolution
from .solve import solve_spline

__all__ = ["optimal_times"]

#: central-difference step in the softmax coordinates: the solves' costs are exact to
#: ~1e-12 relative (tol 1e-12), so the gradient is good to ~1e-8 relative
FD_STEP = 1e-4
#: bound on the softmax coordinates (see optimal_times)
BOUND = 2.0


def _times(y: np.ndarray, T: float) -> np.ndarray:
    a = np.concatenate([y, [0.0]])
    d = np.exp(a - a.max())
    return np.concatenate([[0.0], np.cumsum(T * d / d.sum())])


def optimal_times(problem: str, rotations, T: float, *, gtol: float = 1e-7,
                  max_iter: int = 60, max_solves: int = 300,
                  time_limit: float = OPTIMAL_TIMES_TIME_LIMIT,
                  **kwargs) -> tuple[SplineSolution, dict]:
    """The spline through ``rotations`` over ``[0, T]`` with cost-minimising knot times.

    Parameters
    ----------
    problem, rotations, **kwargs
        As :func:`sasaki.solve_spline` (``times`` excepted): on SE(3) and SE(2) the
        poses, with ``group=`` and ``metric=`` in ``kwargs``.
    T : float
        Total duration, ``> 0``.
    gtol, max_iter
        The optimiser's gradient tolerance (relative to the uniform-times cost)
        and iteration cap.
    max_solves, time_limit : int, float
        Caps on the spline solves and the seconds of the whole search; when one is
        reached the best times found so far are returned (``info["stopped"]``
        says which).

    Returns
    -------
    (SplineSolution, dict)
        The spline at the best times found, and ``{"uniform_cost", "cost",
        "reduction" (1 - cost / uniform_cost), "times", "solves", "iterations"}``.
    """
    T = validation.positive(T, "T")
    budget = TimeBudget(validation.positive(time_limit, "time_limit"))
    key = lie.spline_group(kwargs.get("group"), rotations, kwargs.get("system"))
    # the waypoints are checked by the first solve; here only counted (poses off SO(3))
    n = (len(validation.rotations_like(rotations, "rotations")) if key == "SO3"
         else len(lie.waypoints(rotations, key, len(rotations))))
    if n < 2:
        raise ValueError(f"rotations: at least 2 waypoints are needed, got {n}")
    kw = dict(kwargs, tol=kwargs.get("tol", OPTIMAL_TIMES_TOL))
    y0 = np.zeros(n - 2)
    uniform = solve_spline(problem, _times(y0, T), rotations, **kw)
    log: dict[str, Any] = {"solves": 1, "best": (uniform.cost, y0), "stopped": ""}
    if n == 2 or uniform.cost <= 0.0:
        # no interior knot to move, or a curve of zero cost (a geodesic of the metric
        # through every waypoint): the costs are sums of squares, so nothing is lower
        return uniform, _info(uniform, uniform, log, 0)

    def f(y):
        if budget.expired() or log["solves"] >= max_solves:
            log["stopped"] = (f"time limit of {time_limit:g} s" if budget.expired()
                              else f"{max_solves} solves")
            raise StopIteration
        log["solves"] += 1
        try:
            c = solve_spline(problem, _times(y, T), rotations,
                             time_limit=max(budget.remaining(), 1e-3), **kw).cost
        except BVPConvergenceError:
            # a trial step with a very short segment: a steep wall tells the line
            # search to take a shorter step
            return 1e6
        if c < log["best"][0]:
            log["best"] = (c, y.copy())
        return c / uniform.cost

    def grad(y):
        g = np.empty_like(y)
        for i in range(y.size):
            e = np.zeros_like(y)
            e[i] = FD_STEP
            g[i] = (f(y + e) - f(y - e)) / (2 * FD_STEP)
        return g

    it = 0
    try:
        # durations within e^(+-2 BOUND) of each other: beyond, segments so short that
        # the solves fail long before the cost could gain
        res = minimize(f, y0, jac=grad, method="L-BFGS-B", bounds=[(-BOUND, BOUND)] * y0.size,
                       options={"gtol": gtol, "maxiter": max_iter})
        it = int(res.nit)
    except StopIteration:
        pass
    best = solve_spline(problem, _times(log["best"][1], T), rotations, **kw)
    info = _info(uniform, best, log, it)
    return best, info


def _info(uniform: SplineSolution, best: SplineSolution, log: dict, iterations: int) -> dict:
    return {"uniform_cost": uniform.cost, "cost": best.cost,
            "reduction": 1.0 - best.cost / uniform.cost if uniform.cost > 0.0 else 0.0,
            "times": best.knots,
            "solves": log["solves"] + 1, "iterations": iterations, "stopped": log["stopped"]}
