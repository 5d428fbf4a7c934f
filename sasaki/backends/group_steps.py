"""The integrators' step primitives on any group, in numpy: the twins of the group
headers' ``grp_factor_exp``, ``grp_factor_tangent`` and ``grp_dexpinv`` (and its
Jacobians) of ``templates/c/kernels/group_<g>.h`` and ``lie_series.h``.

* :func:`factor`: ``exp(a)``, ``Ad_{exp(a)}^{-1}`` and ``J_r(a)``, what carries a
  trivialised tangent through ``g -> g exp(a)``: ``theta' = Ad^{-1} theta + J_r da``;
* :func:`dexpinv`: RKMK's slope ``K = dexp_{-u}^{-1}(w) = J_r(u)^{-1} w``, with its
  Jacobians in ``w`` and ``u`` (:func:`dexpinv_jacobians`).

On SO(3) (:class:`sasaki.group.SO3`) every one is the closed form of
:mod:`sasaki.so3`, the calls the SO(3) references always made.  On any other group
of the seam with an ``ad`` (:class:`~sasaki.group.SE3`, :class:`~sasaki.group.SE2`)
dexp^{-1} is the Bernoulli series through ``ad_u^8``, as in ``lie_series.h``
(whose header states why that keeps RKMK8's order), and its Jacobians are the exact
derivatives of that truncated series.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sasaki import newton_schulz, so3
from sasaki.group import SO3, Group

__all__ = ["BERNOULLI", "dexpinv", "dexpinv_jacobians", "factor", "is_so3", "reorthonormalise"]

Array = NDArray[np.float64]

#: ``B_k (-1)^k / k!``, k = 0..8: ``dexp_{-u}^{-1} = sum_k BERNOULLI[k] ad_u^k``
BERNOULLI = (1.0, 0.5, 1.0 / 12.0, 0.0, -1.0 / 720.0, 0.0, 1.0 / 30240.0, 0.0,
             -1.0 / 1209600.0)


def is_so3(group: Group) -> bool:
    """Whether ``group`` is SO(3), whose closed forms the references keep."""
    return isinstance(group, SO3)


def reorthonormalise(group: Group, Y: Array, offsets) -> None:
    """Every group field of the states ``Y`` (``shape=[n]`` or ``[m, n]``) one step back
    onto the group, in place: :func:`sasaki.newton_schulz.reorthonormalise` on SO(3),
    else the group's :meth:`~sasaki.group.Group.reorthonormalise`."""
    if is_so3(group):
        newton_schulz.reorthonormalise(Y, offsets)
        return
    lead, nm = Y.shape[:-1], group.n_mat
    for o in offsets:
        g = Y[..., o : o + nm].reshape(lead + group.matrix_shape)
        Y[..., o : o + nm] = group.reorthonormalise(g).reshape(lead + (nm,))


def factor(group: Group, a: Array) -> tuple[Array, Array, Array]:
    """``(exp(a), Ad_{exp(a)}^{-1}, J_r(a))`` of one algebra vector ``a``."""
    if is_so3(group):
        E = so3.exp1(a)
        return E, E.T, so3.right_jacobian1(a)
    E = group.exp1(a)
    return E, group.adjoint(group.exp1(-np.asarray(a))), group.right_jacobian1(a)


def _powers(group: Group, u: Array, w: Array) -> list[Array]:
    """``z_k = ad_u^k w``, k = 0..8, vectorised over leading axes."""
    A = group.ad(u)
    z = [np.asarray(w, dtype=np.float64)]
    for _ in range(len(BERNOULLI) - 1):
        z.append(np.einsum("...ij,...j->...i", A, z[-1]))
    return z


def dexpinv(group: Group, u: Array, w: Array) -> Array:
    """``K = J_r(u)^{-1} w`` (``shape=[..., dim]``): SO(3)'s closed form, else the
    series through ``ad_u^8``."""
    if is_so3(group):
        return np.einsum("...ij,...j->...i", so3.right_jacobian_inv(u), w)
    z = _powers(group, u, w)
    acc = np.zeros_like(z[0])
    for k in range(len(BERNOULLI) - 1, 0, -1):
        acc = acc + BERNOULLI[k] * z[k]
    return z[0] + acc


def dexpinv_jacobians(group: Group, u: Array, w: Array) -> tuple[Array, Array]:
    """``(dK/dw, dK/du)`` of :func:`dexpinv` at one ``u``, ``w``, ``shape=[dim, dim]``."""
    if is_so3(group):
        return so3.right_jacobian_inv(u), so3.right_jacobian_inv_derivative(u, w)
    A = group.ad(u)
    top = len(BERNOULLI) - 1
    eye = np.eye(group.dim)
    Ji = BERNOULLI[top] * eye
    for k in range(top - 1, -1, -1):
        Ji = A @ Ji + BERNOULLI[k] * eye
    z = _powers(group, u, w)
    # dK/du = -sum_j ad_u^j ad(y_j), y_j = sum_{k > j} beta_k z_{k-1-j} (lie_series.h)
    D = np.zeros((group.dim, group.dim))
    for j in range(top - 1, -1, -1):
        y = sum(BERNOULLI[k] * z[k - 1 - j] for k in range(j + 1, top + 1))
        D = A @ D - group.ad(y)
    return Ji, D
