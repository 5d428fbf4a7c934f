"""Optimal control of the rigid body with first-order actuator dynamics.

:func:`solve_min_command` is the *direct* route (CasADi + IPOPT, Gauss-Legendre
collocation on SO(3)) to the minimum-command problem; see
:mod:`sasaki.ocp.direct`.  CasADi is an optional dependency (the extra
``sasaki[ocp]``): importing this package does not import it, the first solve
does, and a missing CasADi raises an ``ImportError`` saying how to install it.
"""
from __future__ import annotations

from .direct import OCPConvergenceError, OCPSolution, solve_min_command

__all__ = ["solve_min_command", "OCPSolution", "OCPConvergenceError"]
