"""Variational splines through many attitudes (issue 13): :func:`solve_spline`.

``conditions`` (the knot and end conditions, from ``generated/knot_conditions.json``),
``newton`` (the banded Newton on the knot unknowns), ``solve`` (validation, guess,
step control), ``solution`` (:class:`SplineSolution`).
"""
from .conditions import SPLINE_PROBLEMS
from .solution import SplineSolution, load_spline
from .solve import SplineWarning, solve_spline

__all__ = ["SPLINE_PROBLEMS", "SplineSolution", "SplineWarning", "load_spline", "solve_spline"]
