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

On SE(3) and SE(2) (``ProblemSpec.group``, :func:`get_problem` with ``group=``)
the four jet families are the same problems on the group's systems
(``se3_cubic``, ``se3_cubic_tension``, ``se3_quintic_tension``, ...): ``R`` is the
group element (``n_mat`` entries, ``ProblemSpec.state``), every jet a
``d``-vector (``ProblemSpec.dim``), the metric the parameter ``I``.  They add the
plain geodesic, ``geodesic`` on ``<prefix>_geodesic``: unknown ``W0`` at
``t = 0``, only the element matched at ``T`` (cost ``1/2 int |W0|_I^2``).  The
three minimum-command problems are posed on ``<prefix>_min_command`` with the
same ends: the wrench ``w = I W1`` in place of the torque, the command
``K M = I (C (W2 - nabla_W0 W1) + W1)``, the cost ``1/2 int |M|_I^2``
(:meth:`ProblemSpec.command`), and the natural condition of a free wrench end
again ``M = 0``, ``W2 = A W1`` with ``A = nabla_Omega - I/C`` in the metric's
connection (``sasaki.derive.min_command``: the boundary terms of the
Euler-Poincare form are the SO(3) ones with ``ad`` in place of the cross product).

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

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from sasaki import so3
from sasaki.connection import nabla_basis
from sasaki.defaults import STEP_TOL, STEP_TOL_GROUP_MIN_COMMAND, STEP_TOL_MIN_COMMAND
from sasaki.group import DEFAULT_GROUP, SE2, SE3, Group
from sasaki.layouts import GROUP_SIZES

__all__ = ["ProblemSpec", "PROBLEMS", "GROUP_PROBLEMS", "COMMAND_PROBLEMS", "GROUPS",
           "get_problem", "group_key",
           "user_problem"]


def _triv(dim: int) -> dict[str, slice]:
    """Field -> slice of the trivialised layout (the element as ``dim``, then ``W0..``)."""
    return {"R": slice(0, dim), **{f"W{k}": slice(dim * (k + 1), dim * (k + 2))
                                   for k in range(5)}}


def _state(dim: int, n_mat: int) -> dict[str, slice]:
    """Field -> slice of the state layout (the element's ``n_mat`` entries, then ``W0..``)."""
    return {"R": slice(0, n_mat), **{f"W{k}": slice(n_mat + dim * k, n_mat + dim * (k + 1))
                                     for k in range(5)}}


# field -> triv slice of the SO(3) jet systems (R first, then W0..); a problem on another
# group has its own (ProblemSpec.triv, ProblemSpec.state), "R" naming its element
TRIV = _triv(3)
STATE = _state(3, 9)

#: the groups a problem is posed on: key of sasaki.layouts.GROUP_SIZES -> the Group
GROUPS: dict[str, Group] = {"SO3": DEFAULT_GROUP, "SE3": SE3(), "SE2": SE2()}
#: the prefix of each group's system names (sasaki.layouts.GROUP_SYSTEMS)
_PREFIX = {"SE3": "se3", "SE2": "se2"}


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
    #: the configuration group, a key of :data:`sasaki.layouts.GROUP_SIZES` (or a user
    #: group's name, :attr:`user`)
    group: str = "SO3"
    #: a user's group (:class:`sasaki.group.MatrixGroup`, :func:`user_problem`), or None
    user: Any = None

    @property
    def G(self) -> Group:
        """The configuration group (:mod:`sasaki.group`)."""
        return GROUPS[self.group] if self.user is None else self.user

    @property
    def dim(self) -> int:
        """The dimension ``d`` of the algebra: every jet is a ``d``-vector."""
        return GROUP_SIZES[self.group][0] if self.user is None else int(self.user.dim)

    @property
    def n_mat(self) -> int:
        """The entries of the group element's matrix at the start of a state."""
        return GROUP_SIZES[self.group][1] if self.user is None else int(self.user.n_mat)

    @property
    def metric(self) -> str:
        """The name of the metric parameter of the problem's system: ``"J"`` (SO(3),
        the inertia) or ``"I"`` (the group systems)."""
        return "J" if self.group == "SO3" else "I"

    @functools.cached_property
    def triv(self) -> dict[str, slice]:
        """Field -> slice of the trivialised layout (``"R"``: the element)."""
        return TRIV if self.group == "SO3" else _triv(self.dim)

    @functools.cached_property
    def state(self) -> dict[str, slice]:
        """Field -> slice of the state layout (``"R"``: the element)."""
        return STATE if self.group == "SO3" else _state(self.dim, self.n_mat)

    @property
    def n(self):
        return self.n_mat + self.dim * (self.order + 1)

    @property
    def n_triv(self):
        return self.dim * (self.order + 2)

    def unknown_cols(self):
        return np.concatenate([np.arange(self.n_triv)[self.triv[f]] for f in self.unknown])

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
        d = self.dim
        E, P = np.eye(d * len(self.written)), np.eye(d * len(self.read))
        if "M" not in self.matched:
            return E, P
        lam = 1.0 / params["C"]
        if self.group != "SO3":
            return self._group_linear_maps(params, Omega0, Omega1)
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

    def _group_linear_maps(self, params, Omega0, Omega1) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`linear_maps` of a minimum-command problem on a group: ``A = nabla_Omega -
        I/C`` with the connection of the metric ``I`` (:func:`sasaki.connection.nabla_basis`)."""
        d, lam = self.dim, 1.0 / params["C"]
        N = nabla_basis(self.G, np.asarray(params["I"], float))
        A0, A1 = (np.einsum("i,ijk->jk", np.asarray(w, float), N) - lam * np.eye(d)
                  for w in (Omega0, Omega1))
        E = np.eye(d * len(self.written))
        if self.name == "min_command":
            E = np.zeros((4 * d, 3 * d))
            E[0:d, 0:d], E[d:2 * d, 0:d] = np.eye(d), A0
            E[2 * d:, d:] = np.eye(2 * d)
        P = np.zeros((2 * d, 3 * d))
        P[0:d, 0:d] = np.eye(d)
        P[d:, d:2 * d], P[d:, 2 * d:] = -A1, np.eye(d)
        return E, P

    @property
    def commands(self) -> bool:
        """A minimum-command problem (:data:`COMMAND_PROBLEMS`), on any group."""
        return self.name in COMMAND_PROBLEMS

    @property
    def group_command(self) -> bool:
        """A minimum-command problem on a group other than SO(3), whose shooting
        Jacobian is ill-conditioned past SO(3)'s (:data:`GROUP_STEP_TOL_MC`): its own
        step test, Newton budget from the optimum, refinement and acceptance at the
        rounding floor (:mod:`sasaki.bvp.ladder`, :mod:`sasaki.bvp.level`,
        :mod:`sasaki.bvp.floor`)."""
        return self.commands and self.group != "SO3"

    def command(self, params, K: float, W0, W1, W2) -> np.ndarray:
        """The command ``M = I (C (W2 - nabla_W0 W1) + W1) / K`` of the actuator
        ``C wdot + w = K M`` along jets ``W0, W1, W2`` (rows, shape (m, d)), the wrench
        ``w = I W1`` (on SO(3) :func:`sasaki.command.command`, ``I = J``)."""
        if self.group == "SO3":
            from sasaki.command import command

            return command(np.asarray(params["J"], float), float(params["C"]), K, W0, W1, W2)
        I = np.asarray(params["I"], float)  # noqa: E741
        N = nabla_basis(self.G, I)
        W0, W1, W2 = (np.atleast_2d(np.asarray(w, float)) for w in (W0, W1, W2))
        nab = np.einsum("mi,ijk,mk->mj", W0, N, W1)
        return (float(params["C"]) * (W2 - nab) + W1) @ I.T / K

    def command_density(self, params, K: float, Y) -> np.ndarray:
        """``|M|_I^2 = M^T I M`` (SO(3): ``M^T J M``) of :meth:`command` at states ``Y``
        (m, n): the integrand of the minimum-command cost ``1/2 int |M|_I^2``."""
        I = np.asarray(params[self.metric], float)  # noqa: E741
        M = self.command(params, K, *(Y[:, self.state[f"W{k}"]] for k in range(3)))
        return np.einsum("mi,ij,mj->m", M, I, M)

    def cost_weights(self, params):
        """Weights ``(w0, w1, w2)`` of ``|W0|_J^2, |W1|_J^2, |W2|_J^2`` (before the 1/2)."""
        if self.name == "geodesic":
            return (1.0, 0.0, 0.0)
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


#: the problems on the groups other than SO(3): the four jet families and the plain
#: geodesic (unknown ``W0`` at ``t = 0``, only the element matched at ``T``); their
#: systems are ``<prefix>_<system>`` (``se3_cubic``, ...)
GROUP_PROBLEMS = ("geodesic", "cubic", "cubic_tension", "quintic_tension",
                  "natural_quintic_tension")
#: the minimum-command problems (the same names on SE(3) and SE(2), whose systems are
#: ``se3_min_command``, ``se2_min_command``; not on a user's group, which has no
#: generated minimum-command system)
COMMAND_PROBLEMS = ("min_command", "min_command_clamped", "min_command_mixed")
_GEODESIC = ProblemSpec("geodesic", "geodesic", 0, ("W0",), (), (), ())


def group_key(group) -> str:
    """The key of :data:`sasaki.layouts.GROUP_SIZES` of ``group``: a key itself
    (``"SO3"``, ``"SE3"``, ``"SE2"``) or one of the groups of :mod:`sasaki.group`
    (``SO3()``, ``SE3()``, ``SE2()``); ``None`` is SO(3).  Anything else is a
    ``ValueError`` naming it."""
    if group is None:
        return "SO3"
    if isinstance(group, str) and group in GROUPS:
        return group
    for key, G in GROUPS.items():
        if not isinstance(group, str) and type(group) is type(G) and group == G:
            return key
    raise ValueError(f"group must be one of {', '.join(GROUPS)} or sasaki.group.SO3(), SE3(), "
                     f"SE2(), got {group!r}")


def get_problem(name, group="SO3") -> ProblemSpec:
    """The problem ``name`` on ``group`` (:func:`group_key`; default SO(3))."""
    key = group_key(group)
    if key != "SO3":
        if name not in GROUP_PROBLEMS + COMMAND_PROBLEMS:
            raise ValueError(f"unknown problem {name!r} on {key}; expected one of "
                             f"{', '.join(GROUP_PROBLEMS + COMMAND_PROBLEMS)}")
        return _on_group(name, key)
    if name == "geodesic":
        raise ValueError("the geodesic problem is posed on SE3 and SE2 (group='SE3' or "
                         "'SE2'); on SO(3) it is the free rigid body")
    try:
        return PROBLEMS[name]
    except KeyError:
        raise ValueError(
            f"unknown problem {name!r}; expected one of {', '.join(PROBLEMS)} "
            "(the plain quintic is quintic_tension with eps1 = eps2 = 0)"
        ) from None


@functools.cache
def _on_group(name: str, key: str) -> ProblemSpec:
    """The SO(3) problem ``name`` (or the geodesic) on the group ``key``: its system the
    group's system of the same family."""
    spec = _GEODESIC if name == "geodesic" else PROBLEMS[name]
    step_tol = GROUP_STEP_TOL_MC if spec.commands else GROUP_STEP_TOL
    return dataclasses.replace(spec, group=key, system=f"{_PREFIX[key]}_{spec.system}",
                               relative_residual=True, step_tol=step_tol)


def user_problem(name: str, group: Group, prefix: str) -> ProblemSpec:
    """The problem ``name`` (one of :data:`GROUP_PROBLEMS`) on a user's group
    (:mod:`sasaki.derive.lie.user`): ``group`` its :class:`sasaki.group.MatrixGroup`,
    ``prefix`` its name, the system ``<prefix>_<family>``."""
    if name not in GROUP_PROBLEMS:
        raise ValueError(f"unknown problem {name!r} on {prefix}; expected one of "
                         f"{', '.join(GROUP_PROBLEMS)}")
    spec = _GEODESIC if name == "geodesic" else PROBLEMS[name]
    return dataclasses.replace(spec, group=prefix, system=f"{prefix}_{spec.system}",
                               user=group, relative_residual=True, step_tol=GROUP_STEP_TOL)


#: The step test of every problem on a group other than SO(3), whose residual test is
#: relative to the jets' size at the nodes (``relative_residual``): the minimum
#: command's tests (:data:`STEP_TOL_MC`).  A twist's translation part is as large as the
#: motion is fast, and its jets with it: on the SE(3) battery (seed 2026 #67, T = 0.59
#: s, 9 m, costs 9e5 and 5.5e6) both quintics stalled at |F| 2e-9 on 8 segments, spent
#: their 20 s there, and solved in 0.15 s with these tests.  SO(3)'s problems keep
#: theirs.
GROUP_STEP_TOL = STEP_TOL_MC
#: ... and of the minimum-command problems there.  Their jets W3, W4 reach 1e4 to 2e5 on
#: the SE(3) battery (the mass block of the metric against its inertia), and their
#: shooting Jacobian's condition number is ~1e13 after row and column equilibration
#: (seed 2024 #5 on 48 segments): from the direct optimum Newton reaches the floor in
#: one step (#15 on 96 segments: |F| 4e-5 to 2.7e-11), and every later step there is
#: rounding noise of 4e-7 to 6e-7 of ``|z|_inf`` (numpy Newton steps at |F| 2e-9 to
#: 4e-11), which ``STEP_TOL_MC`` refuses: #10 and #15 spent their 120 s at |F| 1e-11
#: to 1e-10 and failed.  With 1e-6 both solve in 6 to 9 s, at the direct optimum's cost
#: to 1.4e-8 (#10) and 1e-10 (#15).  The returned curve meets ``|F| <= tol``, or
#: its measured rounding floor where that lies above ``tol`` (:mod:`sasaki.bvp.floor`).
GROUP_STEP_TOL_MC = STEP_TOL_GROUP_MIN_COMMAND
