"""Gauss-Legendre collocation on SE(3): the SO(3) transcription with a position.

A :class:`RigidTranscription` is a control problem on SE(3) written with body
twists (rotation first, the basis of ``derive/lie/instances.py``)::

    gdot = g hat(v[0:6]),   vdot = f(v, u),   cost  int_0^T L(v, u) dt,

``g = (R, p)``, so ``Rdot = R hat(omega)``, ``pdot = R nu`` with ``(omega, nu) =
v[0:6]``; ``g(0) = g0``, ``g(T) = g1`` and any components of ``v(0)``, ``v(T)``
given.  The direct rung of :func:`sasaki.solve_bvp` on SE(3)
(:mod:`sasaki.bvp.direct`) uses it, and it is the tool for a user's own problem
on SE(3) (the minimum-command functional of a vehicle, say).

Chart
-----
The attitude is the SO(3) transcription's (:mod:`sasaki.ocp.collocation`): a
chart centred at each node, ``R(t) = R_k exp(hat(theta(t)))``, ``thetadot =
J_r(theta)^{-1} omega``, and unit quaternions at the nodes tied by ``q_{k+1} =
q_k (x) exp(theta_k(h) / 2)``, the end attitude the 3 equations
``vec(conj(q1) (x) q_N) = 0`` (no spurious zero, full rank).  The position is
written in the node's frame, ``p(t) = p_k + R_k r(t)``, so ``rdot =
exp(hat(theta)) nu`` (the quaternion's rotation of ``nu``) and ``p_{k+1} = p_k +
R_k r_k(h)``: linear in ``r``, it needs no Jacobian, and the node positions are
plain NLP variables, ``p_0 = p(0)`` and ``p_N = p(T)`` fixed by their bounds.

This chart is the semidirect product's, not the exponential chart of SE(3): the
group's ``exp`` would couple the translation to the rotation through its ``V``
block (and the right Jacobian's ``Q`` block) for nothing a collocation needs;
any smooth chart gives the Gauss method of order ``2 d``, and this one keeps
the quaternion nodes that made the SO(3) rung robust on long, fast problems.
The collocation polynomials are ``x = (theta, r, v)`` of degree ``d`` through the
node and the Gauss points and ``u`` of degree ``d - 1`` through the Gauss
points, as on SO(3); the NLP's derivatives are assembled by
:mod:`sasaki.ocp.collocation`'s machinery from one interval's.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import so3
from . import collocation as col
from .collocation import Expr, Gauss

__all__ = ["RigidGuess", "RigidTranscription", "RigidUnpacked", "build_nlp", "evaluate",
           "run_ipopt", "sx_quat_rotate", "unpack"]

Array = NDArray[np.float64]
#: ``t (n,) -> (g (n, 4, 4), v (n, nv), u (n, nu))``: the NLP's initial point
RigidGuess = Callable[[Array], tuple[Array, Array, Array]]
#: the node variables: the attitude's quaternion (scalar first), then the position
_NODE = 7


@dataclass(frozen=True)
class RigidTranscription:
    """A control problem on SE(3) (module docstring) and its collocation grid.

    Parameters
    ----------
    T : float
        The horizon (s).
    g0, g1 : ndarray, shape=[4, 4]
        The end poses (homogeneous matrices).
    N : int
        Collocation intervals, of length ``h = T / N``.
    col : sasaki.ocp.collocation.Gauss
        The collocation points (order ``2 d``).
    nv, nu : int
        Sizes of ``v`` (its first 6 entries the body twist ``(omega, nu)``, rad/s
        and m/s) and of the control ``u``.
    rhs : callable
        ``(casadi, v (nv,) SX, u (nu,) SX) -> SX (nv,)``: ``vdot``.
    lagrangian : callable
        ``(casadi, v, u) -> SX`` scalar: the cost's integrand ``L``.
    v0, v1 : ndarray, shape=[nv]
        The given components of ``v(0)``, ``v(T)`` (``nan``: free).
    """

    T: float
    g0: Array
    g1: Array
    N: int
    col: Gauss
    nv: int
    nu: int
    rhs: Expr
    lagrangian: Expr
    v0: Array
    v1: Array

    @property
    def h(self) -> float:
        return self.T / self.N

    @property
    def nx(self) -> int:
        """The collocated state ``(theta, r, v)``."""
        return 6 + self.nv

    def stage_times(self) -> Array:
        """``t_k + c_j h`` for every interval ``k`` and ``j = 0..d``, shape (N, d+1)."""
        return self.h * (np.arange(self.N)[:, None] + self.col.c[None, :])


def sx_quat_rotate(ca: Any, q: Any, x: Any) -> Any:
    """The unit quaternion ``q`` (scalar first) applied to the vector ``x``: ``R(q) x =
    x + 2 w (u x x) + 2 u x (u x x)``, ``q = (w, u)``."""
    w, u = q[0], q[1:4]
    ux = ca.cross(u, x)
    return x + 2.0 * w * ux + 2.0 * ca.cross(u, ux)


def _interval_z(ca: Any, P: RigidTranscription) -> Any:
    """One interval's constraints and cost as a CasADi SX function of the stacked
    ``z = (n_k, v_k, v_{k+1}, n_{k+1}, X, U)`` (``n`` the node's quaternion and
    position, ``X`` the Gauss points' ``(theta, r, v)``): the collocation (``nx d``),
    then continuity (``nv + 7``), and the interval's cost."""
    d, h, c, nx, nu, nv = P.col.degree, P.h, P.col, P.nx, P.nu, P.nv
    sizes = (_NODE, nv, nv, _NODE, nx * d, nu * d)
    z = ca.SX.sym("z", sum(sizes))
    nk, vk, vk1, nk1, Xv, Uv = ca.vertsplit(z, np.cumsum((0,) + sizes).tolist())
    Xs = [Xv[nx * i : nx * i + nx] for i in range(d)]
    Us = [Uv[nu * i : nu * i + nu] for i in range(d)]
    allX = [ca.vertcat(ca.SX.zeros(6), vk)] + Xs
    g, cost = [], 0
    for i in range(d):
        th, v = Xs[i][0:3], Xs[i][6:]
        xdot = ca.vertcat(col.sx_jr_inv_apply(ca, th, v[0:3]),
                          sx_quat_rotate(ca, col.sx_quat_exp(ca, th), v[3:6]),
                          P.rhs(ca, v, Us[i]))
        g.append(sum(c.D[i, j] * allX[j] for j in range(d + 1)) - h * xdot)
        cost = cost + h * c.w[i] * P.lagrangian(ca, v, Us[i])
    x_end: Any = sum(c.end[j] * allX[j] for j in range(d + 1))
    qk = nk[0:4]
    q_end = col.sx_quat_mul(ca, qk, col.sx_quat_exp(ca, x_end[0:3]))
    p_end = nk[4:7] + sx_quat_rotate(ca, qk, x_end[3:6])
    g += [vk1 - x_end[6:], nk1[0:4] - q_end, nk1[4:7] - p_end]
    return ca.Function("rigid_interval", [z], [ca.vertcat(*g), cost])


def _initial_point(P: RigidTranscription, guess: RigidGuess) -> dict[str, Array]:
    """The guess on the grid, shaped like the NLP's variables (:func:`build_nlp`)."""
    d, N = P.col.degree, P.N
    Gg, Vg, Ug = (a.reshape((N, d + 1) + a.shape[1:]) for a in guess(P.stage_times().ravel()))
    g_end, v_end, _ = (a[0] for a in guess(np.array([P.T])))
    Rg, pg = Gg[..., :3, :3], Gg[..., :3, 3]
    th = so3.log(np.einsum("kji,kcjl->kcil", Rg[:, 0], Rg[:, 1:]).reshape(-1, 3, 3))
    r = np.einsum("kji,kcj->kci", Rg[:, 0], pg[:, 1:] - pg[:, :1])
    Rn = np.concatenate((Rg[:, 0], g_end[None, :3, :3]))
    rel = so3.matrix_quaternion(np.einsum("kji,kjl->kil", Rn[:-1], Rn[1:]))
    q = [so3.matrix_quaternion(P.g0[None, :3, :3])[0]]
    for a in rel:  # consecutive quaternions on one sheet, as the continuity chains them
        q.append(so3.quaternion_multiply(q[-1], a))
    p = np.concatenate((pg[:, 0], g_end[None, :3, 3]))
    p[0], p[-1] = P.g0[:3, 3], P.g1[:3, 3]
    X = np.concatenate((th.reshape(N, d, 3), r, Vg[:, 1:]), axis=2)
    return {"v": np.concatenate((Vg[:, 0], v_end[None])),
            "n": np.concatenate((np.array(q), p), axis=1),
            "X": X.reshape(N, -1), "U": Ug[:, 1:].reshape(N, -1)}


def build_nlp(ca: Any, P: RigidTranscription, guess: RigidGuess
              ) -> tuple[dict, dict, dict, dict]:
    """The NLP ``{x, f, g}``, its bounds with the initial point ``x0``, the indices of the
    variables (``"v"`` (N+1, nv), ``"n"`` (N+1, 7) the nodes' quaternion and position,
    ``"X"`` (N, nx d), ``"U"`` (N, nu d)) and the derivatives for ``nlpsol``
    (:func:`sasaki.ocp.collocation.build_nlp`'s layout, one interval mapped over all)."""
    d, N, nx, nv, nu = P.col.degree, P.N, P.nx, P.nv, P.nu
    sizes = {"v": (nv, N + 1), "n": (_NODE, N + 1), "X": (nx * d, N), "U": (nu * d, N)}
    idx, start = {}, 0
    for k, (r, c) in sizes.items():
        idx[k] = np.arange(start, start + r * c).reshape(c, r)
        start += r * c
    x0 = _initial_point(P, guess)
    lbx, ubx = np.full(start, -np.inf), np.full(start, np.inf)
    lbx[idx["n"][0]] = ubx[idx["n"][0]] = x0["n"][0]
    lbx[idx["n"][N][4:]] = ubx[idx["n"][N][4:]] = P.g1[:3, 3]
    for k_node, fix in ((0, P.v0), (N, P.v1)):
        given = np.isfinite(fix)
        i = idx["v"][k_node][given]
        lbx[i] = ubx[i] = x0["v"][k_node][given] = fix[given]
    zi = np.concatenate((idx["n"][:-1], idx["v"][:-1], idx["v"][1:], idx["n"][1:], idx["X"],
                         idx["U"]), axis=1)
    x = ca.MX.sym("x", start)
    Z = ca.reshape(x[zi.ravel().tolist()], zi.shape[1], N)
    F = _interval_z(ca, P)
    g, cost = F.map(N)(Z)
    ng = nx * d + nv + _NODE
    q1 = so3.matrix_quaternion(P.g1[None, :3, :3])[0] * np.array([1.0, -1.0, -1.0, -1.0])
    end = col.sx_quat_mul(ca, ca.DM(q1), x[idx["n"][N][:4].tolist()])[1:4]
    nlp = {"x": x, "f": ca.sum2(cost), "g": ca.vertcat(ca.vec(g), end)}
    zeros = np.zeros(ng * N + 3)
    bounds = {"lbx": lbx, "ubx": ubx, "lbg": zeros, "ubg": zeros.copy(),
              "x0": np.concatenate([x0[k].ravel() for k in sizes])}
    return nlp, bounds, idx, col._derivatives(ca, F, x, Z, zi, end, ng)


def run_ipopt(ca: Any, P: RigidTranscription, guess: RigidGuess, opts: dict
              ) -> tuple[Array, float, dict, dict]:
    """:func:`sasaki.ocp.collocation.run_ipopt` of this module's NLP (:func:`build_nlp`):
    ``(x, cost, indices, stats)``, the caller judges ``stats["status"]``."""
    return col.run_ipopt(ca, P, guess, opts, build=build_nlp)


@dataclass(frozen=True)
class RigidUnpacked:
    """The NLP's solution on its grid.

    ``v`` (N+1, nv): the node values; ``X`` (N, d+1, nx): ``(theta, r, v)`` of each
    interval at the node (``theta = r = 0``) and the Gauss points; ``U`` (N, d, nu);
    ``g_nodes`` (N+1, 4, 4): the node poses recomposed from ``g0``;
    ``worst_angle``: the largest chart angle; ``end_error``: the largest of the
    rotation angle (rad) and the position error (m) of ``g_N`` against ``g1``.
    """

    v: Array
    X: Array
    U: Array
    g_nodes: Array
    worst_angle: float
    end_error: float


def unpack(P: RigidTranscription, x: Array, idx: dict) -> RigidUnpacked:
    """The solution vector ``x`` of :func:`build_nlp`'s NLP on its grid."""
    N, d = P.N, P.col.degree
    v = x[idx["v"]]
    Xc = x[idx["X"]].reshape(N, d, P.nx)
    U = x[idx["U"]].reshape(N, d, P.nu)
    X = np.concatenate((np.concatenate((np.zeros((N, 1, 6)), v[:-1, None]), axis=2), Xc),
                       axis=1)
    x_end = np.einsum("j,kjc->kc", P.col.end, X[:, :, 0:6])
    nodes = [np.asarray(P.g0, float)]
    for k in range(N):  # recomposed: on SE(3) to rounding, the NLP's to its violation
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = so3.exp(x_end[k, :3]), x_end[k, 3:6]
        nodes.append(nodes[-1] @ step)
    g = np.array(nodes)
    err = max(float(so3.distance(g[-1, :3, :3], P.g1[:3, :3])),
              float(np.max(np.abs(g[-1, :3, 3] - P.g1[:3, 3]))))
    return RigidUnpacked(v, X, U, g, float(np.max(np.linalg.norm(Xc[:, :, 0:3], axis=-1))), err)


def evaluate(P: RigidTranscription, sol: RigidUnpacked, t: ArrayLike
             ) -> tuple[Array, Array, Array]:
    """The collocation polynomials at times ``t`` (clipped to ``[0, T]``): ``g`` (n, 4,
    4), ``v`` (n, nv) and ``u`` (n, nu) of the interval containing each time."""
    N, h, c = P.N, P.h, P.col.c
    t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, P.T)
    k = np.minimum((t / h).astype(int), N - 1)
    s = t / h - k
    g = np.empty((len(t), 4, 4))
    v, u = np.empty((len(t), P.nv)), np.empty((len(t), P.nu))
    for kk in np.unique(k):
        m = k == kk
        x = col.lagrange(c, s[m]) @ sol.X[kk]
        v[m], u[m] = x[:, 6:], col.lagrange(c[1:], s[m]) @ sol.U[kk]
        local = np.tile(np.eye(4), (int(m.sum()), 1, 1))
        local[:, :3, :3], local[:, :3, 3] = so3.exp(x[:, 0:3]), x[:, 3:6]
        g[m] = sol.g_nodes[kk] @ local
    return g, v, u
