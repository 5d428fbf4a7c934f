"""The Levi-Civita connection of a left-invariant metric on a group's Lie algebra.

``nabla_a b = 1/2 ([a, b] - I^-1 (ad_a^T I b + ad_b^T I a))`` for twists ``a, b`` in the
basis of the group's ``ad`` (``generated/equations_se3.md``; ``derive/lie/connection.py``
derives it symbolically).  It is bilinear, so one ``(d, d, d)`` array holds it.
"""
from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["basis_ads", "nabla_basis", "self_nabla"]

Array = NDArray[np.float64]


def nabla_basis(G: Any, I: Array) -> Array:  # noqa: E741
    """``N`` of shape ``(d, d, d)`` with ``N[i] @ b = nabla_{e_i} b``, so that ``nabla_a
    b = sum_i a_i N[i] b``, for the metric ``I`` (SPD ``(d, d)``) on ``G``'s algebra.

    ``ad_b^T I e_i`` is linear in ``b``: its matrix has row ``k`` equal to ``-(ad_{e_k}^T I
    e_i)^T`` (``ad_b e_k = -ad_{e_k} b``).
    """
    I = np.asarray(I, dtype=float)  # noqa: E741
    ads = basis_ads(G)  # ad_{e_i}
    C = -np.einsum("klj,li->ikj", ads, I)
    return 0.5 * (ads - np.linalg.solve(I, ads.transpose(0, 2, 1) @ I + C))


def self_nabla(G: Any, I: Array, W: Array) -> Array:  # noqa: E741
    """``nabla_W W = -I^-1 ad_W^T I W`` of the left-invariant metric ``I``, rows of ``W``
    (M, d): the geodesic equation ``W' = -nabla_W W`` is Euler-Poincare's.  The
    bracket term of :func:`nabla_basis`'s formula vanishes here, so this is a
    second route to it (``tests/test_se3_direct.py``); ``ad_W`` is linear in ``W``,
    built from the basis's."""
    I = np.asarray(I, dtype=float)  # noqa: E741
    W = np.asarray(W, dtype=float)
    ads = basis_ads(G)
    ad = np.einsum("mi,ijk->mjk", W, ads)
    return -np.linalg.solve(I, np.einsum("mji,mj->mi", ad, W @ I.T).T).T


def basis_ads(G: Any) -> Array:
    """``ad_{e_i}`` of every basis vector of ``G``'s algebra, ``(d, d, d)``, read-only:
    kept per group where the group is hashable (SO(3), SE(3), SE(2): a function of the
    group alone, which the least-cost check asks for twice per solve), else built."""
    try:
        return _basis_ads(G)
    except TypeError:  # an unhashable group (a MatrixGroup of arrays): built each time
        return _build_ads(G)


@functools.lru_cache(maxsize=8)
def _basis_ads(G: Any) -> Array:
    ads = _build_ads(G)
    ads.flags.writeable = False
    return ads


def _build_ads(G: Any) -> Array:
    return np.array([np.asarray(G.ad(e), float) for e in np.eye(G.dim)])
