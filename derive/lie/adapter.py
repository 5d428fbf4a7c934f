"""A left-invariant metric as the geometry of the jet engine.

:class:`LieJetGeometry` wraps a :class:`~sasaki.derive.lie.LeftInvariant`
(algebra + metric) in the interface :class:`sasaki.derive.jets.JetGeometry`
that :class:`~sasaki.derive.jets.JetSpace`, the variational engine
(:mod:`sasaki.derive.engine`) and the paper's Lagrangians
(:mod:`sasaki.derive.functionals`) ask of SO(3)'s
:class:`~sasaki.derive.so3.Inertia`: the dimension d, the metric matrix
``J = I`` and its inverse, ``<,>``, ``nabla``, the bracket and ``R``.  With
it the same engine derives the Euler-Lagrange equations on SE(3), SE(2) or
any matrix Lie group; on so(3) in the hat basis it reproduces ``Inertia``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from sasaki.derive.lie.connection import LeftInvariant

__all__ = ["LieJetGeometry"]


@dataclass(frozen=True)
class LieJetGeometry:
    """The :class:`~sasaki.derive.jets.JetGeometry` of a left-invariant metric.

    Vectors are ``sympy.Matrix`` columns of length d, body-frame components
    in the algebra's basis (on se(3) the twist ``(omega, v)``).

    Attributes
    ----------
    left : LeftInvariant
        The algebra with its metric.
    """

    left: LeftInvariant

    @property
    def dim(self) -> int:
        """The dimension d of the algebra."""
        return self.left.dim

    @property
    def J(self) -> sp.Matrix:
        """The metric matrix ``I``, shape (d, d) (the engine's name, after SO(3)'s inertia)."""
        return sp.Matrix(self.left.metric.I)

    @property
    def Jinv(self) -> sp.Matrix:
        """The inverse ``I^-1``, shape (d, d)."""
        return sp.Matrix(self.left.metric.Iinv)

    @property
    def is_numeric(self) -> bool:
        """True for a concrete (rational) metric."""
        return self.left.metric.is_numeric

    def inner(self, a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
        """``<a, b>_I = a^T I b``."""
        return self.left.inner(a, b)

    def nabla(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The Levi-Civita connection on the algebra, ``nabla_xi eta`` (d-vector)."""
        return self.left.nabla(xi, eta)

    def bracket(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The Lie bracket ``[xi, eta]`` (d-vector)."""
        return self.left.algebra.bracket(xi, eta)

    def curvature(self, xi: sp.Matrix, eta: sp.Matrix, sigma: sp.Matrix) -> sp.Matrix:
        """``R(xi, eta) sigma`` for left-invariant fields (d-vector)."""
        return self.left.curvature(xi, eta, sigma)

    def ad_star(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The metric adjoint ``ad*_xi eta = I^-1 ad_xi^T I eta`` (d-vector)."""
        return self.left.ad_star(xi, eta)
