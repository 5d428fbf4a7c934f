"""Numerical SE(3) utilities for the runtime (numpy only): closed forms.

Conventions (those of :class:`sasaki.group.SO3`, extended):

* an element is the 4x4 homogeneous matrix ``g = [[R, p], [0, 1]]``, ``R`` a
  rotation, ``p`` a position (m);
* an algebra element is the body-frame twist ``x = (omega, v)``, **rotation
  first**: ``omega`` the body angular velocity (rad, or rad/s as a velocity),
  ``v`` the body-frame linear velocity (m, or m/s), and
  ``hat(x) = [[hat(omega), v], [0, 0]]`` with :func:`sasaki.so3.hat`;
* velocities are left-trivialised, ``gdot = g hat(x)``: ``Rdot = R hat(omega)``
  and ``pdot = R v``;
* the Jacobians are those of :mod:`sasaki.so3` and :mod:`sasaki.group`:
  ``d/ds exp(x + s d) = exp(x) hat(J_r(x) d) = hat(J_l(x) d) exp(x)``, so
  ``J_l(x) = sum_k ad_x^k / (k + 1)!`` and ``J_r(x) = J_l(-x)``.

With the twist ordered ``(omega, v)``, ``ad_x = [[hat(omega), 0], [hat(v),
hat(omega)]]`` is block lower triangular, and so are the Jacobians:

    J_l(x) = [[J_l(omega), 0], [Q(omega, v), J_l(omega)]],

with ``J_l(omega)`` the SO(3) left Jacobian and ``Q`` the block of Barfoot &
Furgale, "Associating uncertainty with three-dimensional poses for use in
estimation problems", IEEE T-RO 30(3), 2014, eq. (102) (also Sola, Deray &
Atchuthan, "A micro Lie theory for state estimation in robotics",
arXiv:1812.01537, eq. (180)); their twist is ``(rho, theta) = (v, omega)``,
translation first, so their upper-right block is this lower-left one.  With
``t = |omega|``, ``W = hat(omega)``, ``V = hat(v)``:

    Q = 1/2 V + c1 (W V + V W + W V W)
          + c2 (W W V + V W W - 3 W V W)
          + c3 (W V W W + W W V W),
    c1 = (t - sin t)/t^3,
    c2 = (t^2 + 2 cos t - 2)/(2 t^4) = -q2,
    c3 = (2 t - 3 sin t + t cos t)/(2 t^5) = -(q2 - 3 q3)/2,

where ``q2 = (1 - t^2/2 - cos t)/t^4`` and ``q3 = (t - sin t - t^3/6)/t^5``.
Near ``t = 0`` every coefficient is its Taylor series in ``t^2``, built from
:data:`sasaki.so3.SINC_SERIES` and :data:`sasaki.so3.COSC_SERIES` and summed by
:func:`sasaki.so3.horner`; the SO(3) blocks are :mod:`sasaki.so3`'s own.

The logarithm is ``omega = so3.log(R)`` (with its near-pi branch) and
``v = J_l(omega)^{-1} p``; at an angle of exactly ``pi`` the sign of the
axis is arbitrary, as in :func:`sasaki.so3.log` (both are logarithms).

Every function is vectorised over leading axes: twists ``shape=[..., 6]``,
elements ``shape=[..., 4, 4]``, adjoints and Jacobians ``shape=[..., 6, 6]``.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sasaki import so3
from sasaki.errors import InputError

__all__ = ["hat", "vee", "ad", "exp", "log", "compose", "inverse", "adjoint", "q_block",
           "right_jacobian", "right_jacobian_inv", "left_jacobian", "left_jacobian_inv"]

Array = NDArray[np.float64]

# (1 - t^2/2 - cos t)/t^4 = sum_{k>=1} COSC_SERIES[k] t^(2k-2): the series of
# (1 - cos t)/t^2 less its constant, over t^2 (9 terms; below 1e-17 relative
# for t < 1.5)
_Q2_SERIES = tuple(so3.COSC_SERIES[1:])
# (t - sin t - t^3/6)/t^5 = -sum_{k>=2} SINC_SERIES[k] t^(2k-4) (8 terms;
# below 2e-15 relative for t < 1.5, where the closed form loses ~5e-15)
_Q3_SERIES = tuple(-c for c in so3.SINC_SERIES[2:])
_Q_SMALL = 1.5
_I3 = np.eye(3)


def _as_last(x: ArrayLike, shape: tuple[int, ...], name: str) -> Array:
    """``x`` as float64 with trailing axes ``shape``; an :class:`InputError` otherwise."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim < len(shape) or a.shape[a.ndim - len(shape):] != shape:
        want = ", ".join(("...",) + tuple(map(str, shape)))
        raise InputError(f"{name} must have shape ({want}); got shape {a.shape}")
    return a


def _coef_q2(t: Array) -> Array:
    """``(1 - t^2/2 - cos t)/t^4`` (``-1/24`` at 0)."""
    small = t < _Q_SMALL
    ts = np.where(small, 1.0, t)
    direct = (1.0 - 0.5 * ts * ts - np.cos(ts)) / ts**4
    return np.where(small, so3.horner(_Q2_SERIES, t * t), direct)


def _coef_q3(t: Array) -> Array:
    """``(t - sin t - t^3/6)/t^5`` (``-1/120`` at 0)."""
    small = t < _Q_SMALL
    ts = np.where(small, 1.0, t)
    direct = (ts - np.sin(ts) - ts**3 / 6.0) / ts**5
    return np.where(small, so3.horner(_Q3_SERIES, t * t), direct)


def hat(x: ArrayLike) -> Array:
    """The twist's matrix, ``se(3) -> 4x4``.

    Parameters
    ----------
    x : array_like, shape=[..., 6]
        Twists ``(omega, v)`` (rad, m).

    Returns
    -------
    ndarray, shape=[..., 4, 4]
        ``[[hat(omega), v], [0, 0]]``.
    """
    x = _as_last(x, (6,), "x")
    out = np.zeros(x.shape[:-1] + (4, 4))
    out[..., :3, :3] = so3.hat(x[..., :3])
    out[..., :3, 3] = x[..., 3:]
    return out


def vee(X: ArrayLike) -> Array:
    """Inverse of :func:`hat`: ``(vee(skew part of X[:3, :3]), X[:3, 3])``, ``shape=[..., 6]``."""
    X = _as_last(X, (4, 4), "X")
    return np.concatenate((so3.vee(X[..., :3, :3]), X[..., :3, 3]), axis=-1)


def ad(x: ArrayLike) -> Array:
    """``ad_x y = [x, y]``, ``[[hat(omega), 0], [hat(v), hat(omega)]]``, ``shape=[..., 6, 6]``."""
    x = _as_last(x, (6,), "x")
    W, V = so3.hat(x[..., :3]), so3.hat(x[..., 3:])
    return _lower(W, V, W)


def _lower(A: Array, B: Array, D: Array) -> Array:
    """The block matrix ``[[A, 0], [B, D]]`` of 3x3 blocks, ``shape=[..., 6, 6]``."""
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], D.shape[:-2])
    out = np.zeros(lead + (6, 6))
    out[..., :3, :3] = A
    out[..., 3:, :3] = B
    out[..., 3:, 3:] = D
    return out


def _pose(R: Array, p: Array) -> Array:
    """``[[R, p], [0, 1]]``, ``shape=[..., 4, 4]``."""
    out = np.zeros(np.broadcast_shapes(R.shape[:-2], p.shape[:-1]) + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out


def exp(x: ArrayLike) -> Array:
    """Exponential map ``se(3) -> SE(3)``, ``expm(hat(x))`` in closed form.

    Parameters
    ----------
    x : array_like, shape=[..., 6]
        Body twists ``(omega, v)`` (rad, m).

    Returns
    -------
    ndarray, shape=[..., 4, 4]
        ``[[so3.exp(omega), J_l(omega) v], [0, 1]]``.
    """
    x = _as_last(x, (6,), "x")
    w = x[..., :3]
    # so3.exp(w) and so3.left_jacobian(w), term for term, from one angle and one
    # sinc, (1 - cos)/t^2, hat and outer product (the same numbers, half the calls)
    t = np.linalg.norm(w, axis=-1)
    a = so3._sinc(t)[..., None, None]
    b = so3._coef_b(t)[..., None, None]
    W, ww = so3.hat(w), so3._outer(w)
    R = np.cos(t)[..., None, None] * _I3 + a * W + b * ww
    Jl = a * _I3 + b * W + so3._coef_c(t)[..., None, None] * ww
    return _pose(R, (Jl @ x[..., 3:, None])[..., 0])


def log(g: ArrayLike) -> Array:
    """Principal logarithm ``SE(3) -> se(3)``, ``exp(log(g)) = g``.

    Parameters
    ----------
    g : array_like, shape=[..., 4, 4]
        Poses (not validated: the rotation block is taken as a rotation).

    Returns
    -------
    ndarray, shape=[..., 6]
        ``(omega, v)`` with ``omega = so3.log(R)``, ``|omega| <= pi`` (stable
        near ``pi``), and ``v = J_l(omega)^{-1} p``.
    """
    g = _as_last(g, (4, 4), "g")
    w = so3.log(g[..., :3, :3])
    v = (so3.left_jacobian_inv(w) @ g[..., :3, 3, None])[..., 0]
    return np.concatenate((w, v), axis=-1)


def compose(g: ArrayLike, h: ArrayLike) -> Array:
    """The product ``g h``, ``shape=[..., 4, 4]``."""
    return _as_last(g, (4, 4), "g") @ _as_last(h, (4, 4), "h")


def inverse(g: ArrayLike) -> Array:
    """``g^{-1} = [[R^T, -R^T p], [0, 1]]``, ``shape=[..., 4, 4]``."""
    g = _as_last(g, (4, 4), "g")
    Rt = np.swapaxes(g[..., :3, :3], -1, -2)
    return _pose(Rt, -(Rt @ g[..., :3, 3, None])[..., 0])


def adjoint(g: ArrayLike) -> Array:
    """``Ad_g = [[R, 0], [hat(p) R, R]]``: ``g exp(x) g^{-1} = exp(Ad_g x)``.

    Parameters
    ----------
    g : array_like, shape=[..., 4, 4]

    Returns
    -------
    ndarray, shape=[..., 6, 6]
    """
    g = _as_last(g, (4, 4), "g")
    R = g[..., :3, :3]
    return _lower(R, so3.hat(g[..., :3, 3]) @ R, R)


def q_block(omega: ArrayLike, v: ArrayLike) -> Array:
    """The lower-left block ``Q(omega, v)`` of :func:`left_jacobian` (module notes).

    Parameters
    ----------
    omega, v : array_like, shape=[..., 3]
        The twist's rotation (rad) and translation (m).

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``sum_{n, m >= 0} hat(omega)^n hat(v) hat(omega)^m / (n + m + 2)!``.
    """
    W = so3.hat(omega)
    V = so3.hat(v)
    t = np.linalg.norm(np.asarray(omega, dtype=np.float64), axis=-1)
    c1 = so3._coef_c(t)[..., None, None]
    q2, q3 = _coef_q2(t), _coef_q3(t)
    c2 = (-q2)[..., None, None]
    c3 = (-0.5 * (q2 - 3.0 * q3))[..., None, None]
    WV, VW = W @ V, V @ W
    WVW = WV @ W
    return (0.5 * V + c1 * (WV + VW + WVW) + c2 * (W @ WV + VW @ W - 3.0 * WVW)
            + c3 * (WVW @ W + W @ WVW))


def left_jacobian(x: ArrayLike) -> Array:
    """Left Jacobian of :func:`exp`: ``d/ds exp(x + s d) = hat(J_l(x) d) exp(x)``.

    Parameters
    ----------
    x : array_like, shape=[..., 6]

    Returns
    -------
    ndarray, shape=[..., 6, 6]
        ``[[J_l(omega), 0], [Q(omega, v), J_l(omega)]]`` (:func:`q_block`).
    """
    x = _as_last(x, (6,), "x")
    J = so3.left_jacobian(x[..., :3])
    return _lower(J, q_block(x[..., :3], x[..., 3:]), J)


def right_jacobian(x: ArrayLike) -> Array:
    """Right Jacobian of :func:`exp`, ``J_r(x) = J_l(-x)``:
    ``d/ds exp(x + s d) = exp(x) hat(J_r(x) d)``, ``shape=[..., 6] -> [..., 6, 6]``."""
    return left_jacobian(-_as_last(x, (6,), "x"))


def left_jacobian_inv(x: ArrayLike) -> Array:
    """Inverse of :func:`left_jacobian` (``|omega| < 2 pi``).

    Parameters
    ----------
    x : array_like, shape=[..., 6]

    Returns
    -------
    ndarray, shape=[..., 6, 6]
        ``[[A, 0], [-A Q A, A]]`` with ``A = J_l(omega)^{-1}`` (:mod:`sasaki.so3`).
    """
    x = _as_last(x, (6,), "x")
    A = so3.left_jacobian_inv(x[..., :3])
    return _lower(A, -(A @ q_block(x[..., :3], x[..., 3:]) @ A), A)


def right_jacobian_inv(x: ArrayLike) -> Array:
    """Inverse of :func:`right_jacobian`, ``J_l(-x)^{-1}`` (``|omega| < 2 pi``),
    ``shape=[..., 6] -> [..., 6, 6]``."""
    return left_jacobian_inv(-_as_last(x, (6,), "x"))
