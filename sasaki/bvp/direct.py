"""The direct rung of :func:`sasaki.solve_bvp`: minimise the problem's functional itself.

The functionals of the four jet problems (:mod:`sasaki.bvp.problems`; the
paper's ``E^(1)``, eq. ``cubic_in_tension_variational_principle``, and
``E^(2)``, eq. ``quintic_in_tension_variational_principle``) are
``1/2 int sum_k w_k |W_k|_J^2`` with the weights of
:meth:`~sasaki.bvp.problems.ProblemSpec.cost_weights` and the covariant jets
``W_0 = Omega``, ``W_{k+1} = D_t W_k = Wdot_k + nabla_{W_0} W_k`` (the
connection of :func:`sasaki.so3.nabla_matrix`).  They are bounded below and
coercive, so a minimiser exists and solves the Euler-Lagrange equations; a
direct method meets no folds.  With ``p = order / 2`` (1: cubic, 2:
quintic), ``v = (W_0 .. W_{p-1})`` is the state, ``u = W_p`` the control::

    Rdot = R hat(W_0),   Wdot_k = W_{k+1} - nabla_{W_0} W_k   (k < p),

transcribed by Gauss-Legendre collocation (:mod:`sasaki.ocp.collocation`, the
machinery of :func:`sasaki.solve_min_command`) and solved with IPOPT.  The
given ends are the problem's (``R``, ``W_0`` and, for the clamped quintic,
``W_1``); the natural quintic leaves ``W_1`` free at both ends, and its
natural condition ``J W_2 = 0`` comes out of the optimum.

The optimum is only a first guess: :func:`minimise` returns a curve whose
jets at the shooting nodes start the multiple-shooting Newton
(:class:`sasaki.bvp.ladder.Direct`), so the answer is the shooting solution
with all its checks.  The higher jets ``W_{p+1} ..`` at the nodes are the
covariant derivatives of the control polynomial.

On SE(3) and SE(2) the same functionals in the metric ``I`` (twists ``(omega, v)``,
the connection ``nabla_a b = 1/2 ([a, b] - I^-1 (ad_a^T I b + ad_b^T I a))`` from
the group's ``ad``, :func:`sasaki.connection.nabla_basis`) are transcribed by
:mod:`sasaki.ocp.rigid` (at the nodes the position and the attitude's spin: a unit
quaternion on SE(3), a unit complex number of the half angle on SE(2), the group's
:data:`sasaki.ocp.rigid.CHARTS`) and started from the solve's ``initial`` curve
(on SE(3) the product first guess, :mod:`sasaki.bvp.product`), else the flat guess;
:func:`rigid_transcription`, :func:`rigid_states`.
"""
from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sasaki import so3
from sasaki.ocp import collocation as col
from sasaki.ocp import rigid
from sasaki.ocp.plant import min_command_transcription, rigid_min_command_transcription

from ..connection import nabla_basis
from .budget import ipopt_limit
from .budget import now as budget_now
from .flat import euclidean_guess
from .instance import Instance, frequency
from .level import curve_states
from .problems import ProblemSpec

__all__ = ["DirectResult", "GROUPS", "HARD_TURNS", "MAX_INTERVALS", "available", "compares",
           "intervals", "looks_hard", "minimise", "rigid_states",
           "rigid_transcription", "transcription"]

Array = NDArray[np.float64]
_log = logging.getLogger("sasaki.bvp")

#: Gauss points per interval: order 2 d = 10 at the nodes, so the intervals can be
#: long (``_PER_RADIAN``) and the NLP small
DEGREE = 5
#: intervals per radian of ``T * frequency`` (``sasaki.bvp.instance.frequency``: the
#: fastest rate of the guess's jets and of the free body's nutation; it overestimates
#: the optimum's rates).  Seed 2024 #33 quintic (T lambda = 660 rad): 0.5 (330
#: intervals) and 0.25 (168) gave optima Newton polished, IPOPT in 18 s and 8 s;
#: 0.125 (84) gave one outside Newton's basin (|F| 76)
_PER_RADIAN = 0.25
#: the same on the other groups, whose frequency is twice the metric rate
#: (``sasaki.bvp.instance.metric_rate``).  With the eigenvalue ratio of the metric in
#: its place (kg m^2 against kg, up to 100 in the SE(3) battery) seed 2026 #5 cubic
#: got 378 intervals and IPOPT ran out of time after 73 iterations; with the metric
#: rate (T lambda = 161 rad: the floor, 48 intervals) it solved in 22 iterations,
#: 1.3 s CPU.  The battery's first 10 per type of seed 2026: 32/40 before, 35/40
#: with the metric rate here and in the coarse steps, 36/40 with twice it in both
#: and 0.125 per radian here (the same intervals)
_PER_RADIAN_RIGID = 0.125
#: intervals per shooting segment at least (h <= 0.25 s on the default 2 s segments):
#: on the paper's data and four easy battery problems the optimum is then within
#: 3e-6 of the shooting solution (R, W0 .. W_p) and 3e-11 in cost, against 7e-5 and
#: 2e-8 at 4 (tests/test_bvp_direct.py)
_MIN_PER_SEGMENT = 8
#: the most intervals the rung builds: 6x the hardest of the battery's 2,400 solves (168,
#: T lambda = 660 rad); beyond it the NLP's build alone takes seconds
MAX_INTERVALS = 1000
#: seconds per interval of building the NLP and a few IPOPT iterations (measured 0.3 s
#: to build 168 intervals, 0.1 s per iteration there): less time left skips the rung
_SECONDS_PER_INTERVAL = 5e-3
#: IPOPT's tolerance (its scaled KKT error): the optimum only starts Newton
TOL = 1e-8
_MAX_ITER = 500
#: SE(3) and SE(2): IPOPT first on 1/_COARSE of the intervals (at least
#: _MIN_COARSE_PER_SEGMENT per segment), with at most _COARSE_SHARE of the rung's time;
#: from its optimum the run on all of them took 3 iterations (battery seed 2026 #12
#: quintic in tension: 117 iterations, 18.6 s of CPU on the 96 intervals from the
#: product guess)
_COARSE = 4
_MIN_COARSE_PER_SEGMENT = 4
_COARSE_SHARE = 0.75
#: ... on NLPs of this many intervals or more: below, building a second NLP costs more
#: than IPOPT's iterations save (the benchmark's body in water on 8 intervals: 0.2 s a
#: solve, 0.3 s with a coarse run on 4)
_COARSE_FROM = 32
#: ... and from the coarse optimum the run on all of them gets this many iterations
#: before it runs again from the first guess: on seed 2026 #83 cubic (T = 5.8 s, 10 m,
#: a fast flow) the coarse optimum on 12 intervals led the run on 39 through 500
#: iterations (16 s) to a cost of 11.1, where from the product guess it took 29
#: iterations (1.5 s) to 10.02; the longest converging runs from a coarse optimum took
#: 130 and 197 iterations (seed 2026 #12 cubic in tension and cubic, which then solve
#: in 15 and 17 s of the battery's 20; at 40 the former failed)
_FROM_COARSE_ITER = 250
#: IPOPT's statuses of a converged run
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: the largest constraint violation (and distance of R(T) from R1, rad) of a usable optimum
_FEASIBLE = 1e-4
#: ``T * frequency`` (rad) from which the data look hard (:func:`looks_hard`): in the
#: battery's seeds 2024, 7 and 90210 (2,400 solves) 13 of the 14 failures of the
#: ladder without this rung were above 150 (not seed 7 #122: 22), and so were its 12
#: slowest successes
HARD_TURNS = 150.0
_PROBLEMS = ("cubic", "cubic_tension", "quintic_tension", "natural_quintic_tension")
#: the minimum-command problems and their torque ends (:mod:`sasaki.ocp.direct`)
_COMMAND_ENDS = {"min_command": "free", "min_command_clamped": "clamped",
                 "min_command_mixed": "mixed"}
#: the largest constraint violation (and distance of R(T) from R1, rad) of an optimum
#: whose cost counts as that of a feasible curve (:attr:`DirectResult.feasible`)
_VERIFIED = 1e-8
#: The minimum-command problems of SE(3) and SE(2) start IPOPT from their
#: multipliers' least-squares estimate, whatever its size (``constr_mult_init_max``;
#: IPOPT's default 1e3 discards a larger estimate for zeros), when the run with the
#: default has not converged in ``_ZEROED_MULT_ITER`` iterations, and always from a
#: coarse optimum.  The multipliers are the plant's costates, of the command cost's
#: scale (1e-3 to 1e5 on the SE(3) battery).  Started at zero, the first Newton steps
#: ignore the dynamics' curvature and each iteration refactorises the KKT matrix for
#: its inertia many times (seed 2024 #18 on 56 intervals: 315 ms an iteration against
#: 61 ms from the estimate): on seed 2024 #0-19 from the natural quintic's curve 5
#: of the 20 first runs then failed (#1: 440 iterations, out of time at cost 6e4)
#: where the estimate converged (#1: 79 iterations, cost 1583).  But the estimate's
#: runs also ended at dearer optima where the default's converged (#10: 800 against
#: 2.57 in 100 iterations, #15: 22.4 against 0.513 in 85), so the default runs first
_COMMAND_MULT_INIT_MAX = 1e20
_ZEROED_MULT_ITER = 150
#: the groups the rung transcribes (SE(3) and SE(2): :mod:`sasaki.ocp.rigid`,
#: :func:`_minimise_rigid`)
GROUPS = ("SO3", *rigid.CHARTS)


@functools.cache
def available() -> bool:
    """CasADi is importable: the switch of the direct rung.  CasADi is a dependency of
    sasaki, so only a broken installation (or a test that switches the rung off to
    exercise the rest of the ladder) sees ``False``."""
    try:
        col.casadi_module()
    except ImportError:
        return False
    return True


def _nabla_basis(J: Array) -> Array:
    """``N[i] = nabla_matrix(J, e_i)``, shape (3, 3, 3): ``nabla_a b = sum_i a_i N[i] b``
    (the connection is linear in ``a``), so CasADi expressions reuse so3's formula."""
    return np.array([so3.nabla_matrix(J, e) for e in np.eye(3)])


def _ca_nabla(ca: Any, N: Array, a: Any, b: Any) -> Any:
    return sum(a[i] * ca.mtimes(ca.DM(N[i]), b) for i in range(len(N)))


def transcription(spec: ProblemSpec, params: dict, inst: Instance, N: int,
                  degree: int = DEGREE) -> col.Transcription:
    """The collocation problem of ``spec``'s functional with ``inst``'s data on ``N``
    intervals (module docstring; the minimum-command problems: the plant of
    :func:`sasaki.ocp.plant.min_command_transcription` with ``K = 1``, which only
    scales the cost)."""
    if spec.name in _COMMAND_ENDS:
        return _command_transcription(spec, params, inst, N, degree)
    p = spec.order // 2
    J = np.asarray(params["J"], float)
    Nb, w = _nabla_basis(J), spec.cost_weights(params)

    def rhs(ca: Any, v: Any, u: Any) -> Any:
        W = [v[3 * k : 3 * k + 3] for k in range(p)] + [u]
        return ca.vertcat(*(W[k + 1] - _ca_nabla(ca, Nb, W[0], W[k]) for k in range(p)))

    def lagrangian(ca: Any, v: Any, u: Any) -> Any:
        W = [v[3 * k : 3 * k + 3] for k in range(p)] + [u]
        Jd = ca.DM(J)
        return 0.5 * sum(wk * ca.dot(W[k], ca.mtimes(Jd, W[k])) for k, wk in enumerate(w) if wk)

    free = np.full(3, np.nan)
    v0, v1 = [inst.Om0], [inst.Om1]
    if p == 2:
        v0.append(inst.jets0.get("W1", free))
        v1.append(inst.jetsT.get("W1", free))
    return col.Transcription(inst.T, inst.R0, inst.R1, N, col.Gauss.of_degree(degree), 3 * p, 3,
                             rhs, lagrangian, np.concatenate(v0), np.concatenate(v1))


def intervals(spec: ProblemSpec, params: dict, inst: Instance, M: int) -> int:
    """Collocation intervals for ``M`` shooting segments: a multiple of ``M``, at least
    ``_MIN_PER_SEGMENT`` per segment and ``_PER_RADIAN`` per radian of ``T *
    frequency`` (the flat guess's jets and the free body's nutation bound
    ``(l_max / l_min - 1) |W_0|``).  That bound is far above the optimum's own rates:
    its velocity turns slowly instead of following the free body's nutation.  So
    ``h lambda = 4`` rad is no step of the linear theory (where the Gauss method
    of order ``2 d = 10`` has the local error ``~1.4e-6 (h lambda)^11``, 1e-6 at
    ``h lambda = 1``); the measured check is the optimum's distance from the
    shooting solution it starts (tests/test_bvp_direct.py), and that Newton's
    basin is wide.  On easy data the floor of 8 intervals per segment rules.
    """
    rate = _PER_RADIAN if spec.group == "SO3" else _PER_RADIAN_RIGID
    per = max(_MIN_PER_SEGMENT, math.ceil(rate * _turns(spec, params, inst, M) / M))
    return per * M


def _turns(spec: ProblemSpec, params: dict, inst: Instance, M: int) -> float:
    """``T * frequency`` of the flat guess on ``M`` segments (radians); the parameters'
    rates alone (zero jets) where the flat problem's linear system is singular in floats."""
    try:
        _, jets = euclidean_guess(spec, params, inst.T, inst.X, inst.Om0, inst.Om1,
                                  *inst.guess_jets(), [inst.T * i / M for i in range(M + 1)])
    except np.linalg.LinAlgError:
        # a minimum command with T / C of tens: the flat modes e^(t / C) swamp the
        # others and the elimination meets an exact zero; 1 / C still sets the rate
        jets = np.zeros((M + 1, spec.order + 1, spec.dim))
    return inst.T * frequency(spec, params, jets)


def looks_hard(spec: ProblemSpec, params: dict, inst: Instance, M: int) -> bool:
    """The data look hard for the shooting from the flat guess: ``T * frequency`` (the
    turns of the fastest rate, :func:`intervals`) at least ``HARD_TURNS``.  Then the
    direct rung runs right after Newton from the flat guess."""
    return _turns(spec, params, inst, M) >= HARD_TURNS


def compares(spec: ProblemSpec) -> bool:
    """The solve compares every solution it finds with the direct route's: the
    minimum-command problems.  Their Euler-Lagrange equations have many stationary
    curves that are not minimal (on the paper's data at ``T = 20``, Newton from every
    start and segment count converges to one 5x the optimum), so every horizon and
    every inertia is at risk, and the direct rung (one NLP of a few hundred
    intervals, a fraction of a second) always runs, right after Newton."""
    return spec.name in _COMMAND_ENDS


def _command_transcription(spec: ProblemSpec, params: dict, inst: Instance, N: int,
                           degree: int) -> col.Transcription:
    J = np.asarray(params["J"], float)
    # the given torques J W1 (clamped: both ends, mixed: t = 0; the free ends: none)
    tau0, tauT = (None if W is None else J @ W
                  for W in (inst.jets0.get("W1"), inst.jetsT.get("W1")))
    return min_command_transcription(inst.T, inst.R0, inst.R1, inst.Om0, inst.Om1, J,
                                     params["C"], 1.0, tau0, tauT, N, col.Gauss.of_degree(degree))


def _curve_start(spec: ProblemSpec, params: dict, curve: Callable[[Array], Array]) -> col.Guess:
    """The minimum-command NLP's initial point read off ``curve(t) -> states``: ``R``,
    ``v = (W0, J W1)`` and the feed-forward command ``u`` (``K = 1``) of its jets (the
    jets it lacks are zero)."""
    from sasaki.command import command

    J = np.asarray(params["J"], float)

    def guess(t: Array) -> tuple[Array, Array, Array]:
        Y = np.asarray(curve(t), float)
        W = np.zeros((len(t), 3, 3))
        k = min(3, (Y.shape[1] - 9) // 3)
        W[:, :k] = Y[:, 9 : 9 + 3 * k].reshape(len(t), k, 3)
        v = np.concatenate((W[:, 0], W[:, 1] @ J.T), axis=1)
        return Y[:, :9].reshape(-1, 3, 3), v, command(J, params["C"], 1.0, *W.transpose(1, 0, 2))

    return guess


def _flat_curve(spec: ProblemSpec, params: dict, inst: Instance) -> Callable[[Array], Array]:
    """The flat guess as a curve ``t -> states (m, 9 + 3 (order + 1))``."""

    def curve(t: Array) -> Array:
        x, jets = euclidean_guess(spec, params, inst.T, inst.X, inst.Om0, inst.Om1,
                                  *inst.guess_jets(), t)
        R = inst.R0 @ so3.exp(x)
        return np.concatenate((R.reshape(-1, 9), jets.reshape(len(t), -1)), axis=1)

    return curve


def _flat_start(spec: ProblemSpec, params: dict, inst: Instance) -> col.Guess:
    """The NLP's initial point: the flat guess (:func:`~sasaki.bvp.flat.euclidean_guess`)."""
    p = spec.order // 2

    def guess(t: Array) -> tuple[Array, Array, Array]:
        x, jets = euclidean_guess(spec, params, inst.T, inst.X, inst.Om0, inst.Om1,
                                  *inst.guess_jets(), t)
        return inst.R0 @ so3.exp(x), jets[:, :p].reshape(len(t), 3 * p), jets[:, p]

    return guess


@dataclass(frozen=True)
class DirectResult:
    """IPOPT's optimum: ``curve(t) -> states (m, n)`` (the jet system's layout), its
    ``cost`` (the minimum-command problems: with ``K = 1``), IPOPT's ``stats``
    (:func:`sasaki.ocp.collocation.run_ipopt`) and ``end_error``, the distance of its
    ``R(T)`` from ``R1`` (rad)."""

    curve: Callable[[Array], Array]
    cost: float
    stats: dict
    end_error: float = math.nan

    @property
    def feasible(self) -> bool:
        """The optimum meets the constraints to ``_VERIFIED``: its cost is that of a
        curve with the data (to the collocation's error), which the solve's answer
        must not exceed."""
        return self.stats["infeasibility"] <= _VERIFIED and self.end_error <= _VERIFIED


def _states(spec: ProblemSpec, J: Array, P: col.Transcription, sol: col.Unpacked,
            t: Array) -> Array:
    """The states ``(m, 9 + 3 (order + 1))`` of the optimum at ``t``: ``R`` row-major, the
    jets of the polynomials, and ``W_{p+1} .. W_order`` as the covariant derivatives
    ``D_t u = udot + nabla_{W_0} u`` of the control polynomial (and ``D_t`` of those)."""
    p, c, h = spec.order // 2, P.col.c, P.h
    t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, P.T)
    k = np.minimum((t / h).astype(int), P.N - 1)
    s = t / h - k
    Dx, Du = col.differentiation_matrix(c), col.differentiation_matrix(c[1:])
    Nb = _nabla_basis(J)
    out = np.empty((len(t), 9 + 3 * (spec.order + 1)))
    for kk in np.unique(k):
        m = k == kk
        Lx, Lu = col.lagrange(c, s[m]), col.lagrange(c[1:], s[m])
        X, U = sol.X[kk], sol.U[kk]
        W0 = Lx @ X[:, 3:6]
        W0dot = Lx @ (Dx @ X[:, 3:6]) / h
        u = [Lu @ U, Lu @ (Du @ U) / h, Lu @ (Du @ (Du @ U)) / h**2]  # u, u', u''
        jets = [(Lx @ X[:, 3 + 3 * j : 6 + 3 * j]) for j in range(p)] + [u[0]]
        nab = np.einsum("mi,ijk->mjk", W0, Nb)  # nabla_{W0} as a matrix per time
        nab_dot = np.einsum("mi,ijk->mjk", W0dot, Nb)
        if spec.order > p:  # D_t u
            jets.append(u[1] + np.einsum("mjk,mk->mj", nab, u[0]))
        if spec.order > p + 1:  # D_t^2 u = u'' + nabla_{W0'} u + 2 nabla_{W0} u' + nabla^2 u
            jets.append(u[2] + np.einsum("mjk,mk->mj", nab_dot, u[0])
                        + 2.0 * np.einsum("mjk,mk->mj", nab, u[1])
                        + np.einsum("mjk,mkl,ml->mj", nab, nab, u[0]))
        R = sol.R_nodes[kk] @ so3.exp(Lx @ X[:, 0:3])
        out[m, :9] = R.reshape(-1, 9)
        out[m, 9:] = np.concatenate(jets[: spec.order + 1], axis=1)
    return out


def _command_states(params: dict, P: col.Transcription, sol: col.Unpacked, t: Array) -> Array:
    """The states ``(m, 24)`` of the minimum-command optimum at ``t``: ``R``, ``W0 =
    Omega``, ``W1 = J^-1 tau`` and ``W_{k+1} = D_t W_k``, with the time derivatives of
    ``Omega`` and ``tau`` from the plant (``K = 1``) and those of ``M`` from its
    polynomial."""
    J, C = np.asarray(params["J"], float), float(params["C"])
    Jinv, Nb = np.linalg.inv(J), _nabla_basis(J)
    R, v, _ = col.evaluate(P, sol, t)
    t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, P.T)
    k = np.minimum((t / P.h).astype(int), P.N - 1)
    s = t / P.h - k
    Du = col.differentiation_matrix(P.col.c[1:])
    M = np.empty((3, len(t), 3))  # M and its first two derivatives
    for kk in np.unique(k):
        m, U = k == kk, sol.U[kk]
        Lu = col.lagrange(P.col.c[1:], s[m])
        M[:, m] = (Lu @ U, Lu @ (Du @ U) / P.h, Lu @ (Du @ (Du @ U)) / P.h**2)

    def nab(a, b):  # nabla_a b, batched
        return np.einsum("mi,ijk,mk->mj", a, Nb, b)

    W0, tau = v[:, 0:3], v[:, 3:6]
    taus = [tau]  # tau and its first three derivatives, from C taudot + tau = M
    for j in range(3):
        taus.append((M[j] - taus[-1]) / C)
    W1 = [x @ Jinv.T for x in taus]  # W1 and its time derivatives

    def euler(a, a_dot):  # d/dt of J^-1 (J W0 x W0) along W0 = a, W0' = a_dot
        return (np.cross(a_dot @ J.T, a) + np.cross(a @ J.T, a_dot)) @ Jinv.T

    W0d = np.cross(W0 @ J.T, W0) @ Jinv.T + W1[0]
    W0dd = euler(W0, W0d) + W1[1]
    W2 = [W1[1] + nab(W0, W1[0]),
          W1[2] + nab(W0d, W1[0]) + nab(W0, W1[1]),
          W1[3] + nab(W0dd, W1[0]) + 2.0 * nab(W0d, W1[1]) + nab(W0, W1[2])]
    W3 = [W2[1] + nab(W0, W2[0]), W2[2] + nab(W0d, W2[0]) + nab(W0, W2[1])]
    W4 = W3[1] + nab(W0, W3[0])
    return np.concatenate((R.reshape(-1, 9), W0, W1[0], W2[0], W3[0], W4), axis=1)


def _ipopt_options(tol: float, seconds: float, max_iter: int = _MAX_ITER) -> dict:
    """The rung's IPOPT options: ``tol``, at most ``seconds`` (on the budget's clock,
    :func:`~sasaki.bvp.budget.ipopt_limit`) and ``max_iter`` iterations."""
    return {"tol": tol, "acceptable_tol": 1e-6, "print_level": 0, "sb": "yes",
            "max_iter": max_iter, "mumps_pivot_order": 0, "mumps_scaling": 0,
            "mumps_permuting_scaling": 0, **ipopt_limit(seconds)}


def _usable(stats: dict, sol: Any, miss: str) -> bool:
    """IPOPT ended at a feasible point inside every chart that meets the end pose (any
    status: out of time or iterations short of tol too; the shooting Newton judges the
    guess); else ``False`` with the reason at INFO (``miss``: the end error's words)."""
    if not (stats["infeasibility"] <= _FEASIBLE and sol.worst_angle < math.pi
            and sol.end_error <= _FEASIBLE):
        _log.info("direct rung: IPOPT %s after %d iterations (%.3g s), chart angle %.3g, "
                  + miss, stats["status"], stats["iterations"], stats["seconds"],
                  sol.worst_angle, sol.end_error)
        return False
    # DEBUG: the ladder's INFO line for the stage follows (one INFO line per stage)
    _log.debug("direct rung: IPOPT %s after %d iterations (%.3g s) on %d intervals",
               stats["status"], stats["iterations"], stats["seconds"], stats["intervals"])
    return True


def minimise(spec: ProblemSpec, params: dict, inst: Instance, M: int, seconds: float,
             tol: float = TOL, start: Callable[[Array], Array] | None = None,
             coarse: bool = True) -> DirectResult | None:
    """IPOPT's optimum of the problem's functional with ``inst``'s data, on
    :func:`intervals` ``(.., M)`` intervals, in at most ``seconds`` of IPOPT wall time
    (IPOPT's ``tol``: ``tol``), from the flat guess (the minimum-command problems:
    from ``start(t) -> states`` when given, ``solve_bvp(initial=...)``);
    ``None`` (the reason logged at INFO) when CasADi is missing, the problem has
    no functional here, the NLP would need more than ``MAX_INTERVALS``
    intervals or more time than ``seconds``, or IPOPT ends at no feasible point,
    leaves an interval's chart or misses ``R1``.  ``coarse=False``: on SE(3) and SE(2)
    no coarse run first (:func:`_minimise_rigid`; a ``start`` that is an optimum on
    fewer intervals already is one)."""
    if spec.name not in _PROBLEMS and spec.name not in _COMMAND_ENDS:
        return None
    if spec.group not in GROUPS:
        _log.info("direct rung skipped: its collocation is on %s only, not %s",
                  " and ".join(GROUPS), spec.group)
        return None
    if not available():
        _log.info("direct rung skipped: CasADi is not importable (pip install 'casadi>=3.6')")
        return None
    if spec.group != "SO3":
        return _minimise_rigid(spec, params, inst, M, seconds, tol, start, coarse)
    N = intervals(spec, params, inst, M)
    if N > MAX_INTERVALS or seconds < _SECONDS_PER_INTERVAL * N:
        _log.info("direct rung skipped: %d intervals (at most %d) in %.3g s", N,
                  MAX_INTERVALS, seconds)
        return None
    P = transcription(spec, params, inst, N)
    if spec.name in _COMMAND_ENDS:
        guess = _curve_start(spec, params, start or _flat_curve(spec, params, inst))
    else:
        guess = _flat_start(spec, params, inst)
    opts = _ipopt_options(tol, seconds)
    try:
        x, cost, sl, stats = col.run_ipopt(col.casadi_module(), P, guess, opts)
    except RuntimeError as e:  # CasADi's own failures (an evaluation error, say)
        _log.info("direct rung: CasADi failed: %s", e)
        return None
    sol = col.unpack(P, x, sl)
    if not _usable(stats, sol, "R(T) off by %.3g rad"):
        return None
    if spec.name in _COMMAND_ENDS:
        return DirectResult(lambda t: _command_states(params, P, sol, t), cost, stats,
                            sol.end_error)
    J = np.asarray(params["J"], float)
    return DirectResult(lambda t: _states(spec, J, P, sol, t), cost, stats, sol.end_error)


# ---------------------------------------------------------------------------
# SE(3) and SE(2): the same functionals in the metric I (sasaki.ocp.rigid's transcription)
# ---------------------------------------------------------------------------
def rigid_transcription(spec: ProblemSpec, params: dict, inst: Instance, N: int,
                        degree: int = DEGREE) -> rigid.RigidTranscription:
    """The collocation problem of ``spec``'s functional on SE(3) or SE(2) (module
    docstring, the metric ``I`` in place of ``J``; the group's node chart,
    :data:`sasaki.ocp.rigid.CHARTS`) with ``inst``'s data (poses and twists) on ``N``
    intervals."""
    p, d = spec.order // 2, spec.dim
    I = np.asarray(params["I"], float)  # noqa: E741
    Nb, w = nabla_basis(spec.G, I), spec.cost_weights(params)

    def jets(v: Any, u: Any) -> list:
        return [v[d * k : d * k + d] for k in range(p)] + [u]

    def rhs(ca: Any, v: Any, u: Any) -> Any:
        W = jets(v, u)
        return ca.vertcat(*(W[k + 1] - _ca_nabla(ca, Nb, W[0], W[k]) for k in range(p)))

    def lagrangian(ca: Any, v: Any, u: Any) -> Any:
        W, Id = jets(v, u), ca.DM(I)
        return 0.5 * sum(wk * ca.dot(W[k], ca.mtimes(Id, W[k])) for k, wk in enumerate(w) if wk)

    free = np.full(d, np.nan)
    v0, v1 = [inst.Om0], [inst.Om1]
    if p == 2:
        v0.append(inst.jets0.get("W1", free))
        v1.append(inst.jetsT.get("W1", free))
    return rigid.RigidTranscription(inst.T, inst.R0, inst.R1, N, col.Gauss.of_degree(degree),
                                    d * p, d, rhs, lagrangian, np.concatenate(v0),
                                    np.concatenate(v1), rigid.CHARTS[spec.group])


def _rigid_start(spec: ProblemSpec, params: dict, inst: Instance,
                 curve: Callable[[Array], Array] | None) -> rigid.RigidGuess:
    """The SE(3) (SE(2)) NLP's initial point: ``curve(t) -> states`` (its pose and jets;
    those it lacks zero), else the flat guess in the group's log chart."""
    p, d, nm, G = spec.order // 2, spec.dim, spec.n_mat, spec.G
    n = math.isqrt(nm)

    def guess(t: Array) -> tuple[Array, Array, Array]:
        if curve is None:
            x, W = euclidean_guess(spec, params, inst.T, inst.X, inst.Om0, inst.Om1,
                                   *inst.guess_jets(), t)
            g = np.array([G.compose(inst.R0, G.exp(xi)) for xi in x])
        else:
            Y = curve_states(curve, t, sizes=(d, nm))
            k = min(p + 1, (Y.shape[1] - nm) // d)
            W = np.zeros((len(t), p + 1, d))
            W[:, :k] = Y[:, nm : nm + d * k].reshape(len(t), k, d)
            g = Y[:, :nm].reshape(len(t), n, n)
        return g, W[:, :p].reshape(len(t), d * p), W[:, p]

    return guess


def rigid_states(spec: ProblemSpec, Nb: Array, P: rigid.RigidTranscription,
                 sol: rigid.RigidUnpacked, t: Array) -> Array:
    """The states ``(m, n_mat + d (order + 1))`` of the SE(3) or SE(2) optimum at ``t``: the pose
    row-major, the jets of the polynomials and ``W_{p+1} .. W_order`` the covariant
    derivatives of the control polynomial (:func:`_states`, ``nabla`` of ``Nb``,
    :func:`sasaki.connection.nabla_basis`)."""
    p, d, c, h = spec.order // 2, spec.dim, P.col.c, P.h
    t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, P.T)
    k = np.minimum((t / h).astype(int), P.N - 1)
    s = t / h - k
    Dx, Du = col.differentiation_matrix(c), col.differentiation_matrix(c[1:])
    g, _, _ = rigid.evaluate(P, sol, t)
    out = np.empty((len(t), spec.n_mat + d * (spec.order + 1)))
    out[:, : spec.n_mat] = g.reshape(len(t), -1)
    for kk in np.unique(k):
        m = k == kk
        Lx, Lu = col.lagrange(c, s[m]), col.lagrange(c[1:], s[m])
        X, U = sol.X[kk][:, d:], sol.U[kk]
        W0, W0dot = Lx @ X[:, :d], Lx @ (Dx @ X[:, :d]) / h
        u = [Lu @ U, Lu @ (Du @ U) / h, Lu @ (Du @ (Du @ U)) / h**2]
        jets = [Lx @ X[:, d * j : d * j + d] for j in range(p)] + [u[0]]
        nab = np.einsum("mi,ijk->mjk", W0, Nb)
        if spec.order > p:
            jets.append(u[1] + np.einsum("mjk,mk->mj", nab, u[0]))
        if spec.order > p + 1:
            nab_dot = np.einsum("mi,ijk->mjk", W0dot, Nb)
            jets.append(u[2] + np.einsum("mjk,mk->mj", nab_dot, u[0])
                        + 2.0 * np.einsum("mjk,mk->mj", nab, u[1])
                        + np.einsum("mjk,mkl,ml->mj", nab, nab, u[0]))
        out[m, spec.n_mat :] = np.concatenate(jets[: spec.order + 1], axis=1)
    return out


def _minimise_rigid(spec: ProblemSpec, params: dict, inst: Instance, M: int, seconds: float,
                    tol: float, start: Callable[[Array], Array] | None,
                    coarse_first: bool = True) -> DirectResult | None:
    """:func:`minimise` on SE(3) and SE(2): the same intervals, options and acceptance,
    from ``start`` (the product first guess or the user's curve) when given, else the
    flat guess; the end error the larger of ``R(T)``'s angle (rad) and ``p(T)``'s (m).

    From ``_COARSE_FROM`` intervals on, IPOPT first runs on ``1 / _COARSE`` of them (at
    least ``_MIN_COARSE_PER_SEGMENT`` per segment), whose iterations cost that much less, and
    its optimum starts the run on all of them, which then takes a few iterations; if
    the coarse run finds none, the fine run starts from ``start`` in the time left.  A
    fine run from the coarse optimum that has not converged in ``_FROM_COARSE_ITER``
    iterations is run again from ``start`` in the time left (the coarse optimum was
    then another curve's)."""
    N = intervals(spec, params, inst, M)
    if N > MAX_INTERVALS or seconds < _SECONDS_PER_INTERVAL * N:
        _log.info("direct rung skipped: %d intervals (at most %d) in %.3g s", N,
                  MAX_INTERVALS, seconds)
        return None
    Nc, coarse = M * max(_MIN_COARSE_PER_SEGMENT, N // (M * _COARSE)), None
    if coarse_first and N >= _COARSE_FROM and Nc < N:
        t0 = budget_now()
        coarse = _ipopt_rigid(spec, params, inst, Nc, _COARSE_SHARE * seconds, tol, start)
        seconds -= budget_now() - t0
    if coarse is None:
        return _ipopt_rigid(spec, params, inst, N, seconds, tol, start)
    t0 = budget_now()
    fine = _ipopt_rigid(spec, params, inst, N, seconds, tol, coarse.curve, _FROM_COARSE_ITER,
                        optimum=True)
    if fine is None or fine.stats["status"] not in _CONVERGED:
        again = _ipopt_rigid(spec, params, inst, N, seconds - (budget_now() - t0), tol, start)
        if again is not None or fine is None:
            return again
    fine.stats["coarse"] = {k: coarse.stats[k] for k in ("intervals", "iterations")}
    return fine


def _ipopt_rigid(spec: ProblemSpec, params: dict, inst: Instance, N: int, seconds: float,
                 tol: float, start: Callable[[Array], Array] | None,
                 max_iter: int = _MAX_ITER, optimum: bool = False) -> DirectResult | None:
    """IPOPT on ``N`` intervals of :func:`rigid_transcription` (a minimum-command problem:
    :func:`_rigid_command_transcription`) from ``start``, in at most ``seconds`` and
    ``max_iter`` iterations; ``None`` (logged) when CasADi fails or the optimum is not
    usable.  A minimum-command run that has not converged in ``_ZEROED_MULT_ITER``
    iterations runs again from ``start`` with the multipliers' least-squares estimate
    (``_COMMAND_MULT_INIT_MAX``) in the time left; its ``stats["zeroed_iterations"]``
    are the first run's.  From an ``optimum`` (the coarse run's, whose multipliers the
    estimate recovers) the estimate's run is the only one."""
    command = spec.name in _COMMAND_ENDS
    P = (_rigid_command_transcription if command else rigid_transcription)(spec, params,
                                                                          inst, N)
    guess = (_rigid_command_start if command else _rigid_start)(spec, params, inst, start)
    if not command:
        return _rigid_result(spec, params, P, guess, _ipopt_options(tol, seconds, max_iter))
    t0, first = budget_now(), None
    if not optimum:
        first = _rigid_result(spec, params, P, guess,
                              _ipopt_options(tol, seconds, min(max_iter, _ZEROED_MULT_ITER)))
        if first is not None and first.stats["status"] in _CONVERGED:
            return first
    left = seconds - (budget_now() - t0)
    if not optimum and (max_iter <= _ZEROED_MULT_ITER or left < _SECONDS_PER_INTERVAL * N):
        return first
    opts = {**_ipopt_options(tol, left, max_iter), "constr_mult_init_max": _COMMAND_MULT_INIT_MAX}
    again = _rigid_result(spec, params, P, guess, opts)
    if again is None:
        return first
    if first is not None:
        again.stats["zeroed_iterations"] = first.stats["iterations"]
    return again


def _rigid_result(spec: ProblemSpec, params: dict, P: rigid.RigidTranscription,
                  guess: rigid.RigidGuess, opts: dict) -> DirectResult | None:
    """One IPOPT run of ``P`` from ``guess`` with ``opts``: its optimum as a
    :class:`DirectResult`, ``None`` (logged) when CasADi fails or it is not usable."""
    try:
        x, cost, sl, stats = rigid.run_ipopt(col.casadi_module(), P, guess, opts)
    except RuntimeError as e:
        _log.info("direct rung: CasADi failed: %s", e)
        return None
    sol = rigid.unpack(P, x, sl)
    if not _usable(stats, sol, "g(T) off by %.3g (rad, m)"):
        return None
    Nb = nabla_basis(spec.G, np.asarray(params["I"], float))
    if spec.name in _COMMAND_ENDS:
        return DirectResult(lambda t: rigid_command_states(spec, params, Nb, P, sol, t), cost,
                            stats, sol.end_error)
    return DirectResult(lambda t: rigid_states(spec, Nb, P, sol, t), cost, stats, sol.end_error)


def _rigid_command_transcription(spec: ProblemSpec, params: dict, inst: Instance, N: int,
                                 degree: int = DEGREE) -> rigid.RigidTranscription:
    """The minimum-command collocation problem on SE(3) or SE(2) with ``inst``'s data
    (:func:`sasaki.ocp.plant.rigid_min_command_transcription`, ``K = 1``; the given
    wrenches ``I W1``)."""
    I = np.asarray(params["I"], float)  # noqa: E741
    w0, wT = (None if W is None else I @ W for W in (inst.jets0.get("W1"), inst.jetsT.get("W1")))
    return rigid_min_command_transcription(
        spec.G, rigid.CHARTS[spec.group], inst.T, inst.R0, inst.R1, inst.Om0, inst.Om1, I,
        float(params["C"]), 1.0, w0, wT, N, col.Gauss.of_degree(degree))


def _rigid_command_start(spec: ProblemSpec, params: dict, inst: Instance,
                         curve: Callable[[Array], Array] | None) -> rigid.RigidGuess:
    """The minimum-command NLP's initial point on SE(3) or SE(2): the pose, ``v = (W0, I
    W1)`` and the feed-forward command (``K = 1``) of ``curve``'s jets (or the flat
    guess's, :func:`_rigid_start`)."""
    jets, d = _rigid_start(spec, params, inst, curve), spec.dim
    I = np.asarray(params["I"], float)  # noqa: E741

    def guess(t: Array) -> tuple[Array, Array, Array]:
        g, V, W2 = jets(t)
        W0, W1 = V[:, :d], V[:, d:2 * d]
        return g, np.concatenate((W0, W1 @ I.T), axis=1), spec.command(params, 1.0, W0, W1, W2)

    return guess


def rigid_command_states(spec: ProblemSpec, params: dict, Nb: Array,
                         P: rigid.RigidTranscription, sol: rigid.RigidUnpacked,
                         t: Array) -> Array:
    """The states ``(m, n_mat + 5 d)`` of the minimum-command optimum on SE(3) or SE(2)
    at ``t``: the pose, ``W0 = xi``, ``W1 = I^-1 w`` and ``W_{k+1} = D_t W_k``, with the
    time derivatives of ``xi`` and ``w`` from the plant (``K = 1``) and those of ``M``
    from its polynomial (SO(3)'s :func:`_command_states` with ``ad`` and the metric's
    ``nabla``, ``Nb`` of :func:`sasaki.connection.nabla_basis`)."""
    I, C, d, G = np.asarray(params["I"], float), float(params["C"]), spec.dim, spec.G  # noqa: E741
    Iinv = np.linalg.inv(I)
    g, v, _ = rigid.evaluate(P, sol, t)
    t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, P.T)
    k = np.minimum((t / P.h).astype(int), P.N - 1)
    s = t / P.h - k
    Du = col.differentiation_matrix(P.col.c[1:])
    M = np.empty((3, len(t), d))  # M and its first two derivatives
    for kk in np.unique(k):
        m, U = k == kk, sol.U[kk]
        Lu = col.lagrange(P.col.c[1:], s[m])
        M[:, m] = (Lu @ U, Lu @ (Du @ U) / P.h, Lu @ (Du @ (Du @ U)) / P.h**2)
    ads = np.array([np.asarray(G.ad(e), float) for e in np.eye(d)])

    def nab(a, b):  # nabla_a b, batched
        return np.einsum("mi,ijk,mk->mj", a, Nb, b)

    def coad(a, y):  # ad_a^T y, batched
        return np.einsum("mi,ikj,mk->mj", a, ads, y)

    W0, w = v[:, 0:d], v[:, d:2 * d]
    ws = [w]  # the wrench and its first three derivatives, from C wdot + w = M
    for j in range(3):
        ws.append((M[j] - ws[-1]) / C)
    W1 = [x @ Iinv.T for x in ws]  # W1 and its time derivatives
    W0d = coad(W0, W0 @ I.T) @ Iinv.T + W1[0]
    W0dd = (coad(W0d, W0 @ I.T) + coad(W0, W0d @ I.T)) @ Iinv.T + W1[1]
    W2 = [W1[1] + nab(W0, W1[0]),
          W1[2] + nab(W0d, W1[0]) + nab(W0, W1[1]),
          W1[3] + nab(W0dd, W1[0]) + 2.0 * nab(W0d, W1[1]) + nab(W0, W1[2])]
    W3 = [W2[1] + nab(W0, W2[0]), W2[2] + nab(W0d, W2[0]) + nab(W0, W2[1])]
    W4 = W3[1] + nab(W0, W3[0])
    return np.concatenate((g.reshape(len(t), -1), W0, W1[0], W2[0], W3[0], W4), axis=1)
