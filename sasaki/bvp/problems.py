"""The four boundary-value problems: which system, which unknown jets, which residuals.

Trivialised coordinates (``System.triv_layout``) of the jet systems: the
rotation ``R`` as 3 (``R -> R exp(hat(theta))``), then ``W0, W1, ...`` as
3-vectors.  ``TRIV[field]`` below is the slice of each field.

=========================  =================  ================  ================
problem                    system             unknown at t = 0  matched at t = T
=========================  =================  ================  ================
``cubic``                  ``cubic``          W1, W2            R, W0
``cubic_tension``          ``cubic_tension``  W1, W2            R, W0
``quintic_tension``        ``quintic_tension``  W2, W3, W4      R, W0, W1
``natural_quintic_tension`` ``quintic_tension`` W1, W3, W4      R, W0, W2 (= 0)
``min_command``            ``min_command``    W1, W3, W4        R, W0, M (= 0)
``min_command_clamped``    ``min_command``    W2, W3, W4        R, W0, W1
``min_command_mixed``      ``min_command``    W2, W3, W4        R, W0, M (= 0)
=========================  =================  ================  ================

Known at t = 0: ``R0, W0 = Omega0`` and ``W1 = W1_0`` (quintic) or ``W2 = 0``
(natural quintic).  The cost functionals (body components, ``|v|_J^2 = v^T J v``):

* cubic: ``1/2 int |W1|_J^2``;  cubic in tension: ``1/2 int eps^2 |W0|_J^2 + |W1|_J^2``;
* quintic in tension (both): ``1/2 int eps1^2 |W0|_J^2 + eps2^2 |W1|_J^2 + |W2|_J^2``
  (the paper's optimal-control functional, with ``u = W2``);
* minimum command (both): ``1/2 int |M|_J^2``, ``K M = J (C (W2 - nabla_W0 W1) + W1)``
  (``sasaki.derive.functionals``).

The torque of the actuated body is ``tau = J W1``.  ``min_command_clamped``
gives it at both ends (``W1 = J^-1 tau``), ``min_command_mixed`` at ``t = 0``
only (the plant starts from a known torque).  ``min_command`` leaves it free,
and its natural boundary condition (``generated/equations.md``) is ``M = 0``
at both ends: ``W2 = A W1`` with ``A = nabla_Omega - I/C`` at the end's
``Omega``.  The conditions are linear in the jets, so the shooting kernel
takes them as matrices (:meth:`ProblemSpec.linear_maps`): at ``t = 0`` the
unknowns ``W1, W3, W4`` set ``W1, W2 = A(Omega0) W1, W3, W4``, and at ``T``
the rows are ``W0 - Omega1`` and ``W2 - A(Omega1) W1``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sasaki import so3
from sasaki.defaults import STEP_TOL, STEP_TOL_MIN_COMMAND

__all__ = ["ProblemSpec", "PROBLEMS", "get_problem"]

# field -> triv slice, the same for every jet system (R first, then W0..)
TRIV = {"R": slice(0, 3), **{f"W{k}": slice(3 + 3 * k, 6 + 3 * k) for k in range(5)}}
STATE = {"R": slice(0, 9), **{f"W{k}": slice(9 + 3 * k, 12 + 3 * k) for k in range(5)}}


@dataclass(frozen=True)
class ProblemSpec:
    name: str
    system: str
    order: int  # 2 (cubic: jets W0..W2) or 4 (quintic: W0..W4)
    unknown: tuple[str, ...]  # jets unknown at t = 0
    known0: tuple[str, ...]  # vector jets fixed at t = 0 (besides R)
    matched: tuple[str, ...]  # vector jets matched at t = T (besides R)
    scalars: tuple[str, ...]  # system scalar parameters
    #: jets written by the unknowns at t = 0 and read by the rows at T (default:
    #: ``unknown`` and ``matched``); they differ when the conditions mix jets
    start_fields: tuple[str, ...] = ()
    end_fields: tuple[str, ...] = ()
    #: the default segment length of the shooting (``segments = ceil(T / length)``):
    #: the minimum-command flow is far more nonlinear over a segment (its J^3
    #: weights).  On the paper's data (T = 2) Newton from the flat guess took 43
    #: iterations on one segment and 4 to 6 on 2 to 4; 2 segments (1 s,
    #: :data:`SEGMENT_MC`) were the fastest (2.8 ms against 3.2 ms on 3, thread
    #: time), and on the 18 of the first 40 battery problems of seed 2024 with the
    #: paper's J both 0.7 and 1 s solved all 18
    segment_length: float = 2.0
    #: the default ``step_tol`` of :func:`sasaki.solve_bvp`: the last Newton step
    #: ``<= step_tol * max(1, |z|_inf)`` (see :data:`STEP_TOL_MC`)
    step_tol: float = STEP_TOL
    #: the residual test relative to the jets' size at the nodes
    #: (:meth:`sasaki.bvp.shooting.Shooter.norm`; see :data:`STEP_TOL_MC`)
    relative_residual: bool = False

    @property
    def n(self):
        return 9 + 3 * (self.order + 1)

    @property
    def n_triv(self):
        return 3 + 3 * (self.order + 1)

    def unknown_cols(self):
        return np.concatenate([np.arange(18)[TRIV[f]] for f in self.unknown])

    @property
    def written(self) -> tuple[str, ...]:
        return self.start_fields or self.unknown

    @property
    def read(self) -> tuple[str, ...]:
        return self.end_fields or self.matched

    def linear_maps(self, params, Omega0, Omega1) -> tuple[np.ndarray, np.ndarray]:
        """``(E, P)``: the start state's written jets are ``E u0`` (shape=[3 w, 3 k]) and
        the end rows ``P yend[read] - targets`` (shape=[3 m, 3 r]); identities for a
        problem whose conditions are plain jets."""
        E, P = np.eye(3 * len(self.written)), np.eye(3 * len(self.read))
        if "M" not in self.matched:
            return E, P
        lam = 1.0 / params["C"]
        if self.name == "min_command":
            E = np.zeros((12, 9))
            E[0:3, 0:3] = np.eye(3)
            E[3:6, 0:3] = so3.nabla_matrix(params["J"], Omega0) - lam * np.eye(3)
            E[6:12, 3:9] = np.eye(6)
        P = np.zeros((6, 9))
        P[0:3, 0:3] = np.eye(3)
        P[3:6, 3:6] = -(so3.nabla_matrix(params["J"], Omega1) - lam * np.eye(3))
        P[3:6, 6:9] = np.eye(3)
        return E, P

    def cost_weights(self, params):
        """Weights ``(w0, w1, w2)`` of ``|W0|_J^2, |W1|_J^2, |W2|_J^2`` (before the 1/2)."""
        if self.name == "cubic":
            return (0.0, 1.0, 0.0)
        if self.name == "cubic_tension":
            return (params["eps"] ** 2, 1.0, 0.0)
        return (params["eps1"] ** 2, params["eps2"] ** 2, 1.0)


#: The segment length of the minimum-command problems (see ProblemSpec.segment_length).
SEGMENT_MC = 1.0
#: The Newton step test of the minimum-command problems.  Their residual test is
#: relative to the jets' size at the nodes (``relative_residual``,
#: :meth:`sasaki.bvp.shooting.Shooter.norm`): their W3, W4 reach 1e2 to 3e3 on
#: anisotropic bodies, and the continuity rows of those jets then carry rounding of
#: 1e-10 to 1e-9 (battery seed 2024 #188: W3 1.1e-10, W4 6.9e-10 at |W4| 400 to
#: 2700), above an absolute 1e-10.  Their shooting Jacobian is far worse conditioned
#: than the jet problems' (~3e9 on battery problems with inertia ratios 5 to 30), so
#: at the floor every further Newton step is rounding noise, measured up to a few
#: 1e-9 relative (seed 2024 #158 on 40 segments: 44 such steps at |F| 2e-12 to 6e-12,
#: none below 1e-10).  1e-8 accepts those steps and loses nothing where Newton
#: converges quadratically: the step that passes the test is applied, and the
#: iterate's error after it is of the order of its square.  The returned curve still
#: meets ``|F| <= tol`` and is checked against the continuous data
#: (tests/battery.py ``check``).
STEP_TOL_MC = STEP_TOL_MIN_COMMAND

PROBLEMS = {
    "cubic": ProblemSpec("cubic", "cubic", 2, ("W1", "W2"), ("W0",), ("W0",), ()),
    "cubic_tension": ProblemSpec(
        "cubic_tension", "cubic_tension", 2, ("W1", "W2"), ("W0",), ("W0",), ("eps",)
    ),
    "quintic_tension": ProblemSpec(
        "quintic_tension", "quintic_tension", 4, ("W2", "W3", "W4"), ("W0", "W1"),
        ("W0", "W1"), ("eps1", "eps2"),
    ),
    "natural_quintic_tension": ProblemSpec(
        "natural_quintic_tension", "quintic_tension", 4, ("W1", "W3", "W4"), ("W0", "W2"),
        ("W0", "W2"), ("eps1", "eps2"),
    ),
    "min_command": ProblemSpec(
        "min_command", "min_command", 4, ("W1", "W3", "W4"), ("W0",), ("W0", "M"), ("C",),
        start_fields=("W1", "W2", "W3", "W4"), end_fields=("W0", "W1", "W2"),
        segment_length=SEGMENT_MC, step_tol=STEP_TOL_MC, relative_residual=True,
    ),
    "min_command_clamped": ProblemSpec(
        "min_command_clamped", "min_command", 4, ("W2", "W3", "W4"), ("W0", "W1"),
        ("W0", "W1"), ("C",), segment_length=SEGMENT_MC, step_tol=STEP_TOL_MC,
        relative_residual=True,
    ),
    "min_command_mixed": ProblemSpec(
        "min_command_mixed", "min_command", 4, ("W2", "W3", "W4"), ("W0", "W1"),
        ("W0", "M"), ("C",), end_fields=("W0", "W1", "W2"), segment_length=SEGMENT_MC,
        step_tol=STEP_TOL_MC, relative_residual=True,
    ),
}


def get_problem(name) -> ProblemSpec:
    try:
        return PROBLEMS[name]
    except KeyError:
        raise ValueError(
            f"unknown problem {name!r}; expected one of {', '.join(PROBLEMS)} "
            "(the plain quintic is quintic_tension with eps1 = eps2 = 0)"
        ) from None
