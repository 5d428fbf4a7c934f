"""The named matrix Lie algebras: so(3), se(3) and se(2), with their conventions.

Every instance is built by :func:`~sasaki.derive.lie.algebra.from_matrices`
from its matrix basis, so its structure constants are computed, never typed.
Vectors are body-frame (left-trivialised) velocities: ``hat(xi) = g^-1 gdot``.

so(3)
    ``Omega = (Omega_0, Omega_1, Omega_2)``, ``E_i = hat(e_i)`` with the hat
    map of :mod:`sasaki.layouts` (``hat([x, y, z]) = [[0, -z, y], [z, 0, -x],
    [-y, x, 0]]``, the one :mod:`sasaki.derive.so3` uses), so
    ``[Omega, Sigma] = Omega x Sigma``.
se(3)
    Twists ``xi = (omega, v)``, rotation first: ``hat(xi) = [[hat(omega), v],
    [0, 0]]`` (4 x 4), ``g = [[R, p], [0, 1]]``, ``omega = (R^T Rdot)^vee``
    and ``v = R^T pdot``, both in the body frame.  Then
    ``[(w1, v1), (w2, v2)] = (w1 x w2, w1 x v2 - w2 x v1)``.
se(2)
    ``xi = (omega, v_x, v_y)``: ``hat(xi) = [[0, -omega, v_x], [omega, 0,
    v_y], [0, 0, 0]]`` (3 x 3), ``v = R^T pdot`` in the body frame.  Then
    ``[(w1, v1), (w2, v2)] = (0, w1 J v2 - w2 J v1)`` with ``J = [[0, -1],
    [1, 0]]``.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from sasaki.derive.lie.algebra import LieAlgebra, from_matrices
from sasaki.derive.so3 import hat

__all__ = ["so3", "se3", "se2", "ALGEBRAS", "SO3_LABELS", "SE3_LABELS", "SE2_LABELS"]

SO3_LABELS = ("Omega_0", "Omega_1", "Omega_2")
SE3_LABELS = ("omega_0", "omega_1", "omega_2", "v_0", "v_1", "v_2")
SE2_LABELS = ("omega", "v_x", "v_y")


def _unit(i: int, n: int) -> sp.Matrix:
    return sp.Matrix([int(k == i) for k in range(n)])


def so3() -> LieAlgebra:
    """so(3) in the hat basis of :mod:`sasaki.layouts`, ``[Omega, Sigma] = Omega x Sigma``."""
    return from_matrices([hat(_unit(i, 3)) for i in range(3)], name="so3", labels=SO3_LABELS)


def se3() -> LieAlgebra:
    """se(3) with body twists ``(omega, v)``, rotation first (see the module docstring)."""
    basis = []
    for i in range(3):
        E = sp.zeros(4, 4)
        E[:3, :3] = hat(_unit(i, 3))
        basis.append(E)
    for i in range(3):
        E = sp.zeros(4, 4)
        E[i, 3] = 1
        basis.append(E)
    return from_matrices(basis, name="se3", labels=SE3_LABELS)


def se2() -> LieAlgebra:
    """se(2) with body twists ``(omega, v_x, v_y)`` (see the module docstring)."""
    E0 = sp.Matrix([[0, -1, 0], [1, 0, 0], [0, 0, 0]])
    E1 = sp.Matrix([[0, 0, 1], [0, 0, 0], [0, 0, 0]])
    E2 = sp.Matrix([[0, 0, 0], [0, 0, 1], [0, 0, 0]])
    return from_matrices([E0, E1, E2], name="se2", labels=SE2_LABELS)


#: The algebra of each configuration group of :data:`sasaki.layouts.GROUP_SIZES`.
ALGEBRAS: dict[str, Callable[[], LieAlgebra]] = {"SO3": so3, "SE3": se3, "SE2": se2}
