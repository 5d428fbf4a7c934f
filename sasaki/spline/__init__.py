"""Variational splines through many attitudes: :func:`solve_spline`.

``conditions`` (the knot and end conditions, from ``generated/knot_conditions.json``),
``newton`` (the banded Newton on the knot unknowns), ``solve`` (validation, guess,
step control), ``solution`` (:class:`SplineSolution`), ``timing`` (knot times that
minimise the cost for a given duration: :func:`optimal_times`).
"""
from .conditions import SPLINE_PROBLEMS
from .solution import SplineSolution, load_spline
from .solve import SplineWarning, solve_spline
from .timing import optimal_times

__all__ = ["SPLINE_PROBLEMS", "SplineSolution", "SplineWarning", "load_spline", "optimal_times",
           "solve_spline"]
