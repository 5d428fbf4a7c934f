"""Minimum-command optimal control on SO(3) by direct collocation (CasADi + IPOPT).

The plant (body components; ``J`` SPD, ``C, K > 0``)::

    Rdot = R hat(Omega),   J Omegadot = (J Omega) x Omega + tau,   C taudot + tau = K M,

the cost ``1/2 int_0^T M^T J M dt``, and the boundary data ``R(0) = R0``,
``Omega(0) = Omega0``, ``R(T) = RT``, ``Omega(T) = OmegaT`` with the torque
ends ``"free"`` (``tau(0)``, ``tau(T)`` free), ``"clamped"`` (both given) or
``"mixed"`` (``tau(0)`` given, ``tau(T)`` free); optionally ``|M(t)|_2 <= M_max``.

Transcription: :mod:`sasaki.ocp.collocation` (Gauss-Legendre collocation of
degree ``d`` in node-centred charts, the Gauss Runge-Kutta method of order
``2d``) with ``v = (Omega, tau)`` and the control ``u = M``; the cost is the
Gauss quadrature of ``M^T J M``, exact for the polynomial ``M``.

CasADi is imported on the first solve, not by ``import sasaki.ocp``.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3, validation
from ..defaults import GUESS_ROTATION_TOL, OCP_TOL
from ..errors import BVPConvergenceError
from .collocation import Gauss, Transcription, Unpacked, casadi_module, evaluate, run_ipopt, unpack
from .plant import min_command_transcription

__all__ = ["solve_min_command", "OCPSolution", "OCPConvergenceError", "ENDS"]

Array = NDArray[np.float64]

#: the torque end conditions
ENDS = ("free", "clamped", "mixed")
#: defaults of :func:`solve_min_command`: against N = 80, d = 7 they gave relative
#: cost errors <= 3e-15, node errors <= 8e-11 and dense-output errors <= 2e-8 on the
#: paper's data (3 torque ends), a 90 deg rest-to-rest, a spin and an anisotropic J
DEFAULT_INTERVALS = 40
DEFAULT_DEGREE = 5

class OCPConvergenceError(BVPConvergenceError):
    """IPOPT did not solve the transcribed problem (or its answer failed a check).

    Attributes
    ----------
    status : str
        IPOPT's return status (``"Maximum_Iterations_Exceeded"``, ...).
    infeasibility : float
        ``max`` violation of the NLP constraints at IPOPT's final iterate.
    iterations : int
    """

    def __init__(self, message: str, status: str, infeasibility: float, iterations: int,
                 hint: str = "") -> None:
        self.status = status
        self.infeasibility = infeasibility
        self.iterations = iterations
        super().__init__(message, best_residual=infeasibility, hint=hint)


@dataclass
class _Problem:
    """The validated data of one solve."""

    T: float
    R0: Array
    R1: Array
    Omega0: Array
    Omega1: Array
    J: Array
    C: float
    K: float
    tau0: Array | None
    tauT: Array | None
    M_max: float | None
    N: int
    col: Gauss

    def transcription(self) -> Transcription:
        """The collocation problem: ``v = (Omega, tau)``, ``u = M``, ``L = 1/2 M^T J M``."""
        return min_command_transcription(self.T, self.R0, self.R1, self.Omega0, self.Omega1,
                                         self.J, self.C, self.K, self.tau0, self.tauT, self.N,
                                         self.col, self.M_max)


# ---------------------------------------------------------------------------
# Initial guesses: callables (t (n,), problem) -> (R, Omega, tau, M) at t
# ---------------------------------------------------------------------------
def _five_point(f: Callable[[Array], Array], t: Array, delta: float) -> Array:
    """Fourth-order central difference of ``f`` at ``t`` (first axis is time)."""
    return (f(t - 2 * delta) - 8 * f(t - delta) + 8 * f(t + delta) - f(t + 2 * delta)) / (
        12 * delta
    )


def _hermite_guess(t: Array, P: _Problem) -> tuple[Array, Array, Array, Array]:
    """A cubic Hermite curve in the chart at ``R0``, and the torque and command it needs.

    ``theta(0) = 0``, ``theta(T) = log(R0^T R1)``, ``thetadot`` matching
    ``Omega0`` and ``Omega1``; ``R = R0 exp(theta)``, ``Omega = J_r(theta) thetadot``;
    ``tau`` and ``M`` from the plant with derivatives by finite differences (a
    guess need not be exact).
    """
    phi = so3.log(P.R0.T @ P.R1)
    v0, v1 = P.Omega0, so3.right_jacobian_inv(phi) @ P.Omega1

    def theta(s: Array) -> tuple[Array, Array]:
        u = (s / P.T)[:, None]
        # the cubic Hermite basis (theta(0) = 0: no h00 term) and its derivative
        h10, h01, h11 = u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        d10, d01, d11 = 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
        th = h10 * P.T * v0 + h01 * phi + h11 * P.T * v1
        return th, d10 * v0 + d01 * phi / P.T + d11 * v1

    def omega(s: Array) -> Array:
        th, dth = theta(s)
        return np.einsum("nij,nj->ni", so3.right_jacobian(th), dth)

    def torque(s: Array) -> Array:
        om = omega(s)
        return _five_point(omega, s, 1e-4 * P.T) @ P.J.T - np.cross(om @ P.J.T, om)

    tau = torque(t)
    M = (P.C * _five_point(torque, t, 1e-3 * P.T) + tau) / P.K
    return P.R0 @ so3.exp(theta(t)[0]), omega(t), tau, M


# ---------------------------------------------------------------------------
# The solution
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class OCPSolution:
    """A solved minimum-command problem.

    Attributes
    ----------
    t : ndarray, shape=[n]
        The nodes and Gauss points, ``n = intervals (degree + 1) + 1``.
    R : ndarray, shape=[n, 3, 3]
    Omega, tau, M : ndarray, shape=[n, 3]
        At ``t``.  At the Gauss points these are the NLP's values; at the
        nodes ``R``, ``Omega``, ``tau`` are the NLP's node values and ``M`` is its
        polynomial on the interval to the right extrapolated there (on the
        last interval for ``t = T``; the polynomials of neighbouring intervals
        differ there by the discretisation error).
    node_index : ndarray of int, shape=[intervals + 1]
        Where the nodes are in ``t``.
    cost : float
        ``1/2 int M^T J M dt`` by Gauss quadrature (exact for the piecewise
        polynomial ``M``).
    stats : dict
        ``iterations``, ``status`` (IPOPT's), ``seconds`` (IPOPT wall time),
        ``build_seconds`` (building the NLP), ``infeasibility`` (max
        constraint violation), ``n_variables``, ``n_constraints``,
        ``intervals``, ``degree``, ``ends``, ``M_max``.
    """

    t: Array
    R: Array
    Omega: Array
    tau: Array
    M: Array
    node_index: NDArray[np.int_]
    cost: float
    stats: dict
    _data: dict = field(repr=False)

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array, Array]:
        """The collocation polynomials at times ``t`` (dense output).

        Parameters
        ----------
        t : array_like, shape=[n]
            Times in ``[0, T]`` (clipped to it).

        Returns
        -------
        R : ndarray, shape=[n, 3, 3]
            ``R_k exp(hat(theta_k(t)))`` (on SO(3) to rounding).
        Omega, tau, M : ndarray, shape=[n, 3]
            ``Omega`` and ``tau`` (degree ``d``) and ``M`` (degree ``d - 1``) of
            the interval containing each time (the right one at a node).
        """
        P, sol = self._data["transcription"], self._data["unpacked"]
        R, v, M = evaluate(P, sol, t)
        return R, v[:, 0:3], v[:, 3:6], M


# ---------------------------------------------------------------------------
# The solve
# ---------------------------------------------------------------------------
def _rate(v: ArrayLike | None, name: str) -> Array:
    """A body rate at an end, rad/s: zero (rest) when ``None``."""
    return np.zeros(3) if v is None else validation.vector3(v, name)


def _validate(T, R0, RT, Omega0, OmegaT, J, C, K, tau0, tauT, ends, M_max, intervals,
              degree, tol) -> tuple[_Problem, float]:
    if ends not in ENDS:
        raise ValueError(f"ends must be one of {ENDS}, got {ends!r}")
    given = {"free": (False, False), "clamped": (True, True), "mixed": (True, False)}[ends]
    taus = []
    for name, v, need in (("tau0", tau0, given[0]), ("tauT", tauT, given[1])):
        if not need and v is not None:
            raise ValueError(f"{name} is given ({v!r}) but ends={ends!r} leaves it free; "
                             f"pass {name}=None or choose other ends")
        taus.append(None if not need else validation.vector3(np.zeros(3) if v is None else v,
                                                            name))
    P = _Problem(
        T=validation.positive(T, "T"), R0=validation.rotation_like(R0, "R0"),
        R1=validation.rotation_like(RT, "RT"),
        Omega0=_rate(Omega0, "Omega0"), Omega1=_rate(OmegaT, "OmegaT"),
        J=validation.inertia(J, "J"), C=validation.positive(C, "C"), K=validation.positive(K, "K"),
        tau0=taus[0], tauT=taus[1],
        M_max=None if M_max is None else validation.positive(M_max, "M_max"),
        N=validation.integer(intervals, "intervals", 1),
        col=Gauss.of_degree(validation.integer(degree, "degree", 1)),
    )
    return P, validation.positive(tol, "tol")


def _from_jets(sol: Any, C: float, K: float) -> Callable:
    """``t -> (R, Omega, tau, M)`` of a :class:`sasaki.bvp.BVPSolution` (any problem: its
    jets ``W0, W1, W2`` give ``tau = J W1`` and the feed-forward ``M``)."""
    from ..command import command, torque

    J = np.asarray(sol.params["J"], float)

    def f(t: Array) -> tuple[Array, ...]:
        Y = sol(t)
        W = [Y[:, 9 + 3 * k: 12 + 3 * k] for k in range(3)]
        return Y[:, :9].reshape(-1, 3, 3), W[0], torque(J, W[1]), command(J, C, K, *W)

    return f


def _guess_function(guess: Any, C: float, K: float) -> Callable:
    if guess is None:
        return _hermite_guess
    from ..bvp import BVPSolution

    if isinstance(guess, BVPSolution):
        guess = _from_jets(guess, C, K)
    f = guess.evaluate if callable(getattr(guess, "evaluate", None)) else guess
    if not callable(f):
        raise ValueError(f"guess must be None, an OCPSolution, a BVPSolution or a callable "
                         f"t -> (R, Omega, tau, M), got {type(guess).__name__}")

    def checked(t: Array, P: _Problem) -> tuple[Array, ...]:
        R, Om, tau, M = (np.asarray(a, dtype=float) for a in f(t))
        shapes = (R.shape, Om.shape, tau.shape, M.shape)
        if shapes != ((len(t), 3, 3),) + ((len(t), 3),) * 3:
            raise ValueError(f"guess(t) for {len(t)} times must return arrays of shapes "
                             f"(n, 3, 3), (n, 3), (n, 3), (n, 3); got {shapes}")
        return validation.rotation(R, "guess R", tol=GUESS_ROTATION_TOL), Om, tau, M

    return checked


def solve_min_command(
    T: float, R0: validation.RotationLike, RT: validation.RotationLike | None = None,
    Omega0: ArrayLike | None = None, OmegaT: ArrayLike | None = None,
    J: ArrayLike | None = None, C: float | None = None, K: float | None = None, *,
    tau0: ArrayLike | None = None, tauT: ArrayLike | None = None, ends: str = "free",
    M_max: float | None = None, intervals: int = DEFAULT_INTERVALS,
    degree: int = DEFAULT_DEGREE, tol: float = OCP_TOL, guess: Any = None, max_iter: int = 500,
    ipopt_options: dict | None = None, R1: validation.RotationLike | None = None,
    Omega1: ArrayLike | None = None,
) -> OCPSolution:
    """Minimise ``1/2 int_0^T M^T J M dt`` subject to the plant and the boundary data.

    Parameters
    ----------
    T : float
        Horizon, > 0.
    R0, RT : array_like, shape=[3, 3], or another rotation form
        ``R(0)`` and ``R(T)`` (``RT`` required): matrices, rotation vectors ``(3,)``,
        :class:`sasaki.Quaternion` or single scipy ``Rotation``
        (:func:`sasaki.validation.rotation_like`).
    Omega0, OmegaT : array_like, shape=[3], optional
        ``Omega(0)`` and ``Omega(T)`` (body frame, rad/s; default zero: at rest).
    J : array_like, shape=[3, 3]
        Inertia, symmetric positive definite (required).
    C, K : float
        The actuator ``C taudot + tau = K M``, both > 0.
    tau0, tauT : array_like, shape=[3], optional
        ``tau(0)`` (``ends`` "clamped" or "mixed") and ``tau(T)`` ("clamped");
        ``None`` there means zero.  Giving one the ends leave free is an error.
    ends : {"free", "clamped", "mixed"}
    M_max : float, optional
        Imposes ``|M|_2 <= M_max`` (> 0) at the Gauss points.
    intervals, degree : int
        Collocation intervals and Gauss-Legendre points per interval (>= 1;
        node values and cost converge with order ``2 degree``).
    tol : float
        IPOPT's ``tol`` (and ``constr_viol_tol``), > 0 (default :data:`sasaki.defaults.OCP_TOL`).
    guess : OCPSolution, BVPSolution or callable, optional
        Initial point: a solution (e.g. a coarser solve; its dense output is
        used), a boundary-value solution of any problem (its curve, torque
        ``J W1`` and feed-forward command), or a callable
        ``t (n,) -> (R (n, 3, 3), Omega, tau, M (n, 3))``.
        Default: a cubic Hermite curve in the chart at ``R0`` (so it turns by
        the principal ``log(R0^T R1)``; pass a guess for manoeuvres that wind
        further) with the torque and command it needs.  IPOPT finds a local
        optimum near the guess.
    max_iter : int
    ipopt_options : dict, optional
        Extra IPOPT options (names without the ``ipopt.`` prefix).
    R1, Omega1 : optional
        Deprecated names of ``RT`` and ``OmegaT`` (a ``DeprecationWarning``).

    Returns
    -------
    OCPSolution

    Raises
    ------
    ValueError
        An input is invalid (the message names it).
    OCPConvergenceError
        IPOPT's status is not ``Solve_Succeeded`` (no "acceptable level"
        answers), or the end attitude is not ``RT``.
    ImportError
        CasADi is not installed.
    """
    RT = validation.renamed("RT", RT, "R1", R1, "solve_min_command")
    OmegaT = validation.renamed("OmegaT", OmegaT, "Omega1", Omega1, "solve_min_command")
    P, tol = _validate(T, R0, RT, Omega0, OmegaT, J, C, K, tau0, tauT, ends, M_max,
                       intervals, degree, tol)
    max_iter = validation.integer(max_iter, "max_iter", 1)
    return _solve(P, _guess_function(guess, P.C, P.K), ends, {
        "tol": tol, "constr_viol_tol": tol, "acceptable_iter": 0, "print_level": 0,
        "bound_relax_factor": 0.0, "max_iter": max_iter, "sb": "yes", **(ipopt_options or {})})


def _solve(P: Any, guess_fn: Callable, ends: str, opts: dict) -> OCPSolution:
    """IPOPT on the transcription of the validated problem ``P`` from ``guess_fn``."""
    Ptr = P.transcription()

    def guess_v(t: Array) -> tuple[Array, Array, Array]:
        R, Om, tau, M = guess_fn(t, P)
        return R, np.concatenate((Om, tau), axis=1), M

    x, f, sl, stats = run_ipopt(casadi_module(), Ptr, guess_v, opts)
    stats.update(ends=ends, M_max=P.M_max)
    _check_status(stats)
    return _package(Ptr, unpack(Ptr, x, sl), f, stats)


def _check_status(stats: dict) -> None:
    """Raise :class:`OCPConvergenceError` unless IPOPT reports ``Solve_Succeeded``."""
    if stats["status"] != "Solve_Succeeded":
        raise OCPConvergenceError(
            f"IPOPT did not solve the minimum-command problem: status {stats['status']} "
            f"after {stats['iterations']} iterations, constraint violation "
            f"{stats['infeasibility']:.3g}",
            status=stats["status"], infeasibility=stats["infeasibility"],
            iterations=stats["iterations"],
            hint="try a guess from a coarser solve, more intervals, or a looser tol")


def _package(P: Transcription, sol: Unpacked, cost: float, stats: dict) -> OCPSolution:
    """The NLP's solution as an :class:`OCPSolution` (after checking the chart and end)."""
    N, d = P.N, P.col.degree
    if sol.worst_angle >= math.pi or sol.end_error > 1e-6:
        raise OCPConvergenceError(
            f"the NLP's solution fails a check: largest chart angle {sol.worst_angle:.3g} rad "
            f"(must be < pi), distance of R(T) from RT {sol.end_error:.3g} rad",
            status=stats["status"], infeasibility=stats["infeasibility"],
            iterations=stats["iterations"], hint="use more intervals")
    data = {"transcription": P, "unpacked": sol}
    t = np.concatenate((P.stage_times().ravel(), [P.T]))
    R, v, M = evaluate(P, sol, t)
    Omega, tau_t = v[:, 0:3], v[:, 3:6]
    # the last node: its node values (evaluate gives the polynomials of the last interval)
    R[-1], Omega[-1], tau_t[-1] = sol.R_nodes[-1], sol.v[-1, 0:3], sol.v[-1, 3:6]
    return OCPSolution(t=t, R=R, Omega=Omega, tau=tau_t, M=M,
                       node_index=np.arange(0, N * (d + 1) + 1, d + 1), cost=cost,
                       stats=stats, _data=data)
