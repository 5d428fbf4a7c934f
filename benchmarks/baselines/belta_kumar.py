"""Belta & Kumar's projection method for the minimum-acceleration motion on SE(3).

Source: C. Belta and V. Kumar, "An SVD-based projection method for interpolation
on SE(3)", IEEE Transactions on Robotics and Automation 18(3), 334-345, 2002.
Their method has two steps:

1. Optimise in the ambient space: the affine group GA+(3) of pairs ``(M, d)``
   (``M`` in GL+(3), ``d`` in R^3), as 12 numbers, with the kinetic energy of
   the body deformed by ``x -> M x + d``,
   ``int rho |M' x + d'|^2 dV = m |d'|^2 + tr(M' Sigma M'^T)`` (the origin at the
   centre of mass, ``Sigma = int rho x x^T dV`` the second moment). This metric
   is constant, so the space is flat and the minimum-acceleration curve with
   given end points and end velocities is, entry by entry, the cubic Hermite
   polynomial: ``X'''' = 0`` whatever the (constant) metric.
2. Project each ambient point onto SE(3) by the closest rigid displacement in
   that metric: ``p = d`` and ``R`` the maximiser of ``tr(R^T M Sigma)``, the
   polar factor of ``M Sigma`` from its SVD ``M Sigma = U S V^T``,
   ``R = U diag(1, 1, det(U V^T)) V^T`` (``Sigma`` proportional to the identity
   gives the plain SVD projection of ``M``).

On a rotation the ambient metric restricted to SO(3) is the body's kinetic
energy, ``tr(R omega^ Sigma omega^T R^T) = omega^T J omega`` with
``J = tr(Sigma) 1 - Sigma``, so ``Sigma = tr(J)/2 1 - J`` is read off the
rotational block ``J`` of our metric. The projection's differential at a
rotation maps ``R omega^`` to itself, so the projected curve keeps the end
poses and end twists of the data. The translational block and any coupling of
our metric do not enter: the ambient optimum does not depend on a constant
metric, and the centre-of-mass projection of step 2 leaves ``d`` as it is; that
is the method's approximation, which the benchmark measures against the exact
cubic of the full metric.
"""
from __future__ import annotations

import numpy as np

from sasaki import so3

__all__ = ["belta_kumar_cubic", "project", "second_moment"]


def second_moment(J: np.ndarray) -> np.ndarray:
    """``Sigma = tr(J)/2 1 - J``, the second moment of a body of inertia ``J``.

    Raises
    ------
    ValueError
        ``Sigma`` is not positive definite: ``J`` breaks the triangle inequality
        of a body's principal moments, and the projection would not fix the
        rotations themselves.
    """
    J = np.asarray(J, dtype=float)
    Sigma = 0.5 * np.trace(J) * np.eye(3) - J
    if np.linalg.eigvalsh(Sigma).min() <= 0.0:
        raise ValueError(f"the rotational block {J.tolist()} is no body's inertia (its "
                         f"principal moments break the triangle inequality); Belta-Kumar's "
                         f"projection needs tr(J)/2 - J positive definite")
    return Sigma


def project(M: np.ndarray, Sigma: np.ndarray) -> np.ndarray:
    """The rotations closest to ``M`` (``shape=[..., 3, 3]``) in the metric of ``Sigma``."""
    U, _, Vt = np.linalg.svd(M @ Sigma)
    D = np.ones(U.shape[:-1])
    D[..., -1] = np.linalg.det(U @ Vt)
    return (U * D[..., None, :]) @ Vt


def _hermite(T: float, t: np.ndarray):
    """The cubic Hermite basis on ``[0, T]`` at ``t``: values of
    ``(h00, h10, h01, h11)`` with ``h10``, ``h11`` scaled for derivatives in 1/s."""
    s = np.asarray(t, dtype=float) / T
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = (s**3 - 2 * s**2 + s) * T
    h01 = -2 * s**3 + 3 * s**2
    h11 = (s**3 - s**2) * T
    return h00, h10, h01, h11


def belta_kumar_cubic(T: float, g0: np.ndarray, gT: np.ndarray, xi0: np.ndarray,
                      xiT: np.ndarray, I: np.ndarray, t: np.ndarray) -> np.ndarray:  # noqa: E741
    """The projected ambient cubic from ``(g0, xi0)`` to ``(gT, xiT)`` over ``[0, T]``.

    Parameters
    ----------
    T : float
        Duration (s).
    g0, gT : ndarray, shape=[4, 4]
        End poses.
    xi0, xiT : ndarray, shape=[6]
        End body twists ``(omega, v)`` (rad/s, m/s).
    I : ndarray, shape=[6, 6]
        Our metric; its rotational block gives ``Sigma`` (module docstring).
    t : ndarray, shape=[N]
        Times in ``[0, T]`` at which to return the curve.

    Returns
    -------
    ndarray, shape=[N, 4, 4]
        The poses.
    """
    g0, gT = np.asarray(g0, float), np.asarray(gT, float)
    xi0, xiT = np.asarray(xi0, float), np.asarray(xiT, float)
    # ambient end points and velocities: X = [[M, d], [0, 1]], X' = g hat(xi)
    V0 = np.zeros((4, 4))
    VT = np.zeros((4, 4))
    V0[:3, :3], V0[:3, 3] = g0[:3, :3] @ so3.hat(xi0[:3]), g0[:3, :3] @ xi0[3:]
    VT[:3, :3], VT[:3, 3] = gT[:3, :3] @ so3.hat(xiT[:3]), gT[:3, :3] @ xiT[3:]
    h00, h10, h01, h11 = (h[:, None, None] for h in _hermite(T, t))
    X = h00 * g0 + h10 * V0 + h01 * gT + h11 * VT
    out = np.zeros_like(X)
    out[:, :3, :3] = project(X[:, :3, :3], second_moment(np.asarray(I, float)[:3, :3]))
    out[:, :3, 3] = X[:, :3, 3]
    out[:, 3, 3] = 1.0
    return out
