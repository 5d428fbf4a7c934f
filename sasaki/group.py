"""The group seam: everything the boundary-value solver does with the configuration group.

The solver (:mod:`sasaki.bvp`: the shooting residual and its Jacobian, the node
updates of Newton, the flat first guess, the continuation paths) touches the
group only through a :class:`Group`: compose, inverse, exp, log, the adjoint,
the right and left Jacobians of exp and their inverses, re-orthonormalisation,
the geodesic between two elements, and the blend of an inertia toward an
isotropic one that the continuation in the inertia follows.  :class:`SO3` is
the first implementation; it delegates to :mod:`sasaki.so3` and
:mod:`sasaki.newton_schulz`, formula for formula, so that every number of a
solve is what those modules compute.

The C kernels have the same seam, ``templates/c/kernels/group_so3.h``
(``GRP_DIM``, ``GRP_NMAT``, ``grp_exp``, ``grp_log``, ``grp_between``,
``grp_rmul_exp``, ``grp_adjoint``, ``grp_jr_inv``, ``grp_jl_inv``,
``grp_reorthonormalise``); :attr:`Group.dim` and :attr:`Group.n_mat` are its
``GRP_DIM`` and ``GRP_NMAT``.  ``docs/architecture.md`` ("A new group") says
how a second group is added.

Conventions: a group element is a matrix of shape :attr:`Group.matrix_shape`,
stored in a state as its :attr:`Group.n_mat` row-major entries at the start
(:meth:`Group.element`); an algebra element is a vector of :attr:`Group.dim`
coordinates (for SO(3) the hat map of :mod:`sasaki.layouts`); velocities are
left-trivialised, ``gdot = g hat(xi)``, and tangent vectors at ``g`` are
``g hat(theta)``.  The Jacobians are those of :mod:`sasaki.so3`:
``d/ds exp(x + s d) = exp(x) hat(J_r(x) d) = hat(J_l(x) d) exp(x)``, so
``d log(g exp(theta)) = J_r^{-1}(log g) theta`` and
``d log(exp(theta) g) = J_l^{-1}(log g) theta`` at ``theta = 0``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sasaki import newton_schulz, so3

__all__ = ["DEFAULT_GROUP", "Group", "SO3"]

Array = NDArray[np.float64]


@runtime_checkable
class Group(Protocol):
    """A matrix Lie group as the solver uses it (the module docstring).

    Vectorised methods take leading axes (``shape=[..., dim]`` for algebra
    vectors, ``shape=[..., *matrix_shape]`` for elements) and broadcast them.
    The methods ending in ``1`` are single-element fast paths: one algebra
    vector in Python floats, agreeing with their vectorised twins to rounding
    (not bit for bit); the solver calls each where it always has, so its
    numbers do not depend on which is faster.
    """

    @property
    def name(self) -> str:
        """The group's name, as the paper writes it (``"SO(3)"``)."""
        ...

    @property
    def dim(self) -> int:
        """The algebra's dimension (the C kernels' ``GRP_DIM``)."""
        ...

    @property
    def matrix_shape(self) -> tuple[int, int]:
        """The shape of an element's matrix."""
        ...

    @property
    def n_mat(self) -> int:
        """The entries of an element's matrix (the C kernels' ``GRP_NMAT``)."""
        ...

    def identity(self) -> Array:
        """The identity element, ``shape=matrix_shape``."""
        ...

    def element(self, y: Array) -> Array:
        """The element stored in the first :attr:`n_mat` entries of a state ``y``."""
        ...

    def compose(self, g: ArrayLike, h: ArrayLike) -> Array:
        """The product ``g h``."""
        ...

    def inverse(self, g: ArrayLike) -> Array:
        """The inverse ``g^{-1}``."""
        ...

    def between(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g^{-1} h``, the element that carries ``g`` to ``h`` on the right."""
        ...

    def exp(self, x: ArrayLike) -> Array:
        """The exponential of algebra vectors ``x``."""
        ...

    def log(self, g: ArrayLike) -> Array:
        """The principal logarithm, ``exp(log(g)) = g``."""
        ...

    def adjoint(self, g: ArrayLike) -> Array:
        """``Ad_g``, ``shape=[..., dim, dim]``: ``g exp(x) g^{-1} = exp(Ad_g x)``."""
        ...

    def right_jacobian(self, x: ArrayLike) -> Array:
        """``J_r(x)``, ``shape=[..., dim, dim]``."""
        ...

    def right_jacobian_inv(self, x: ArrayLike) -> Array:
        """``J_r(x)^{-1}``."""
        ...

    def left_jacobian(self, x: ArrayLike) -> Array:
        """``J_l(x)``."""
        ...

    def left_jacobian_inv(self, x: ArrayLike) -> Array:
        """``J_l(x)^{-1}``."""
        ...

    def exp1(self, x: ArrayLike) -> Array:
        """:meth:`exp` of one algebra vector (fast path)."""
        ...

    def right_jacobian1(self, x: ArrayLike) -> Array:
        """:meth:`right_jacobian` of one algebra vector (fast path)."""
        ...

    def right_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:meth:`right_jacobian_inv` of one algebra vector (fast path)."""
        ...

    def left_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:meth:`left_jacobian_inv` of one algebra vector (fast path)."""
        ...

    def reorthonormalise(self, g: ArrayLike) -> Array:
        """One step from a matrix near the group back toward it (moves ``g`` by
        O(its distance from the group); the identity on tangent vectors)."""
        ...

    def geodesic(self, g: ArrayLike, h: ArrayLike, s: float) -> Array:
        """``g exp(s log(g^{-1} h))``: ``g`` at ``s = 0``, ``h`` at ``s = 1``."""
        ...

    def blend_inertia(self, J: ArrayLike, s: float) -> Array:
        """The inertia at ``s`` of the continuation from an isotropic body
        (``s = 0``) to ``J`` (``s = 1``)."""
        ...


@dataclass(frozen=True)
class SO3:
    """SO(3), rotation matrices ``shape=[3, 3]`` and rotation vectors ``shape=[3]``
    (radians), every operation the one of :mod:`sasaki.so3`.

    Examples
    --------
    >>> import numpy as np
    >>> G = SO3()
    >>> R = G.exp([0.0, 0.0, np.pi / 2])          # a quarter turn about z
    >>> bool(np.allclose(G.log(G.between(R, R @ R)), [0.0, 0.0, np.pi / 2]))
    True
    """

    name: str = "SO(3)"
    dim: int = 3
    matrix_shape: tuple[int, int] = (3, 3)
    n_mat: int = 9

    def identity(self) -> Array:
        """``I``, ``shape=[3, 3]``."""
        return np.eye(3)

    def element(self, y: Array) -> Array:
        """The rotation of a state ``y`` (its first 9 entries, row-major), a view
        ``shape=[3, 3]``."""
        return y[:9].reshape(3, 3)

    def compose(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g @ h``, ``shape=[..., 3, 3]``."""
        return np.asarray(g, dtype=np.float64) @ np.asarray(h, dtype=np.float64)

    def inverse(self, g: ArrayLike) -> Array:
        """``g^T``, ``shape=[..., 3, 3]`` (a view)."""
        return np.swapaxes(np.asarray(g, dtype=np.float64), -1, -2)

    def between(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g^T @ h``, ``shape=[..., 3, 3]``."""
        return self.inverse(g) @ np.asarray(h, dtype=np.float64)

    def exp(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.exp`: ``shape=[..., 3] -> [..., 3, 3]``."""
        return so3.exp(x)

    def log(self, g: ArrayLike) -> Array:
        """:func:`sasaki.so3.log`: ``shape=[..., 3, 3] -> [..., 3]``, angle in ``[0, pi]``."""
        return so3.log(g)

    def adjoint(self, g: ArrayLike) -> Array:
        """``Ad_R = R`` (``hat(R x) = R hat(x) R^T``), a copy ``shape=[..., 3, 3]``."""
        return np.array(g, dtype=np.float64)

    def right_jacobian(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.right_jacobian`."""
        return so3.right_jacobian(x)

    def right_jacobian_inv(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.right_jacobian_inv` (``|x| < 2 pi``)."""
        return so3.right_jacobian_inv(x)

    def left_jacobian(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.left_jacobian`."""
        return so3.left_jacobian(x)

    def left_jacobian_inv(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.left_jacobian_inv` (``|x| < 2 pi``)."""
        return so3.left_jacobian_inv(x)

    def exp1(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.exp1` (one vector ``shape=[3]``, not validated)."""
        return so3.exp1(x)

    def right_jacobian1(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.right_jacobian1` (one vector, not validated)."""
        return so3.right_jacobian1(x)

    def right_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.right_jacobian_inv1` (one vector, not validated)."""
        return so3.right_jacobian_inv1(x)

    def left_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:func:`sasaki.so3.left_jacobian_inv1` (one vector, not validated)."""
        return so3.left_jacobian_inv1(x)

    def reorthonormalise(self, g: ArrayLike) -> Array:
        """:func:`sasaki.newton_schulz.newton_schulz`, ``R (3 I - R^T R) / 2``."""
        return newton_schulz.newton_schulz(np.asarray(g, dtype=np.float64))

    def geodesic(self, g: ArrayLike, h: ArrayLike, s: float) -> Array:
        """``g @ exp(s log(g^T h))``, the bi-invariant geodesic from ``g`` to ``h``."""
        return self.compose(g, self.exp(s * self.log(self.between(g, h))))

    def blend_inertia(self, J: ArrayLike, s: float) -> Array:
        """``(1 - s) tr(J)/3 I + s J``: at ``s = 0`` the isotropic body of the same
        trace, whose free motions are one-axis rotations.

        Parameters
        ----------
        J : array_like, shape=[3, 3]
            Symmetric positive-definite inertia (kg m^2); not checked here.
        s : float
            In ``[0, 1]`` (outside it the blend need not be positive definite).

        Returns
        -------
        ndarray, shape=[3, 3]
        """
        J = np.asarray(J, dtype=np.float64)
        return (1.0 - s) * (np.trace(J) / 3.0) * np.eye(3) + s * J


#: the group of every system and boundary-value problem today
DEFAULT_GROUP: Group = SO3()
