"""The named left-invariant metrics of se(3) at runtime, in floats.

Twists are ``(omega, v)``, rotation first, body frame (the basis of the
group systems, :mod:`sasaki.layouts`).  These are the float forms of the
exact metrics the derivation uses (``sasaki.derive.lie.metric``; the
runtime never imports the derivation):

* :func:`rigid_body` ``(J, m)``: ``diag(J, m I3)``, the kinetic energy of a
  rigid body in the twists of its centre of mass; with ``offset=c`` the same
  body's kinetic energy in the twists of a reference point at ``c`` from the
  centre of mass (body frame);
* :func:`kirchhoff` ``(J, m, J_a, M_a)``: ``diag(J + J_a, m I3 + M_a)``, a
  body in an ideal fluid with added inertia ``J_a`` and added mass ``M_a``.

Each returns a new ``(6, 6)`` symmetric positive-definite array; bad input is
an :class:`sasaki.errors.InputError` naming the value.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import so3, validation
from .errors import InputError

__all__ = ["rigid_body", "kirchhoff", "added_block"]


def rigid_body(J: ArrayLike, m: float, offset: ArrayLike | None = None) -> np.ndarray:
    """The kinetic-energy metric of a rigid body on se(3).

    Parameters
    ----------
    J : array_like, shape=[3, 3]
        Inertia about the centre of mass, body axes (kg m^2), symmetric positive definite.
    m : float
        Mass (kg), > 0.
    offset : array_like, shape=[3], optional
        ``c``: the reference point whose twists the metric measures sits at ``c``
        from the centre of mass, body frame (m).  ``None``: the centre of mass.

    Returns
    -------
    ndarray, shape=[6, 6]
        ``I = T^T diag(J, m I3) T`` with ``T = [[I3, 0], [hat(c), I3]]``, the map
        from the reference point's twist ``(omega, v)`` to the centre of
        mass's ``(omega, v + c x omega)`` (``T = I6`` without an offset).
    """
    J = validation.inertia(J, "rigid_body: J")
    m = validation.positive(m, "rigid_body: m")
    I_cm = np.zeros((6, 6))
    I_cm[:3, :3], I_cm[3:, 3:] = J, m * np.eye(3)
    if offset is None:
        return I_cm
    c = validation.vector3(offset, "rigid_body: offset")
    T = np.eye(6)
    T[3:, :3] = so3.hat(c)
    I = T.T @ I_cm @ T  # noqa: E741
    return 0.5 * (I + I.T)


def added_block(A: ArrayLike, name: str) -> np.ndarray:
    """An added-mass or added-inertia block: a finite symmetric 3x3 matrix (not
    necessarily definite; the total metric must be), as a new array."""
    a = validation.real_array(A, name, "a real 3x3 matrix")
    if a.shape != (3, 3) or not np.isfinite(a).all():
        raise InputError(f"{name} must be a finite real 3x3 matrix, got {np.asarray(A).tolist()}")
    asym = float(np.abs(a - a.T).max())
    if asym > validation.SYMMETRY_RTOL * max(1e-300, float(np.abs(a).max())):
        raise InputError(f"{name} must be symmetric, got max |A - A^T| = {asym:.3g}")
    return 0.5 * (a + a.T)


def kirchhoff(J: ArrayLike, m: float, J_a: ArrayLike, M_a: ArrayLike) -> np.ndarray:
    """A rigid body in an ideal fluid: ``I = diag(J + J_a, m I3 + M_a)`` on se(3).

    Parameters
    ----------
    J : array_like, shape=[3, 3]
        The body's inertia about its centre of mass (kg m^2), symmetric positive definite.
    m : float
        The body's mass (kg), > 0.
    J_a : array_like, shape=[3, 3]
        The added inertia of the fluid, body axes (kg m^2), symmetric.
    M_a : array_like, shape=[3, 3]
        The added mass, body axes (kg), symmetric, anisotropic in general.

    Returns
    -------
    ndarray, shape=[6, 6]
        Symmetric positive definite (else :class:`~sasaki.errors.InputError`).
    """
    I = rigid_body(J, m)  # noqa: E741
    I[:3, :3] += added_block(J_a, "kirchhoff: J_a")
    I[3:, 3:] += added_block(M_a, "kirchhoff: M_a")
    return validation.spd(I, 6, "kirchhoff: the total metric diag(J + J_a, m I3 + M_a)")
