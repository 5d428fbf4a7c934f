"""The minimum-command problem as a collocation problem: the plant, its cost, its ends.

One home of the transcription that both direct routes build:
:func:`sasaki.solve_min_command` (:mod:`sasaki.ocp.direct`) and the direct
rung of :func:`sasaki.solve_bvp` for the ``min_command`` problems
(:mod:`sasaki.bvp.direct`).  ``v = (Omega, tau)``, the control ``u = M``::

    J Omegadot = (J Omega) x Omega + tau,   C taudot + tau = K M,

the cost ``1/2 int M^T J M dt``.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .collocation import Gauss, Transcription

__all__ = ["min_command_transcription"]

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

    def path(ca: Any, M: Any) -> Any:  # |M|^2 / M_max^2 <= 1 at the Gauss points
        assert M_max is not None  # the path constraint exists only with a bound
        return ca.dot(M, M) / M_max**2

    free = np.full(3, np.nan)
    v0 = np.concatenate((Omega0, free if tau0 is None else tau0))
    v1 = np.concatenate((Omega1, free if tauT is None else tauT))
    return Transcription(T, R0, R1, N, col, 6, 3, rhs, cost, v0, v1,
                         None if M_max is None else path)
