"""Optimal control of the rigid body with first-order actuator dynamics.

:func:`solve_min_command` is the *direct* route (CasADi + IPOPT, Gauss-Legendre
collocation on SO(3)) to the minimum-command problem; see
:mod:`sasaki.ocp.direct`.  CasADi is a dependency of sasaki, imported
on the first solve (not by importing this package); a broken installation without
it raises an ``ImportError`` saying how to install it.

:func:`casadi_dynamics` exports every generated system's right-hand side as a
``casadi.Function`` (:mod:`sasaki.ocp.export`), and :mod:`sasaki.ocp.collocation`
is the SO(3) transcription for a user's own costs and constraints;
:mod:`sasaki.ocp.rigid` is the same on SE(3) and SE(2) (quaternion, or unit complex,
and position nodes).
"""
from __future__ import annotations

from .direct import OCPConvergenceError, OCPSolution, solve_min_command
from .export import casadi_dynamics

__all__ = ["solve_min_command", "OCPSolution", "OCPConvergenceError", "casadi_dynamics"]
