"""Minimum-command optimal control on SO(3) by direct collocation (CasADi + IPOPT).

The plant (body components; ``J`` SPD, ``C, K > 0``)::

    Rdot = R hat(Omega),   J Omegadot = (J Omega) x Omega + tau,   C taudot + tau = K M,

the cost ``1/2 int_0^T M^T J M dt``, and the boundary data ``R(0) = R0``,
``Omega(0) = Omega0``, ``R(T) = R1``, ``Omega(T) = Omega1`` with the torque
ends ``"free"`` (``tau(0)``, ``tau(T)`` free), ``"clamped"`` (both given) or
``"mixed"`` (``tau(0)`` given, ``tau(T)`` free); optionally ``|M(t)|_2 <= M_max``.

Transcription
-------------
The horizon is cut into ``intervals`` equal intervals ``[t_k, t_k + h]``.  On
interval ``k`` the attitude is written in a chart centred at the node,
``R(t) = R_k exp(hat(theta(t)))`` with ``theta(t_k) = 0`` and
``thetadot = J_r(theta)^{-1} Omega`` (the closed-form inverse right Jacobian
of :mod:`sasaki.so3`, its coefficient by the same Bernoulli series below
``|theta| = 2``).  ``x = (theta, Omega, tau)`` is a polynomial of degree ``d``
through the node and the ``d`` Gauss-Legendre points, and ``M`` a polynomial
of degree ``d - 1`` through the Gauss-Legendre points (an algebraic variable);
the ODE is collocated at the Gauss-Legendre points.  This is the Gauss
Runge-Kutta method of order ``2d``; it is symplectic, so its discrete
optimality system is the same Gauss method applied to Pontryagin's
boundary-value problem and the node values and the cost converge with order
``2d`` (observed: see ``tests/test_ocp.py``).  The cost is the
Gauss quadrature of ``M^T J M``, exact for the polynomial ``M``.

The node attitudes ``R_1..R_N`` are NLP variables (9 entries each) tied by
``R_{k+1} = R_k exp(hat(theta_k(h)))``: these 9 equations determine
``R_{k+1}`` (their Jacobian in ``R_{k+1}`` is the identity), so the
rotations stay on SO(3) with no orthogonality or quaternion-norm constraint.
The end condition ``R_N = R1`` is the 3 equations
``vee((Q - Q^T)/2) = 0``, ``Q = R1^T R_N`` (that is ``sin(phi) n = 0``): smooth,
of full rank 3 wherever the angle ``phi`` of ``Q`` is below ``pi/2``, and
``0`` only at ``Q = I`` among angles below ``pi``; the initial guess starts at
``Q = I``, and the result is checked to be at angle ``< pi/2`` from ``R1``.
(9 entry equations ``R_N = R1`` would be rank-deficient, and
``log(Q) = 0`` needs a branch at ``0`` for its derivatives.)

CasADi is imported on the first solve, so ``import sasaki.ocp`` works without it.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3, validation
from ..errors import BVPConvergenceError
from ..so3 import D_SERIES  # the inverse-Jacobian series: one home, in so3

__all__ = ["solve_min_command", "OCPSolution", "OCPConvergenceError", "ENDS"]

Array = NDArray[np.float64]

#: the torque end conditions
ENDS = ("free", "clamped", "mixed")
#: defaults of :func:`solve_min_command`: against N = 80, d = 7 they gave relative
#: cost errors <= 3e-15, node errors <= 8e-11 and dense-output errors <= 2e-8 on the
#: paper's data (3 torque ends), a 90 deg rest-to-rest, a spin and an anisotropic J
DEFAULT_INTERVALS = 40
DEFAULT_DEGREE = 5

# Taylor coefficients in s = t^2 of sin(t)/t and (1 - cos t)/t^2, used for
# s < 1: the first omitted terms are below 1e-18 there.
_SINC_S = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(10))
_COSC_S = tuple((-1) ** k / math.factorial(2 * k + 2) for k in range(10))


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


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as exc:  # the optional extra is missing
        raise ImportError(
            "sasaki.ocp needs CasADi: pip install sasaki[ocp]"
        ) from exc
    return casadi


# ---------------------------------------------------------------------------
# Collocation coefficients
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _Gauss:
    """Gauss-Legendre collocation of degree ``d`` on ``[0, 1]``.

    ``c`` (d+1,): ``0`` and the Gauss points; ``D`` (d, d+1): ``D[i, j]`` is the
    derivative at ``c[i+1]`` of the Lagrange polynomial of ``c[j]``; ``end``
    (d+1,): those polynomials at 1; ``w`` (d,): the quadrature weights.
    """

    c: Array
    D: Array
    end: Array
    w: Array

    @classmethod
    def of_degree(cls, d: int) -> _Gauss:
        x, w = np.polynomial.legendre.leggauss(d)
        c = np.concatenate(([0.0], 0.5 * (x + 1.0)))
        D = _differentiation_matrix(c)[1:]
        return cls(c=c, D=D, end=_lagrange(c, np.array([1.0]))[0], w=0.5 * w)


def _lagrange(nodes: Array, s: Array) -> Array:
    """Lagrange basis of ``nodes`` (m,) at ``s`` (n,), shape (n, m).

    As products of ``(s - x_k) / (x_j - x_k)``: expanding the polynomials'
    coefficients (``np.poly1d``) loses ~1e-12 at degree 7.
    """
    s = np.asarray(s, dtype=float)
    out = np.ones((len(s), len(nodes)))
    for j, xj in enumerate(nodes):
        for k, xk in enumerate(nodes):
            if k != j:
                out[:, j] *= (s - xk) / (xj - xk)
    return out


def _differentiation_matrix(nodes: Array) -> Array:
    """``D[i, j] = l_j'(x_i)`` by the barycentric formula, shape (m, m).

    ``D[i, j] = (w_j / w_i) / (x_i - x_j)`` with ``w_j = 1 / prod_k (x_j - x_k)``,
    and the diagonal makes each row sum to exactly 0 (constants have derivative 0).
    """
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    w = 1.0 / np.prod(diff, axis=1)
    D = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    np.fill_diagonal(D, -D.sum(axis=1))
    return D


# ---------------------------------------------------------------------------
# SO(3) in CasADi (functions of s = |theta|^2, which is smooth at 0)
# ---------------------------------------------------------------------------
def _series(coeffs: tuple[float, ...], s: Any) -> Any:
    out = coeffs[-1]
    for c in coeffs[-2::-1]:
        out = out * s + c
    return out


def _sx_exp(ca: Any, th: Any) -> Any:
    """``exp(hat(th))`` as a 3x3 SX, Rodrigues with ``cos t = 1 - s (1 - cos t)/s``."""
    s = ca.dot(th, th)
    big = ca.fmax(s, 1.0)  # the closed forms never see s < 1
    t = ca.sqrt(big)
    a = ca.if_else(s < 1.0, _series(_SINC_S, s), ca.sin(t) / t)
    b = ca.if_else(s < 1.0, _series(_COSC_S, s), (1.0 - ca.cos(t)) / big)
    return (1.0 - s * b) * ca.SX.eye(3) + a * ca.skew(th) + b * ca.mtimes(th, th.T)


def _sx_jr_inv_apply(ca: Any, th: Any, om: Any) -> Any:
    """``J_r(th)^{-1} om = om + th x om / 2 + d(s) th x (th x om)`` (so3.right_jacobian_inv)."""
    s = ca.dot(th, th)
    big = ca.fmax(s, 4.0)  # so3 switches at |theta| = 2
    h = 0.5 * ca.sqrt(big)
    d = ca.if_else(s < 4.0, _series(D_SERIES, s), (1.0 - h * ca.cos(h) / ca.sin(h)) / big)
    tx = ca.cross(th, om)
    return om + 0.5 * tx + d * ca.cross(th, tx)


# ---------------------------------------------------------------------------
# The NLP
# ---------------------------------------------------------------------------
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
    col: _Gauss

    @property
    def h(self) -> float:
        return self.T / self.N

    def stage_times(self) -> Array:
        """``t_k + c_j h`` for every interval ``k`` and ``j = 0..d``, shape (N, d+1)."""
        return self.h * (np.arange(self.N)[:, None] + self.col.c[None, :])


class _Vars:
    """Sequential allocation of NLP variables with their bounds and initial values."""

    def __init__(self, ca: Any) -> None:
        self.ca, self.syms, self.lb, self.ub, self.x0 = ca, [], [], [], []
        self.n = 0

    def add(self, size: int, x0: ArrayLike, fixed: ArrayLike | None = None) -> tuple[Any, slice]:
        sym = self.ca.MX.sym(f"v{len(self.syms)}", size)
        x0 = np.asarray(x0, dtype=float).ravel()
        lo = np.full(size, -np.inf) if fixed is None else np.ravel(fixed)
        hi = np.full(size, np.inf) if fixed is None else np.ravel(fixed)
        self.syms.append(sym)
        self.lb.append(lo)
        self.ub.append(hi)
        self.x0.append(x0 if fixed is None else np.ravel(fixed))
        sl = slice(self.n, self.n + size)
        self.n += size
        return sym, sl


class _Constraints:
    """The NLP constraints with their bounds."""

    def __init__(self, ca: Any) -> None:
        self.ca, self.g, self.lb, self.ub = ca, [], [], []

    def eq(self, expr: Any) -> None:
        self.g.append(expr)
        self.lb += [0.0] * expr.numel()
        self.ub += [0.0] * expr.numel()

    def le(self, expr: Any, upper: float) -> None:
        self.g.append(expr)
        self.lb += [-np.inf] * expr.numel()
        self.ub += [upper] * expr.numel()


def _plant_function(ca: Any, P: _Problem) -> Any:
    """CasADi function ``(x = (theta, Omega, tau), M) -> xdot`` in the interval's chart."""
    x, M = ca.SX.sym("x", 9), ca.SX.sym("M", 3)
    th, om, tau = x[0:3], x[3:6], x[6:9]
    J = ca.DM(P.J)
    om_dot = ca.mtimes(ca.DM(np.linalg.inv(P.J)), ca.cross(ca.mtimes(J, om), om) + tau)
    tau_dot = (P.K * M - tau) / P.C
    xdot = ca.vertcat(_sx_jr_inv_apply(ca, th, om), om_dot, tau_dot)
    return ca.Function("plant", [x, M], [xdot])


def _interval_function(ca: Any, P: _Problem) -> Any:
    """One interval's constraints and cost as a CasADi SX function.

    Inputs: the node values ``R_k`` (9, column-major), ``Omega_k``, ``tau_k``,
    ``Omega_{k+1}``, ``tau_{k+1}``, ``R_{k+1}`` and the Gauss-point values
    ``X`` (9 d: ``theta, Omega, tau`` per point) and ``M`` (3 d).  Outputs: the
    constraints (collocation 9 d, then ``|M|^2 / M_max^2`` at the d points if
    saturated, then continuity 6 + 9) and the interval's cost.  The NLP calls
    it once per interval, so CasADi differentiates it once, not N times.
    """
    d, h, col = len(P.col.w), P.h, P.col
    plant = _plant_function(ca, P)
    Rk, Rk1 = ca.SX.sym("Rk", 9), ca.SX.sym("Rk1", 9)
    Ok, Tk, Ok1, Tk1 = (ca.SX.sym(n, 3) for n in ("Ok", "Tk", "Ok1", "Tk1"))
    Xv, Mv = ca.SX.sym("X", 9 * d), ca.SX.sym("M", 3 * d)
    Xs = [Xv[9 * i : 9 * i + 9] for i in range(d)]
    Ms = [Mv[3 * i : 3 * i + 3] for i in range(d)]
    allX = [ca.vertcat(ca.SX.zeros(3), Ok, Tk)] + Xs
    g, sat, cost = [], [], 0
    Jd = ca.DM(P.J)
    for i in range(d):
        g.append(sum(col.D[i, j] * allX[j] for j in range(d + 1)) - h * plant(Xs[i], Ms[i]))
        cost = cost + 0.5 * h * col.w[i] * ca.dot(Ms[i], ca.mtimes(Jd, Ms[i]))
        if P.M_max is not None:
            sat.append(ca.dot(Ms[i], Ms[i]) / P.M_max**2)
    x_end = sum(col.end[j] * allX[j] for j in range(d + 1))
    R_end = ca.mtimes(ca.reshape(Rk, 3, 3), _sx_exp(ca, x_end[0:3]))
    g += sat + [Ok1 - x_end[3:6], Tk1 - x_end[6:9], Rk1 - ca.reshape(R_end, 9, 1)]
    return ca.Function("interval", [Rk, Ok, Tk, Ok1, Tk1, Rk1, Xv, Mv],
                       [ca.vertcat(*g), cost])


def _build_nlp(ca: Any, P: _Problem, guess: Callable) -> tuple[dict, dict, dict]:
    """The NLP ``{x, f, g}`` (MX), its bounds and initial point, and the variables' slices."""
    d, N = len(P.col.w), P.N
    F = _interval_function(ca, P)
    g0 = guess(P.stage_times().ravel(), P)  # (R, Omega, tau, M) at every stage time
    Rg, Og, Tg, Mg = (a.reshape((N, d + 1) + a.shape[1:]) for a in g0)
    end_g = [a[0] for a in guess(np.array([P.T]), P)]
    V = _Vars(ca)
    sl: dict[str, list] = {"Om": [], "tau": [], "R": [], "X": [], "M": []}
    node = {"Om": [], "tau": [], "R": [ca.reshape(ca.DM(P.R0), 9, 1)]}
    for k in range(N + 1):
        R_g, O_g, T_g = (a[k, 0] for a in (Rg, Og, Tg)) if k < N else end_g[:3]
        fixO = P.Omega0 if k == 0 else (P.Omega1 if k == N else None)
        fixT = P.tau0 if k == 0 else (P.tauT if k == N else None)
        for name, size, x0, fix in (("Om", 3, O_g, fixO), ("tau", 3, T_g, fixT),
                                    ("R", 9, R_g.T, None)):
            if name == "R" and k == 0:
                continue
            sym, i = V.add(size, x0, fix)  # R column-major, as ca.reshape reads it
            node[name].append(sym)
            sl[name].append(i)
    G = _Constraints(ca)
    cost = 0
    for k in range(N):
        th_g = so3.log(np.einsum("ji,njk->nik", Rg[k, 0], Rg[k, 1:]))
        X, i = V.add(9 * d, np.concatenate((th_g, Og[k, 1:], Tg[k, 1:]), axis=1))
        sl["X"].append(i)
        M, i = V.add(3 * d, Mg[k, 1:])
        sl["M"].append(i)
        gk, ck = F(node["R"][k], node["Om"][k], node["tau"][k], node["Om"][k + 1],
                   node["tau"][k + 1], node["R"][k + 1], X, M)
        cost = cost + ck
        G.eq(gk[: 9 * d])
        if P.M_max is not None:  # |M|^2 / M_max^2 <= 1 at the Gauss points
            G.le(gk[9 * d : 10 * d], 1.0)
        G.eq(gk[gk.numel() - 15 :])
    Q = ca.mtimes(ca.DM(P.R1).T, ca.reshape(node["R"][N], 3, 3))
    G.eq(0.5 * ca.vertcat(Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]))
    nlp = {"x": ca.vertcat(*V.syms), "f": cost, "g": ca.vertcat(*G.g)}
    bounds = {"lbx": np.concatenate(V.lb), "ubx": np.concatenate(V.ub),
              "lbg": np.array(G.lb), "ubg": np.array(G.ub), "x0": np.concatenate(V.x0)}
    return nlp, bounds, sl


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
        D = self._data
        N, h, c = D["N"], D["h"], D["c"]
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, N * h)
        k = np.minimum((t / h).astype(int), N - 1)
        s = t / h - k
        out = [np.empty((len(t), 3)) for _ in range(3)] + [np.empty((len(t), 3, 3))]
        for kk in np.unique(k):
            m = k == kk
            L, Lm = _lagrange(c, s[m]), _lagrange(c[1:], s[m])
            X = D["X"][kk]  # (d+1, 9), row 0 the node (theta = 0)
            x = L @ X
            out[0][m], out[1][m], out[2][m] = x[:, 3:6], x[:, 6:9], Lm @ D["M"][kk]
            out[3][m] = D["R_nodes"][kk] @ so3.exp(x[:, 0:3])
        return out[3], out[0], out[1], out[2]


# ---------------------------------------------------------------------------
# The solve
# ---------------------------------------------------------------------------
def _validate(T, R0, R1, Omega0, Omega1, J, C, K, tau0, tauT, ends, M_max, intervals,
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
        R1=validation.rotation_like(R1, "R1"),
        Omega0=validation.vector3(Omega0, "Omega0"), Omega1=validation.vector3(Omega1, "Omega1"),
        J=validation.inertia(J, "J"), C=validation.positive(C, "C"), K=validation.positive(K, "K"),
        tau0=taus[0], tauT=taus[1],
        M_max=None if M_max is None else validation.positive(M_max, "M_max"),
        N=validation.integer(intervals, "intervals", 1),
        col=_Gauss.of_degree(validation.integer(degree, "degree", 1)),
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
        return validation.rotation(R, "guess R", tol=1e-6), Om, tau, M

    return checked


def solve_min_command(
    T: float, R0: validation.RotationLike, R1: validation.RotationLike, Omega0: ArrayLike,
    Omega1: ArrayLike, J: ArrayLike, C: float, K: float, *, tau0: ArrayLike | None = None,
    tauT: ArrayLike | None = None, ends: str = "free", M_max: float | None = None,
    intervals: int = DEFAULT_INTERVALS, degree: int = DEFAULT_DEGREE, tol: float = 1e-12,
    guess: Any = None, max_iter: int = 500, ipopt_options: dict | None = None,
) -> OCPSolution:
    """Minimise ``1/2 int_0^T M^T J M dt`` subject to the plant and the boundary data.

    Parameters
    ----------
    T : float
        Horizon, > 0.
    R0, R1 : array_like, shape=[3, 3], or another rotation form
        ``R(0)`` and ``R(T)``: matrices, rotation vectors ``(3,)``,
        :class:`sasaki.Quaternion` or single scipy ``Rotation``
        (:func:`sasaki.validation.rotation_like`).
    Omega0, Omega1 : array_like, shape=[3]
        ``Omega(0)`` and ``Omega(T)`` (body frame).
    J : array_like, shape=[3, 3]
        Inertia, symmetric positive definite.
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
        IPOPT's ``tol`` (and ``constr_viol_tol``), > 0.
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

    Returns
    -------
    OCPSolution

    Raises
    ------
    ValueError
        An input is invalid (the message names it).
    OCPConvergenceError
        IPOPT's status is not ``Solve_Succeeded`` (no "acceptable level"
        answers), or the end attitude is not ``R1``.
    ImportError
        CasADi is not installed.
    """
    P, tol = _validate(T, R0, R1, Omega0, Omega1, J, C, K, tau0, tauT, ends, M_max,
                       intervals, degree, tol)
    max_iter = validation.integer(max_iter, "max_iter", 1)
    guess_fn = _guess_function(guess, P.C, P.K)
    opts = {"tol": tol, "constr_viol_tol": tol, "acceptable_iter": 0, "print_level": 0,
            "bound_relax_factor": 0.0, "max_iter": max_iter, "sb": "yes",
            **(ipopt_options or {})}
    x, f, sl, stats = _run_ipopt(_casadi(), P, guess_fn, opts)
    stats["ends"] = ends
    return _package(P, x, f, sl, stats)


def _run_ipopt(ca: Any, P: _Problem, guess_fn: Callable, opts: dict):
    """Build the NLP, solve it: ``(x, cost, slices, stats)``; raises
    :class:`OCPConvergenceError` unless IPOPT reports ``Solve_Succeeded``."""
    import time

    start = time.perf_counter()
    nlp, bounds, sl = _build_nlp(ca, P, guess_fn)
    solver = ca.nlpsol("ocp", "ipopt", nlp, {"print_time": False,
                                             **{f"ipopt.{k}": v for k, v in opts.items()}})
    build = time.perf_counter() - start
    x0 = bounds.pop("x0")
    start = time.perf_counter()
    res = solver(x0=x0, **bounds)
    seconds = time.perf_counter() - start
    st = solver.stats()
    x, gval = np.asarray(res["x"]).ravel(), np.asarray(res["g"]).ravel()
    infeas = float(max(np.max(bounds["lbg"] - gval, initial=0.0),
                       np.max(gval - bounds["ubg"], initial=0.0)))
    stats = {"iterations": int(st["iter_count"]), "status": st["return_status"],
             "seconds": seconds, "build_seconds": build,
             "infeasibility": infeas, "n_variables": int(x.size), "n_constraints": int(gval.size),
             "intervals": P.N, "degree": len(P.col.w), "M_max": P.M_max}
    if st["return_status"] != "Solve_Succeeded":
        raise OCPConvergenceError(
            f"IPOPT did not solve the minimum-command problem: status {st['return_status']} "
            f"after {stats['iterations']} iterations, constraint violation {infeas:.3g}",
            status=st["return_status"], infeasibility=infeas, iterations=stats["iterations"],
            hint="try a guess from a coarser solve, more intervals, or a looser tol")
    return x, float(res["f"]), sl, stats


def _package(P: _Problem, x: Array, cost: float, sl: dict, stats: dict) -> OCPSolution:
    """The NLP's solution as an :class:`OCPSolution` (after checking the chart and end)."""
    N, d = P.N, len(P.col.w)
    Om = np.array([x[i] for i in sl["Om"]])
    tau = np.array([x[i] for i in sl["tau"]])
    Xc = np.array([x[i] for i in sl["X"]]).reshape(N, d, 9)
    Mc = np.array([x[i] for i in sl["M"]]).reshape(N, d, 3)
    X = np.concatenate((np.concatenate((np.zeros((N, 1, 3)), Om[:-1, None], tau[:-1, None]),
                                       axis=2), Xc), axis=1)
    # node attitudes recomposed from R0 (on SO(3) to rounding; they equal the NLP's
    # R_k to its constraint violation)
    theta_end = np.einsum("j,kjc->kc", P.col.end, X[:, :, 0:3])
    R_nodes = [P.R0]
    for k in range(N):
        R_nodes.append(R_nodes[-1] @ so3.exp(theta_end[k]))
    R_nodes = np.array(R_nodes)
    worst = float(np.max(np.linalg.norm(Xc[:, :, 0:3], axis=-1)))
    end_err = float(so3.distance(R_nodes[-1], P.R1))
    if worst >= math.pi or end_err > 1e-6:
        raise OCPConvergenceError(
            f"the NLP's solution fails a check: largest chart angle {worst:.3g} rad (must be "
            f"< pi), distance of R(T) from R1 {end_err:.3g} rad",
            status=stats["status"], infeasibility=stats["infeasibility"],
            iterations=stats["iterations"], hint="use more intervals")
    data = {"N": N, "h": P.h, "c": P.col.c, "X": X, "M": Mc, "R_nodes": R_nodes}
    t = np.concatenate((P.stage_times().ravel(), [P.T]))
    shell = OCPSolution(t=t, R=None, Omega=None, tau=None, M=None, node_index=None,
                        cost=cost, stats=stats, _data=data)
    R, Omega, tau_t, M = shell.evaluate(t)
    # the last node: its node values (evaluate gives the polynomials of the last interval)
    R[-1], Omega[-1], tau_t[-1] = R_nodes[-1], Om[-1], tau[-1]
    return OCPSolution(t=t, R=R, Omega=Omega, tau=tau_t, M=M,
                       node_index=np.arange(0, N * (d + 1) + 1, d + 1), cost=cost,
                       stats=stats, _data=data)
