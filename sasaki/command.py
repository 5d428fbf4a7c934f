"""The actuator command that flies a nominal exactly: ``M = J (C (W2 - nabla_W0 W1) + W1) / K``.

The paper's plant (section "Rigid Body Actuation"): ``Rdot = R hat(Omega)``,
``J Omegadot = J Omega x Omega + tau``, ``C taudot + tau = K M``.  Along a
curve with jets ``W0 = Omega``, ``W1``, ``W2`` (:mod:`sasaki.layouts`) the
torque is ``tau = J W1`` (``nabla_Omega Omega = -J^-1 (J Omega x Omega)``) and
``taudot = J (W2 - nabla_{W0} W1)``, so the command with zero tracking error
(the feed-forward) is the expression above, and ``u = W2`` is the paper's
proxy input.  This is the one home of that formula in the runtime; the
derivation's (``sasaki.derive.functionals.command_velocity``) is the same.
The connection ``nabla`` is :func:`sasaki.so3.nabla`'s, its one runtime home.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import so3, validation

__all__ = ["command", "torque"]


def torque(J: ArrayLike, W1: ArrayLike) -> np.ndarray:
    """``tau = J W1`` (shape=[..., 3])."""
    return np.asarray(W1, float) @ np.asarray(J, float).T


def command(J: ArrayLike, C: float, K: float, W0: ArrayLike, W1: ArrayLike,
            W2: ArrayLike) -> np.ndarray:
    """The feed-forward command ``M = J (C (W2 - nabla_W0 W1) + W1) / K``.

    Parameters
    ----------
    J : array_like, shape=[3, 3]
        Symmetric positive-definite inertia.
    C, K : float
        The actuator's time constant and gain, ``> 0``.
    W0, W1, W2 : array_like, shape=[..., 3]
        The jets of the curve (``W0 = Omega``).

    Returns
    -------
    M : ndarray, shape=[..., 3]
    """
    J = validation.inertia(J)
    C = validation.positive(C, "C")
    K = validation.positive(K, "K")
    W0, W1, W2 = (np.asarray(w, float) for w in (W0, W1, W2))
    v = C * (W2 - so3.nabla(J, W0, W1)) + W1
    return v @ J.T / K
