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

:class:`SE3` and :class:`SE2` are the rigid motions of space and of the plane,
their closed forms those of :mod:`sasaki.se3` and :mod:`sasaki.se2` (twists in
the body frame, rotation first); :class:`MatrixGroup` is any matrix Lie group
given by a basis of its algebra, by ``scipy.linalg.expm`` and ``logm``.  No
system or solver takes them yet: they are the Python half of a new group.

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
from types import ModuleType
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from sasaki import newton_schulz, se2, se3, so3
from sasaki.errors import InputError
from sasaki.layouts import GROUP_OF

__all__ = ["DEFAULT_GROUP", "Group", "MatrixGroup", "SE2", "SE3", "SO3", "group_of",
           "module_group"]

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

    def ad(self, x: ArrayLike) -> Array:
        """``ad_x``, ``shape=[..., dim, dim]``: ``ad_x y = [x, y]``."""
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

    def ad(self, x: ArrayLike) -> Array:
        """``ad_x = hat(x)`` (``[x, y] = x cross y``), ``shape=[..., 3, 3]``."""
        return so3.hat(x)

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


class _Rigid:
    """What :class:`SE3` and :class:`SE2` share: homogeneous matrices
    ``[[R, p], [0, 1]]`` whose closed forms are one module's (``_ops``).

    ``_k`` is the size of the rotation block ``R`` and ``_r`` the number of
    rotation coordinates that lead the twist (SE(3): 3 and 3, SE(2): 2 and 1).
    """

    _ops: ClassVar[ModuleType]
    _k: ClassVar[int]
    _r: ClassVar[int]
    dim: int
    matrix_shape: tuple[int, int]
    n_mat: int

    def _call(self, op: str, *args: ArrayLike) -> Array:
        """The closed form ``op`` of the group's module on ``args``, as float64."""
        return np.asarray(getattr(self._ops, op)(*args), dtype=np.float64)

    def identity(self) -> Array:
        """``I``, ``shape=matrix_shape``."""
        return np.eye(self._k + 1)

    def element(self, y: Array) -> Array:
        """The pose of a state ``y`` (its first :attr:`n_mat` entries, row-major), a view."""
        return y[: self.n_mat].reshape(self.matrix_shape)

    def compose(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g @ h``, ``shape=[..., *matrix_shape]``."""
        return self._call("compose", g, h)

    def inverse(self, g: ArrayLike) -> Array:
        """``[[R^T, -R^T p], [0, 1]]``."""
        return self._call("inverse", g)

    def between(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g^{-1} @ h``."""
        return self.compose(self.inverse(g), h)

    def hat(self, x: ArrayLike) -> Array:
        """The twist's matrix, ``shape=[..., dim] -> [..., *matrix_shape]``."""
        return self._call("hat", x)

    def vee(self, X: ArrayLike) -> Array:
        """Inverse of :meth:`hat`."""
        return self._call("vee", X)

    def ad(self, x: ArrayLike) -> Array:
        """``ad_x``, ``shape=[..., dim, dim]``: ``ad_x y = vee([hat x, hat y])``."""
        return self._call("ad", x)

    def exp(self, x: ArrayLike) -> Array:
        """The closed-form exponential of body twists (rotation first)."""
        return self._call("exp", x)

    def log(self, g: ArrayLike) -> Array:
        """The principal logarithm, rotation angle in ``[0, pi]``."""
        return self._call("log", g)

    def adjoint(self, g: ArrayLike) -> Array:
        """``Ad_g``, ``shape=[..., dim, dim]``."""
        return self._call("adjoint", g)

    def right_jacobian(self, x: ArrayLike) -> Array:
        """``J_r(x)``, ``shape=[..., dim, dim]``."""
        return self._call("right_jacobian", x)

    def right_jacobian_inv(self, x: ArrayLike) -> Array:
        """``J_r(x)^{-1}`` (rotation angle ``< 2 pi``)."""
        return self._call("right_jacobian_inv", x)

    def left_jacobian(self, x: ArrayLike) -> Array:
        """``J_l(x) = J_r(-x)``."""
        return self._call("left_jacobian", x)

    def left_jacobian_inv(self, x: ArrayLike) -> Array:
        """``J_l(x)^{-1}`` (rotation angle ``< 2 pi``)."""
        return self._call("left_jacobian_inv", x)

    def exp1(self, x: ArrayLike) -> Array:
        """:meth:`exp` of one twist (the vectorised formula)."""
        return self.exp(x)

    def right_jacobian1(self, x: ArrayLike) -> Array:
        """:meth:`right_jacobian` of one twist (the vectorised formula)."""
        return self.right_jacobian(x)

    def right_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:meth:`right_jacobian_inv` of one twist (the vectorised formula)."""
        return self.right_jacobian_inv(x)

    def left_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:meth:`left_jacobian_inv` of one twist (the vectorised formula)."""
        return self.left_jacobian_inv(x)

    def reorthonormalise(self, g: ArrayLike) -> Array:
        """The rotation block by :func:`sasaki.newton_schulz.newton_schulz`
        (SE(2)'s 2x2 block inside ``diag(R, 1)``, which the step keeps block
        diagonal), the translation kept and the bottom row reset to ``[0, 1]``.

        Parameters
        ----------
        g : array_like, shape=[..., *matrix_shape]

        Returns
        -------
        ndarray, shape=[..., *matrix_shape]
            A new array.
        """
        g = np.array(g, dtype=np.float64)
        k = self._k
        block = np.zeros(g.shape[:-2] + (3, 3))
        block[..., :k, :k] = g[..., :k, :k]
        block[..., k:, k:] = np.eye(3 - k)
        g[..., :k, :k] = newton_schulz.newton_schulz(block)[..., :k, :k]
        g[..., k, :] = 0.0
        g[..., k, k] = 1.0
        return g

    def geodesic(self, g: ArrayLike, h: ArrayLike, s: float) -> Array:
        """``g @ exp(s log(g^{-1} h))``, the one-parameter subgroup (a screw motion)
        from ``g`` to ``h``."""
        return self.compose(g, self.exp(s * self.log(self.between(g, h))))

    def blend_inertia(self, J: ArrayLike, s: float) -> Array:
        """``(1 - s) I_0 + s J``, with ``I_0 = diag(tr(J_rr)/r I_r, tr(J_tt)/t I_t)``
        the rotation block ``J_rr`` and the translation block ``J_tt`` each made
        isotropic of the same trace, their coupling dropped.

        Parameters
        ----------
        J : array_like, shape=[dim, dim]
            Symmetric positive-definite metric on the twists (rotation first:
            kg m^2, kg m, kg); its positivity is not checked here.
        s : float
            In ``[0, 1]``.

        Returns
        -------
        ndarray, shape=[dim, dim]
        """
        J = np.asarray(J, dtype=np.float64)
        if J.shape != (self.dim, self.dim):
            raise InputError(f"J must have shape ({self.dim}, {self.dim}) for this group; "
                             f"got shape {J.shape}")
        r, t = self._r, self.dim - self._r
        iso = np.zeros_like(J)
        iso[:r, :r] = np.trace(J[:r, :r]) / r * np.eye(r)
        iso[r:, r:] = np.trace(J[r:, r:]) / t * np.eye(t)
        return (1.0 - s) * iso + s * J


@dataclass(frozen=True)
class SE3(_Rigid):
    """SE(3), poses ``shape=[4, 4]`` and body twists ``(omega, v)`` ``shape=[6]``
    (rad, m), every operation the closed form of :mod:`sasaki.se3`.

    Examples
    --------
    >>> import numpy as np
    >>> G = SE3()
    >>> g = G.exp([0.0, 0.0, np.pi / 2, 1.0, 0.0, 0.0])   # a quarter screw about z
    >>> bool(np.allclose(G.log(g), [0.0, 0.0, np.pi / 2, 1.0, 0.0, 0.0]))
    True
    """

    _ops: ClassVar[ModuleType] = se3
    _k: ClassVar[int] = 3
    _r: ClassVar[int] = 3
    name: str = "SE(3)"
    dim: int = 6
    matrix_shape: tuple[int, int] = (4, 4)
    n_mat: int = 16


@dataclass(frozen=True)
class SE2(_Rigid):
    """SE(2), poses ``shape=[3, 3]`` and body twists ``(omega, v_x, v_y)``
    ``shape=[3]`` (rad, m), every operation the closed form of :mod:`sasaki.se2`.

    Examples
    --------
    >>> import numpy as np
    >>> G = SE2()
    >>> bool(np.allclose(G.log(G.exp([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0]))
    True
    """

    _ops: ClassVar[ModuleType] = se2
    _k: ClassVar[int] = 2
    _r: ClassVar[int] = 1
    name: str = "SE(2)"
    dim: int = 3
    matrix_shape: tuple[int, int] = (3, 3)
    n_mat: int = 9


#: relative size of the imaginary part, and of the part off the algebra, that
#: :meth:`MatrixGroup.log` accepts from ``scipy.linalg.logm`` (its own error is ~1e-13)
_LOGM_TOL = 1e-9


def _phi1(A: Array) -> Array:
    """``sum_k A^k / (k + 1)!``, the top-right block of ``expm([[A, I], [0, 0]])``."""
    d = A.shape[-1]
    M = np.zeros(A.shape[:-2] + (2 * d, 2 * d))
    M[..., :d, :d] = A
    M[..., :d, d:] = np.eye(d)
    out: Array = scipy.linalg.expm(M)[..., :d, d:]
    return out


class MatrixGroup:
    """Any matrix Lie group, given by a basis ``E_1 .. E_dim`` of its Lie algebra:
    ``hat(x) = sum_i x_i E_i``, exp by ``scipy.linalg.expm``, log by
    ``scipy.linalg.logm`` (its real part, checked), the Jacobians
    ``J_l(x) = sum_k ad_x^k / (k + 1)!`` and ``J_r(x) = J_l(-x)`` summed exactly
    by one ``expm`` of a block matrix, ``ad`` from the structure constants the
    basis defines.  Slower than a closed form, but correct for every group;
    the conventions are :class:`Group`'s (left-trivialised velocities).

    Parameters
    ----------
    basis : array_like, shape=[dim, n, n]
        Linearly independent real matrices whose span is closed under the
        commutator.
    name : str, optional
        The group's name.

    Raises
    ------
    InputError
        The basis is not ``dim`` finite square matrices, is linearly
        dependent, or its span is not closed under the commutator.

    Examples
    --------
    >>> import numpy as np
    >>> from sasaki import so3
    >>> G = MatrixGroup(so3.hat(np.eye(3)), name="SO(3)")
    >>> bool(np.allclose(G.exp([0.1, 0.2, 0.3]), so3.exp([0.1, 0.2, 0.3])))
    True
    """

    def __init__(self, basis: ArrayLike, *, name: str = "matrix group") -> None:
        B = np.array(basis, dtype=np.float64)
        if B.ndim != 3 or B.shape[0] < 1 or B.shape[1] != B.shape[2] or not np.isfinite(B).all():
            raise InputError("basis must be finite matrices stacked as shape (dim, n, n); "
                             f"got shape {B.shape}")
        dim, n = B.shape[0], B.shape[1]
        flat = B.reshape(dim, n * n).T
        rank = int(np.linalg.matrix_rank(flat))
        if rank < dim:
            raise InputError(f"basis must be linearly independent; its {dim} matrices span "
                             f"{rank} dimensions: drop the dependent ones")
        self._basis = B
        self._name = name
        self._pinv = np.linalg.pinv(flat)
        brackets = B[:, None] @ B[None, :] - B[None, :] @ B[:, None]  # [i, j, n, n]
        C = self.vee(brackets)  # [E_i, E_j] = sum_k C[i, j, k] E_k
        off = float(np.abs(self.hat(C) - brackets).max())
        if off > 1e-10 * max(1.0, float(np.abs(B).max()) ** 2):
            raise InputError(f"basis must span a Lie algebra; a commutator of two of its "
                             f"matrices is off its span by {off:.1e}: add the missing matrices")
        self._structure = np.transpose(C, (2, 0, 1))  # [k, i, j]

    def __repr__(self) -> str:
        return f"<MatrixGroup {self._name!r}: dim {self.dim}, {self.matrix_shape} matrices>"

    @property
    def name(self) -> str:
        """The group's name."""
        return self._name

    @property
    def dim(self) -> int:
        """The algebra's dimension, the number of basis matrices."""
        return int(self._basis.shape[0])

    @property
    def matrix_shape(self) -> tuple[int, int]:
        """``(n, n)``."""
        n = int(self._basis.shape[1])
        return (n, n)

    @property
    def n_mat(self) -> int:
        """``n * n``."""
        return int(self._basis.shape[1]) ** 2

    @property
    def basis(self) -> Array:
        """A copy of the basis, ``shape=[dim, n, n]``."""
        return self._basis.copy()

    def _matrices(self, g: ArrayLike, name: str = "g") -> Array:
        g = np.asarray(g, dtype=np.float64)
        if g.ndim < 2 or g.shape[-2:] != self.matrix_shape:
            raise InputError(f"{name} must have shape (..., {self.matrix_shape[0]}, "
                             f"{self.matrix_shape[1]}); got shape {g.shape}")
        return g

    def _vectors(self, x: ArrayLike) -> Array:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim < 1 or x.shape[-1] != self.dim:
            raise InputError(f"x must have shape (..., {self.dim}); got shape {x.shape}")
        return x

    def hat(self, x: ArrayLike) -> Array:
        """``sum_i x_i E_i``, ``shape=[..., dim] -> [..., n, n]``."""
        return np.tensordot(self._vectors(x), self._basis, axes=([-1], [0]))

    def vee(self, X: ArrayLike) -> Array:
        """The coordinates of ``X``'s least-squares projection on the algebra,
        ``shape=[..., n, n] -> [..., dim]``."""
        X = self._matrices(X, "X")
        return X.reshape(X.shape[:-2] + (self.n_mat,)) @ self._pinv.T

    def ad(self, x: ArrayLike) -> Array:
        """``ad_x``, ``shape=[..., dim, dim]``, from the structure constants."""
        return np.einsum("kij,...i->...kj", self._structure, self._vectors(x))

    def identity(self) -> Array:
        """``I``, ``shape=matrix_shape``."""
        return np.eye(self.matrix_shape[0])

    def element(self, y: Array) -> Array:
        """The element of a state ``y`` (its first :attr:`n_mat` entries, row-major)."""
        return y[: self.n_mat].reshape(self.matrix_shape)

    def compose(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g @ h``."""
        return self._matrices(g) @ self._matrices(h, "h")

    def inverse(self, g: ArrayLike) -> Array:
        """``numpy.linalg.inv(g)``."""
        return np.asarray(np.linalg.inv(self._matrices(g)), dtype=np.float64)

    def between(self, g: ArrayLike, h: ArrayLike) -> Array:
        """``g^{-1} h`` (by a solve)."""
        g, h = self._matrices(g), self._matrices(h, "h")
        return np.asarray(np.linalg.solve(g, h), dtype=np.float64)

    def exp(self, x: ArrayLike) -> Array:
        """``scipy.linalg.expm(hat(x))``, ``shape=[..., dim] -> [..., n, n]``."""
        out: Array = scipy.linalg.expm(self.hat(x))
        return out

    def _logm(self, g: ArrayLike) -> Array:
        """``scipy.linalg.logm`` of each matrix, its real part (the imaginary part checked)."""
        g = self._matrices(g)
        flat = g.reshape((-1,) + self.matrix_shape)
        L = np.array([scipy.linalg.logm(a) for a in flat]).reshape(g.shape)
        if np.iscomplexobj(L):
            imag = float(np.abs(L.imag).max())
            if imag > _LOGM_TOL * (1.0 + float(np.abs(L).max())):
                raise InputError(f"g has no real principal logarithm (imaginary part "
                                 f"{imag:.1e}); pass an element nearer the identity")
            L = L.real
        return np.asarray(L, dtype=np.float64)

    def log(self, g: ArrayLike) -> Array:
        """``vee(scipy.linalg.logm(g))``, the principal logarithm.

        Raises
        ------
        InputError
            ``g`` has no real principal logarithm (e.g. a rotation by exactly
            ``pi``), or its logarithm is not in the algebra (``g`` is not in
            the group).
        """
        L = self._logm(g)
        x = self.vee(L)
        off = float(np.abs(self.hat(x) - L).max(initial=0.0))
        if off > _LOGM_TOL * (1.0 + float(np.abs(L).max(initial=0.0))):
            raise InputError(f"g is not in {self.name}: its logarithm is off the algebra by "
                             f"{off:.1e}")
        return x

    def element_of(self, value: ArrayLike, name: str = "g") -> Array:
        """``value`` as a new float64 element, checked: shape :attr:`matrix_shape`, finite,
        and in the group, its principal logarithm real and in the algebra (:meth:`log`);
        else an :class:`~sasaki.errors.InputError` naming ``name``."""
        try:
            A = np.array(value, dtype=np.float64)
        except (TypeError, ValueError):
            A = np.zeros(0)
        n = self.matrix_shape[0]
        if A.shape != self.matrix_shape or not np.isfinite(A).all():
            raise InputError(f"{name} must be a finite ({n}, {n}) matrix of {self.name}, got "
                             f"{value!r}")
        try:
            self.log(A)
        except (InputError, ValueError, np.linalg.LinAlgError) as exc:
            raise InputError(f"{name} is not an element of {self.name} with a principal "
                             f"logarithm ({exc}); pass exp(hat(x)) of a twist x") from None
        return A

    def adjoint(self, g: ArrayLike) -> Array:
        """``Ad_g``, column ``j`` the coordinates of ``g E_j g^{-1}``, ``shape=[..., dim, dim]``."""
        g = self._matrices(g)
        conj = g[..., None, :, :] @ self._basis @ np.linalg.inv(g)[..., None, :, :]
        return np.swapaxes(self.vee(conj), -1, -2)

    def left_jacobian(self, x: ArrayLike) -> Array:
        """``J_l(x) = sum_k ad_x^k / (k + 1)!``, ``shape=[..., dim, dim]``."""
        return _phi1(self.ad(x))

    def right_jacobian(self, x: ArrayLike) -> Array:
        """``J_r(x) = sum_k (-ad_x)^k / (k + 1)!``."""
        return _phi1(-self.ad(x))

    def left_jacobian_inv(self, x: ArrayLike) -> Array:
        """``J_l(x)^{-1}`` (by ``numpy.linalg.inv``)."""
        return np.asarray(np.linalg.inv(self.left_jacobian(x)), dtype=np.float64)

    def right_jacobian_inv(self, x: ArrayLike) -> Array:
        """``J_r(x)^{-1}`` (by ``numpy.linalg.inv``)."""
        return np.asarray(np.linalg.inv(self.right_jacobian(x)), dtype=np.float64)

    def exp1(self, x: ArrayLike) -> Array:
        """:meth:`exp` of one vector."""
        return self.exp(x)

    def right_jacobian1(self, x: ArrayLike) -> Array:
        """:meth:`right_jacobian` of one vector."""
        return self.right_jacobian(x)

    def right_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:meth:`right_jacobian_inv` of one vector."""
        return self.right_jacobian_inv(x)

    def left_jacobian_inv1(self, x: ArrayLike) -> Array:
        """:meth:`left_jacobian_inv` of one vector."""
        return self.left_jacobian_inv(x)

    def reorthonormalise(self, g: ArrayLike) -> Array:
        """``expm(vee(logm(g)))``: ``g``'s logarithm projected on the algebra and
        taken back to the group (the identity on tangent vectors ``g hat(theta)``;
        as ill-conditioned as ``logm`` near a rotation by ``pi``)."""
        return self.exp(self.vee(self._logm(g)))

    def geodesic(self, g: ArrayLike, h: ArrayLike, s: float) -> Array:
        """``g exp(s log(g^{-1} h))``."""
        return self.compose(g, self.exp(s * self.log(self.between(g, h))))

    def blend_inertia(self, J: ArrayLike, s: float) -> Array:
        """``(1 - s) tr(J)/dim I + s J``, ``shape=[dim, dim]`` (positivity not checked)."""
        J = np.asarray(J, dtype=np.float64)
        if J.shape != (self.dim, self.dim):
            raise InputError(f"J must have shape ({self.dim}, {self.dim}) for this group; "
                             f"got shape {J.shape}")
        return (1.0 - s) * (np.trace(J) / self.dim) * np.eye(self.dim) + s * J


#: the groups of :data:`sasaki.layouts.GROUP_SIZES`, by key
_GROUPS: dict[str, Group] = {"SO3": SO3(), "SE3": SE3(), "SE2": SE2()}


def group_of(system: str) -> Group:
    """The configuration group of a generated system (:data:`sasaki.layouts.GROUP_OF`).

    Parameters
    ----------
    system : str
        A system name of :data:`sasaki.layouts.LAYOUTS` (``"cubic"``, ``"se3_cubic"``).

    Returns
    -------
    Group
        :class:`SO3` for every SO(3) system, :class:`SE3` or :class:`SE2` for the
        ``se3_*`` and ``se2_*`` systems.

    Raises
    ------
    InputError
        For a name that is no system.
    """
    try:
        return _GROUPS[GROUP_OF[system]]
    except KeyError:
        raise InputError(f"unknown system {system!r}: its group is not known; "
                         f"use one of {', '.join(sorted(GROUP_OF))}") from None


def module_group(module: ModuleType) -> Group:
    """The group of a generated numpy module: :func:`group_of` its ``NAME``, or for a
    user's group (:mod:`sasaki.derive.lie.user`, a module with ``BASIS``) the
    :class:`MatrixGroup` of that basis, named ``GROUP``, built once per module."""
    basis = getattr(module, "BASIS", None)
    if basis is None:
        return group_of(module.NAME)
    G = module.__dict__.get("_sasaki_group")
    if G is None:
        G = MatrixGroup(basis, name=str(module.GROUP))
        module.__dict__["_sasaki_group"] = G  # once per module
    return G
