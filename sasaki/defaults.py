"""The runtime's default tolerances and time limits: one definition each.

Every function whose keyword defaults to one of these numbers cites the
constant here, so a default is changed in one place and documented once.
Units: tolerances are dimensionless unless stated (a residual's or a step's
norm in the units of the problem's scaled unknowns), times in seconds,
rotation tolerances bound ``||R^T R - I||_F`` and ``|det R - 1|``
(:func:`sasaki.validation.rotation`).  The validation's own bounds (symmetry
of ``J``, a given ``Jinv``, a quaternion's norm) are documented in
:mod:`sasaki.validation`, their one home.

Boundary-value solves (``sasaki.solve_bvp``, ``sasaki.solve_spline``, the
shooting Newton of :mod:`sasaki.bvp.shooting`)
    :data:`BVP_TOL`, :data:`STEP_TOL`, :data:`STEP_TOL_MIN_COMMAND`,
    :data:`STEP_TOL_GROUP_MIN_COMMAND`, :data:`COARSE_TOL`, :data:`OPTIMAL_TIMES_TOL`.
Integration (``sasaki.integrate``)
    :data:`INTEGRATION_RTOL`.
Direct optimal control (:mod:`sasaki.ocp`)
    :data:`OCP_TOL`.
Time limits
    :data:`TIME_LIMIT` (one solve, one sweep point), :data:`SPLINE_TIME_LIMIT`,
    :data:`OPTIMAL_TIMES_TIME_LIMIT`.
Rotations
    :data:`ROTATION_TOL` (a given rotation), :data:`STATE_ROTATION_TOL` (a
    rotation inside a state vector), :data:`GUESS_ROTATION_TOL` (a first
    guess's attitudes).
"""
from __future__ import annotations

__all__ = [
    "BVP_TOL", "STEP_TOL", "STEP_TOL_MIN_COMMAND", "STEP_TOL_GROUP_MIN_COMMAND", "COARSE_TOL",
    "OPTIMAL_TIMES_TOL",
    "INTEGRATION_RTOL", "OCP_TOL",
    "TIME_LIMIT", "SPLINE_TIME_LIMIT", "OPTIMAL_TIMES_TIME_LIMIT",
    "ROTATION_TOL", "STATE_ROTATION_TOL", "GUESS_ROTATION_TOL",
]

# --- boundary-value solves --------------------------------------------------
#: Newton's tolerance on the residual of a boundary-value solve (``tol=``)
BVP_TOL = 1e-10
#: Newton's tolerance on the step of the jet problems (``step_tol=``)
STEP_TOL = 1e-12
#: the step tolerance of the ``min_command`` problems, whose Newton steps at their
#: rounding floor are larger (``sasaki.bvp.problems.STEP_TOL_MC`` says why)
STEP_TOL_MIN_COMMAND = 1e-8
#: ... and on groups other than SO(3), whose minimum-command Jacobians are worse still
#: (``sasaki.bvp.problems.GROUP_STEP_TOL_MC`` says why)
STEP_TOL_GROUP_MIN_COMMAND = 1e-6
#: the residual tolerance of the intermediate levels of a continuation (``coarse_tol=``)
COARSE_TOL = 1e-3
#: the tolerance of the solves inside ``sasaki.spline.optimal_times``
OPTIMAL_TIMES_TOL = 1e-12

# --- integration and direct optimal control ---------------------------------
#: the relative tolerance of the adaptive RKMK DOPRI5 integration (``rtol=``)
INTEGRATION_RTOL = 1e-10
#: IPOPT's tolerance (``tol``, ``constr_viol_tol``) for the direct routes
OCP_TOL = 1e-12

# --- time limits (s) ----------------------------------------------------------
#: one boundary-value solve, and one sweep point's budget for all its solves: tens
#: of seconds at most, so that no failure hangs a user or a sweep
#: (:mod:`sasaki.bvp.budget` says why)
TIME_LIMIT = 20.0
#: one spline solve (many knots, each a boundary problem)
SPLINE_TIME_LIMIT = 60.0
#: ``optimal_times``: up to hundreds of spline solves
OPTIMAL_TIMES_TIME_LIMIT = 120.0

# --- rotations ----------------------------------------------------------------
#: ``||R^T R - I||_F`` and ``|det R - 1|`` of a rotation given as a matrix
ROTATION_TOL = 1e-9
#: the same for a rotation field of a state vector (``validation.state``)
STATE_ROTATION_TOL = 1e-8
#: the same for the attitudes of a first guess (it only starts a solve, it is not data)
GUESS_ROTATION_TOL = 1e-6
