"""A finite-dimensional real Lie algebra in a fixed basis, exactly.

An algebra is its structure constants ``C[i, j, k] = c_ij^k`` in a basis
``e_0 .. e_{d-1}``, ``[e_i, e_j] = sum_k c_ij^k e_k``, and optionally the
basis as matrices (a matrix Lie algebra), from which the constants are
computed by exact linear algebra.  Vectors of the algebra are ``sympy.Matrix``
columns of their coordinates in the basis.

``ad_xi`` is the matrix of ``eta -> [xi, eta]``: ``(ad_xi)[k, j] = sum_i
xi_i c_ij^k``.  For a matrix algebra ``hat(xi) = sum_i xi_i E_i`` and ``vee``
is its inverse; ``Ad_g`` is the matrix of ``xi -> vee(g hat(xi) g^-1)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from sasaki.errors import InputError

__all__ = ["LieAlgebra", "from_matrices", "from_structure_constants"]


def _zero(expr: sp.Expr) -> bool:
    """Exact test ``expr == 0`` for a polynomial or rational expression."""
    return sp.expand(sp.together(expr)) == 0


@dataclass(frozen=True)
class LieAlgebra:
    """A real Lie algebra: structure constants and, optionally, a matrix basis.

    Build one with :func:`from_matrices` or :func:`from_structure_constants`
    (which check antisymmetry and the Jacobi identity), or take a named
    instance from :mod:`sasaki.derive.lie.instances`.

    Attributes
    ----------
    name : str
        A short name used in messages (``"se3"``).
    structure : sympy.ImmutableDenseNDimArray, shape (d, d, d)
        ``structure[i, j, k] = c_ij^k``, ``[e_i, e_j] = sum_k c_ij^k e_k``.
    labels : tuple of str, length d
        The coordinate names, in basis order (``("omega_0", ..., "v_2")``).
    basis : tuple of sympy.ImmutableMatrix (n, n), length d, or None
        The basis as matrices, when the algebra is a matrix Lie algebra.
    """

    name: str
    structure: sp.ImmutableDenseNDimArray
    labels: tuple[str, ...]
    basis: tuple[sp.ImmutableMatrix, ...] | None = None

    @property
    def dim(self) -> int:
        """The dimension d of the algebra."""
        return len(self.labels)

    def vector(self, name: str) -> sp.Matrix:
        """A column d-vector of real symbols ``name_0 .. name_{d-1}``."""
        return sp.Matrix(sp.symbols(f"{name}_0:{self.dim}", real=True))

    def ad(self, xi: sp.Matrix) -> sp.Matrix:
        """The (d, d) matrix of ``ad_xi = [xi, .]``."""
        d, C = self.dim, self.structure
        return sp.Matrix(d, d, lambda k, j: sum(xi[i] * C[i, j, k] for i in range(d)))

    def bracket(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The Lie bracket ``[xi, eta]`` (a column d-vector)."""
        return self.ad(xi) * eta

    def hat(self, xi: sp.Matrix) -> sp.Matrix:
        """The matrix ``sum_i xi_i E_i`` of a vector (matrix algebras only)."""
        basis = self._matrices()
        out = sp.zeros(*basis[0].shape)
        for x, E in zip(xi, basis):
            out += x * E
        return out

    def vee(self, X: sp.Matrix) -> sp.Matrix:
        """The coordinates of a matrix in the basis; inverse of :meth:`hat`.

        Raises
        ------
        InputError
            If ``X`` is not in the span of the basis.
        """
        return _coordinates(self._matrices(), sp.Matrix(X), what=f"matrix for {self.name}")

    def Ad(self, g: sp.Matrix) -> sp.Matrix:
        """The (d, d) matrix of ``Ad_g xi = vee(g hat(xi) g^-1)`` for a group element ``g``."""
        g = sp.Matrix(g)
        ginv = g.inv()
        cols = [self.vee(g * E * ginv) for E in self._matrices()]
        return sp.Matrix.hstack(*cols)

    def _matrices(self) -> tuple[sp.ImmutableMatrix, ...]:
        if self.basis is None:
            raise InputError(
                f"Lie algebra {self.name!r} has no matrix basis; build it with from_matrices"
            )
        return self.basis


def _flatten(matrices: Sequence[sp.Matrix]) -> sp.Matrix:
    """The (n*n, d) matrix whose columns are the basis matrices, row-major."""
    return sp.Matrix.hstack(*[sp.Matrix(E).reshape(len(E), 1) for E in matrices])


def _coordinates(
    basis: Sequence[sp.Matrix], X: sp.Matrix, *, what: str, fix: str = ""
) -> sp.Matrix:
    """Exact coordinates of ``X`` in ``basis`` (independent matrices), or an error."""
    B = _flatten(basis)
    x = sp.Matrix(X).reshape(len(X), 1)
    c = (B.T * B).inv() * (B.T * x)  # B has full column rank: the least-squares map is exact
    if not all(_zero(r) for r in B * c - x):
        raise InputError(f"{what} {X.tolist()} is not in the span of the basis{fix}")
    return c.applyfunc(sp.cancel)


def _check_jacobi(name: str, C: sp.ImmutableDenseNDimArray, d: int) -> None:
    """Antisymmetry ``c_ij^k = -c_ji^k`` and the Jacobi identity, exactly."""
    for i in range(d):
        for j in range(d):
            for k in range(d):
                if not _zero(C[i, j, k] + C[j, i, k]):
                    raise InputError(
                        f"structure constants of {name!r} are not antisymmetric: "
                        f"c_{i}{j}^{k} = {C[i, j, k]}, c_{j}{i}^{k} = {C[j, i, k]}; "
                        "give c_ij^k = -c_ji^k"
                    )
    for i in range(d):
        for j in range(i + 1, d):
            for k in range(j + 1, d):
                for m in range(d):
                    # [[e_i, e_j], e_k] + cyclic, coordinate m
                    s = sum(
                        C[a, b, n] * C[n, c, m]
                        for a, b, c in ((i, j, k), (j, k, i), (k, i, j))
                        for n in range(d)
                    )
                    if not _zero(s):
                        raise InputError(
                            f"structure constants of {name!r} fail the Jacobi identity on "
                            f"(e_{i}, e_{j}, e_{k}) (coordinate {m}: {s}); "
                            "they do not define a Lie algebra"
                        )


def _labels(labels: Sequence[str] | None, d: int, name: str) -> tuple[str, ...]:
    if labels is None:
        return tuple(f"e_{i}" for i in range(d))
    labels = tuple(labels)
    if len(labels) != d:
        raise InputError(f"{name!r} has dimension {d} but {len(labels)} labels {labels}")
    return labels


def from_structure_constants(
    C: object, *, name: str = "g", labels: Sequence[str] | None = None
) -> LieAlgebra:
    """An abstract Lie algebra from its structure constants.

    Parameters
    ----------
    C : array_like, shape (d, d, d)
        ``C[i][j][k] = c_ij^k``, ``[e_i, e_j] = sum_k c_ij^k e_k``; exact
        (integers, rationals or symbols).
    name : str, optional
        The name used in messages.
    labels : sequence of str, optional
        The coordinate names (default ``e_0 .. e_{d-1}``).

    Returns
    -------
    LieAlgebra
        Without a matrix basis.

    Raises
    ------
    InputError
        If ``C`` is not (d, d, d), not antisymmetric in ``i, j`` or fails
        the Jacobi identity.
    """
    arr = sp.ImmutableDenseNDimArray(C)
    shape = arr.shape
    if len(shape) != 3 or not shape[0] == shape[1] == shape[2] or shape[0] == 0:
        raise InputError(f"structure constants of {name!r} must have shape (d, d, d), got {shape}")
    d = int(shape[0])
    _check_jacobi(name, arr, d)
    return LieAlgebra(name, arr, _labels(labels, d, name))


def from_matrices(
    basis: Sequence[object], *, name: str = "g", labels: Sequence[str] | None = None
) -> LieAlgebra:
    """A matrix Lie algebra from a basis; its structure constants by exact algebra.

    Parameters
    ----------
    basis : sequence of (n, n) matrices
        Linearly independent square matrices whose span is closed under the
        commutator ``[A, B] = AB - BA``; exact entries.
    name : str, optional
        The name used in messages.
    labels : sequence of str, optional
        The coordinate names (default ``e_0 .. e_{d-1}``).

    Returns
    -------
    LieAlgebra
        ``structure[i, j, k]`` the coordinates of ``[E_i, E_j]`` in the basis.

    Raises
    ------
    InputError
        If the basis is empty, not square of one size, dependent, or its span
        is not closed under the commutator.
    """
    mats = tuple(sp.ImmutableMatrix(E) for E in basis)
    if not mats or any(not E.is_square or E.shape != mats[0].shape for E in mats):
        raise InputError(
            f"basis of {name!r} must be a non-empty list of square matrices of one size, "
            f"got shapes {[E.shape for E in mats]}"
        )
    d = len(mats)
    if _flatten(mats).rank() != d:
        raise InputError(f"basis of {name!r} is linearly dependent; give {d} independent matrices")
    C = [[[sp.S.Zero] * d for _ in range(d)] for _ in range(d)]
    for i in range(d):
        for j in range(i + 1, d):
            comm = mats[i] * mats[j] - mats[j] * mats[i]
            c = _coordinates(
                mats, comm, what=f"commutator [E_{i}, E_{j}] of {name!r}:",
                fix="; the span is not closed under the commutator (add it to the basis)",
            )
            for k in range(d):
                C[i][j][k], C[j][i][k] = c[k], -c[k]
    return LieAlgebra(name, sp.ImmutableDenseNDimArray(C), _labels(labels, d, name), mats)
