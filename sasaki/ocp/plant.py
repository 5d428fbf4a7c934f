"""The minimum-command problem as a collocation problem: the plant, its cost, its ends.

One home of the transcription that both direct routes build:
:func:`sasaki.solve_min_command` (:mod:`sasaki.ocp.direct`) and the direct
rung of :func:`sasaki.solve_bvp` for the ``min_command`` problems
(:mod:`sasaki.bvp.direct`).  ``v = (Omega, tau)``, the control ``u = M``::

    J Omegadot = (J Omega) x Omega + tau,   C taudot + tau = K M,

the cost ``1/2 int M^T J M dt``.  On SE(3) and SE(2)
(:func:`rigid_min_command_transcription`, :mod:`sasaki.ocp.rigid`'s collocation)
the same with the body twist and the wrench, ``v = (xi, w)``::

    I xidot = ad_xi^T I xi + w,   C wdot + w = K M,

the cost ``1/2 int M^T I M dt`` (SO(3): ``ad_Omega^T m = m x Omega``).
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .collocation import Gauss, Transcription
from .rigid import NodeChart, RigidTranscription

__all__ = ["min_command_transcription", "rigid_min_command_transcription"]

Array = NDArray[np.float64]


def min_command_transcription(T: float, R0: Array, R1: Array, Omega0: Array, Omega1: Array,
                              J: Array, C: float, K: float, tau0: Array | None,
                              tauT: Array | None, N: int, col: Gauss,
                              M_max: float | None = None) -> Transcription:
    """The collocation problem of the minimum-command plant on ``N`` intervals.

    Parameters
    ----------
    T, R0, R1, Omega0, Omega1 : the horizon and the end data (validated).
    J : ndarray, shape=[3, 3]
        The inertia (SPD).
    C, K : float
        The actuator ``C taudot + tau = K M``.
    tau0, tauT : ndarray, shape=[3], or None
        The torques at both ends (``None``: free).
    N : int
        Collocation intervals.
    col : Gauss
        The collocation points.
    M_max : float, optional
        Imposes ``|M|_2 <= M_max`` at the Gauss points.

    Returns
    -------
    Transcription
    """
    J = np.asarray(J, float)
    Jinv = np.linalg.inv(J)

    def rhs(ca: Any, v: Any, M: Any) -> Any:
        om, tau = v[0:3], v[3:6]
        om_dot = ca.mtimes(ca.DM(Jinv), ca.cross(ca.mtimes(ca.DM(J), om), om) + tau)
        return ca.vertcat(om_dot, (K * M - tau) / C)

    def cost(ca: Any, v: Any, M: Any) -> Any:
        return 0.5 * ca.dot(M, ca.mtimes(ca.DM(J), M))

    m2 = None if M_max is None else M_max**2

    def path(ca: Any, v: Any, M: Any) -> Any:  # |M|^2 / M_max^2 <= 1 at the Gauss points
        return ca.dot(M, M) / m2

    free = np.full(3, np.nan)
    v0 = np.concatenate((Omega0, free if tau0 is None else tau0))
    v1 = np.concatenate((Omega1, free if tauT is None else tauT))
    return Transcription(T, R0, R1, N, col, 6, 3, rhs, cost, v0, v1,
                         None if m2 is None else path)


def rigid_min_command_transcription(G: Any, chart: NodeChart, T: float, g0: Array, g1: Array,
                                    xi0: Array, xi1: Array, I: Array, C: float, K: float,  # noqa: E741
                                    w0: Array | None, wT: Array | None, N: int,
                                    col: Gauss, weight: Array | None = None
                                    ) -> RigidTranscription:
    """The collocation problem of the minimum-command plant on SE(3) or SE(2).

    Parameters
    ----------
    G : sasaki.group.Group
        The group (its ``ad`` in the twist basis, rotation first).
    chart : NodeChart
        Its node chart (:data:`sasaki.ocp.rigid.CHARTS`).
    T, g0, g1, xi0, xi1 : the horizon, the end poses and twists (validated).
    I : ndarray, shape=[d, d]
        The metric (SPD).
    C, K : float
        The actuator ``C wdot + w = K M``.
    w0, wT : ndarray, shape=[d], or None
        The wrenches at both ends (``None``: free).
    N : int
        Collocation intervals.
    col : Gauss
    weight : ndarray, shape=[d, d], optional
        The cost's ``1/2 int M^T weight M`` (default ``I``, the minimum command's).

    Returns
    -------
    RigidTranscription
        ``v = (xi, w)``, the control ``M``.
    """
    I = np.asarray(I, float)  # noqa: E741
    d = I.shape[0]
    # ad_{e_i}^T: ad_xi^T y = sum_i xi_i ad_{e_i}^T y
    adT = [np.asarray(G.ad(e), float).T for e in np.eye(d)]
    Iinv = np.linalg.inv(I)
    W = I if weight is None else np.asarray(weight, float)

    def rhs(ca: Any, v: Any, M: Any) -> Any:
        xi, w = v[0:d], v[d:2 * d]
        Ixi = ca.mtimes(ca.DM(I), xi)
        coad = sum((xi[i] * ca.mtimes(ca.DM(adT[i]), Ixi) for i in range(d)), ca.DM.zeros(d))
        xi_dot = ca.mtimes(ca.DM(Iinv), coad + w)
        return ca.vertcat(xi_dot, (K * M - w) / C)

    def cost(ca: Any, v: Any, M: Any) -> Any:
        return 0.5 * ca.dot(M, ca.mtimes(ca.DM(W), M))

    free = np.full(d, np.nan)
    v0 = np.concatenate((xi0, free if w0 is None else w0))
    v1 = np.concatenate((xi1, free if wT is None else wT))
    return RigidTranscription(T, g0, g1, N, col, 2 * d, d, rhs, cost, v0, v1, chart)
