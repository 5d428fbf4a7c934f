"""so(3) with the left-invariant metric of an inertia J, symbolically.

Conventions (hat map, left trivialisation, metric) are those of
:mod:`sasaki.layouts`.  Vectors are ``sympy.Matrix`` columns of length 3.

The connection and curvature implement the displays of the paper's section
"Rigid Body Actuation":

* ``nabla(xi, eta) = 1/2 (xi x eta - J^{-1}(J xi x eta + J eta x xi))``
* ``curvature(xi, eta, sigma) = nabla_xi nabla_eta sigma - nabla_eta nabla_xi sigma
  - nabla_{xi x eta} sigma``

With ``J = I`` they reduce to ``1/2 xi x eta`` and ``-1/4 (xi x eta) x sigma``
(the paper's bi-invariant identities), which the tests check.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = [
    "Inertia",
    "cross",
    "hat",
    "vee",
    "vec",
    "symbolic_inertia",
    "identity_inertia",
    "rational_inertia",
]


def vec(name: str) -> sp.Matrix:
    """A column 3-vector of real symbols ``name_0, name_1, name_2``."""
    return sp.Matrix(sp.symbols(f"{name}_0:3", real=True))


def cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    """Cross product of two column 3-vectors (no simplification)."""
    return sp.Matrix(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )


def hat(x: sp.Matrix) -> sp.Matrix:
    """The hat isomorphism R^3 -> so(3) of :mod:`sasaki.layouts`."""
    return sp.Matrix([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]])


def vee(X: sp.Matrix) -> sp.Matrix:
    """Inverse of :func:`hat` (reads the skew part's lower-left entries)."""
    return sp.Matrix([X[2, 1], X[0, 2], X[1, 0]])


@dataclass(frozen=True)
class Inertia:
    """A left-invariant metric on SO(3), given by ``J`` and ``Jinv``.

    ``J`` and ``Jinv`` are kept as separate matrices so that expressions stay
    polynomial in their entries: generated code receives both, and symbolic
    identities that need ``J Jinv = I`` are checked after substituting a
    concrete (rational) inertia, see :meth:`substitute`.
    """

    J: sp.Matrix
    Jinv: sp.Matrix

    @property
    def dim(self) -> int:
        """The dimension of so(3), 3 (the :class:`~sasaki.derive.jets.JetGeometry` seam)."""
        return 3

    def bracket(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The bracket of so(3) in the hat basis, ``[xi, eta] = xi x eta``."""
        return cross(xi, eta)

    @property
    def is_identity(self) -> bool:
        return self.J == sp.eye(3) and self.Jinv == sp.eye(3)

    @property
    def is_numeric(self) -> bool:
        """True for a concrete (rational) inertia, including ``J = I``."""
        return not (self.J.free_symbols or self.Jinv.free_symbols)

    def inner(self, a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
        """``<a, b>_J = a^T J b``."""
        return (a.T * self.J * b)[0, 0]

    def nabla(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """Levi-Civita connection on the algebra, ``nabla^{so(3)}_xi eta``."""
        if self.is_identity:
            # Bi-invariant case kept exact and short: 1/2 xi x eta.
            return cross(xi, eta) / 2
        J = self.J
        return (cross(xi, eta) - self.Jinv * (cross(J * xi, eta) + cross(J * eta, xi))) / 2

    def curvature(self, xi: sp.Matrix, eta: sp.Matrix, sigma: sp.Matrix) -> sp.Matrix:
        """``R(xi, eta) sigma`` for left-invariant fields (paper's display)."""
        n = self.nabla
        return n(xi, n(eta, sigma)) - n(eta, n(xi, sigma)) - n(cross(xi, eta), sigma)

    def nabla_curvature(self, x: sp.Matrix, a: sp.Matrix, b: sp.Matrix, c: sp.Matrix) -> sp.Matrix:
        """``(nabla_x R)(a, b) c`` for left-invariant fields x, a, b, c.

        The covariant derivative of the (1,3) tensor R, by the Leibniz rule:
        ``nabla_x(R(a,b)c) - R(nabla_x a, b)c - R(a, nabla_x b)c - R(a,b)nabla_x c``.
        """
        n, Rm = self.nabla, self.curvature
        return n(x, Rm(a, b, c)) - Rm(n(x, a), b, c) - Rm(a, n(x, b), c) - Rm(a, b, n(x, c))

    def substitute(self, J_value: sp.Matrix) -> dict[sp.Symbol, sp.Expr]:
        """Substitution dict sending the symbolic J, Jinv to ``J_value`` and its inverse."""
        J_value = sp.Matrix(J_value)
        Jinv_value = J_value.inv()
        sub: dict[sp.Symbol, sp.Expr] = {}
        for M, V in ((self.J, J_value), (self.Jinv, Jinv_value)):
            for i in range(3):
                for j in range(3):
                    if isinstance(M[i, j], sp.Symbol):
                        sub[M[i, j]] = V[i, j]
        return sub


def _symmetric(name: str) -> sp.Matrix:
    s = {
        (i, j): sp.Symbol(f"{name}_{min(i, j)}{max(i, j)}", real=True)
        for i in range(3)
        for j in range(3)
    }
    return sp.Matrix(3, 3, lambda i, j: s[(i, j)])


def symbolic_inertia() -> Inertia:
    """A general symmetric inertia: symbols ``J_ij`` and ``Jinv_ij`` (i <= j)."""
    return Inertia(_symmetric("J"), _symmetric("Jinv"))


def rational_inertia(J: sp.Matrix) -> Inertia:
    """A concrete inertia with exact rational entries; ``Jinv`` is its exact inverse."""
    J = sp.Matrix(J).applyfunc(sp.nsimplify)
    if J != J.T or not all(J[:k, :k].det() > 0 for k in (1, 2, 3)):  # Sylvester
        raise ValueError(f"inertia must be symmetric positive definite, got {J.tolist()}")
    return Inertia(J, J.inv())


def identity_inertia() -> Inertia:
    """The bi-invariant metric, ``J = I``."""
    return Inertia(sp.eye(3), sp.eye(3))
