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

The node attitudes are unit quaternions ``q_1..q_N``, NLP variables (4 entries
each) tied by ``q_{k+1} = q_k (x) exp(theta_k(h) / 2)``: these 4 equations
determine ``q_{k+1}`` (their Jacobian in ``q_{k+1}`` is the identity) and keep
its norm, so the attitudes stay on the sphere with no norm constraint.  The
end condition ``R_N = R1`` is the 3 equations ``vec(conj(q1) (x) q_N) = 0``:
zero exactly where ``q_N = +-q1``, that is ``R_N = R1``, and of full rank 3
there.  (In rotation matrices ``vee((Q - Q^T)/2) = sin(phi) n``, ``Q = R1^T
R_N``, is zero at ``phi = pi`` too, with a singular Jacobian, and IPOPT's
iterates on long, fast battery problems converged there; every 3-equation
function of ``Q`` alone has such a spurious zero or a singularity, a
quaternion has neither.  9 entry equations ``R_N = R1`` are rank-deficient.)
:func:`unpack` recomposes the node matrices from ``R0`` and the charts and
reports the distance of ``R_N`` from ``R1``.

A user's problem
----------------
The transcription is a public tool: write any such problem as a
:class:`Transcription` (its docstring has a worked example, a slew with bounded
rates) and :func:`solve` it; :func:`evaluate` reads the optimum at any time.
The SO(3) pieces, :func:`sx_quat_exp`, :func:`sx_quat_mul` and
:func:`sx_jr_inv_apply`, use :mod:`sasaki.so3`'s series coefficients, and
:func:`sasaki.ocp.casadi_dynamics` gives every generated system's right-hand
side as CasADi expressions.

CasADi is imported by :func:`casadi_module` on the first solve, so importing
this module works without it.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from ..defaults import OCP_TOL
from ..so3 import COSC_SERIES, D_SERIES, SINC_SERIES, horner  # the series: one home, in so3
from ..tableaux import gauss_legendre

__all__ = ["Builder", "Gauss", "Grid", "Solved", "Transcription", "Unpacked", "build_nlp",
           "casadi_module", "differentiation_matrix", "evaluate", "geodesic_guess",
           "lagrange", "run_ipopt", "solve", "sx_jr_inv_apply", "sx_quat_exp", "sx_quat_mul",
           "unpack"]

Array = NDArray[np.float64]

def casadi_module() -> Any:
    """``casadi``, or an ``ImportError`` saying how to install it."""
    try:
        import casadi
    except ImportError as exc:  # a dependency of sasaki, so a broken installation
        raise ImportError("sasaki.ocp needs CasADi, a dependency of sasaki that is not "
                          "importable: pip install 'casadi>=3.6'") from exc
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
        x, w = gauss_legendre(d)
        c = np.concatenate(([0.0], x))
        D = differentiation_matrix(c)[1:]
        return cls(c=c, D=D, end=lagrange(c, np.array([1.0]))[0], w=w)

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
def sx_quat_exp(ca: Any, th: Any) -> Any:
    """The unit quaternion ``(cos(t/2), sin(t/2) th / t)`` of ``exp(hat(th))``, ``t = |th|``,
    scalar first, as a 4-vector SX."""
    s = 0.25 * ca.dot(th, th)  # (t/2)^2
    big = ca.fmax(s, 1.0)
    u = ca.sqrt(big)
    a = ca.if_else(s < 1.0, horner(SINC_SERIES, s), ca.sin(u) / u)
    b = ca.if_else(s < 1.0, horner(COSC_SERIES, s), (1.0 - ca.cos(u)) / big)
    return ca.vertcat(1.0 - s * b, 0.5 * a * th)


def sx_quat_mul(ca: Any, p: Any, q: Any) -> Any:
    """The quaternion product ``p (x) q`` (scalar first) as a 4-vector SX."""
    pv, qv = p[1:4], q[1:4]
    return ca.vertcat(p[0] * q[0] - ca.dot(pv, qv), p[0] * qv + q[0] * pv + ca.cross(pv, qv))


def sx_jr_inv_apply(ca: Any, th: Any, om: Any) -> Any:
    """``J_r(th)^{-1} om = om + th x om / 2 + d(s) th x (th x om)`` (so3.right_jacobian_inv)."""
    s = ca.dot(th, th)
    big = ca.fmax(s, 4.0)  # so3 switches at |theta| = 2
    h = 0.5 * ca.sqrt(big)
    d = ca.if_else(s < 4.0, horner(D_SERIES, s), (1.0 - h * ca.cos(h) / ca.sin(h)) / big)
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

    The public tool for a user's own problem on SO(3): give the dynamics of ``v``,
    the integrand and any path constraints as functions of CasADi symbols, then
    :func:`solve` it (or :func:`run_ipopt` and :func:`unpack` for the raw NLP).

    Parameters
    ----------
    T : float
        The horizon (s).
    R0, R1 : ndarray, shape=[3, 3]
        The end attitudes (rotations).
    N : int
        Collocation intervals, of length ``h = T / N``.
    col : Gauss
        The collocation points (``Gauss.of_degree(d)``: order ``2 d``).
    nv, nu : int
        Sizes of ``v`` (its first 3 entries are the body velocity ``Omega``, rad/s)
        and of the control ``u``.
    rhs : callable
        ``(casadi, v (nv,) SX, u (nu,) SX) -> SX (nv,)``: ``vdot``.
    lagrangian : callable
        ``(casadi, v, u) -> SX`` scalar: the cost's integrand ``L``.
    v0, v1 : ndarray, shape=[nv]
        The given components of ``v(0)``, ``v(T)`` (``nan``: free).
    path : callable, optional
        ``(casadi, v, u) -> SX`` (p,), each entry imposed ``<= 1`` at the Gauss
        points (write a bound ``g <= b`` as ``g / b``).

    Examples
    --------
    A rest-to-rest slew of 1.2 rad about the body x axis in 10 s with the least
    torque energy and the rates bounded, ``|Omega_i| <= 0.15`` rad/s:

    >>> import numpy as np
    >>> from sasaki import so3
    >>> from sasaki.ocp import collocation as col
    >>> J = np.diag([1.0, 2.0, 3.0]); Jinv = np.linalg.inv(J)
    >>> def rhs(ca, v, u):            # J Omegadot = J Omega x Omega + u
    ...     return ca.mtimes(ca.DM(Jinv), ca.cross(ca.mtimes(ca.DM(J), v), v) + u)
    >>> def energy(ca, v, u):
    ...     return 0.5 * ca.dot(u, u)
    >>> def rate_bound(ca, v, u):     # -0.15 <= Omega_i <= 0.15, each as <= 1
    ...     return ca.vertcat(v, -v) / 0.15
    >>> P = col.Transcription(T=10.0, R0=np.eye(3), R1=so3.exp([1.2, 0.0, 0.0]), N=20,
    ...                       col=col.Gauss.of_degree(3), nv=3, nu=3, rhs=rhs,
    ...                       lagrangian=energy, v0=np.zeros(3), v1=np.zeros(3),
    ...                       path=rate_bound)
    >>> res = col.solve(P)
    >>> res.stats["status"]
    'Solve_Succeeded'
    >>> R, Omega, u = col.evaluate(P, res.grid, np.linspace(0.0, 10.0, 101))
    >>> R.shape, Omega.shape, u.shape                 # rad/s and N m, body frame
    ((101, 3, 3), (101, 3), (101, 3))
    >>> bool(np.abs(Omega).max() <= 0.15 + 1e-6)
    True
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
    path: Callable[[Any, Any, Any], Any] | None = None

    @property
    def h(self) -> float:
        return self.T / self.N

    @property
    def nx(self) -> int:
        return 3 + self.nv

    def stage_times(self) -> Array:
        """``t_k + c_j h`` for every interval ``k`` and ``j = 0..d``, shape (N, d+1)."""
        return self.h * (np.arange(self.N)[:, None] + self.col.c[None, :])


def _n_path(ca: Any, P: Transcription) -> int:
    if P.path is None:
        return 0
    return int(P.path(ca, ca.SX.sym("v", P.nv), ca.SX.sym("u", P.nu)).numel())


def _interval_function(ca: Any, P: Transcription) -> Any:
    """One interval's constraints and cost as a CasADi SX function.

    Inputs: the node values ``q_k`` (4), ``v_k``, ``v_{k+1}``, ``q_{k+1}`` and the
    Gauss-point values ``X`` (``nx d``: ``theta, v`` per point) and ``U`` (``nu d``).
    Outputs: the constraints (collocation ``nx d``, then the path constraints at
    the d points, then continuity ``nv + 4``) and the interval's cost.  The NLP maps
    it over the intervals, so CasADi differentiates it once, not N times.
    """
    d, h, col, nx, nu = P.col.degree, P.h, P.col, P.nx, P.nu
    qk, qk1 = ca.SX.sym("qk", 4), ca.SX.sym("qk1", 4)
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
            path.append(P.path(ca, v, Us[i]))
    x_end: Any = sum(col.end[j] * allX[j] for j in range(d + 1))
    q_end = sx_quat_mul(ca, qk, sx_quat_exp(ca, x_end[0:3]))
    g += path + [vk1 - x_end[3:], qk1 - q_end]
    return ca.Function("interval", [qk, vk, vk1, qk1, Xv, Uv], [ca.vertcat(*g), cost])


def _initial_point(P: Transcription, guess: Guess) -> dict[str, Array]:
    """The guess on the grid, shaped like the NLP's variables (:func:`build_nlp`)."""
    d, N = P.col.degree, P.N
    Rg, Vg, Ug = (a.reshape((N, d + 1) + a.shape[1:]) for a in guess(P.stage_times().ravel()))
    R_end, v_end, _ = (a[0] for a in guess(np.array([P.T])))
    # the chart angles of the Gauss points from their interval's node
    th = so3.log(np.einsum("kji,kcjl->kcil", Rg[:, 0], Rg[:, 1:]).reshape(-1, 3, 3))
    th = th.reshape(N, d, 3)
    Rn = np.concatenate((Rg[:, 0], R_end[None]))  # R_0 .. R_N
    # q_0 of R0, then the relative rotations of the nodes: consecutive quaternions on
    # the same sheet, as the continuity equations chain them
    rel = so3.matrix_quaternion(np.einsum("kji,kjl->kil", Rn[:-1], Rn[1:]))
    q = [so3.matrix_quaternion(P.R0[None])[0]]
    for r in rel:
        q.append(so3.quaternion_multiply(q[-1], r))
    return {"v": np.concatenate((Vg[:, 0], v_end[None])),
            "q": np.array(q),
            "X": np.concatenate((th, Vg[:, 1:]), axis=2).reshape(N, -1),
            "U": Ug[:, 1:].reshape(N, -1)}


def _scatter(ca: Any, nz: Any, rows: NDArray[Any], cols: NDArray[Any],
             shape: tuple[int, int]) -> Any:
    """The sparse MX matrix with entries ``nz[i]`` at ``(rows[i], cols[i])``, duplicates
    summed: one sparse 0/1 product orders (and sums) them as the CCS pattern needs."""
    key = cols.astype(np.int64) * shape[0] + rows
    uniq, pos = np.unique(key, return_inverse=True)  # sorted by column, then row
    sp = ca.Sparsity.triplet(shape[0], shape[1], (uniq % shape[0]).tolist(),
                             (uniq // shape[0]).tolist())
    S = ca.DM(ca.Sparsity.triplet(len(uniq), len(key), pos.tolist(), list(range(len(key)))),
              1.0)
    return ca.MX(sp, ca.mtimes(S, nz))


def _block_nz(ca: Any, f: Any, N: int, *args: Any) -> tuple[Any, NDArray[np.int_],
                                                             NDArray[np.int_]]:
    """``f`` mapped over the ``N`` intervals: the nonzeros of its ``N`` blocks (each of
    ``f``'s output pattern) in order, with the pattern's rows and columns."""
    out = f.map(N)(*args)
    r, c = f.sparsity_out(0).get_triplet()
    return out.nz[:], np.asarray(r, dtype=np.int_), np.asarray(c, dtype=np.int_)


def _derivatives(ca: Any, F: Any, x: Any, Z: Any, idx: NDArray[np.int_], end: Any,
                 ng: int) -> dict:
    """``jac_g`` and ``hess_lag`` of the NLP for IPOPT, assembled from the interval
    function's own sparse Jacobian and Hessian (SX, once) mapped over the intervals.

    CasADi's AD of the mapped NLP colours the whole Jacobian (~100 directional
    derivatives of every interval: ~80 ms per evaluation at ``N = 168``), and
    expanding it to SX took 6 s to differentiate; these take ~1/10 of the first.
    ``idx`` (N, nz): the variables of each interval's input ``z``.
    """
    N, nz = idx.shape
    n, m = x.shape[0], ng * N + end.shape[0]
    z, lam, lf = ca.SX.sym("z", nz), ca.SX.sym("lam", ng), ca.SX.sym("lf")
    g, c = F(z)
    Jf = ca.Function("jz", [z], [ca.jacobian(g, z)])
    Hf = ca.Function("hz", [z, lam, lf], [ca.hessian(lf * c + ca.dot(lam, g), z)[0]])
    nzJ, r, cc = _block_nz(ca, Jf, N, Z)
    k = np.repeat(np.arange(N), len(r))
    Jg = _scatter(ca, nzJ, np.tile(r, N) + ng * k, idx[k, np.tile(cc, N)], (ng * N, n))
    xs, p, lam_f, lam_g = x, ca.MX.sym("p", 0), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", m)
    Lk = ca.reshape(lam_g[: ng * N], ng, N)
    nzH, r, cc = _block_nz(ca, Hf, N, Z, Lk, ca.repmat(lam_f, 1, N))
    k = np.repeat(np.arange(N), len(r))
    gr, gc = idx[k, np.tile(r, N)], idx[k, np.tile(cc, N)]
    upper = np.flatnonzero(gr <= gc)  # the pattern is symmetric: one of each pair
    H = _scatter(ca, nzH[upper.tolist()], gr[upper], gc[upper], (n, n))
    H_end = ca.triu(ca.hessian(ca.dot(lam_g[ng * N :], end), xs)[0])
    g_all = ca.vertcat(ca.vec(F.map(N)(Z)[0]), end)
    return {"jac_g": ca.Function("jac_g", [xs, p], [g_all, ca.vertcat(Jg, ca.jacobian(end, xs))]),
            "hess_lag": ca.Function("hess_lag", [xs, p, lam_f, lam_g], [H + H_end])}


def build_nlp(ca: Any, P: Transcription, guess: Guess) -> tuple[dict, dict, dict, dict]:
    """The NLP ``{x, f, g}`` (MX), its bounds and initial point ``x0``, the indices of
    the variables in ``x`` (``"v"`` (N+1, nv) per node, ``"q"`` (N+1, 4) per node
    (``q_0``, of ``R0``, fixed), ``"X"`` (N, nx d) and ``"U"`` (N, nu d) per
    interval), and ``nlpsol`` options with its derivatives (:func:`_derivatives`).

    The variables are matrices with a column per node or interval and the interval
    function is mapped over the columns (``Function.map``): CasADi builds and
    differentiates one call, not ``N`` (an ``N``-call graph took ~0.5 ms per
    interval and evaluation at ``N = 330``, more than IPOPT's own work).
    """
    d, N, nx, nv, nu = P.col.degree, P.N, P.nx, P.nv, P.nu
    sizes = {"v": (nv, N + 1), "q": (4, N + 1), "X": (nx * d, N), "U": (nu * d, N)}
    idx, start = {}, 0
    for k, (r, c) in sizes.items():
        idx[k] = np.arange(start, start + r * c).reshape(c, r)  # column-major vec
        start += r * c
    x0 = _initial_point(P, guess)
    lbx, ubx = np.full(start, -np.inf), np.full(start, np.inf)
    lbx[idx["q"][0]] = ubx[idx["q"][0]] = x0["q"][0]
    for k_node, fix in ((0, P.v0), (N, P.v1)):
        given = np.isfinite(fix)
        i = idx["v"][k_node][given]
        lbx[i] = ubx[i] = x0["v"][k_node][given] = fix[given]
    # each interval's input z = (q_k, v_k, v_{k+1}, q_{k+1}, X_k, U_k)
    zi = np.concatenate((idx["q"][:-1], idx["v"][:-1], idx["v"][1:], idx["q"][1:], idx["X"],
                         idx["U"]), axis=1)
    x = ca.MX.sym("x", start)
    Z = ca.reshape(x[zi.ravel().tolist()], zi.shape[1], N)
    F = _interval_z(ca, P)
    g, cost = F.map(N)(Z)
    n_col, n_path = nx * d, d * _n_path(ca, P)
    ng = n_col + n_path + nv + 4
    lbg, ubg = np.zeros((N, ng)), np.zeros((N, ng))
    lbg[:, n_col : n_col + n_path], ubg[:, n_col : n_col + n_path] = -np.inf, 1.0
    q1 = so3.matrix_quaternion(P.R1[None])[0] * np.array([1.0, -1.0, -1.0, -1.0])  # conj(q1)
    end = sx_quat_mul(ca, ca.DM(q1), x[idx["q"][N].tolist()])[1:4]
    nlp = {"x": x, "f": ca.sum2(cost), "g": ca.vertcat(ca.vec(g), end)}
    bounds = {"lbx": lbx, "ubx": ubx, "lbg": np.concatenate((lbg.ravel(), np.zeros(3))),
              "ubg": np.concatenate((ubg.ravel(), np.zeros(3))),
              "x0": np.concatenate([x0[k].ravel() for k in sizes])}
    return nlp, bounds, idx, _derivatives(ca, F, x, Z, zi, end, ng)


def _interval_z(ca: Any, P: Transcription) -> Any:
    """:func:`_interval_function` of one stacked input ``z`` (:func:`build_nlp`)."""
    F = _interval_function(ca, P)
    sizes = [F.size1_in(i) for i in range(F.n_in())]
    z = ca.SX.sym("z", sum(sizes))
    parts = ca.vertsplit(z, np.cumsum([0] + sizes).tolist())
    g, c = F(*parts)
    return ca.Function("interval_z", [z], [g, c])


class Grid(Protocol):
    """What :func:`run_ipopt` reads of a transcription: its intervals and points."""

    @property
    def N(self) -> int: ...

    @property
    def col(self) -> Gauss: ...


#: ``(casadi, P, guess) -> (nlp, bounds with x0, indices, nlpsol derivatives)``
Builder = Callable[[Any, Any, Any], tuple[dict, dict, dict, dict]]


def run_ipopt(ca: Any, P: Grid, guess: Any, opts: dict, build: Builder | None = None
              ) -> tuple[Array, float, dict, dict]:
    """Build the NLP and solve it with IPOPT (options ``opts``, without the ``ipopt.``
    prefix): ``(x, cost, indices, stats)``.  ``stats``: ``iterations``, ``status``
    (IPOPT's return status), ``seconds`` (IPOPT), ``build_seconds``,
    ``infeasibility`` (max constraint violation), ``n_variables``,
    ``n_constraints``, ``intervals``, ``degree``.  The caller judges the status.

    ``build``: the transcription's NLP, default :func:`build_nlp` (a
    :class:`Transcription` on SO(3)); :func:`sasaki.ocp.rigid.run_ipopt` passes its
    own, so one function builds, runs and reports every collocation's solver."""
    builder: Builder = build or build_nlp
    start = time.perf_counter()
    nlp, bounds, idx, derivatives = builder(ca, P, guess)
    solver = ca.nlpsol("ocp", "ipopt", nlp, {"print_time": False, **derivatives,
                                             **{f"ipopt.{k}": v for k, v in opts.items()}})
    build_seconds = time.perf_counter() - start
    x0 = bounds.pop("x0")
    start = time.perf_counter()
    res = solver(x0=x0, **bounds)
    seconds = time.perf_counter() - start
    st = solver.stats()
    x, gval = np.asarray(res["x"]).ravel(), np.asarray(res["g"]).ravel()
    infeas = float(max(np.max(bounds["lbg"] - gval, initial=0.0),
                       np.max(gval - bounds["ubg"], initial=0.0)))
    stats = {"iterations": int(st["iter_count"]), "status": st["return_status"],
             "seconds": seconds, "build_seconds": build_seconds,
             "infeasibility": infeas, "n_variables": int(x.size), "n_constraints": int(gval.size),
             "intervals": P.N, "degree": P.col.degree}
    return x, float(res["f"]), idx, stats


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


def unpack(P: Transcription, x: Array, idx: dict) -> Unpacked:
    """The solution vector ``x`` of :func:`build_nlp`'s NLP on its grid."""
    N, d = P.N, P.col.degree
    v = x[idx["v"]]  # (N+1, nv)
    Xc = x[idx["X"]].reshape(N, d, P.nx)
    U = x[idx["U"]].reshape(N, d, P.nu)
    X = np.concatenate((np.concatenate((np.zeros((N, 1, 3)), v[:-1, None]), axis=2), Xc),
                       axis=1)
    # node attitudes recomposed from R0 (on SO(3) to rounding; they equal the NLP's
    # R_k to its constraint violation)
    theta_end = np.einsum("j,kjc->kc", P.col.end, X[:, :, 0:3])
    nodes = [P.R0]
    for k in range(N):
        nodes.append(nodes[-1] @ so3.exp(theta_end[k]))
    R_nodes = np.array(nodes)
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


# ---------------------------------------------------------------------------
# A user's problem, solved
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Solved:
    """The optimum of a :class:`Transcription` (:func:`solve`).

    ``grid``: the solution on the collocation grid (:func:`evaluate` reads it at
    any time); ``cost``: the Gauss quadrature of ``int_0^T L dt`` there;
    ``stats``: :func:`run_ipopt`'s (``status`` ``"Solve_Succeeded"``).
    """

    grid: Unpacked
    cost: float
    stats: dict


def geodesic_guess(P: Transcription) -> Guess:
    """The first guess :func:`solve` starts from without one: the attitude on the
    geodesic ``R0 exp(t/T log(R0^T R1))``, ``v`` its constant body rate (then zeros),
    ``u = 0``."""
    xi = so3.log(P.R0.T @ P.R1)

    def guess(t: Array) -> tuple[Array, Array, Array]:
        v = np.zeros((len(t), P.nv))
        v[:, 0:3] = xi / P.T
        return P.R0 @ so3.exp(np.outer(t / P.T, xi)), v, np.zeros((len(t), P.nu))
    return guess


def solve(P: Transcription, guess: Guess | None = None, *,
          ipopt_options: dict | None = None) -> Solved:
    """Solve the collocation problem ``P`` with IPOPT.

    Parameters
    ----------
    P : Transcription
        The problem and its grid (see its example).
    guess : callable, optional
        ``t (n,) -> (R (n, 3, 3), v (n, nv), u (n, nu))``; default
        :func:`geodesic_guess`.
    ipopt_options : dict, optional
        IPOPT options without the ``ipopt.`` prefix, over the defaults ``tol`` and
        ``constr_viol_tol`` :data:`sasaki.defaults.OCP_TOL`, ``print_level = 0``.

    Returns
    -------
    Solved

    Raises
    ------
    sasaki.errors.ConvergenceError
        If IPOPT does not report ``Solve_Succeeded``, or a chart angle of the
        solution reaches ``pi`` (more intervals fix it).
    """
    from ..errors import ConvergenceError

    opts = {"tol": OCP_TOL, "constr_viol_tol": OCP_TOL, "print_level": 0, "sb": "yes",
            **(ipopt_options or {})}
    x, cost, idx, stats = run_ipopt(casadi_module(), P, guess or geodesic_guess(P), opts)
    if stats["status"] != "Solve_Succeeded":
        raise ConvergenceError(f"IPOPT did not solve the transcription: status {stats['status']} "
                               f"after {stats['iterations']} iterations, constraint violation "
                               f"{stats['infeasibility']:.3g}; try another guess or more "
                               f"intervals")
    grid = unpack(P, x, idx)
    if grid.worst_angle >= math.pi:
        raise ConvergenceError(f"a chart angle of the solution is {grid.worst_angle:.3g} rad "
                               f"(must be < pi); use more intervals than N = {P.N}")
    return Solved(grid, cost, stats)
