"""Gauss-Legendre collocation on SE(3) and SE(2): the SO(3) transcription with a position.

A :class:`RigidTranscription` is a control problem on SE(3) (or SE(2)) written with
body twists (rotation first, the basis of ``derive/lie/instances.py``)::

    gdot = g hat(v[0:dim]),   vdot = f(v, u),   cost  int_0^T L(v, u) dt,

``g = (R, p)``, so ``Rdot = R hat(omega)``, ``pdot = R nu`` with ``(omega, nu) =
v[0:dim]`` (SE(3): ``dim = 6``, ``omega`` and ``nu`` 3-vectors; SE(2): ``dim = 3``,
``omega`` the rate about ``z`` and ``nu`` a 2-vector); ``g(0) = g0``, ``g(T) = g1``
and any components of ``v(0)``, ``v(T)`` given.  The direct rung of
:func:`sasaki.solve_bvp` on SE(3) and SE(2) (:mod:`sasaki.bvp.direct`) uses it, and
it is the tool for a user's own problem there (the minimum-command functional of
a vehicle, say).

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

On SE(2) the same with the plane's spin group in place of the quaternions
(:data:`SE2_CHART`): ``theta`` the angle, ``thetadot = omega`` (SO(2) is abelian,
``J_r = 1``), and at the nodes the unit complex numbers of the *half* angle,
``z = (cos(a/2), sin(a/2))``, tied by ``z_{k+1} = z_k exp(i theta_k(h) / 2)``.  The
end attitude is the 1 equation ``Im(conj(z1) z_N) = sin((a_N - a1)/2) = 0``: zero
exactly where ``R_N = R1`` (any winding), of full rank there; with the full angle
it would vanish at the half turn too, as a rotation matrix's 3 equations do on
SO(3).  What differs between the groups is a :class:`NodeChart` (:data:`CHARTS`):
how a node's attitude is parametrised, its product, its action on a vector, the
chart's rate and their numpy counterparts; everything else is one code.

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

__all__ = ["CHARTS", "NodeChart", "RigidGuess", "RigidTranscription", "RigidUnpacked",
           "SE2_CHART", "SE3_CHART", "build_nlp", "evaluate", "run_ipopt", "sx_quat_rotate",
           "unpack"]

Array = NDArray[np.float64]
#: ``t (n,) -> (g (n, k, k), v (n, nv), u (n, nu))``: the NLP's initial point (``k`` 4
#: on SE(3), 3 on SE(2))
RigidGuess = Callable[[Array], tuple[Array, Array, Array]]


def sx_quat_rotate(ca: Any, q: Any, x: Any) -> Any:
    """The unit quaternion ``q`` (scalar first) applied to the vector ``x``: ``R(q) x =
    x + 2 w (u x x) + 2 u x (u x x)``, ``q = (w, u)``."""
    w, u = q[0], q[1:4]
    ux = ca.cross(u, x)
    return x + 2.0 * w * ux + 2.0 * ca.cross(u, ux)


def _sx_spin_exp(ca: Any, th: Any) -> Any:
    """The unit complex number ``(cos(a/2), sin(a/2))`` of the angle ``a = th[0]``."""
    return ca.vertcat(ca.cos(0.5 * th[0]), ca.sin(0.5 * th[0]))


def _sx_spin_mul(ca: Any, p: Any, q: Any) -> Any:
    """The complex product ``p q``, each ``(re, im)``."""
    return ca.vertcat(p[0] * q[0] - p[1] * q[1], p[0] * q[1] + p[1] * q[0])


def _sx_spin_rotate(ca: Any, z: Any, x: Any) -> Any:
    """The rotation by twice the angle of the unit complex ``z = (c, s)`` applied to the
    2-vector ``x``: ``cos a = c^2 - s^2``, ``sin a = 2 c s``."""
    ca_, sa = z[0] * z[0] - z[1] * z[1], 2.0 * z[0] * z[1]
    return ca.vertcat(ca_ * x[0] - sa * x[1], sa * x[0] + ca_ * x[1])


def _angle(R: Array) -> Array:
    """The angles ``(n, 1)`` of 2x2 rotations ``(n, 2, 2)``, in ``(-pi, pi]``."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])[..., None]


def _rotation2(a: Array) -> Array:
    """The 2x2 rotations of the angles ``a`` (n, 1)."""
    c, s = np.cos(a[..., 0]), np.sin(a[..., 0])
    return np.stack((np.stack((c, -s), -1), np.stack((s, c), -1)), -2)


def _spin_of(R: Array) -> Array:
    """The unit complex numbers ``(n, 2)`` of the half angles of rotations ``(n, 2, 2)``
    (real part ``>= 0``, as :func:`sasaki.so3.matrix_quaternion`'s ``w``)."""
    a = 0.5 * _angle(R)[..., 0]
    return np.stack((np.cos(a), np.sin(a)), -1)


def _spin_mul(p: Array, q: Array) -> Array:
    return np.stack((p[..., 0] * q[..., 0] - p[..., 1] * q[..., 1],
                     p[..., 0] * q[..., 1] + p[..., 1] * q[..., 0]), -1)


def _distance2(R1: Array, R2: Array) -> float:
    """The angle (rad, in ``[0, pi]``) between two 2x2 rotations."""
    return float(np.abs(_angle(R1.T @ R2)[0]))


@dataclass(frozen=True)
class NodeChart:
    """How :class:`RigidTranscription` writes one group's attitudes (module docstring).

    ``rot``, ``pos``: the rotation's and the position's coordinates (SE(3): 3, 3;
    SE(2): 1, 2); ``spin``: the node attitude's variables (4 quaternion entries, 2 of
    a unit complex number), whose first entry is the real part (``conj`` negates the
    others).  The CasADi pieces, of SX: ``sx_exp(ca, theta) -> spin`` (the spin of
    ``exp(hat(theta))``), ``sx_mul(ca, p, q)``, ``sx_rotate(ca, spin, x)`` (its
    rotation of a position vector) and ``sx_rate(ca, theta, omega) -> thetadot``
    (``J_r(theta)^{-1} omega``).  Their numpy counterparts: ``log`` (rotations ``(n,
    k, k)`` to chart coordinates ``(n, rot)``), ``exp``, ``spin_of`` (rotations to
    spins ``(n, spin)``), ``spin_mul`` and ``distance`` (rad)."""

    rot: int
    pos: int
    spin: int
    sx_exp: Callable[[Any, Any], Any]
    sx_mul: Callable[[Any, Any, Any], Any]
    sx_rotate: Callable[[Any, Any, Any], Any]
    sx_rate: Callable[[Any, Any, Any], Any]
    log: Callable[[Array], Array]
    exp: Callable[[Array], Array]
    spin_of: Callable[[Array], Array]
    spin_mul: Callable[[Array, Array], Array]
    distance: Callable[[Array, Array], Any]

    @property
    def dim(self) -> int:
        """The algebra's dimension: the twist's and the chart's coordinates."""
        return self.rot + self.pos

    @property
    def node(self) -> int:
        """A node's NLP variables: the spin, then the position."""
        return self.spin + self.pos

    def conj(self, spin: Array) -> Array:
        """The conjugate (inverse) of a unit spin."""
        return spin * np.r_[1.0, -np.ones(self.spin - 1)]


#: SE(3): unit quaternions at the nodes, the rotation vector in the charts
SE3_CHART = NodeChart(3, 3, 4, col.sx_quat_exp, col.sx_quat_mul, sx_quat_rotate,
                      col.sx_jr_inv_apply, so3.log, so3.exp, so3.matrix_quaternion,
                      so3.quaternion_multiply, so3.distance)
#: SE(2): unit complex numbers of the half angle at the nodes, the angle in the charts
SE2_CHART = NodeChart(1, 2, 2, _sx_spin_exp, _sx_spin_mul, _sx_spin_rotate,
                      lambda ca, th, om: om, _angle, _rotation2, _spin_of, _spin_mul,
                      _distance2)
#: the node chart of each group the transcription covers (``sasaki.layouts.GROUP_OF``'s
#: names)
CHARTS = {"SE3": SE3_CHART, "SE2": SE2_CHART}


@dataclass(frozen=True)
class RigidTranscription:
    """A control problem on SE(3) or SE(2) (module docstring) and its collocation grid.

    Parameters
    ----------
    T : float
        The horizon (s).
    g0, g1 : ndarray, shape=[k, k]
        The end poses (homogeneous matrices; ``k = 4`` on SE(3), 3 on SE(2)).
    N : int
        Collocation intervals, of length ``h = T / N``.
    col : sasaki.ocp.collocation.Gauss
        The collocation points (order ``2 d``).
    nv, nu : int
        Sizes of ``v`` (its first ``dim`` entries the body twist ``(omega, nu)``, rad/s
        and m/s) and of the control ``u``.
    rhs : callable
        ``(casadi, v (nv,) SX, u (nu,) SX) -> SX (nv,)``: ``vdot``.
    lagrangian : callable
        ``(casadi, v, u) -> SX`` scalar: the cost's integrand ``L``.
    v0, v1 : ndarray, shape=[nv]
        The given components of ``v(0)``, ``v(T)`` (``nan``: free).
    chart : NodeChart, optional
        The group's: :data:`SE3_CHART` (default) or :data:`SE2_CHART`.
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
    chart: NodeChart = SE3_CHART

    @property
    def h(self) -> float:
        return self.T / self.N

    @property
    def nx(self) -> int:
        """The collocated state ``(theta, r, v)``."""
        return self.chart.dim + self.nv

    def stage_times(self) -> Array:
        """``t_k + c_j h`` for every interval ``k`` and ``j = 0..d``, shape (N, d+1)."""
        return self.h * (np.arange(self.N)[:, None] + self.col.c[None, :])


def _interval_z(ca: Any, P: RigidTranscription) -> Any:
    """One interval's constraints and cost as a CasADi SX function of the stacked
    ``z = (n_k, v_k, v_{k+1}, n_{k+1}, X, U)`` (``n`` the node's spin and position,
    ``X`` the Gauss points' ``(theta, r, v)``): the collocation (``nx d``), then
    continuity (``nv`` and the node's), and the interval's cost."""
    d, h, c, nx, nu, nv, ch = P.col.degree, P.h, P.col, P.nx, P.nu, P.nv, P.chart
    r, k = ch.rot, ch.dim
    sizes = (ch.node, nv, nv, ch.node, nx * d, nu * d)
    z = ca.SX.sym("z", sum(sizes))
    nk, vk, vk1, nk1, Xv, Uv = ca.vertsplit(z, np.cumsum((0,) + sizes).tolist())
    Xs = [Xv[nx * i : nx * i + nx] for i in range(d)]
    Us = [Uv[nu * i : nu * i + nu] for i in range(d)]
    allX = [ca.vertcat(ca.SX.zeros(k), vk)] + Xs
    g, cost = [], 0
    for i in range(d):
        th, v = Xs[i][0:r], Xs[i][k:]
        xdot = ca.vertcat(ch.sx_rate(ca, th, v[0:r]),
                          ch.sx_rotate(ca, ch.sx_exp(ca, th), v[r:k]),
                          P.rhs(ca, v, Us[i]))
        g.append(sum(c.D[i, j] * allX[j] for j in range(d + 1)) - h * xdot)
        cost = cost + h * c.w[i] * P.lagrangian(ca, v, Us[i])
    x_end: Any = sum(c.end[j] * allX[j] for j in range(d + 1))
    qk = nk[0 : ch.spin]
    q_end = ch.sx_mul(ca, qk, ch.sx_exp(ca, x_end[0:r]))
    p_end = nk[ch.spin :] + ch.sx_rotate(ca, qk, x_end[r:k])
    g += [vk1 - x_end[k:], nk1[0 : ch.spin] - q_end, nk1[ch.spin :] - p_end]
    return ca.Function("rigid_interval", [z], [ca.vertcat(*g), cost])


def _initial_point(P: RigidTranscription, guess: RigidGuess) -> dict[str, Array]:
    """The guess on the grid, shaped like the NLP's variables (:func:`build_nlp`)."""
    d, N, ch = P.col.degree, P.N, P.chart
    a = ch.pos  # the rotation block's size and the position's column
    Gg, Vg, Ug = (x.reshape((N, d + 1) + x.shape[1:]) for x in guess(P.stage_times().ravel()))
    g_end, v_end, _ = (x[0] for x in guess(np.array([P.T])))
    Rg, pg = Gg[..., :a, :a], Gg[..., :a, a]
    th = ch.log(np.einsum("kji,kcjl->kcil", Rg[:, 0], Rg[:, 1:]).reshape(-1, a, a))
    r = np.einsum("kji,kcj->kci", Rg[:, 0], pg[:, 1:] - pg[:, :1])
    Rn = np.concatenate((Rg[:, 0], g_end[None, :a, :a]))
    rel = ch.spin_of(np.einsum("kji,kjl->kil", Rn[:-1], Rn[1:]))
    q = [ch.spin_of(P.g0[None, :a, :a])[0]]
    for s in rel:  # consecutive spins on one sheet, as the continuity chains them
        q.append(ch.spin_mul(q[-1], s))
    p = np.concatenate((pg[:, 0], g_end[None, :a, a]))
    p[0], p[-1] = P.g0[:a, a], P.g1[:a, a]
    X = np.concatenate((th.reshape(N, d, ch.rot), r, Vg[:, 1:]), axis=2)
    return {"v": np.concatenate((Vg[:, 0], v_end[None])),
            "n": np.concatenate((np.array(q), p), axis=1),
            "X": X.reshape(N, -1), "U": Ug[:, 1:].reshape(N, -1)}


def build_nlp(ca: Any, P: RigidTranscription, guess: RigidGuess
              ) -> tuple[dict, dict, dict, dict]:
    """The NLP ``{x, f, g}``, its bounds with the initial point ``x0``, the indices of the
    variables (``"v"`` (N+1, nv), ``"n"`` (N+1, spin + pos) the nodes' spin and
    position, ``"X"`` (N, nx d), ``"U"`` (N, nu d)) and the derivatives for ``nlpsol``
    (:func:`sasaki.ocp.collocation.build_nlp`'s layout, one interval mapped over all)."""
    d, N, nx, nv, nu, ch = P.col.degree, P.N, P.nx, P.nv, P.nu, P.chart
    a = ch.pos
    sizes = {"v": (nv, N + 1), "n": (ch.node, N + 1), "X": (nx * d, N), "U": (nu * d, N)}
    idx, start = {}, 0
    for k, (r, c) in sizes.items():
        idx[k] = np.arange(start, start + r * c).reshape(c, r)
        start += r * c
    x0 = _initial_point(P, guess)
    lbx, ubx = np.full(start, -np.inf), np.full(start, np.inf)
    lbx[idx["n"][0]] = ubx[idx["n"][0]] = x0["n"][0]
    lbx[idx["n"][N][ch.spin :]] = ubx[idx["n"][N][ch.spin :]] = P.g1[:a, a]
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
    ng = nx * d + nv + ch.node
    q1 = ch.conj(ch.spin_of(P.g1[None, :a, :a])[0])
    end = ch.sx_mul(ca, ca.DM(q1), x[idx["n"][N][: ch.spin].tolist()])[1 : ch.spin]
    nlp = {"x": x, "f": ca.sum2(cost), "g": ca.vertcat(ca.vec(g), end)}
    zeros = np.zeros(ng * N + ch.rot)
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
    ``g_nodes`` (N+1, k, k): the node poses recomposed from ``g0``;
    ``worst_angle``: the largest chart angle; ``end_error``: the largest of the
    rotation angle (rad) and the position error (m) of ``g_N`` against ``g1``.
    """

    v: Array
    X: Array
    U: Array
    g_nodes: Array
    worst_angle: float
    end_error: float


def _local(ch: NodeChart, x: Array) -> Array:
    """The poses ``(n, k, k)`` of chart coordinates ``x`` (n, dim) ``(theta, r)``."""
    a = ch.pos
    out = np.tile(np.eye(a + 1), (len(x), 1, 1))
    out[:, :a, :a], out[:, :a, a] = ch.exp(x[:, 0 : ch.rot]), x[:, ch.rot : ch.dim]
    return out


def unpack(P: RigidTranscription, x: Array, idx: dict) -> RigidUnpacked:
    """The solution vector ``x`` of :func:`build_nlp`'s NLP on its grid."""
    N, d, ch = P.N, P.col.degree, P.chart
    a, k = ch.pos, ch.dim
    v = x[idx["v"]]
    Xc = x[idx["X"]].reshape(N, d, P.nx)
    U = x[idx["U"]].reshape(N, d, P.nu)
    X = np.concatenate((np.concatenate((np.zeros((N, 1, k)), v[:-1, None]), axis=2), Xc),
                       axis=1)
    steps = _local(ch, np.einsum("j,kjc->kc", P.col.end, X[:, :, 0:k]))
    nodes = [np.asarray(P.g0, float)]
    for step in steps:  # recomposed: on the group to rounding, the NLP's to its violation
        nodes.append(nodes[-1] @ step)
    g = np.array(nodes)
    err = max(float(ch.distance(g[-1, :a, :a], P.g1[:a, :a])),
              float(np.max(np.abs(g[-1, :a, a] - P.g1[:a, a]))))
    worst = float(np.max(np.linalg.norm(Xc[:, :, 0 : ch.rot], axis=-1)))
    return RigidUnpacked(v, X, U, g, worst, err)


def evaluate(P: RigidTranscription, sol: RigidUnpacked, t: ArrayLike
             ) -> tuple[Array, Array, Array]:
    """The collocation polynomials at times ``t`` (clipped to ``[0, T]``): ``g`` (n, k,
    k), ``v`` (n, nv) and ``u`` (n, nu) of the interval containing each time."""
    N, h, c, ch = P.N, P.h, P.col.c, P.chart
    t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, P.T)
    k = np.minimum((t / h).astype(int), N - 1)
    s = t / h - k
    g = np.empty((len(t), ch.pos + 1, ch.pos + 1))
    v, u = np.empty((len(t), P.nv)), np.empty((len(t), P.nu))
    for kk in np.unique(k):
        m = k == kk
        x = col.lagrange(c, s[m]) @ sol.X[kk]
        v[m], u[m] = x[:, ch.dim :], col.lagrange(c[1:], s[m]) @ sol.U[kk]
        g[m] = sol.g_nodes[kk] @ _local(ch, x)
    return g, v, u
