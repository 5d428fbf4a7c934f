"""Boundary-value problems on SO(3): cubics, cubics in tension, quintics in tension.

``solve_bvp(problem, T, R0, RT, Omega0, OmegaT, *, J=..., ...)`` (see
:func:`sasaki.bvp.solve.solve_bvp`) returns a :class:`BVPSolution`.
Modules: :mod:`.problems` (unknowns, residuals, cost of each problem),
:mod:`.shooting` (multiple shooting with exact RKMK8 sensitivities, damped
Newton, flat initial guess), :mod:`.instance` (the boundary data of one solve
and its flat guess), :mod:`.level` (one level solve: coarse Newton, step-count
control, chord iterations), :mod:`.ladder` (the rescue ladder: more steps,
another preimage, Levenberg-Marquardt, continuation, more segments),
:mod:`.stages` (the ladder's step names and the record of each that ran),
:mod:`.budget` (the time limit, the memory limit, the cost estimates),
:mod:`.solve` (validation, then the ladder), :mod:`.solution` (the solution
object, ``.npz`` save/load).
"""
from __future__ import annotations

from .problems import PROBLEMS, get_problem
from .solution import BVPSolution, load_solution
from .solve import solve_bvp
from .stages import Stage, StageRecord

__all__ = [
    "solve_bvp", "BVPSolution", "load_solution", "PROBLEMS", "get_problem", "Stage", "StageRecord",
]
