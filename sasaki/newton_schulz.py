"""The Newton--Schulz re-orthonormalisation of the numpy integrators, defined once.

Products of many exact SO(3) exponentials still let round-off random-walk
away from SO(3) (~1e-13 after 1e5 steps), so every numpy integrator ends a
step with one Newton--Schulz step on each rotation field,

    R <- R (3 I - R^T R) / 2,

as the C kernels do (``cf4_reorthogonalise`` of ``templates/c/kernels/cf4.h``):
it moves R by O(|R^T R - I|), and its derivative on tangent vectors
``R hat(theta)`` is the identity, so the sensitivities are unchanged.  The
users: :mod:`sasaki.backends.cf4`, :mod:`sasaki.backends.rkmk` and the
adaptive RKMK of :mod:`sasaki.integration`.

Every user evaluates the same ``R @ (1.5 I - 0.5 (R^T @ R))``, in that order.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["newton_schulz", "reorthonormalise"]

_I3 = np.eye(3)


def newton_schulz(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """One Newton--Schulz step towards the nearest rotation.

    Parameters
    ----------
    R : ndarray, shape=[..., 3, 3]
        Matrices near SO(3) (not validated).

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``R (3 I - R^T R) / 2``.
    """
    return R @ (1.5 * _I3 - 0.5 * (np.swapaxes(R, -1, -2) @ R))


def reorthonormalise(Y: NDArray[np.float64], rot: Sequence[int]) -> None:
    """:func:`newton_schulz` on every rotation field of the states ``Y``, in place.

    Parameters
    ----------
    Y : ndarray, shape=[n] or [m, n]
        One state or a batch of states, each rotation 9 row-major entries.
    rot : sequence of int
        The offsets of the rotation fields in a state (the layout's).
    """
    lead = Y.shape[:-1]
    for o in rot:
        R = Y[..., o : o + 9].reshape(lead + (3, 3))
        Y[..., o : o + 9] = newton_schulz(R).reshape(lead + (9,))
