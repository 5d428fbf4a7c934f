"""The Levi-Civita connection and curvature of a left-invariant metric, on the algebra.

For left-invariant fields ``xi, eta`` on a group with algebra ``g`` and the
metric ``I`` (:class:`~sasaki.derive.lie.metric.Metric`), with the metric
adjoint ``ad*_xi = I^-1 ad_xi^T I`` (``<ad*_xi eta, zeta> = <eta, [xi, zeta]>``):

* ``nabla_xi eta = 1/2 ([xi, eta] - ad*_xi eta - ad*_eta xi)``
  ``= 1/2 ([xi, eta] - I^-1 (ad_xi^T I eta + ad_eta^T I xi))``;
* ``R(X, Y) Z = nabla_X nabla_Y Z - nabla_Y nabla_X Z - nabla_[X,Y] Z``.

On so(3) in the hat basis, ``ad_xi^T I eta = (J eta) x xi``, so ``nabla``
is the display of :mod:`sasaki.derive.so3` (the paper's section "Rigid
Body Actuation") term by term, and ``R`` is its ``curvature``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from sasaki.derive.lie.algebra import LieAlgebra
from sasaki.derive.lie.metric import Metric
from sasaki.errors import InputError

__all__ = ["LeftInvariant"]


@dataclass(frozen=True)
class LeftInvariant:
    """A Lie algebra with a left-invariant metric: ``<,>``, ``nabla``, ``R``.

    Vectors are ``sympy.Matrix`` columns of length d, body-frame (left
    trivialised) components in the algebra's basis.

    Attributes
    ----------
    algebra : LieAlgebra
    metric : Metric
        Of the same dimension as ``algebra``.
    """

    algebra: LieAlgebra
    metric: Metric

    def __post_init__(self) -> None:
        if self.metric.dim != self.algebra.dim:
            raise InputError(
                f"metric {self.metric.name!r} is {self.metric.dim}x{self.metric.dim} but "
                f"{self.algebra.name} has dimension {self.algebra.dim}; give a "
                f"{self.algebra.dim}x{self.algebra.dim} metric"
            )

    @property
    def dim(self) -> int:
        """The dimension d of the algebra."""
        return self.algebra.dim

    def inner(self, a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
        """``<a, b>_I = a^T I b``."""
        return self.metric.inner(a, b)

    def ad_star(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The metric adjoint ``ad*_xi eta = I^-1 ad_xi^T I eta``."""
        m = self.metric
        return m.Iinv * (self.algebra.ad(xi).T * (m.I * eta))

    def nabla(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The Levi-Civita connection on the algebra, ``nabla_xi eta`` (d-vector)."""
        return (self.algebra.bracket(xi, eta) - self.ad_star(xi, eta) - self.ad_star(eta, xi)) / 2

    def curvature(self, X: sp.Matrix, Y: sp.Matrix, Z: sp.Matrix) -> sp.Matrix:
        """``R(X, Y) Z`` for left-invariant fields (d-vector)."""
        n = self.nabla
        return n(X, n(Y, Z)) - n(Y, n(X, Z)) - n(self.algebra.bracket(X, Y), Z)

    def christoffel(self) -> sp.ImmutableDenseNDimArray:
        """``Gamma[i, j, k]``: coordinate k of ``nabla_{e_i} e_j``, shape (d, d, d)."""
        d = self.dim
        unit = [sp.Matrix([int(a == i) for a in range(d)]) for i in range(d)]
        cols = [[self.nabla(unit[i], unit[j]) for j in range(d)] for i in range(d)]
        return sp.ImmutableDenseNDimArray(
            [[[cols[i][j][k] for k in range(d)] for j in range(d)] for i in range(d)]
        )
