"""Numerical SO(3) utilities for the runtime (numpy only).

Conventions are those of :mod:`sasaki.layouts` and are not redefined here:
the hat map is ``hat([x, y, z]) = [[0, -z, y], [z, 0, -x], [-y, x, 0]]`` and
``vee`` is its inverse; body (left-trivialised) velocities satisfy
``Rdot = R hat(Omega)``.

Every function is vectorised over leading axes: a vector argument has
``shape=[..., 3]`` and a matrix argument ``shape=[..., 3, 3]``; leading axes
broadcast where two arguments are taken.  All computations are in float64.

Accuracy notes
--------------
* :func:`exp` uses Rodrigues' formula written as
  ``cos(t) I + sinc(t) hat(x) + (1 - cos t)/t^2 x x^T`` with
  ``(1 - cos t)/t^2 = 2 sin^2(t/2)/t^2``, which has no cancellation at any
  angle; the ``sin(t)/t`` factor uses its Taylor series near ``t = 0``.
* :func:`log` reads the angle as ``atan2(|w|, (tr R - 1)/2)`` with
  ``w = vee((R - R^T)/2) = sin(t) n``, which is well conditioned at every
  angle.  For angles up to ``pi/2`` the vector is ``t/sin(t) w``.  Beyond
  ``pi/2`` it does *not* divide by ``sin(t)`` (that is what goes wrong near
  ``pi``); the axis is read from the symmetric part,
  ``(R + R^T)/2 - cos(t) I = (1 - cos t) n n^T``, using its column with the
  largest diagonal entry, and only the sign of the axis is taken from ``w``.
  At exactly ``pi`` the sign is arbitrary (both are correct logarithms).
* The Jacobian coefficients ``(t - sin t)/t^3`` and
  ``1/t^2 - (1 + cos t)/(2 t sin t)`` are evaluated by their Taylor series
  for ``t < 1`` and ``t < 2`` respectively (truncation below 1e-17 relative)
  and in closed form above, so they are accurate to about 2 ulp at every
  angle where they are defined.

Single-vector fast paths
------------------------
:func:`exp1`, :func:`right_jacobian1`, :func:`right_jacobian_inv1` and
:func:`left_jacobian_inv1` take ONE 3-vector and evaluate the same formulas
with the same series and switch points in Python floats: for one vector each
numpy call costs more than the whole formula (they are ~10x faster than the
vectorised functions on a ``(3,)`` argument).  They do not validate their
argument; they agree with the vectorised functions to rounding (tested).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "hat",
    "nabla",
    "nabla_matrix",
    "vee",
    "exp",
    "log",
    "project_to_so3",
    "distance",
    "left_jacobian",
    "left_jacobian_inv",
    "right_jacobian",
    "right_jacobian_inv",
    "exp1",
    "right_jacobian1",
    "right_jacobian_inv1",
    "left_jacobian_inv1",
    "right_jacobian_inv_derivative",
    "Quaternion",
    "QUATERNION_ORDERS",
    "quaternion_matrix",
    "matrix_quaternion",
    "quaternion_multiply",
    "SINC_SERIES",
    "COSC_SERIES",
    "D_SERIES",
    "horner",
]

Array = NDArray[np.float64]

_I3 = np.eye(3)

# Taylor coefficients in t^2.
#   sin(t)/t           = sum_k (-1)^k t^(2k) / (2k+1)!
#   (1 - cos t)/t^2    = sum_k (-1)^k t^(2k) / (2k+2)!
#   (t - sin t)/t^3    = sum_k (-1)^k t^(2k) / (2k+3)!
#   1/t^2 - cot(t/2)/(2t) = sum_k D_SERIES[k] t^(2k)   (Bernoulli numbers;
#   coefficients from sympy.series, checked against mpmath in the tests)
#: ``sin(t)/t = sum_k SINC_SERIES[k] t^(2k)``, 10 terms: for ``t < 1`` the first
#: omitted one is below 1e-18 (the CasADi charts of :mod:`sasaki.ocp.collocation`
#: use all of them; :func:`exp` only the first 4, below ``t = 1e-3``)
SINC_SERIES = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(10))
#: ``(1 - cos t)/t^2 = sum_k COSC_SERIES[k] t^(2k)``, 10 terms (below 1e-19 for ``t < 1``)
COSC_SERIES = tuple((-1) ** k / math.factorial(2 * k + 2) for k in range(10))
_SINC_SERIES = SINC_SERIES[:4]  # enough below _SINC_SMALL
_C_SERIES = tuple((-1) ** k / math.factorial(2 * k + 3) for k in range(10))
#: ``1/t^2 - cot(t/2)/(2t) = sum_k D_SERIES[k] t^(2k)``, the coefficient of the inverse
#: Jacobians (:func:`right_jacobian_inv`), 18 terms: for ``t < 2`` below 1e-17 relative
D_SERIES = (
    1 / 12,
    1 / 720,
    1 / 30240,
    1 / 1209600,
    1 / 47900160,
    691 / 1307674368000,
    1 / 74724249600,
    3617 / 10670622842880000,
    43867 / 5109094217170944000,
    174611 / 802857662698291200000,
    77683 / 14101100039391805440000,
    236364091 / 1693824136731743669452800000,
    657931 / 186134520519971831808000000,
    3392780147 / 37893265687455865519472640000000,
    1723168255201 / 759790291646040068357842010112000000,
    7709321041217 / 134196726836183700385281186201600000000,
    151628697551 / 104199811425742637946218332815360000000,
    26315271553053477373 / 713925872841910517552409860896601407488000000000,
)
# d/ds of the series in s = t^2 of D_SERIES
DD_SERIES = tuple(k * c for k, c in enumerate(D_SERIES))[1:]
# Below these angles the series is used; the truncation error there is below
# 1e-17 relative, and above them the closed forms lose at most ~2 ulp.
_SINC_SMALL = 1e-3
_C_SMALL = 1.0
_D_SMALL = 2.0


def _as_vec(x: ArrayLike, name: str) -> Array:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim < 1 or x.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3); got shape {x.shape}")
    return x


def _as_mat(R: ArrayLike, name: str) -> Array:
    R = np.asarray(R, dtype=np.float64)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3); got shape {R.shape}")
    return R


def horner(coeffs: tuple[float, ...], s: Any) -> Any:
    """The polynomial ``sum_k coeffs[k] s^k`` by Horner's rule.

    One evaluation for floats, numpy arrays and CasADi expressions alike (the
    series of this module, e.g. :data:`SINC_SERIES` in ``s = t^2``), so every
    path rounds the same way.

    Parameters
    ----------
    coeffs : tuple of float
        At least two coefficients, the constant first.
    s : float, ndarray or casadi.SX/MX
        Anything with ``*`` and ``+`` by floats.

    Returns
    -------
    The type of ``s``.

    Examples
    --------
    >>> horner(SINC_SERIES, 0.25) == math.sin(0.5) / 0.5
    True
    """
    out = coeffs[-1] * s + coeffs[-2]
    for c in coeffs[-3::-1]:
        out = out * s + c
    return out


def _sinc(t: Array) -> Array:
    """``sin(t)/t`` (1 at 0)."""
    small = t < _SINC_SMALL
    ts = np.where(small, 1.0, t)
    return np.where(small, horner(_SINC_SERIES, t * t), np.sin(ts) / ts)


def _coef_b(t: Array) -> Array:
    """``(1 - cos t)/t^2 = 1/2 sinc(t/2)^2`` (no cancellation)."""
    s = _sinc(0.5 * t)
    return 0.5 * s * s


def _coef_c(t: Array) -> Array:
    """``(t - sin t)/t^3``."""
    small = t < _C_SMALL
    ts = np.where(small, 1.0, t)
    return np.where(small, horner(_C_SERIES, t * t), (ts - np.sin(ts)) / ts**3)


def _coef_d(t: Array) -> Array:
    """``1/t^2 - (1 + cos t)/(2 t sin t) = (1 - (t/2) cot(t/2))/t^2`` (singular at 2 pi)."""
    small = t < _D_SMALL
    ts = np.where(small, 1.0, t)
    h = 0.5 * ts
    direct = (1.0 - h * np.cos(h) / np.sin(h)) / (ts * ts)
    return np.where(small, horner(D_SERIES, t * t), direct)


def _outer(x: Array) -> Array:
    return x[..., :, None] * x[..., None, :]


def _skew_vee(R: Array) -> Array:
    """``vee((R - R^T)/2)``."""
    return 0.5 * np.stack(
        (R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]),
        axis=-1,
    )


def _angle(R: Array) -> Array:
    """Rotation angle in ``[0, pi]`` of ``R``, ``atan2(|w|, (tr R - 1)/2)``."""
    s = np.linalg.norm(_skew_vee(R), axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


def hat(x: ArrayLike) -> Array:
    """The hat map of :mod:`sasaki.layouts`, ``R^3 -> so(3)``.

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``[[0, -x2, x1], [x2, 0, -x0], [-x1, x0, 0]]``, so ``hat(x) @ y = x x y``.
    """
    x = _as_vec(x, "x")
    out = np.zeros(x.shape[:-1] + (3, 3))
    out[..., 0, 1] = -x[..., 2]
    out[..., 0, 2] = x[..., 1]
    out[..., 1, 0] = x[..., 2]
    out[..., 1, 2] = -x[..., 0]
    out[..., 2, 0] = -x[..., 1]
    out[..., 2, 1] = x[..., 0]
    return out


def vee(X: ArrayLike) -> Array:
    """Inverse of :func:`hat`: the vector of the skew-symmetric part of ``X``.

    Parameters
    ----------
    X : array_like, shape=[..., 3, 3]

    Returns
    -------
    ndarray, shape=[..., 3]
        ``vee((X - X^T)/2)``; equals ``(X[2,1], X[0,2], X[1,0])`` when ``X`` is
        skew-symmetric.
    """
    return _skew_vee(_as_mat(X, "X"))


def exp(x: ArrayLike) -> Array:
    """Exponential map ``so(3) -> SO(3)``, ``exp(hat(x))`` (Rodrigues).

    Parameters
    ----------
    x : array_like, shape=[..., 3]
        Rotation vectors (angle ``|x|``, axis ``x/|x|``, right-handed).

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``cos t I + sin(t)/t hat(x) + (1 - cos t)/t^2 x x^T`` with ``t = |x|``;
        a Taylor series is used for ``sin(t)/t`` near 0, so tiny angles are
        exact to rounding.
    """
    x = _as_vec(x, "x")
    t = np.linalg.norm(x, axis=-1)
    a = _sinc(t)[..., None, None]
    b = _coef_b(t)[..., None, None]
    c = np.cos(t)[..., None, None]
    return c * _I3 + a * hat(x) + b * _outer(x)


def log(R: ArrayLike) -> Array:
    """Principal logarithm ``SO(3) -> so(3)``, returned as a rotation vector.

    Parameters
    ----------
    R : array_like, shape=[..., 3, 3]
        Rotation matrices (not validated; see :func:`sasaki.validation.rotation`).

    Returns
    -------
    ndarray, shape=[..., 3]
        ``x`` with ``exp(x) = R`` and ``|x| <= pi``.  Stable at every angle:
        near 0 it is exact to rounding, and near ``pi`` the axis comes from
        the symmetric part of ``R`` (see the module notes), so the result is
        accurate to a few ulp in absolute terms up to and including ``pi``.
        At exactly ``pi`` the sign of the axis is arbitrary.
    """
    R = _as_mat(R, "R")
    if R.shape == (3, 3):  # one matrix: scalar arithmetic, ~20x less overhead than the arrays
        return np.array(_log_one(R.tolist()))
    lead = R.shape[:-2]
    Rf = R.reshape(-1, 3, 3)
    w = _skew_vee(Rf)  # sin(t) n
    s = np.linalg.norm(w, axis=-1)
    c = 0.5 * (np.trace(Rf, axis1=-2, axis2=-1) - 1.0)
    t = np.arctan2(s, c)
    # t / sin(t) from the computed pair; 1 at the identity.
    pos = s > 0
    ratio = np.where(pos, t / np.where(pos, s, 1.0), 1.0)
    out = ratio[:, None] * w
    far = c < 0.0  # angle > pi/2: do not divide by sin(t)
    if np.any(far):
        Rs, cs, ws = Rf[far], c[far], w[far]
        M = 0.5 * (Rs + np.swapaxes(Rs, -1, -2)) - cs[:, None, None] * _I3  # (1-c) n n^T
        k = np.argmax(np.diagonal(M, axis1=-2, axis2=-1), axis=-1)
        col = np.take_along_axis(M, k[:, None, None], axis=-1)[..., 0]  # (1-c) n_k n
        nrm = np.linalg.norm(col, axis=-1)
        n = col / np.where(nrm > 0, nrm, 1.0)[:, None]
        sign = np.where(np.einsum("ij,ij->i", n, ws) < 0.0, -1.0, 1.0)
        out[far] = (sign * t[far])[:, None] * n
    return out.reshape(lead + (3,))


def project_to_so3(M: ArrayLike) -> Array:
    """Nearest rotation in the Frobenius norm (orthogonal polar factor, det fixed).

    Parameters
    ----------
    M : array_like, shape=[..., 3, 3]
        Finite matrices.

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``U diag(1, 1, det(U V^T)) V^T`` from the SVD ``M = U S V^T``.
    """
    M = _as_mat(M, "M")
    if not np.all(np.isfinite(M)):
        raise ValueError("M contains non-finite entries (NaN or inf)")
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


#: the component orders a :class:`Quaternion` may state: scalar first, scalar last
QUATERNION_ORDERS = ("wxyz", "xyzw")


@dataclass(frozen=True, eq=False)
class Quaternion:
    """A unit quaternion, or a stack of them, with its component order stated.

    Both orders are common, so a bare length-4 array is never read as a
    rotation: ``"xyzw"`` (scalar last) is scipy's ``Rotation.from_quat`` and
    ROS messages; ``"wxyz"`` (scalar first) is most texts, MATLAB and Eigen's
    ``Quaternion(w, x, y, z)`` constructor.  ``q = (cos(t/2), sin(t/2) n)`` in
    scalar-first order is the rotation ``exp(hat(t n))``; ``q`` and ``-q`` are
    the same rotation.

    Parameters
    ----------
    q : array_like, shape=[4] or [N, 4]
        Real components in the stated order.  Finiteness and ``| |q| - 1 |
        <= 1e-6`` (:data:`sasaki.validation.QUATERNION_NORM_TOL`) are checked
        where the quaternion is used as a rotation, so the message can name
        the argument (and the index of a bad one in a stack).
    order : ``"wxyz"`` or ``"xyzw"``
        Required: there is no default.

    Examples
    --------
    >>> from sasaki import validation
    >>> R = validation.rotation_like(Quaternion([0, 0, 0, 1], order="wxyz"), "R")  # pi about z
    >>> bool(np.allclose(R, np.diag([-1.0, -1.0, 1.0])))
    True
    """

    q: Array
    order: str

    def __post_init__(self) -> None:
        if not (isinstance(self.order, str) and self.order in QUATERNION_ORDERS):
            raise ValueError(
                f"Quaternion order must be 'wxyz' (scalar first) or 'xyzw' (scalar last, "
                f"scipy's), got {self.order!r}"
            )
        try:
            a = np.array(self.q, dtype=np.float64) if _real_data(self.q) else None
        except (TypeError, ValueError):
            a = None
        if a is None:  # strings, booleans and complex numbers would convert
            raise ValueError(f"Quaternion q must be real numbers, got {self.q!r}") from None
        if a.ndim not in (1, 2) or a.shape[-1] != 4:
            raise ValueError(f"Quaternion q must have shape (4,) or (N, 4), got shape {a.shape}")
        a.setflags(write=False)  # frozen: the components cannot change behind a check
        object.__setattr__(self, "q", a)

    def wxyz(self) -> Array:
        """The components in scalar-first order, shape=[4] or [N, 4] (a new array)."""
        return self.q.copy() if self.order == "wxyz" else self.q[..., [3, 0, 1, 2]]


def _real_data(q) -> bool:
    """Whether ``q`` holds only real numbers: no string, boolean or complex entry
    (``np.array(q, float)`` would parse, cast or drop them)."""
    if isinstance(q, np.ndarray) and q.dtype.kind in "iuf":
        return True
    try:
        flat = np.array(q, dtype=object).ravel()
    except ValueError:  # ragged: the conversion's own error
        return True
    bad = (bool, np.bool_, str, bytes, complex, np.complexfloating)
    return not any(isinstance(e, bad) for e in flat)


def quaternion_matrix(q: ArrayLike) -> Array:
    """Rotation matrices of unit quaternions in scalar-first order (not validated).

    Parameters
    ----------
    q : array_like, shape=[..., 4]
        ``(w, x, y, z)`` with ``w^2 + x^2 + y^2 + z^2 = 1``.

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``I + 2 w hat(v) + 2 hat(v)^2`` with ``v = (x, y, z)``: the rotation
        ``exp(hat(t n))`` for ``q = (cos(t/2), sin(t/2) n)``.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.ndim < 1 or q.shape[-1] != 4:
        raise ValueError(f"q must have shape (..., 4); got shape {q.shape}")
    w, x, y, z = np.moveaxis(q, -1, 0)
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[..., 0, 1] = 2.0 * (x * y - w * z)
    out[..., 0, 2] = 2.0 * (x * z + w * y)
    out[..., 1, 0] = 2.0 * (x * y + w * z)
    out[..., 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[..., 1, 2] = 2.0 * (y * z - w * x)
    out[..., 2, 0] = 2.0 * (x * z - w * y)
    out[..., 2, 1] = 2.0 * (y * z + w * x)
    out[..., 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return out


def matrix_quaternion(R: ArrayLike) -> Array:
    """Unit quaternions (scalar first) of rotation matrices, the inverse of
    :func:`quaternion_matrix`: ``(cos(t/2), sin(t/2) x / t)`` with ``x = log(R)``,
    ``t = |x|`` (so ``w >= 0``).

    ``R`` shape=[..., 3, 3] -> shape=[..., 4].
    """
    x = log(R)
    t = np.linalg.norm(x, axis=-1, keepdims=True)
    return np.concatenate((np.cos(0.5 * t), 0.5 * np.sinc(0.5 * t / np.pi) * x), axis=-1)


def quaternion_multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """The product ``p (x) q`` of quaternions in scalar-first order (the rotation
    ``quaternion_matrix(p) @ quaternion_matrix(q)``); shape=[..., 4]."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    w = p[..., :1] * q[..., :1] - np.sum(p[..., 1:] * q[..., 1:], axis=-1, keepdims=True)
    v = p[..., :1] * q[..., 1:] + q[..., :1] * p[..., 1:] + np.cross(p[..., 1:], q[..., 1:])
    return np.concatenate((w, v), axis=-1)


def distance(R1: ArrayLike, R2: ArrayLike) -> Array:
    """Geodesic (bi-invariant) distance ``|log(R1^T R2)|``, in ``[0, pi]``.

    Parameters
    ----------
    R1, R2 : array_like, shape=[..., 3, 3]
        Rotations; leading axes broadcast.

    Returns
    -------
    ndarray, shape=[...]
        The rotation angle of ``R1^T R2``, computed as
        ``atan2(|vee(skew)|, (tr - 1)/2)`` (accurate at every angle).
    """
    R1 = _as_mat(R1, "R1")
    R2 = _as_mat(R2, "R2")
    return _angle(np.einsum("...ji,...jk->...ik", R1, R2))


def right_jacobian(x: ArrayLike) -> Array:
    """Right Jacobian of :func:`exp`.

    ``d/ds exp(x + s d) |_{s=0} = exp(x) hat(J_r(x) d)``.

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``J_r = I - (1 - cos t)/t^2 hat(x) + (t - sin t)/t^3 hat(x)^2``
        ``= sin(t)/t I - (1 - cos t)/t^2 hat(x) + (t - sin t)/t^3 x x^T``.
    """
    x = _as_vec(x, "x")
    t = np.linalg.norm(x, axis=-1)
    a, b, c = (f(t)[..., None, None] for f in (_sinc, _coef_b, _coef_c))
    return a * _I3 - b * hat(x) + c * _outer(x)


def left_jacobian(x: ArrayLike) -> Array:
    """Left Jacobian of :func:`exp`.

    ``d/ds exp(x + s d) |_{s=0} = hat(J_l(x) d) exp(x)``; ``J_l(x) = J_r(-x)
    = J_r(x)^T = exp(x) J_r(x)``.

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``I + (1 - cos t)/t^2 hat(x) + (t - sin t)/t^3 hat(x)^2``.
    """
    x = _as_vec(x, "x")
    t = np.linalg.norm(x, axis=-1)
    a, b, c = (f(t)[..., None, None] for f in (_sinc, _coef_b, _coef_c))
    return a * _I3 + b * hat(x) + c * _outer(x)


def right_jacobian_inv(x: ArrayLike) -> Array:
    """Inverse of :func:`right_jacobian` (defined for ``|x| < 2 pi``).

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``I + 1/2 hat(x) + (1/t^2 - (1 + cos t)/(2 t sin t)) hat(x)^2``.
    """
    x = _as_vec(x, "x")
    t = np.linalg.norm(x, axis=-1)
    d = _coef_d(t)
    e = (1.0 - d * t * t)[..., None, None]  # (t/2) cot(t/2)
    return e * _I3 + 0.5 * hat(x) + d[..., None, None] * _outer(x)


def left_jacobian_inv(x: ArrayLike) -> Array:
    """Inverse of :func:`left_jacobian` (defined for ``|x| < 2 pi``).

    Parameters
    ----------
    x : array_like, shape=[..., 3]

    Returns
    -------
    ndarray, shape=[..., 3, 3]
        ``I - 1/2 hat(x) + (1/t^2 - (1 + cos t)/(2 t sin t)) hat(x)^2``.
    """
    x = _as_vec(x, "x")
    t = np.linalg.norm(x, axis=-1)
    d = _coef_d(t)
    e = (1.0 - d * t * t)[..., None, None]
    return e * _I3 - 0.5 * hat(x) + d[..., None, None] * _outer(x)


# ---------------------------------------------------------------------------
# One 3-vector in Python floats (see "Single-vector fast paths" above)
# ---------------------------------------------------------------------------
def _sinc1(t: float) -> float:
    return horner(_SINC_SERIES, t * t) if t < _SINC_SMALL else math.sin(t) / t


def _norm1(x) -> tuple[float, float, float, float]:
    """``(x0, x1, x2, |x|)`` of one 3-vector, ``|x|`` summed as ``np.linalg.norm`` does."""
    a, b, c = map(float, x)
    return a, b, c, math.sqrt(a * a + b * b + c * c)


def _sym_plus_skew(e: float, h: float, d: float, a: float, b: float, c: float) -> Array:
    """``e I + h hat(x) + d x x^T`` for ``x = (a, b, c)``, as ``(3, 3)``."""
    return np.array([
        [e + d * (a * a), -h * c + d * (a * b), h * b + d * (a * c)],
        [h * c + d * (b * a), e + d * (b * b), -h * a + d * (b * c)],
        [-h * b + d * (c * a), h * a + d * (c * b), e + d * (c * c)],
    ])


def exp1(x: ArrayLike) -> Array:
    """:func:`exp` of one rotation vector, in float arithmetic.

    Parameters
    ----------
    x : array_like, shape=[3]
        Not validated.

    Returns
    -------
    ndarray, shape=[3, 3]
        ``exp(hat(x))``, equal to ``exp(x)`` to rounding.
    """
    a, b, c, t = _norm1(x)
    s = _sinc1(0.5 * t)
    return _sym_plus_skew(math.cos(t), _sinc1(t), 0.5 * s * s, a, b, c)


def right_jacobian1(x: ArrayLike) -> Array:
    """:func:`right_jacobian` of one vector, in float arithmetic.

    Parameters
    ----------
    x : array_like, shape=[3]
        Not validated.

    Returns
    -------
    ndarray, shape=[3, 3]
        ``sin(t)/t I - (1 - cos t)/t^2 hat(x) + (t - sin t)/t^3 x x^T``.
    """
    a, b, c, t = _norm1(x)
    s = _sinc1(0.5 * t)
    cc = horner(_C_SERIES, t * t) if t < _C_SMALL else (t - math.sin(t)) / t**3
    return _sym_plus_skew(_sinc1(t), -0.5 * s * s, cc, a, b, c)


def _jac_inv1(x: ArrayLike, half: float) -> Array:
    a, b, c, t = _norm1(x)
    if t < _D_SMALL:
        d = horner(D_SERIES, t * t)
    else:
        h = 0.5 * t
        d = (1.0 - h * math.cos(h) / math.sin(h)) / (t * t)
    return _sym_plus_skew(1.0 - d * t * t, half, d, a, b, c)


def right_jacobian_inv1(x: ArrayLike) -> Array:
    """:func:`right_jacobian_inv` of one vector (``|x| < 2 pi``), in float arithmetic.

    Parameters
    ----------
    x : array_like, shape=[3]
        Not validated.

    Returns
    -------
    ndarray, shape=[3, 3]
        ``I + 1/2 hat(x) + (1/t^2 - (1 + cos t)/(2 t sin t)) hat(x)^2``.
    """
    return _jac_inv1(x, 0.5)


def left_jacobian_inv1(x: ArrayLike) -> Array:
    """:func:`left_jacobian_inv` of one vector (``|x| < 2 pi``), in float arithmetic.

    Parameters
    ----------
    x : array_like, shape=[3]
        Not validated.

    Returns
    -------
    ndarray, shape=[3, 3]
        ``I - 1/2 hat(x) + (1/t^2 - (1 + cos t)/(2 t sin t)) hat(x)^2``.
    """
    return _jac_inv1(x, -0.5)


def right_jacobian_inv_derivative(u: ArrayLike, w: ArrayLike) -> Array:
    """``D(u, w) = d/du [J_r(u)^{-1} w]`` for one ``u`` and one ``w``.

    With ``s = |u|^2`` and ``d(s) = 1/s - (1 + cos t)/(2 t sin t)``,
    ``J_r(u)^{-1} w = w + u x w / 2 + d(s) u x (u x w)``, so
    ``D = -hat(w)/2 + d ((u.w) I + u w^T - 2 w u^T) + 2 d'(s) (u x (u x w)) u^T``
    (the RKMK sensitivities, ``templates/c/kernels/rkmk.h``).  ``d`` and
    ``d'`` by the series of :func:`right_jacobian_inv` for ``s < 1``, in
    closed form beyond (where its cancellation costs at most 3 digits of ``d'``).

    Parameters
    ----------
    u, w : array_like, shape=[3]

    Returns
    -------
    ndarray, shape=[3, 3]
    """
    u = np.asarray(u, dtype=float)
    w = np.asarray(w, dtype=float)
    s = float(u @ u)
    if s < 1.0:
        d = horner(D_SERIES, s)
        dd = horner(DD_SERIES, s)
    else:
        t = math.sqrt(s)
        cot_h = math.sin(t) / (1.0 - math.cos(t))
        csc2_h = 2.0 / (1.0 - math.cos(t))
        d = 1.0 / s - cot_h / (2.0 * t)
        dd = (-2.0 / (s * t) + cot_h / (2.0 * s) + csc2_h / (4.0 * t)) / (2.0 * t)
    uw = float(u @ w)
    w2 = u * uw - w * s
    return (
        -0.5 * hat(w)
        + d * (uw * _I3 + np.outer(u, w) - 2.0 * np.outer(w, u))
        + 2.0 * dd * np.outer(w2, u)
    )


def _log_one(q: list) -> list:
    """:func:`log` of one rotation given as nested lists: the same formulas, in floats."""
    w0 = 0.5 * (q[2][1] - q[1][2])
    w1 = 0.5 * (q[0][2] - q[2][0])
    w2 = 0.5 * (q[1][0] - q[0][1])
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    c = 0.5 * (q[0][0] + q[1][1] + q[2][2] - 1.0)
    t = math.atan2(s, c)
    if not c < 0.0:
        r = t / s if s > 0 else 1.0
        return [r * w0, r * w1, r * w2]
    # angle > pi/2: the axis from the symmetric part (1 - c) n n^T, signed by w
    M = [[0.5 * (q[i][k] + q[k][i]) - (c if i == k else 0.0) for k in range(3)] for i in range(3)]
    k = max(range(3), key=lambda i: M[i][i])
    col = [M[0][k], M[1][k], M[2][k]]
    nrm = math.sqrt(col[0] ** 2 + col[1] ** 2 + col[2] ** 2)
    n = [x / nrm for x in col] if nrm > 0 else col
    sign = -1.0 if n[0] * w0 + n[1] * w1 + n[2] * w2 < 0.0 else 1.0
    return [sign * t * x for x in n]


def nabla(J: ArrayLike, a: ArrayLike, b: ArrayLike) -> Array:
    """``nabla_a b = 1/2 (a x b - J^-1 (J a x b + J b x a))``, the Levi-Civita
    connection of the left-invariant metric of ``J`` on left-invariant fields.

    The connection applied; :func:`nabla_matrix` is its matrix in ``b`` (the
    two agree to rounding).

    Parameters
    ----------
    J : array_like, shape=[3, 3]
        Symmetric positive-definite inertia (not checked here).
    a, b : array_like, shape=[..., 3]
        Leading axes broadcast.

    Returns
    -------
    ndarray, shape=[..., 3]
    """
    J = np.asarray(J, dtype=float)
    a, b = _as_vec(a, "a"), _as_vec(b, "b")
    Ja, Jb = a @ J.T, b @ J.T
    return 0.5 * (np.cross(a, b) - (np.cross(Ja, b) + np.cross(Jb, a)) @ np.linalg.inv(J).T)


def nabla_matrix(J: ArrayLike, a: ArrayLike) -> Array:
    """The matrix ``N`` of ``b -> nabla_a b``, the Levi-Civita connection of the
    left-invariant metric of ``J`` on left-invariant fields (``sasaki.layouts``).

    ``nabla_a b = 1/2 (a x b - J^-1 (J a x b + J b x a))`` (:func:`nabla`).

    Parameters
    ----------
    J : array_like, shape=[3, 3]
        Symmetric positive-definite inertia (not checked here).
    a : array_like, shape=[..., 3]

    Returns
    -------
    N : ndarray, shape=[..., 3, 3]
        ``N @ b == nabla_a b``.  Each ``N[i]`` is bit for bit the matrix of
        ``a[i]`` alone.
    """
    J = np.asarray(J, dtype=float)
    a = _as_vec(a, "a")
    Ja = (J @ a[..., None])[..., 0]  # J @ a for every a, rounded as one product
    # a x b = hat(a) b, J a x b = hat(Ja) b, J b x a = -hat(a) J b
    return 0.5 * (hat(a) - np.linalg.solve(J, hat(Ja) - hat(a) @ J))
