"""The covariant acceleration cost of a sampled SE(3) curve, one way for every method.

For a curve ``g(t)`` in SE(3) with body twist ``xi = vee(g^{-1} g')`` and the
left-invariant metric ``<a, b> = a^T I b``, the covariant acceleration is::

    W1 = xi' + nabla_xi xi = xi' - I^{-1} ad_xi^T I xi,

(``nabla_xi eta = 1/2 ([xi, eta] - I^{-1}(ad_xi^T I eta + ad_eta^T I xi))``, so
``W1 = 0`` is the Euler-Poincare equation of a geodesic), and the cost of the
minimum-acceleration problem is ``1/2 int_0^T W1^T I W1 dt``.

Only the samples ``g(t_k)`` are used, never a method's own twists: at each sample
the curve is read in the exponential chart centred there,
``u_j = log(g_k^{-1} g_j)`` for the ``STENCIL`` neighbours ``j`` (central, or
shifted at the ends), and ``xi(t_k) = u'(t_k)``, ``xi'(t_k) = u''(t_k)`` exactly
(``xi = J_r(u) u'``, ``J_r(0) = 1`` and ``d/dt J_r(u) u'`` vanishes at ``u = 0``,
``[u', u'] = 0``), each by the finite-difference weights of the stencil (order
``STENCIL - 1`` for the first derivative, ``STENCIL - 2`` for the second). The
integral is Simpson's rule on the samples.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import simpson

from sasaki import se3

__all__ = ["STENCIL", "acceleration_cost", "covariant_acceleration", "twists"]

#: points of the finite-difference stencil (odd)
STENCIL = 9


def _weights(offsets: np.ndarray, order: int) -> np.ndarray:
    """Weights ``w`` with ``sum_j w_j f(s_j) = f^(order)(0) + O(h^(n - order))``
    for the ``n`` distinct ``offsets`` ``s_j`` (the Vandermonde system, scaled by
    the stencil's width so that it stays well conditioned)."""
    n = offsets.size
    h = np.max(np.abs(offsets))
    x = offsets / h
    V = np.vander(x, n, increasing=True).T  # V[i, j] = x_j^i
    rhs = np.zeros(n)
    rhs[order] = float(np.prod(np.arange(1, order + 1)))
    return np.linalg.solve(V, rhs) / h**order


def twists(t: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body twists ``xi(t_k)`` and their derivatives ``xi'(t_k)`` of the sampled curve.

    Parameters
    ----------
    t : ndarray, shape=[N]
        Increasing sample times (s), ``N >= STENCIL``.
    g : ndarray, shape=[N, 4, 4]
        Poses at ``t``.

    Returns
    -------
    xi, dxi : ndarray, shape=[N, 6]
        ``(omega, v)`` (rad/s, m/s) and its derivative.
    """
    t = np.asarray(t, dtype=float)
    g = np.asarray(g, dtype=float)
    N = t.size
    if N < STENCIL or g.shape != (N, 4, 4):
        raise ValueError(f"need >= {STENCIL} samples and poses of shape ({N}, 4, 4); "
                         f"got {N} times and poses of shape {g.shape}")
    half = STENCIL // 2
    xi = np.empty((N, 6))
    dxi = np.empty((N, 6))
    ginv = se3.inverse(g)
    for k in range(N):
        a = min(max(k - half, 0), N - STENCIL)
        idx = np.arange(a, a + STENCIL)
        u = se3.log(ginv[k] @ g[idx])
        s = t[idx] - t[k]
        xi[k] = _weights(s, 1) @ u
        dxi[k] = _weights(s, 2) @ u
    return xi, dxi


def covariant_acceleration(xi: np.ndarray, dxi: np.ndarray, I: np.ndarray) -> np.ndarray:  # noqa: E741
    """``W1 = xi' - I^{-1} ad_xi^T I xi`` row by row, ``shape=[N, 6]``."""
    I = np.asarray(I, dtype=float)  # noqa: E741
    mu = xi @ I  # I xi (I symmetric)
    adT_mu = np.einsum("kji,kj->ki", se3.ad(xi), mu)
    return dxi - np.linalg.solve(I, adT_mu.T).T


def acceleration_cost(t: np.ndarray, g: np.ndarray, I: np.ndarray) -> float:  # noqa: E741
    """``1/2 int W1^T I W1 dt`` of the sampled curve ``g(t)`` (the module docstring).

    Parameters
    ----------
    t : ndarray, shape=[N]
        Sample times (s); uniform for Simpson's rule to be of order 4.
    g : ndarray, shape=[N, 4, 4]
        Poses at ``t``.
    I : ndarray, shape=[6, 6]
        The metric on ``(omega, v)``, symmetric positive definite.

    Returns
    -------
    float
        The cost (the units of ``I`` times 1/s^3).
    """
    xi, dxi = twists(t, g)
    W1 = covariant_acceleration(xi, dxi, I)
    return 0.5 * float(simpson(np.einsum("ki,ij,kj->k", W1, I, W1), x=t))
