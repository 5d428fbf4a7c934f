"""Gauss-Legendre collocation on SO(3) in node-centred charts (CasADi + IPOPT): one home.

A :class:`Transcription` is a control problem on SO(3) written with body
components::

    Rdot = R hat(v[0:3]),   vdot = f(v, u),   cost  int_0^T L(v, u) dt,

with ``R(0) = R0``, ``R(T) = R1`` and any components of ``v(0)``, ``v(T)``
given (the others free: their natural conditions come out of the optimum).
Two problems use it: the minimum-command problem of
:mod:`sasaki.ocp.direct` (``v = (Omega, tau)``, ``u = M``) and the direct
rung of :func:`sasaki.solve_bvp` (:mod:`sasaki.bvp.direct`: ``v`` the body
velocity and its covariant derivatives, ``u`` the top one).

Transcription
-------------
The horizon is cut into ``N`` equal intervals ``[t_k, t_k + h]``.  On
interval ``k`` the attitude is written in a chart centred at the node,
``R(t) = R_k exp(hat(theta(t)))`` with ``theta(t_k) = 0`` and
``thetadot = J_r(theta)^{-1} Omega`` (the closed-form inverse right Jacobian
of :mod:`sasaki.so3`, its coefficient by the same Bernoulli series below
``|theta| = 2``).  ``x = (theta, v)`` is a polynomial of degree ``d``
through the node and the ``d`` Gauss-Legendre points, and ``u`` a polynomial
of degree ``d - 1`` through the Gauss-Legendre points (an algebraic variable);
the ODE is collocated at the Gauss-Legendre points.  This is the Gauss
Runge-Kutta method of order ``2d``; it is symplectic, so its discrete
optimality system is the same Gauss method applied to Pontryagin's
boundary-value problem and the node values and the cost converge with order
``2d`` (observed: ``tests/test_ocp.py``, ``tests/test_bvp_direct.py``).  The
cost is the Gauss quadrature of ``L``.

The node attitudes ``R_1..R_N`` are NLP variables (9 entries each) tied by
``R_{k+1} = R_k exp(hat(theta_k(h)))``: these 9 equations determine
``R_{k+1}`` (their Jacobian in ``R_{k+1}`` is the identity), so the
rotations stay on SO(3) with no orthogonality or quaternion-norm constraint.
The end condition ``R_N = R1`` is the 3 equations
``vee((Q - Q^T)/2) = 0``, ``Q = R1^T R_N`` (that is ``sin(phi) n = 0``): smooth,
of full rank 3 wherever the angle ``phi`` of ``Q`` is below ``pi/2``, and
``0`` only at ``Q = I`` among angles below ``pi``; the initial guess starts at
``Q = I``, and :func:`unpack` checks the result is at angle ``< pi/2`` from ``R1``.
(9 entry equations ``R_N = R1`` would be rank-deficient, and
``log(Q) = 0`` needs a branch at ``0`` for its derivatives.)

CasADi is imported by :func:`casadi_module` on the first solve, so importing
this module works without it.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..so3 import D_SERIES  # the inverse-Jacobian series: one home, in so3

__all__ = ["Gauss", "Transcription", "Unpacked", "build_nlp", "casadi_module", "evaluate",
           "lagrange", "run_ipopt", "sx_exp", "sx_jr_inv_apply", "unpack"]

Array = NDArray[np.float64]

# Taylor coefficients in s = t^2 of sin(t)/t and (1 - cos t)/t^2, used for
# s < 1: the first omitted terms are below 1e-18 there.
_SINC_S = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(10))
_COSC_S = tuple((-1) ** k / math.factorial(2 * k + 2) for k in range(10))


def casadi_module() -> Any:
    """``casadi``, or an ``ImportError`` saying how to install it."""
    try:
        import casadi
    except ImportError as exc:  # the optional extra is missing
        raise ImportError("sasaki.ocp needs CasADi: pip install sasaki[ocp]") from exc
    return casadi


# ---------------------------------------------------------------------------
# Collocation coefficients
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Gauss:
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
    def of_degree(cls, d: int) -> Gauss:
        x, w = np.polynomial.legendre.leggauss(d)
        c = np.concatenate(([0.0], 0.5 * (x + 1.0)))
        D = differentiation_matrix(c)[1:]
        return cls(c=c, D=D, end=lagrange(c, np.array([1.0]))[0], w=0.5 * w)

    @property
    def degree(self) -> int:
        return len(self.w)


def lagrange(nodes: Array, s: Array) -> Array:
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


def differentiation_matrix(nodes: Array) -> Array:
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


def sx_exp(ca: Any, th: Any) -> Any:
    """``exp(hat(th))`` as a 3x3 SX, Rodrigues with ``cos t = 1 - s (1 - cos t)/s``."""
    s = ca.dot(th, th)
    big = ca.fmax(s, 1.0)  # the closed forms never see s < 1
    t = ca.sqrt(big)
    a = ca.if_else(s < 1.0, _series(_SINC_S, s), ca.sin(t) / t)
    b = ca.if_else(s < 1.0, _series(_COSC_S, s), (1.0 - ca.cos(t)) / big)
    return (1.0 - s * b) * ca.SX.eye(3) + a * ca.skew(th) + b * ca.mtimes(th, th.T)


def sx_jr_inv_apply(ca: Any, th: Any, om: Any) -> Any:
    """``J_r(th)^{-1} om = om + th x om / 2 + d(s) th x (th x om)`` (so3.right_jacobian_inv)."""
    s = ca.dot(th, th)
    big = ca.fmax(s, 4.0)  # so3 switches at |theta| = 2
    h = 0.5 * ca.sqrt(big)
    d = ca.if_else(s < 4.0, _series(D_SERIES, s), (1.0 - h * ca.cos(h) / ca.sin(h)) / big)
    tx = ca.cross(th, om)
    return om + 0.5 * tx + d * ca.cross(th, tx)


# ---------------------------------------------------------------------------
# The problem and its NLP
# ---------------------------------------------------------------------------
#: ``(casadi, v (nv,) SX, u (nu,) SX) -> SX``: the right side ``vdot`` or the integrand ``L``
Expr = Callable[[Any, Any, Any], Any]
#: ``t (n,) -> (R (n, 3, 3), v (n, nv), u (n, nu))``: the NLP's initial point
Guess = Callable[[Array], tuple[Array, Array, Array]]


@dataclass(frozen=True)
class Transcription:
    """A control problem on SO(3) (module docstring) and its collocation grid.

    ``v0``, ``v1`` (nv,): the given components of ``v(0)``, ``v(T)`` (``nan``: free).
    ``path``: ``(casadi, u) -> SX`` (p,), imposed ``<= 1`` at the Gauss points.
    """

    T: float
    R0: Array
    R1: Array
    N: int
    col: Gauss
    nv: int
    nu: int
    rhs: Expr
    lagrangian: Expr
    v0: Array
    v1: Array
    path: Callable[[Any, Any], Any] | None = None

    @property
    def h(self) -> float:
        return self.T / self.N

    @property
    def nx(self) -> int:
        return 3 + self.nv

    def stage_times(self) -> Array:
        """``t_k + c_j h`` for every interval ``k`` and ``j = 0..d``, shape (N, d+1)."""
        return self.h * (np.arange(self.N)[:, None] + self.col.c[None, :])


class _Vars:
    """Sequential allocation of NLP variables with their bounds and initial values."""

    def __init__(self, ca: Any) -> None:
        self.ca, self.syms, self.lb, self.ub, self.x0 = ca, [], [], [], []
        self.n = 0

    def add(self, size: int, x0: ArrayLike, fixed: ArrayLike | None = None) -> tuple[Any, slice]:
        """``size`` variables starting at ``x0``; the finite entries of ``fixed`` are fixed."""
        sym = self.ca.MX.sym(f"v{len(self.syms)}", size)
        x0 = np.asarray(x0, dtype=float).ravel().copy()
        fix = np.full(size, np.nan) if fixed is None else np.asarray(fixed, float).ravel()
        given = np.isfinite(fix)
        x0[given] = fix[given]
        self.syms.append(sym)
        self.lb.append(np.where(given, fix, -np.inf))
        self.ub.append(np.where(given, fix, np.inf))
        self.x0.append(x0)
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


def _n_path(ca: Any, P: Transcription) -> int:
    return 0 if P.path is None else int(P.path(ca, ca.SX.sym("u", P.nu)).numel())


def _interval_function(ca: Any, P: Transcription) -> Any:
    """One interval's constraints and cost as a CasADi SX function.

    Inputs: the node values ``R_k`` (9, column-major), ``v_k``, ``v_{k+1}``,
    ``R_{k+1}`` and the Gauss-point values ``X`` (``nx d``: ``theta, v`` per
    point) and ``U`` (``nu d``).  Outputs: the constraints (collocation
    ``nx d``, then the path constraints at the d points, then continuity
    ``nv + 9``) and the interval's cost.  The NLP calls it once per interval, so
    CasADi differentiates it once, not N times.
    """
    d, h, col, nx, nu = P.col.degree, P.h, P.col, P.nx, P.nu
    Rk, Rk1 = ca.SX.sym("Rk", 9), ca.SX.sym("Rk1", 9)
    vk, vk1 = ca.SX.sym("vk", P.nv), ca.SX.sym("vk1", P.nv)
    Xv, Uv = ca.SX.sym("X", nx * d), ca.SX.sym("U", nu * d)
    Xs = [Xv[nx * i : nx * i + nx] for i in range(d)]
    Us = [Uv[nu * i : nu * i + nu] for i in range(d)]
    allX = [ca.vertcat(ca.SX.zeros(3), vk)] + Xs
    g, path, cost = [], [], 0
    for i in range(d):
        th, v = Xs[i][0:3], Xs[i][3:]
        xdot = ca.vertcat(sx_jr_inv_apply(ca, th, v[0:3]), P.rhs(ca, v, Us[i]))
        g.append(sum(col.D[i, j] * allX[j] for j in range(d + 1)) - h * xdot)
        cost = cost + h * col.w[i] * P.lagrangian(ca, v, Us[i])
        if P.path is not None:
            path.append(P.path(ca, Us[i]))
    x_end = sum(col.end[j] * allX[j] for j in range(d + 1))
    R_end = ca.mtimes(ca.reshape(Rk, 3, 3), sx_exp(ca, x_end[0:3]))
    g += path + [vk1 - x_end[3:], Rk1 - ca.reshape(R_end, 9, 1)]
    return ca.Function("interval", [Rk, vk, vk1, Rk1, Xv, Uv], [ca.vertcat(*g), cost])


def build_nlp(ca: Any, P: Transcription, guess: Guess) -> tuple[dict, dict, dict]:
    """The NLP ``{x, f, g}`` (MX), its bounds and initial point ``x0``, and the slices of
    the variables ``"v"``, ``"R"`` (per node; ``R_0`` is not a variable), ``"X"``,
    ``"U"`` (per interval)."""
    d, N, nx = P.col.degree, P.N, P.nx
    F = _interval_function(ca, P)
    Rg, Vg, Ug = (a.reshape((N, d + 1) + a.shape[1:]) for a in guess(P.stage_times().ravel()))
    end_g = [a[0] for a in guess(np.array([P.T]))]
    V = _Vars(ca)
    sl: dict[str, list] = {"v": [], "R": [], "X": [], "U": []}
    node = {"v": [], "R": [ca.reshape(ca.DM(P.R0), 9, 1)]}
    for k in range(N + 1):
        R_g, v_g = (Rg[k, 0], Vg[k, 0]) if k < N else end_g[:2]
        fix = P.v0 if k == 0 else (P.v1 if k == N else None)
        sym, i = V.add(P.nv, v_g, fix)
        node["v"].append(sym)
        sl["v"].append(i)
        if k > 0:
            sym, i = V.add(9, R_g.T)  # column-major, as ca.reshape reads it
            node["R"].append(sym)
            sl["R"].append(i)
    G = _Constraints(ca)
    cost, n_col, n_path = 0, nx * d, d * _n_path(ca, P)
    for k in range(N):
        th_g = so3.log(np.einsum("ji,njk->nik", Rg[k, 0], Rg[k, 1:]))
        X, i = V.add(nx * d, np.concatenate((th_g, Vg[k, 1:]), axis=1))
        sl["X"].append(i)
        U, i = V.add(P.nu * d, Ug[k, 1:])
        sl["U"].append(i)
        gk, ck = F(node["R"][k], node["v"][k], node["v"][k + 1], node["R"][k + 1], X, U)
        cost = cost + ck
        G.eq(gk[:n_col])
        if n_path:
            G.le(gk[n_col : n_col + n_path], 1.0)
        G.eq(gk[n_col + n_path :])
    Q = ca.mtimes(ca.DM(P.R1).T, ca.reshape(node["R"][N], 3, 3))
    G.eq(0.5 * ca.vertcat(Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]))
    nlp = {"x": ca.vertcat(*V.syms), "f": cost, "g": ca.vertcat(*G.g)}
    bounds = {"lbx": np.concatenate(V.lb), "ubx": np.concatenate(V.ub),
              "lbg": np.array(G.lb), "ubg": np.array(G.ub), "x0": np.concatenate(V.x0)}
    return nlp, bounds, sl


def run_ipopt(ca: Any, P: Transcription, guess: Guess, opts: dict) -> tuple[Array, float, dict,
                                                                             dict]:
    """Build the NLP and solve it with IPOPT (options ``opts``, without the ``ipopt.``
    prefix): ``(x, cost, slices, stats)``.  ``stats``: ``iterations``, ``status``
    (IPOPT's return status), ``seconds`` (IPOPT), ``build_seconds``,
    ``infeasibility`` (max constraint violation), ``n_variables``,
    ``n_constraints``, ``intervals``, ``degree``.  The caller judges the status."""
    start = time.perf_counter()
    nlp, bounds, sl = build_nlp(ca, P, guess)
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
             "intervals": P.N, "degree": P.col.degree}
    return x, float(res["f"]), sl, stats


# ---------------------------------------------------------------------------
# The NLP's solution
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Unpacked:
    """The NLP's solution on its grid.

    ``v`` (N+1, nv): the node values; ``X`` (N, d+1, nx): ``(theta, v)`` of each
    interval at the node (``theta = 0``) and the Gauss points; ``U`` (N, d, nu):
    ``u`` at the Gauss points; ``R_nodes`` (N+1, 3, 3): the node attitudes
    recomposed from ``R0``; ``worst_angle``: the largest chart angle; ``end_error``:
    the distance of ``R_N`` from ``R1`` (rad).
    """

    v: Array
    X: Array
    U: Array
    R_nodes: Array
    worst_angle: float
    end_error: float


def unpack(P: Transcription, x: Array, sl: dict) -> Unpacked:
    """The solution vector ``x`` of :func:`build_nlp`'s NLP on its grid."""
    N, d = P.N, P.col.degree
    v = np.array([x[i] for i in sl["v"]])
    Xc = np.array([x[i] for i in sl["X"]]).reshape(N, d, P.nx)
    U = np.array([x[i] for i in sl["U"]]).reshape(N, d, P.nu)
    X = np.concatenate((np.concatenate((np.zeros((N, 1, 3)), v[:-1, None]), axis=2), Xc),
                       axis=1)
    # node attitudes recomposed from R0 (on SO(3) to rounding; they equal the NLP's
    # R_k to its constraint violation)
    theta_end = np.einsum("j,kjc->kc", P.col.end, X[:, :, 0:3])
    R_nodes = [P.R0]
    for k in range(N):
        R_nodes.append(R_nodes[-1] @ so3.exp(theta_end[k]))
    R_nodes = np.array(R_nodes)
    worst = float(np.max(np.linalg.norm(Xc[:, :, 0:3], axis=-1)))
    return Unpacked(v, X, U, R_nodes, worst, float(so3.distance(R_nodes[-1], P.R1)))


def evaluate(P: Transcription, sol: Unpacked, t: ArrayLike) -> tuple[Array, Array, Array]:
    """The collocation polynomials at times ``t`` (clipped to ``[0, T]``): ``R`` (n, 3, 3),
    ``v`` (n, nv) (degree ``d``) and ``u`` (n, nu) (degree ``d - 1``) of the interval
    containing each time (the right one at a node)."""
    N, h, c = P.N, P.h, P.col.c
    t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, P.T)
    k = np.minimum((t / h).astype(int), N - 1)
    s = t / h - k
    R, v, u = np.empty((len(t), 3, 3)), np.empty((len(t), P.nv)), np.empty((len(t), P.nu))
    for kk in np.unique(k):
        m = k == kk
        x = lagrange(c, s[m]) @ sol.X[kk]
        v[m], u[m] = x[:, 3:], lagrange(c[1:], s[m]) @ sol.U[kk]
        R[m] = sol.R_nodes[kk] @ so3.exp(x[:, 0:3])
    return R, v, u
