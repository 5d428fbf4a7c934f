"""Numerical SE(2) utilities for the runtime (numpy only): closed forms.

Conventions (those of :mod:`sasaki.se3`, in the plane):

* an element is the 3x3 homogeneous matrix ``g = [[R, p], [0, 1]]``, ``R`` a
  2x2 rotation by the angle ``theta``, ``p`` a position (m);
* an algebra element is the body-frame twist ``x = (omega, v_x, v_y)``,
  **rotation first** (rad, m), ``hat(x) = [[omega K, v], [0, 0]]`` with
  ``K = [[0, -1], [1, 0]]`` (the 2x2 rotation generator, ``K^2 = -I``);
* velocities are left-trivialised, ``gdot = g hat(x)``, and the Jacobians are
  ``d/ds exp(x + s d) = exp(x) hat(J_r(x) d) = hat(J_l(x) d) exp(x)``, so
  ``J_l(x) = sum_k ad_x^k / (k + 1)!`` and ``J_r(x) = J_l(-x)``.

``ad_x = [[0, 0], [-K v, omega K]]`` is block lower triangular, and summing its
series with ``K^2 = -I`` gives (Sola, Deray & Atchuthan, "A micro Lie theory
for state estimation in robotics", arXiv:1812.01537, section SE(2), there with
the translation first):

    exp(x)   = [[R(omega), V(omega) v], [0, 1]],
    J_l(x)   = [[1, 0], [W(omega) (-K v), V(omega)]],
    V(omega) = sinc(t) I + omega b(t) K,
    W(omega) = b(t) I + omega c(t) K,
    V^{-1}   = (omega/2) cot(omega/2) I - (omega/2) K,

with ``t = |omega|``, ``b = (1 - cos t)/t^2`` and ``c = (t - sin t)/t^3``:
the coefficient functions of :mod:`sasaki.so3` (their series near ``t = 0``),
and ``(omega/2) cot(omega/2) = 1 - d(t) t^2`` with its ``d``.

Every function is vectorised over leading axes: twists ``shape=[..., 3]``,
elements ``shape=[..., 3, 3]``, adjoints and Jacobians ``shape=[..., 3, 3]``.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sasaki import so3
from sasaki.se3 import _as_last

__all__ = ["hat", "vee", "ad", "exp", "log", "compose", "inverse", "adjoint",
           "right_jacobian", "right_jacobian_inv", "left_jacobian", "left_jacobian_inv"]

Array = NDArray[np.float64]

_K = np.array([[0.0, -1.0], [1.0, 0.0]])
_I2 = np.eye(2)


def _twist(x: ArrayLike, name: str = "x") -> Array:
    return _as_last(x, (3,), name)


def _element(g: ArrayLike, name: str = "g") -> Array:
    return _as_last(g, (3, 3), name)


def _perp(v: Array) -> Array:
    """``-K v = (v_y, -v_x)``, ``shape=[..., 2]``."""
    return np.stack((v[..., 1], -v[..., 0]), axis=-1)


def _pose(R: Array, p: Array) -> Array:
    """``[[R, p], [0, 1]]``, ``shape=[..., 3, 3]``."""
    out = np.zeros(np.broadcast_shapes(R.shape[:-2], p.shape[:-1]) + (3, 3))
    out[..., :2, :2] = R
    out[..., :2, 2] = p
    out[..., 2, 2] = 1.0
    return out


def _lower(a: Array, b: Array, D: Array) -> Array:
    """``[[a, 0], [b, D]]`` with a scalar ``a``, a 2-column ``b`` and a 2x2 ``D``."""
    lead = np.broadcast_shapes(np.shape(a), b.shape[:-1], D.shape[:-2])
    out = np.zeros(lead + (3, 3))
    out[..., 0, 0] = a
    out[..., 1:, 0] = b
    out[..., 1:, 1:] = D
    return out


def _scaled(e: Array, f: Array) -> Array:
    """``e I + f K``, ``shape=[..., 2, 2]``."""
    return e[..., None, None] * _I2 + f[..., None, None] * _K


def hat(x: ArrayLike) -> Array:
    """The twist's matrix, ``[[omega K, v], [0, 0]]``, ``shape=[..., 3] -> [..., 3, 3]``."""
    x = _twist(x)
    out = np.zeros(x.shape[:-1] + (3, 3))
    out[..., 0, 1] = -x[..., 0]
    out[..., 1, 0] = x[..., 0]
    out[..., :2, 2] = x[..., 1:]
    return out


def vee(X: ArrayLike) -> Array:
    """Inverse of :func:`hat`: ``((X[1,0] - X[0,1])/2, X[0,2], X[1,2])``, ``shape=[..., 3]``."""
    X = _element(X, "X")
    w = 0.5 * (X[..., 1, 0] - X[..., 0, 1])
    return np.concatenate((w[..., None], X[..., :2, 2]), axis=-1)


def ad(x: ArrayLike) -> Array:
    """``ad_x y = [x, y]``, ``[[0, 0], [-K v, omega K]]``, ``shape=[..., 3, 3]``."""
    x = _twist(x)
    return _lower(np.zeros(x.shape[:-1]), _perp(x[..., 1:]), x[..., 0, None, None] * _K)


def _v_matrix(w: Array) -> Array:
    t = np.abs(w)
    return _scaled(so3._sinc(t), w * so3._coef_b(t))


def _v_inverse(w: Array) -> Array:
    t = np.abs(w)
    return _scaled(1.0 - so3._coef_d(t) * t * t, -0.5 * w)


def _w_matrix(w: Array) -> Array:
    t = np.abs(w)
    return _scaled(so3._coef_b(t), w * so3._coef_c(t))


def exp(x: ArrayLike) -> Array:
    """Exponential map ``se(2) -> SE(2)``, ``expm(hat(x))`` in closed form.

    Parameters
    ----------
    x : array_like, shape=[..., 3]
        Body twists ``(omega, v_x, v_y)`` (rad, m).

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``[[R(omega), V(omega) v], [0, 1]]`` (module notes).
    """
    x = _twist(x)
    w = x[..., 0]
    R = _scaled(np.cos(w), np.sin(w))
    return _pose(R, (_v_matrix(w) @ x[..., 1:, None])[..., 0])


def log(g: ArrayLike) -> Array:
    """Principal logarithm ``SE(2) -> se(2)``, ``exp(log(g)) = g``.

    Parameters
    ----------
    g : array_like, shape=[..., 3, 3]
        Poses (not validated).

    Returns
    -------
    ndarray, shape=[..., 3]
        ``omega = atan2((R10 - R01)/2, (R00 + R11)/2)`` in ``[-pi, pi]`` and
        ``v = V(omega)^{-1} p``.
    """
    g = _element(g)
    w = np.arctan2(0.5 * (g[..., 1, 0] - g[..., 0, 1]), 0.5 * (g[..., 0, 0] + g[..., 1, 1]))
    v = (_v_inverse(w) @ g[..., :2, 2, None])[..., 0]
    return np.concatenate((w[..., None], v), axis=-1)


def compose(g: ArrayLike, h: ArrayLike) -> Array:
    """The product ``g h``, ``shape=[..., 3, 3]``."""
    return _element(g) @ _element(h, "h")


def inverse(g: ArrayLike) -> Array:
    """``g^{-1} = [[R^T, -R^T p], [0, 1]]``, ``shape=[..., 3, 3]``."""
    g = _element(g)
    Rt = np.swapaxes(g[..., :2, :2], -1, -2)
    return _pose(Rt, -(Rt @ g[..., :2, 2, None])[..., 0])


def adjoint(g: ArrayLike) -> Array:
    """``Ad_g = [[1, 0], [-K p, R]]``: ``g exp(x) g^{-1} = exp(Ad_g x)``.

    Parameters
    ----------
    g : array_like, shape=[..., 3, 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
    """
    g = _element(g)
    return _lower(np.ones(g.shape[:-2]), _perp(g[..., :2, 2]), g[..., :2, :2])


def left_jacobian(x: ArrayLike) -> Array:
    """Left Jacobian of :func:`exp`: ``d/ds exp(x + s d) = hat(J_l(x) d) exp(x)``.

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``[[1, 0], [W(omega) (-K v), V(omega)]]`` (module notes).
    """
    x = _twist(x)
    w = x[..., 0]
    col = (_w_matrix(w) @ _perp(x[..., 1:])[..., None])[..., 0]
    return _lower(np.ones(w.shape), col, _v_matrix(w))


def right_jacobian(x: ArrayLike) -> Array:
    """Right Jacobian of :func:`exp`, ``J_r(x) = J_l(-x)``, ``shape=[..., 3] -> [..., 3, 3]``."""
    return left_jacobian(-_twist(x))


def left_jacobian_inv(x: ArrayLike) -> Array:
    """Inverse of :func:`left_jacobian` (``|omega| < 2 pi``).

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``[[1, 0], [-V^{-1} W (-K v), V^{-1}]]``.
    """
    x = _twist(x)
    w = x[..., 0]
    Vi = _v_inverse(w)
    col = -(Vi @ _w_matrix(w) @ _perp(x[..., 1:])[..., None])[..., 0]
    return _lower(np.ones(w.shape), col, Vi)


def right_jacobian_inv(x: ArrayLike) -> Array:
    """Inverse of :func:`right_jacobian`, ``J_l(-x)^{-1}`` (``|omega| < 2 pi``)."""
    return left_jacobian_inv(-_twist(x))
