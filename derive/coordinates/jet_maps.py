"""Jet maps between Euler-angle coordinate jets ``x^(m)`` and the trivialised jets ``W_k``.

``W_k = Omega^(k)`` (:mod:`sasaki.layouts`) along the coordinate curve, by the
body-connection recursion ``W_{k+1} = dW_k/dt + nabla^{so(3)}_{W_0} W_k``
(:func:`nabla_so3`) or as ``W_k = E(x) D_t^k x'`` with the Christoffel
symbols; both are triangular, so :func:`coordinate_jets` inverts
:func:`trivialised_jets` exactly up to rounding.
"""
from __future__ import annotations

import numpy as np

from .euler_chart import _christoffel, _Geometry, _matvec, euler_zyx_angles
from .taylor import TaylorJet, _as_batch, _factorial, _series, _solve3

__all__ = ["nabla_so3", "trivialised_jets", "coordinate_jets"]



def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def nabla_so3(xi, eta, J, Jinv):
    """``nabla^{so(3)}_xi eta = 1/2 (xi x eta - J^{-1}(J xi x eta + J eta x xi))``.

    The body connection of the paper's section "Rigid Body Actuation",
    written out independently of :mod:`sasaki.derive.so3`; works on floats,
    numpy arrays and :class:`TaylorJet` components.
    """
    J, Jinv = np.asarray(J).tolist(), np.asarray(Jinv).tolist()
    s = [p + q for p, q in zip(_cross(_matvec(J, xi), eta), _cross(_matvec(J, eta), xi))]
    return [(a - b) / 2 for a, b in zip(_cross(xi, eta), _matvec(Jinv, s))]


def _curve_series(xjets: np.ndarray, length: int) -> list[TaylorJet]:
    """The curve ``x(t)`` from jets ``x^(m)`` (shape ``(S, M, 3)``) as series."""
    S, M, _ = xjets.shape
    coeffs = np.zeros((3, length, S), dtype=xjets.dtype)
    for m in range(min(M, length)):
        coeffs[:, m, :] = xjets[:, m, :].T / _factorial(m)
    return [_series(coeffs[i]) for i in range(3)]


def _point_value(a, S: int, dtype) -> np.ndarray:
    """Value at t = 0 of a series (or of a constant), shape ``(S,)``."""
    if isinstance(a, TaylorJet):
        return a.value[0]
    return np.full((S,), a, dtype=dtype)


def _trivialised_series(geo: _Geometry, x: list[TaylorJet], count: int, method: str):
    """Series of ``W_0..W_{count-1}`` along the curve ``x(t)``."""
    xd = [xi.derivative() for xi in x]
    E = geo("E", x)
    if method == "so3":
        W = [_matvec(E, xd)]
        for _ in range(count - 1):
            Wk = W[-1]
            nab = nabla_so3(W[0], Wk, geo.J, geo.Jinv)
            W.append([w.derivative() + n for w, n in zip(Wk, nab)])
        return W
    if method == "christoffel":
        G = geo("gamma", x)
        V = [xd]
        for _ in range(count - 1):
            Vk = V[-1]
            V.append([v.derivative() + c for v, c in zip(Vk, _christoffel(G, xd, Vk))])
        return [_matvec(E, v) for v in V]
    raise ValueError(f"unknown method {method!r}; expected 'so3' or 'christoffel'")


def trivialised_jets(
    xjets, J, count: int | None = None, method: str = "so3", precision: str = "longdouble"
) -> np.ndarray:
    """``W_0..W_{count-1}`` and ``dW_{count-1}/dt`` at coordinate jets ``x^(0..M-1)``.

    ``xjets`` has shape ``(..., M, 3)``; ``count`` defaults to ``M - 1`` (all
    jets it determines).  Returns shape ``(..., count + 1, 3)`` in the
    working ``precision`` (see :data:`PRECISIONS`): rows ``W_0..W_{count-1}``,
    then ``dW_{count-1}/dt`` (meaningful if ``M >= count + 2``).  ``method``
    is ``"so3"`` (the recursion with :func:`nabla_so3`) or ``"christoffel"``
    (``W_k = E(x) D_t^k x'`` with the coordinate covariant derivative).
    """
    geo = _Geometry(J, precision)
    xj = geo.convert(xjets)
    xj, lead = _as_batch(xj, xj.shape[-2:])
    M = xj.shape[1]
    count = M - 1 if count is None else count
    W = _trivialised_series(geo, _curve_series(xj, M), count, method)
    out = np.zeros((xj.shape[0], count + 1, 3), dtype=xj.dtype)
    for k in range(count):
        for i in range(3):
            out[:, k, i] = W[k][i].value[0]
    if M > 1:
        for i in range(3):
            out[:, count, i] = W[count - 1][i].value[1]
    return out.reshape(lead + (count + 1, 3))


def coordinate_jets(R, W, J, method: str = "so3", precision: str = "longdouble") -> np.ndarray:
    """Coordinate jets ``x, x', .., x^(n+1)`` of a trivialised state ``(R, W_0..W_n)``.

    ``R`` has shape ``(..., 3, 3)``, ``W`` shape ``(..., n + 1, 3)``.  Solves
    the triangular relations ``W_k = E(x) x^(k+1) + (terms in x..x^(k))``
    order by order, exactly up to rounding in the working ``precision``.
    Returns shape ``(..., n + 2, 3)``.
    """
    geo = _Geometry(J, precision)
    Rb, lead = _as_batch(geo.convert(R), (3, 3))
    Wc = geo.convert(W)
    Wb, _ = _as_batch(Wc, Wc.shape[-2:])
    S, n1 = Wb.shape[0], Wb.shape[1]
    xj = np.zeros((S, n1 + 1, 3), dtype=Wb.dtype)
    xj[:, 0] = euler_zyx_angles(Rb)
    E0 = np.array(
        [[np.full((S,), 0, dtype=Wb.dtype) + e for e in row] for row in geo("E", list(xj[:, 0].T))]
    ).transpose(2, 0, 1)
    for m in range(1, n1 + 1):
        Wk = _trivialised_series(geo, _curve_series(xj[:, : m + 1], m + 1), m, method)[m - 1]
        rest = np.stack([_point_value(w, S, Wb.dtype) for w in Wk], axis=-1)
        xj[:, m] = _solve3(E0, Wb[:, m - 1] - rest)
    return xj.reshape(lead + (n1 + 1, 3))


# ---------------------------------------------------------------------------
# The Lagrangians and the Euler-Lagrange operator
# ---------------------------------------------------------------------------
