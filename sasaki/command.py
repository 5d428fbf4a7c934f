"""The actuator command that flies a nominal exactly: ``M = I (C (W2 - nabla_W0 W1) + W1) / K``.

The paper's plant (section "Rigid Body Actuation"): ``Rdot = R hat(Omega)``,
``J Omegadot = J Omega x Omega + tau``, ``C taudot + tau = K M``.  Along a
curve with jets ``W0 = Omega``, ``W1``, ``W2`` (:mod:`sasaki.layouts`) the
torque is ``tau = J W1`` (``nabla_Omega Omega = -J^-1 (J Omega x Omega)``) and
``taudot = J (W2 - nabla_{W0} W1)``, so the command with zero tracking error
(the feed-forward) is the expression above, and ``u = W2`` is the paper's
proxy input.  This is the one home of that formula in the runtime; the
derivation's (``sasaki.derive.functionals.command_velocity``) is the same.

The same identities hold on any matrix Lie group ``G`` with a left-invariant
metric ``I`` (:class:`sasaki.group.Group`, ``group=``): for the Euler-Poincare
body ``I xi' = ad_xi^T I xi + w`` (``xi = W0``) the wrench is ``w = I W1``
(``W1 = xi' + nabla_xi xi`` and ``nabla_xi xi = -I^-1 ad_xi^T I xi``), the
proxy input is ``u = W2`` and the command of the lag ``C w' + w = K M`` is
``M = I (C (W2 - nabla_{W0} W1) + W1) / K`` (``w' = I (W2 - nabla_{W0} W1)``).
On SO(3) ``ad_xi^T I xi = J Omega x Omega``.  The connection of a group is
:func:`sasaki.connection.nabla_basis`'s; SO(3)'s stays :func:`sasaki.so3.nabla`'s,
so every SO(3) number is what it was.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import connection, so3, validation

__all__ = ["command", "torque", "wrench"]


def torque(J: ArrayLike, W1: ArrayLike) -> np.ndarray:
    """``tau = J W1`` (shape=[..., 3]); on a group, the wrench ``w = I W1`` (:func:`wrench`)."""
    return np.asarray(W1, float) @ np.asarray(J, float).T


def wrench(I: ArrayLike, W1: ArrayLike) -> np.ndarray:  # noqa: E741
    """The wrench ``w = I W1`` of a group body (shape=[..., d]); :func:`torque` on SO(3)."""
    return torque(I, W1)


def _group_nabla(group: Any, I: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:  # noqa: E741
    """``nabla_a b`` of the metric ``I`` on ``group``'s algebra, rows of ``a``, ``b``."""
    N = connection.nabla_basis(group, I)
    return np.einsum("...i,ijk,...k->...j", a, N, b)


def command(J: ArrayLike, C: float, K: float, W0: ArrayLike, W1: ArrayLike,
            W2: ArrayLike, group: Any = None) -> np.ndarray:
    """The feed-forward command ``M = J (C (W2 - nabla_W0 W1) + W1) / K``.

    Parameters
    ----------
    J : array_like, shape=[d, d]
        Symmetric positive-definite inertia (``d = 3``), or the metric ``I`` of
        ``group`` (``d = group.dim``).
    C, K : float
        The actuator's time constant and gain, ``> 0``.
    W0, W1, W2 : array_like, shape=[..., d]
        The jets of the curve (``W0 = Omega``, or the body twist ``xi``).
    group : sasaki.group.Group, optional
        The configuration group (default SO(3), through :func:`sasaki.so3.nabla`
        exactly as before); another group's ``nabla`` is
        :func:`sasaki.connection.nabla_basis`'s.

    Returns
    -------
    M : ndarray, shape=[..., d]
    """
    on_so3 = group is None or getattr(group, "name", None) == "SO(3)"
    J = validation.inertia(J) if on_so3 else validation.spd(J, group.dim, "I")
    C = validation.positive(C, "C")
    K = validation.positive(K, "K")
    W0, W1, W2 = (np.asarray(w, float) for w in (W0, W1, W2))
    nab = so3.nabla(J, W0, W1) if on_so3 else _group_nabla(group, J, W0, W1)
    v = C * (W2 - nab) + W1
    return v @ J.T / K
