"""Validation of user inputs: the one implementation every public entry point calls.

Each function checks one kind of value, returns it normalised (a Python
``float`` or ``int``, or a new float64 array), and otherwise raises a
``ValueError`` whose message names the value, says what was expected and what
was got (the offending value, or a summary: shape, eigenvalues, ``det``,
orthogonality error)::

    J must be positive definite, got eigenvalues [-1.0, 1.0, 1.0]
    T must be a finite number > 0, got -1.0
    R0 is not a rotation matrix: ||R^T R - I||_F = 3.481e-02, det = 1.030301; ...

``name`` is how the caller wants the value called (a parameter name, or a
file location such as ``"f.toml: vehicle.J"``).  Single 3-vectors and 3x3
matrices are checked in float arithmetic: a solve validates its data in a few
microseconds.

:func:`rotation_like` and :func:`rotations_like` take a rotation (or a stack of
waypoints) in the forms of the ecosystem: a matrix, a rotation vector, a
:class:`sasaki.so3.Quaternion` (its component order stated) or a scipy
``Rotation``; they return matrices, and a float64 ``(3, 3)`` ndarray costs
what :func:`rotation` does.

:func:`pose_like` takes a pose of SE(3) or SE(2): a homogeneous matrix, or a
pair ``(rotation, translation)`` whose rotation is any form :func:`rotation_like`
accepts (SE(2): an angle, rad, or a 2x2 rotation); :func:`spd` a metric on a
group's twists and :func:`vector` a twist.

:func:`plain_numbers` is the extra strictness of data read from files (nested
lists of ``int``/``float``).

No function here takes a value that only ``float()`` would make a number: a
string (``"2.0"``), a boolean (``True``, ``np.bool_``, a boolean array), a
complex number or array (even with a zero imaginary part: numpy would drop it
with only a ``ComplexWarning``), or an object array holding any of these, is
refused by name (:func:`real_array`).
"""
from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import so3  # numerical SO(3) (numpy only; it imports nothing of sasaki)
from .defaults import ROTATION_TOL, STATE_ROTATION_TOL
from .errors import InputError

__all__ = [
    "finite_scalar", "positive", "nonnegative", "integer", "vector3", "nonzero_vector3",
    "inertia", "inverse_inertia", "rotation", "rotation_like", "rotations_like", "vector",
    "spd", "pose_like", "state", "plain_numbers", "real_array", "renamed",
]

Array = NDArray[np.float64]
#: a rotation in any form :func:`rotation_like` accepts (a matrix, a rotation vector,
#: a :class:`sasaki.so3.Quaternion`, a scipy ``Rotation``): for type hints
RotationLike = Any

_I3 = np.eye(3)
#: relative bound on ``max |J - J^T|`` (to ``max |J|``) below which ``J`` counts as
#: symmetric (and is symmetrised): rounding of data typed or computed in float64
SYMMETRY_RTOL = 1e-12
#: bound on ``max |J Jinv - I|`` for a given ``Jinv``
INVERSE_TOL = 1e-9
#: bound on ``| |q| - 1 |`` of a quaternion given as a rotation (it is then normalised):
#: quaternions printed to 7 digits pass, a non-unit one (a scaled or garbled q) does not
QUATERNION_NORM_TOL = 1e-6


def _not_real(x: Any, name: str) -> ValueError:
    why = _nonreal(x)
    return ValueError(f"{name} must be a real number, got {_show(x)}" + _because(why))


def _because(why: str | None) -> str:
    return "" if why is None else f" ({why} is not a real number here)"


def _show(v: Any) -> str:
    """``repr(v)`` on one line (an array's repr breaks lines), at most ~200 characters."""
    if isinstance(v, np.ndarray):
        body = np.array2string(v, separator=", ", threshold=24, max_line_width=10**6)
        text = f"array({' '.join(body.split())}, dtype={v.dtype})"
    else:
        text = " ".join(repr(v).split())
    return text if len(text) <= 200 else text[:197] + "..."


#: what a dtype kind that is not a real number holds, for the messages
_KIND = {"b": "a boolean", "c": "a complex number", "U": "a string", "S": "a string (bytes)",
         "M": "a datetime", "m": "a timedelta", "V": "a structured value"}


def _nonreal(v: Any) -> str | None:
    """Why ``v`` (a scalar, a nested list or an array) is not real numeric data, or
    ``None``: a boolean, a string, a complex number, somewhere inside it."""
    if isinstance(v, np.ndarray):
        kind = v.dtype.kind
        if kind in "iuf":
            return None
        if kind == "O":
            return next(filter(None, map(_nonreal, v.flat)), None)
        return _KIND.get(kind, f"dtype {v.dtype}")
    if isinstance(v, (list, tuple)):
        return next(filter(None, map(_nonreal, v)), None)
    if isinstance(v, (bool, np.bool_)):
        return "a boolean"
    if isinstance(v, (str, bytes)):
        return "a string"
    if isinstance(v, (complex, np.complexfloating)):
        return "a complex number"
    return None


def _real_float(x: Any) -> float:
    """``float(x)`` of a real number (``int``, ``float``, numpy's, a 0-d real array);
    ``TypeError`` for anything else, strings and booleans included."""
    t = type(x)
    if t is float or t is int:
        return float(x)
    if isinstance(x, (bool, np.bool_)):
        raise TypeError("a boolean")
    if isinstance(x, (numbers.Real, np.integer, np.floating)):
        return float(x)
    if isinstance(x, np.ndarray) and x.ndim == 0 and x.dtype.kind in "iuf":
        return float(x)
    raise TypeError("not a real number")


def real_array(v: ArrayLike, name: str, expected: str = "a real array") -> Array:
    """``v`` as a new float64 array, refusing what only ``float()`` makes a number.

    Parameters
    ----------
    v : array_like of real numbers
        Booleans, strings, complex entries (even ``1 + 0j``) and object arrays
        holding them are refused; NaN and inf pass (callers check finiteness).
    name : str
    expected : str
        What ``v`` should be, for the message (``"a real 3-vector"``).

    Returns
    -------
    ndarray
    """
    why = _nonreal(v)
    if why is None:
        try:
            return np.array(v, dtype=float)
        except (TypeError, ValueError):
            pass
    raise InputError(f"{name} must be {expected}, got {_show(v)}" + _because(why))


def finite_scalar(x: Any, name: str) -> float:
    """``x`` as a finite ``float``.

    Parameters
    ----------
    x : real number (``int``, ``float``, a numpy real scalar; not a string, a
        boolean or a complex number)
    name : str

    Returns
    -------
    float
    """
    try:
        v = _real_float(x)
    except TypeError:
        raise _not_real(x, name) from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be a finite real number, got {x!r}")
    return v


def _bounded(x: Any, name: str, strict: bool) -> float:
    try:
        v = _real_float(x)
    except TypeError:
        raise _not_real(x, name) from None
    if not ((v > 0 if strict else v >= 0) and math.isfinite(v)):
        raise InputError(f"{name} must be a finite number {'>' if strict else '>='} 0, got {x!r}")
    return v


def positive(x: Any, name: str) -> float:
    """``x`` as a finite ``float > 0``."""
    return _bounded(x, name, strict=True)


def nonnegative(x: Any, name: str) -> float:
    """``x`` as a finite ``float >= 0``."""
    return _bounded(x, name, strict=False)


def integer(x: Any, name: str, minimum: int) -> int:
    """``x`` as an ``int >= minimum``; integral floats (``400.0``) are accepted, booleans not."""
    ok = _nonreal(x) is None
    if ok:
        try:
            i = int(x)
            ok = i == x and i >= minimum
        except (TypeError, ValueError, OverflowError):
            ok = False
    if not ok:
        raise InputError(f"{name} must be an integer >= {minimum}, got {x!r}")
    return i


def renamed(new: str, value: Any, old: str, old_value: Any, where: str) -> Any:
    """The value of keyword ``new`` given as ``new`` or as its deprecated name ``old``.

    Parameters
    ----------
    new, old : str
        The keyword's name and its deprecated alias.
    value, old_value : object
        What the caller passed for each (``None``: not given).
    where : str
        The function, for the messages.

    Returns
    -------
    object
        ``value``, or ``old_value`` with a ``DeprecationWarning`` naming ``new``.

    Raises
    ------
    InputError
        Both were given.
    """
    if old_value is None:
        return value
    if value is not None:
        raise InputError(f"{where}: {old} is the deprecated name of {new}; give {new} only")
    import warnings

    warnings.warn(f"{where}({old}=...) is deprecated: use {new}=...", DeprecationWarning,
                  stacklevel=3)
    return old_value


def vector3(v: ArrayLike, name: str) -> Array:
    """``v`` as a new finite float64 array, ``shape=[3]``.

    Parameters
    ----------
    v : array_like, shape=[3]
    name : str

    Returns
    -------
    ndarray, shape=[3]
    """
    a = real_array(v, name, "a real 3-vector")
    if a.shape != (3,):
        raise InputError(f"{name} must be a real 3-vector (shape (3,)), got shape {a.shape}")
    x, y, z = a.tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise InputError(f"{name} must be a finite 3-vector, got {[x, y, z]}")
    return a


def nonzero_vector3(v: ArrayLike, name: str) -> Array:
    """:func:`vector3`, and not the zero vector (an axis, a direction)."""
    a = vector3(v, name)
    if not a.any():
        raise InputError(f"{name} must be a nonzero 3-vector, got {a.tolist()}")
    return a


def _matrix3(M: ArrayLike, name: str, what: str) -> tuple[Array, list]:
    """``M`` as a new float64 ``(3, 3)`` array and as nested lists, finite."""
    A = real_array(M, name, f"a {what}")
    if A.shape != (3, 3):
        raise InputError(f"{name} must be a {what} (shape (3, 3)), got shape {A.shape}")
    q = A.tolist()
    flat = q[0] + q[1] + q[2]
    if not all(map(math.isfinite, flat)):
        raise InputError(f"{name} must have finite entries, got {q}")
    return A, q


def _cholesky_ok(q: list) -> bool:
    """Whether the Cholesky factorisation of the symmetric ``q`` (nested lists) succeeds.

    The lower Cholesky algorithm of ``np.linalg.cholesky`` (LAPACK ``potrf``)
    written out for 3x3 in floats: every pivot must be > 0 (NaN fails).
    """
    d1 = q[0][0]
    if not d1 > 0:
        return False
    l1 = math.sqrt(d1)
    l21, l31 = q[1][0] / l1, q[2][0] / l1
    d2 = q[1][1] - l21 * l21
    if not d2 > 0:
        return False
    l32 = (q[2][1] - l31 * l21) / math.sqrt(d2)
    return q[2][2] - (l31 * l31 + l32 * l32) > 0


def inertia(J: ArrayLike | None, name: str = "J") -> Array:
    """A symmetric positive-definite 3x3 matrix (an inertia), symmetrised.

    Parameters
    ----------
    J : array_like, shape=[3, 3]
        Finite; ``max |J - J^T| <= 1e-12 max |J|`` (:data:`SYMMETRY_RTOL`), and
        positive definite (its Cholesky factorisation succeeds).
    name : str

    Returns
    -------
    ndarray, shape=[3, 3]
        A new array ``(J + J^T) / 2``.
    """
    if J is None:
        raise InputError(f"{name} (the 3x3 symmetric positive-definite inertia) is required")
    A, q = _matrix3(J, name, "real 3x3 matrix")
    asym = max(abs(q[0][1] - q[1][0]), abs(q[0][2] - q[2][0]), abs(q[1][2] - q[2][1]))
    if asym:
        scale = max(1e-300, max(map(abs, q[0] + q[1] + q[2])))
        if asym > SYMMETRY_RTOL * scale:
            raise InputError(
                f"{name} must be symmetric, got max |J - J^T| = {asym:.3g} "
                f"(tolerance {SYMMETRY_RTOL:g} max |J|): {q}"
            )
        with np.errstate(over="ignore"):
            S = 0.5 * (A + A.T)
        # entries near DBL_MAX: the midpoint without forming the sum
        A = S if np.isfinite(S).all() else A + 0.5 * (A.T - A)
        q = A.tolist()
    if not _cholesky_ok(q):
        raise InputError(
            f"{name} must be positive definite, got eigenvalues {np.linalg.eigvalsh(A).tolist()}"
        )
    return A


def inverse_inertia(Jinv: ArrayLike, J: Array, name: str = "Jinv") -> Array:
    """A given inverse of the validated ``J``: ``max |J Jinv - I| <= 1e-9``.

    Parameters
    ----------
    Jinv : array_like, shape=[3, 3]
    J : ndarray, shape=[3, 3]
        The output of :func:`inertia`.

    Returns
    -------
    ndarray, shape=[3, 3]
    """
    A, _ = _matrix3(Jinv, name, "real 3x3 matrix")
    err = float(np.abs(J @ A - _I3).max())
    if not err <= INVERSE_TOL:
        raise InputError(
            f"{name} must be the inverse of J (max |J Jinv - I| <= {INVERSE_TOL:g}), got "
            f"max |J Jinv - I| = {err:.3g}; omit {name} to have it computed"
        )
    return A


def _rotation_error_one(A: Array, tol: float) -> bool:
    """Whether one ``(3, 3)`` matrix passes both rotation bounds, in floats (NaN fails)."""
    (a, b, c), (e, f, g), (h, i, j) = A.tolist()
    o = math.sqrt(
        (a * a + e * e + h * h - 1.0) ** 2 + (b * b + f * f + i * i - 1.0) ** 2
        + (c * c + g * g + j * j - 1.0) ** 2
        + 2.0 * ((a * b + e * f + h * i) ** 2 + (a * c + e * g + h * j) ** 2
                 + (b * c + f * g + i * j) ** 2)
    )
    d = a * (f * j - g * i) - b * (e * j - g * h) + c * (e * i - f * h)
    return o <= tol and abs(d - 1.0) <= tol


def rotation(R: ArrayLike, name: str = "R", tol: float = ROTATION_TOL) -> Array:
    """Check that ``R`` is a (stack of) rotation matrices and return it as float64.

    Parameters
    ----------
    R : array_like, shape=[..., 3, 3]
    name : str
        Name used in error messages.
    tol : float
        Bound on ``||R^T R - I||_F`` and on ``|det R - 1|``.

    Returns
    -------
    ndarray, shape=[..., 3, 3]

    Raises
    ------
    ValueError
        If the shape is not ``(..., 3, 3)`` (the message gives the shape), an
        entry is not finite, or some matrix is not a rotation (the message
        gives ``||R^T R - I||_F`` and ``det`` of the worst one, and its index).
    """
    if type(R) is np.ndarray and R.dtype == np.float64:  # the common case: no copy
        A = R
    else:
        A = real_array(R, name, "a real array of shape (..., 3, 3)")
    if A.ndim < 2 or A.shape[-2:] != (3, 3):
        raise InputError(f"{name} must have shape (..., 3, 3); got shape {A.shape}")
    if A.shape == (3, 3) and _rotation_error_one(A, tol):
        return A
    finite = np.isfinite(A)
    if not np.all(finite):
        bad = int(np.count_nonzero(~finite))
        entries = "entry" if bad == 1 else "entries"
        raise InputError(f"{name} has {bad} non-finite {entries} (NaN or inf)")
    if A.size == 0:
        return A
    orth = np.linalg.norm(np.einsum("...ji,...jk->...ik", A, A) - _I3, axis=(-2, -1))
    det = np.einsum("...i,...i->...", A[..., 0, :], np.cross(A[..., 1, :], A[..., 2, :]))
    err = np.maximum(orth, np.abs(det - 1.0))
    if np.all(err <= tol):
        return A
    flat = int(np.argmax(err))
    idx = np.unravel_index(flat, err.shape) if err.ndim else ()
    o, d = float(np.ravel(orth)[flat]), float(np.ravel(det)[flat])
    where = f"{name}[{', '.join(map(str, idx))}]" if idx else name
    nbad = int(np.count_nonzero(err > tol))
    count = f" ({nbad} of {err.size} matrices fail)" if err.ndim else ""
    what = " (a reflection, not a rotation)" if d < 0 else ""
    raise InputError(
        f"{where} is not a rotation matrix{count}: ||R^T R - I||_F = {o:.3e}, "
        f"det = {d:.12g}{what}; both must be within tol = {tol:g} of 0 and 1"
    )


_FORMS = ("a 3x3 rotation matrix, a rotation vector (3,), a sasaki.Quaternion or a "
          "scipy.spatial.transform.Rotation")
_STACKS = ("rotation matrices (N, 3, 3), rotation vectors (N, 3), a list of single rotations, "
           "a sasaki.Quaternion holding (N, 4) or a stacked scipy Rotation")


def _bare_quaternion(name: str, shape: tuple) -> ValueError:
    return ValueError(
        f"{name} has shape {shape}: quaternions whose component order is not stated (both "
        f"scalar first and scalar last are common); pass sasaki.Quaternion(q, order='wxyz') "
        f"(scalar first) or sasaki.Quaternion(q, order='xyzw') (scalar last, scipy's), or a "
        f"scipy Rotation"
    )


def _scipy_rotation(value: Any) -> bool:
    """Whether ``value`` is a ``scipy.spatial.transform.Rotation`` (scipy is not imported:
    a caller holding one has imported it)."""
    mod = sys.modules.get("scipy.spatial.transform")
    return mod is not None and isinstance(value, mod.Rotation)


def _quaternion_matrices(Q: Any, name: str, stacked: bool) -> Array:
    """``(N, 3, 3)`` matrices of a :class:`sasaki.so3.Quaternion` (``q`` of shape (4,) as N = 1),
    each ``q`` finite and of norm within :data:`QUATERNION_NORM_TOL` of 1, then normalised."""
    q = np.atleast_2d(Q.wxyz())
    norm = np.sqrt(np.einsum("ij,ij->i", q, q))
    bad = ~(np.abs(norm - 1.0) <= QUATERNION_NORM_TOL)  # NaN fails
    if bad.any():
        i = int(np.argmax(bad))
        where = f"{name}[{i}]" if stacked else name
        given = Q.q[i] if stacked else Q.q
        raise InputError(
            f"{where} must be a unit quaternion (| |q| - 1 | <= {QUATERNION_NORM_TOL:g}), got "
            f"q = {given.tolist()} ({Q.order}), |q| = {float(norm[i])!r}"
        )
    return so3.quaternion_matrix(q / norm[:, None])


def rotation_like(value: RotationLike, name: str = "R", *, tol: float = ROTATION_TOL) -> Array:
    """One rotation in any of the accepted forms, as a new ``(3, 3)`` float64 matrix.

    Parameters
    ----------
    value : one of
        * array_like, shape=[3, 3]: a rotation matrix, checked by :func:`rotation`
          (a float64 ndarray takes this path first: it costs what :func:`rotation` does);
        * array_like, shape=[3]: a rotation vector ``r`` (rad), ``R = exp(hat(r))``
          (:func:`sasaki.so3.exp`; any angle, ``|r|`` near ``pi`` included);
        * :class:`sasaki.so3.Quaternion` holding one ``q`` (shape [4]) with its order
          stated; ``| |q| - 1 | <= 1e-6`` (:data:`QUATERNION_NORM_TOL`), then normalised;
        * a single ``scipy.spatial.transform.Rotation``.

        A bare length-4 array is refused: its order (``wxyz`` or ``xyzw``) is unknown.
    name : str
        How the value is called in error messages (``"R0"``).
    tol : float
        Passed to :func:`rotation` for matrices.

    Returns
    -------
    ndarray, shape=[3, 3]
    """
    if type(value) is np.ndarray and value.shape == (3, 3):  # the common case, first
        return rotation(value, name, tol).copy()
    if isinstance(value, so3.Quaternion):
        if value.q.ndim != 1:
            raise InputError(f"{name} must be a single rotation, got a Quaternion holding "
                             f"{len(value.q)} quaternions (q of shape {value.q.shape})")
        return _quaternion_matrices(value, name, stacked=False)[0]
    if _scipy_rotation(value):
        if not value.single:
            raise InputError(f"{name} must be a single rotation, got a stacked scipy Rotation "
                             f"of {len(value)} rotations")
        return rotation(value.as_matrix(), name, tol).copy()
    A = real_array(value, name, _FORMS)
    if A.shape == (3, 3):
        return rotation(A, name, tol)
    if A.shape == (3,):
        return so3.exp(vector3(A, name))
    if A.shape == (4,):
        raise _bare_quaternion(name, A.shape)
    got = f"got {value!r}" if A.ndim == 0 else f"got shape {A.shape}"
    raise InputError(f"{name} must be {_FORMS} (one rotation), {got}")


def vector(v: ArrayLike, size: int, name: str) -> Array:
    """``v`` as a new finite float64 array, ``shape=[size]`` (a twist of a group;
    :func:`vector3` for ``size = 3``)."""
    if size == 3:
        return vector3(v, name)
    a = real_array(v, name, f"a real {size}-vector")
    if a.shape != (size,):
        raise InputError(f"{name} must be a real {size}-vector (shape ({size},)), got shape "
                         f"{a.shape}")
    if not np.isfinite(a).all():
        raise InputError(f"{name} must be a finite {size}-vector, got {a.tolist()}")
    return a


def spd(M: ArrayLike | None, size: int, name: str = "metric") -> Array:
    """A symmetric positive-definite ``size x size`` matrix (a left-invariant metric),
    symmetrised: :func:`inertia`'s checks in any size.

    Parameters
    ----------
    M : array_like, shape=[size, size]
        Finite; ``max |M - M^T| <= 1e-12 max |M|`` (:data:`SYMMETRY_RTOL`), and
        positive definite (its Cholesky factorisation succeeds).
    size : int
    name : str

    Returns
    -------
    ndarray, shape=[size, size]
        A new array ``(M + M^T) / 2``.
    """
    what = f"{size}x{size} symmetric positive-definite matrix"
    if M is None:
        raise InputError(f"{name} (the {what}) is required")
    # a float64 array accepted before passes again with the same result (its bytes decide:
    # a solve and its bound system check the same metric); a copy, as on the first call
    key = (size, M.tobytes()) if (type(M) is np.ndarray and M.dtype == np.float64
                                  and M.shape == (size, size)) else None
    if key in _SPD_ACCEPTED:
        return _SPD_ACCEPTED[key].copy()
    A = real_array(M, name, f"a real {size}x{size} matrix")
    if A.shape != (size, size):
        raise InputError(f"{name} must be a {what} (shape ({size}, {size})), got shape "
                         f"{A.shape}")
    if not np.isfinite(A).all():
        raise InputError(f"{name} must have finite entries, got {A.tolist()}")
    asym = float(np.abs(A - A.T).max())
    if asym > SYMMETRY_RTOL * max(1e-300, float(np.abs(A).max())):
        raise InputError(f"{name} must be symmetric, got max |M - M^T| = {asym:.3g} "
                         f"(tolerance {SYMMETRY_RTOL:g} max |M|)")
    A = A + 0.5 * (A.T - A)
    try:
        np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        raise InputError(f"{name} must be positive definite, got eigenvalues "
                         f"{np.linalg.eigvalsh(A).tolist()}") from None
    if key is not None:
        if len(_SPD_ACCEPTED) >= 16:
            _SPD_ACCEPTED.clear()
        _SPD_ACCEPTED[key] = A.copy()
    return A


_SPD_ACCEPTED: dict = {}  # spd's symmetrised results by the bytes of the inputs it accepted


#: the rotation block and translation of each group's homogeneous matrices
_POSE_SIZES = {"SE3": 3, "SE2": 2}


def _planar_rotation(value: Any, name: str, tol: float) -> Array:
    """SE(2)'s rotation: an angle (rad) or a 2x2 rotation matrix, as ``(2, 2)``."""
    A = real_array(value, name, "an angle (rad) or a 2x2 rotation matrix")
    if A.shape == ():
        a = finite_scalar(float(A), name)
        return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    if A.shape != (2, 2):
        raise InputError(f"{name} must be an angle (rad) or a 2x2 rotation matrix, got shape "
                         f"{A.shape}")
    block = np.eye(3)
    block[:2, :2] = A
    rotation(block, name, tol)  # orthonormal with det 1, or one line naming it
    return A


def _pose_pair(value: Any, group: str, name: str, tol: float) -> Array:
    """The homogeneous matrix of a pair ``(rotation, translation)``."""
    k = _POSE_SIZES[group]
    rot, trans = value
    R = (rotation_like(rot, f"{name}[0] (the rotation)", tol=tol) if k == 3
         else _planar_rotation(rot, f"{name}[0] (the rotation)", tol))
    p = vector(trans, k, f"{name}[1] (the translation, m)")
    g = np.eye(k + 1)
    g[:k, :k], g[:k, k] = R, p
    return g


def pose_like(value: Any, group: str = "SE3", name: str = "g", *,
              tol: float = ROTATION_TOL) -> Array:
    """One pose of SE(3) or SE(2), as a new homogeneous float64 matrix.

    Parameters
    ----------
    value : one of
        * array_like, shape=[4, 4] (SE(2): [3, 3]): ``[[R, p], [0, 1]]``, its last
          row ``[0, .., 0, 1]`` and ``R`` a rotation, both within ``tol``
          (:func:`rotation`);
        * a pair ``(rotation, translation)`` (a tuple or list of two): on SE(3) the
          rotation in any form of :func:`rotation_like` (a matrix, a rotation
          vector, a :class:`sasaki.Quaternion`, a scipy ``Rotation``), on SE(2) an
          angle (rad) or a 2x2 rotation; the translation ``(3,)`` (``(2,)``), m.
    group : {"SE3", "SE2"}
    name : str
        How the value is called in error messages (``"R0"``).
    tol : float
        The rotation block's tolerance (default :data:`sasaki.defaults.ROTATION_TOL`),
        also of the last row.

    Returns
    -------
    ndarray, shape=[4, 4] or [3, 3]
        The last row exactly ``[0, .., 0, 1]``.
    """
    k = _POSE_SIZES[group]
    if isinstance(value, (tuple, list)) and len(value) == 2:
        return _pose_pair(value, group, name, tol)
    if k == 3 and type(value) is np.ndarray and value.dtype == np.float64 \
            and value.shape == (4, 4):  # the common case in floats; any doubt: the checks below
        q = value.tolist()
        if q[3] == [0.0, 0.0, 0.0, 1.0] and all(map(math.isfinite, q[0] + q[1] + q[2])) \
                and _rotation_error_one(value[:3, :3], tol):
            A = value.copy()
            A[3] = (0.0, 0.0, 0.0, 1.0)
            return A
    shape = f"({k + 1}, {k + 1})"
    A = real_array(value, name, f"a {shape} homogeneous matrix or a pair (rotation, "
                   "translation)")
    if A.shape != (k + 1, k + 1):
        raise InputError(f"{name} must be a {shape} homogeneous matrix [[R, p], [0, 1]] or a "
                         f"pair (rotation, translation) on {group}, got shape {A.shape}")
    if not np.isfinite(A).all():
        raise InputError(f"{name} must have finite entries, got {A.tolist()}")
    last = np.zeros(k + 1)
    last[k] = 1.0
    if not np.abs(A[k] - last).max() <= tol:
        raise InputError(f"{name} is not a homogeneous matrix: its last row is "
                         f"{A[k].tolist()}, not {last.tolist()} (within {tol:g}); pass "
                         "[[R, p], [0, 1]] or a pair (rotation, translation)")
    if k == 3:
        rotation(A[:3, :3], f"{name}[:3, :3] (the rotation block)", tol)
    else:
        _planar_rotation(A[:2, :2], f"{name}[:2, :2] (the rotation block)", tol)
    A[k] = last
    return A


def _is_object_form(v: Any) -> bool:
    return isinstance(v, so3.Quaternion) or _scipy_rotation(v)


def rotations_like(value: RotationLike, name: str = "R", *, tol: float = ROTATION_TOL) -> Array:
    """A stack of rotations (waypoints) in any of the accepted forms, as ``(N, 3, 3)``.

    Parameters
    ----------
    value : one of
        * array_like, shape=[N, 3, 3]: rotation matrices;
        * array_like, shape=[N, 3]: rotation vectors (rad) (a ``(3, 3)`` array is
          three rotation vectors here, not one matrix);
        * a list or tuple of single rotations in any mix of the forms of
          :func:`rotation_like`;
        * a :class:`sasaki.so3.Quaternion` holding ``q`` of shape [N, 4];
        * a stacked (1-D) ``scipy.spatial.transform.Rotation``.

        ``N >= 1``.  Bare ``(N, 4)`` arrays are refused (the order is unknown).
    name : str
        How the stack is called; an error names the bad waypoint as ``name[i]``.
    tol : float
        Passed to :func:`rotation` for matrices.

    Returns
    -------
    ndarray, shape=[N, 3, 3]
        A new array.
    """
    if isinstance(value, so3.Quaternion):
        if value.q.ndim != 2:
            raise InputError(f"{name} must be a stack of rotations, got a Quaternion holding one "
                             f"q; pass Quaternion(q) with q of shape (N, 4), or a list")
        return _quaternion_matrices(value, name, stacked=True)
    if _scipy_rotation(value):
        if value.single:
            raise InputError(f"{name} must be a stack of rotations, got a single scipy Rotation; "
                             f"pass a stacked one (Rotation.concatenate) or a list")
        value = value.as_matrix()
        if value.ndim != 3:
            raise InputError(f"{name} must be a 1-D stack of rotations, got a scipy Rotation "
                             f"of shape {value.shape[:-2]}")
    elif isinstance(value, (list, tuple)) and any(map(_is_object_form, value)):
        return _stack_each(value, name, tol)
    try:
        A = real_array(value, name, _STACKS)
    except ValueError:
        if isinstance(value, (list, tuple)) and _nonreal(value) is None:
            return _stack_each(value, name, tol)  # ragged: a mix of vectors and matrices
        raise
    if A.size == 0:
        raise InputError(f"{name} must hold at least one rotation, got none (shape {A.shape})")
    if A.ndim in (2, 3) and A.shape[1:] in ((3,), (3, 3)):
        bad = ~np.isfinite(A.reshape(len(A), -1)).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{name}[{i}] must be finite, got {A[i].tolist()}")
        return rotation(A, name, tol) if A.ndim == 3 else so3.exp(A)
    if A.ndim == 2 and A.shape[1] == 4:
        raise _bare_quaternion(name, A.shape)
    got = f"got {value!r}" if A.ndim == 0 else f"got shape {A.shape}"
    raise InputError(f"{name} must be {_STACKS}, {got}")


def _stack_each(value: list | tuple, name: str, tol: float) -> Array:
    return np.stack([rotation_like(v, f"{name}[{i}]", tol=tol) for i, v in enumerate(value)])


def state(
    y: ArrayLike, n: int, rotations: Iterable[tuple[str, int]], name: str = "y0",
    tol: float = STATE_ROTATION_TOL,
) -> Array:
    """A finite state vector whose rotation fields are rotations.

    Parameters
    ----------
    y : array_like, shape=[n]
        In the layout of :mod:`sasaki.layouts` (each ``R`` as 9 row-major entries).
    n : int
        The state size.
    rotations : iterable of (field name, offset)
        Where the rotation fields start.
    name : str
    tol : float
        Passed to :func:`rotation` (loose enough for states read back from files).

    Returns
    -------
    ndarray, shape=[n]
        A new C-contiguous float64 array.
    """
    a = real_array(y, name, f"a real vector of shape ({n},)")
    if a.shape != (n,):
        raise InputError(f"{name} must be a real vector of shape ({n},), got shape {a.shape}")
    if not np.isfinite(a).all():
        bad = np.flatnonzero(~np.isfinite(a)).tolist()
        raise InputError(f"{name} must be finite, got non-finite entries at indices {bad}")
    for field, off in rotations:
        rotation(a[off : off + 9].reshape(3, 3), name=f"{name}[{field}]", tol=tol)
    return a


def plain_numbers(v: Any, name: str, expected: str = "a real number") -> Any:
    """Check that ``v`` is an ``int``/``float`` or nested lists of them, and return it.

    For data read from files (TOML, JSON), where ``true`` or ``"1.5"`` is a
    typo: ``float()`` would accept both.  ``expected`` describes ``v`` itself
    in the message (``"a real 3-vector"``); a bad entry of a list is named by
    its index, ``name[i][k]``.
    """
    if isinstance(v, np.ndarray) and v.dtype.kind in "iuf":
        return v
    if isinstance(v, (list, tuple, np.ndarray)):
        for i, x in enumerate(v):
            plain_numbers(x, f"{name}[{i}]")
        return v
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be {expected}, got {v!r}")
    return v
