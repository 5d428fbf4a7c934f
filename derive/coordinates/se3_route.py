"""Geodesics, cubics and quintics on SE(3) in coordinates: a second route to the group systems.

The chart and its Christoffel symbols are :mod:`.se3_chart` (ZYX Euler
angles and position, ``g(q) = A^T I A``).  On it

* the covariant jets are ``V_0 = q'``, ``V_{m+1} = D_t V_m = V_m' + Gamma(q', V_m)``,
  written in the coordinate jets ``X_m = q^(m)`` (:func:`covariant_jets`);
* the Lagrangians of :data:`SE3_FUNCTIONALS` are ``L = sum_m w_m g(V_m, V_m)``
  (the geodesic ``|q'|^2``; the cubic in tension ``eps^2 |q'|^2 + |D_t q'|^2``;
  the quintic in tension ``eps1^2 |q'|^2 + eps2^2 |D_t q'|^2 + |D_t^2 q'|^2``);
* their Euler-Lagrange equations ``sum_m (-d/dt)^m dL/dq^(m) = 0`` are
  evaluated exactly in Taylor-jet arithmetic
  (:func:`~.lagrangian.euler_lagrange`, six coordinates), and solved for the
  top jet ``q^(2k)`` (affine, probed at ``0, e_1 .. e_6``, refined by Newton
  steps) (:func:`se3_top_derivative`);
* the jet maps to the body jets are ``W_m = A(q) V_m`` (the left
  trivialisation of ``nabla^m_{g'} g'``), triangular, so a state
  ``(g, W_0 .. W_n)`` maps to ``(q, .., q^(n+1))`` and back
  (:func:`se3_coordinate_jets`, :func:`se3_body_jets`).

:func:`se3_rhs` composes them into ``(dW_0/dt, .., dW_n/dt)`` at a state of
a generated system ``se3_<name>`` (``tests/test_coordinates_se3.py``
compares them).  Nothing here calls the Lie algebra's connection or
curvature (:mod:`sasaki.derive.lie.connection`) or the reduced engine.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from .lagrangian import CoordinateFunctional, euler_lagrange
from .se3_chart import ANGLES, N, SE3Geometry, _mm, se3_coordinates
from .taylor import TaylorJet, _as_batch, _factorial, _series, _solve

__all__ = [
    "SE3_FUNCTIONALS",
    "covariant_jets",
    "se3_lagrangian",
    "se3_top_derivative",
    "se3_coordinate_jets",
    "se3_body_jets",
    "se3_rhs",
]

#: The functionals of the SE(3) systems, ``L = sum_m w_m |V_m|^2``; ``order``
#: is the highest coordinate jet in ``L`` (the EL equation has order ``2 order``).
SE3_FUNCTIONALS: dict[str, CoordinateFunctional] = {
    f.name: f
    for f in (
        CoordinateFunctional("geodesic", "E^(1): |q'|^2", 1, lambda e: (1.0,), ()),
        CoordinateFunctional("cubic", "|D_t q'|^2", 2, lambda e: (0.0, 1.0), ()),
        CoordinateFunctional(
            "cubic_tension", "eps^2 |q'|^2 + |D_t q'|^2", 2, lambda e: (e["eps"] ** 2, 1.0),
            ("eps",),
        ),
        CoordinateFunctional("quintic", "|D_t^2 q'|^2", 3, lambda e: (0.0, 0.0, 1.0), ()),
        CoordinateFunctional(
            "quintic_tension",
            "eps1^2 |q'|^2 + eps2^2 |D_t q'|^2 + |D_t^2 q'|^2",
            3,
            lambda e: (e["eps1"] ** 2, e["eps2"] ** 2, 1.0),
            ("eps1", "eps2"),
        ),
    )
}


def _functional(name: str) -> CoordinateFunctional:
    base = name.removeprefix("se3_")
    if base not in SE3_FUNCTIONALS:
        raise ValueError(
            f"unknown SE(3) functional {name!r}; expected one of {', '.join(SE3_FUNCTIONALS)}"
        )
    return SE3_FUNCTIONALS[base]


def _conn(G: list, u: Sequence, v: Sequence) -> list:
    """``Gamma(u, v)^i = Gamma^i_jk u^j v^k``."""
    out = []
    for i in range(N):
        acc = 0
        for j in range(N):
            Gu = 0
            for k in range(N):
                if not (isinstance(G[i][j][k], int) and G[i][j][k] == 0):
                    Gu = Gu + G[i][j][k] * v[k]
            acc = acc + u[j] * Gu
        out.append(acc)
    return out


def covariant_jets(geo: SE3Geometry, X: Sequence[Sequence], count: int) -> tuple[list, list]:
    """``V_0 .. V_{count-1}`` in coordinate jets ``X[m] = q^(m)``, and ``g`` at ``X[0]``.

    ``V_1 = X_2 + Gamma(X_1, X_1)``; ``V_2 = D V_1 + Gamma(X_1, V_1)`` with the
    total derivative ``D V_1 = X_3 + Gammadot(X_1, X_1) + Gamma(X_2, X_1) +
    Gamma(X_1, X_2)``, ``Gammadot = sum_m X_1^m d_m Gamma``
    (:meth:`SE3Geometry.christoffel_rate`).  Generic over the number type.
    """
    if count > 3:
        raise NotImplementedError("covariant jets beyond D_t^2 q' are not needed")
    fr = geo.frame_at([X[0][a] for a in ANGLES])
    g, ginv = geo.metric(fr)
    X1 = list(X[1])
    V = [X1]
    if count > 1:
        dg = geo.dmetric(fr)
        G = geo.christoffel(ginv, dg)
        V.append([a + b for a, b in zip(X[2], _conn(G, X1, X1))])
    if count > 2:
        Gd = geo.christoffel_rate(fr, ginv, dg, X1)
        X2 = list(X[2])
        DV1 = [
            a + b + c + d
            for a, b, c, d in zip(X[3], _conn(Gd, X1, X1), _conn(G, X2, X1), _conn(G, X1, X2))
        ]
        V.append([a + b for a, b in zip(DV1, _conn(G, X1, V[1]))])
    return V, g


def se3_lagrangian(
    functional: str, geo: SE3Geometry, params: Mapping[str, float]
) -> Callable[[list[list[TaylorJet]]], TaylorJet]:
    """``L(X) = sum_m w_m g(V_m, V_m)`` of ``functional`` on coordinate jets ``X[m][i]``."""
    fn = _functional(functional)
    missing = [p for p in fn.params if p not in params]
    if missing:
        raise ValueError(f"{fn.name} needs parameter(s) {', '.join(missing)}")
    weights = fn.weights({k: geo.convert(v)[()] for k, v in params.items()})

    def lagrangian(X):
        V, g = covariant_jets(geo, X, fn.order)
        L = 0
        for w, v in zip(weights, V):
            if w != 0:
                gv = _mm(g, [[c] for c in v])
                L = L + w * sum(a * b[0] for a, b in zip(v, gv))
        return L

    return lagrangian


def se3_top_derivative(
    functional: str,
    I,  # noqa: E741 - the metric's name
    params: Mapping[str, float] | None = None,
    precision: str = "longdouble",
    refine: int = 2,
) -> Callable[..., np.ndarray]:
    """``q^(2k)`` from the coordinate Euler-Lagrange equations of ``functional``.

    Parameters
    ----------
    functional : str
        A key of :data:`SE3_FUNCTIONALS` (with or without the ``se3_`` prefix).
    I : (6, 6) array_like
        The metric, symmetric positive definite.
    params : mapping, optional
        ``{"eps": ..}`` or ``{"eps1": .., "eps2": ..}``.
    precision : str
        A key of :data:`~.taylor.PRECISIONS`.
    refine : int
        Newton steps on the (exactly affine) EL residual.

    Returns
    -------
    callable
        Coordinate jets ``q, .., q^(2k-1)`` (shape ``(..., 2k, 6)``) to ``q^(2k)``
        (shape ``(..., 6)``, working precision).
    """
    fn = _functional(functional)
    geo = SE3Geometry(I, precision)
    lagrangian = se3_lagrangian(fn.name, geo, dict(params or {}))
    k = fn.order

    def top(xjets):
        xb, lead = _as_batch(geo.convert(xjets), (2 * k, N))
        S = xb.shape[0]
        full = np.zeros((N + 1, S, 2 * k + 1, N), dtype=xb.dtype)
        full[:, :, : 2 * k] = xb[None]
        for j in range(N):
            full[1 + j, :, 2 * k, j] = 1
        el = euler_lagrange(lagrangian, k, full.reshape((N + 1) * S, 2 * k + 1, N))
        el = el.reshape(N + 1, S, N)
        Mcol = (el[1:] - el[0][None]).transpose(1, 2, 0)  # (S, equation, unknown)
        sol = _solve(Mcol, -el[0])
        chk = full[0].copy()
        for _ in range(refine):
            chk[:, 2 * k] = sol
            sol = sol - _solve(Mcol, euler_lagrange(lagrangian, k, chk))
        return sol.reshape(lead + (N,))

    return top


def _curve_series(xjets: np.ndarray, length: int) -> list[TaylorJet]:
    """The curve ``q(t)`` from jets ``q^(m)`` (shape ``(S, M, 6)``) as series of ``length``."""
    S, M, _ = xjets.shape
    coeffs = np.zeros((N, length, S), dtype=xjets.dtype)
    for m in range(min(M, length)):
        coeffs[:, m, :] = xjets[:, m, :].T / _factorial(m)
    return [_series(coeffs[i]) for i in range(N)]


def _body_series(geo: SE3Geometry, q: list[TaylorJet], count: int) -> list[list]:
    """Series of ``W_0 .. W_{count-1}``, ``W_m = A(q) D_t^m q'``, along ``q(t)``."""
    qd = [c.derivative() for c in q]
    fr = geo.frame_at([q[a] for a in ANGLES])
    _, ginv = geo.metric(fr)
    G = geo.christoffel(ginv, geo.dmetric(fr)) if count > 1 else None
    V = [qd]
    for _ in range(count - 1):
        V.append([v.derivative() + c for v, c in zip(V[-1], _conn(G, qd, V[-1]))])
    return [[r[0] for r in _mm(fr["A"], [[c] for c in v])] for v in V]


def _value(a, order: int, S: int, dtype) -> np.ndarray:
    if isinstance(a, TaylorJet):
        return a.value[order]
    return np.full((S,), a if order == 0 else 0, dtype=dtype)


def se3_body_jets(xjets, I, count: int, precision: str = "longdouble") -> np.ndarray:  # noqa: E741
    """``W_0 .. W_{count-1}`` and their time derivatives at coordinate jets.

    ``xjets`` has shape ``(..., M, 6)`` (``q .. q^(M-1)``, ``M >= count + 1``;
    ``M >= count + 2`` for the derivative of ``W_{count-1}``).  Returns shape
    ``(..., 2, count, 6)``: ``[0]`` the jets, ``[1]`` their derivatives
    ``dW_m/dt``, in the working precision.
    """
    geo = SE3Geometry(I, precision)
    xj, lead = _as_batch(geo.convert(xjets), np.shape(xjets)[-2:])
    S, M = xj.shape[:2]
    W = _body_series(geo, _curve_series(xj, M), count)
    out = np.zeros((S, 2, count, N), dtype=xj.dtype)
    for m in range(count):
        for i in range(N):
            out[:, 0, m, i] = _value(W[m][i], 0, S, xj.dtype)
            out[:, 1, m, i] = _value(W[m][i], 1, S, xj.dtype)
    return out.reshape(lead + (2, count, N))


def se3_coordinate_jets(g, W, I, precision: str = "longdouble") -> np.ndarray:  # noqa: E741
    """Coordinate jets ``q .. q^(n+1)`` of a body state ``(g, W_0 .. W_n)``.

    ``g`` has shape ``(..., 4, 4)`` (rotation in the chart's domain,
    ``|theta| < pi/2``), ``W`` shape ``(..., n + 1, 6)``.  Solves
    ``W_m = A(q) q^(m+1) + (terms in q .. q^(m))`` order by order.  Returns
    shape ``(..., n + 2, 6)`` in the working precision.
    """
    geo = SE3Geometry(I, precision)
    gb, lead = _as_batch(geo.convert(g), (4, 4))
    Wb, _ = _as_batch(geo.convert(W), np.shape(W)[-2:])
    S, n1 = Wb.shape[:2]
    xj = np.zeros((S, n1 + 1, N), dtype=Wb.dtype)
    xj[:, 0] = se3_coordinates(gb)
    A0 = geo.frame_at([xj[:, 0, a] for a in ANGLES])["A"]
    A0 = np.array([[np.zeros(S, dtype=Wb.dtype) + e for e in row] for row in A0])
    A0 = A0.transpose(2, 0, 1)
    for m in range(1, n1 + 1):
        Wm = _body_series(geo, _curve_series(xj[:, : m + 1], m + 1), m)[m - 1]
        rest = np.stack([_value(w, 0, S, Wb.dtype) for w in Wm], axis=-1)
        xj[:, m] = _solve(A0, Wb[:, m - 1] - rest)
    return xj.reshape(lead + (n1 + 1, N))


def se3_rhs(
    functional: str,
    I,  # noqa: E741 - the metric's name
    params: Mapping[str, float] | None = None,
    precision: str = "longdouble",
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``(dW_0/dt, .., dW_n/dt)`` at a body state ``(g, W_0 .. W_n)``, through coordinates.

    ``n = 0`` for the geodesic, 2 for cubics, 4 for quintics.  The callable
    takes ``g`` (shape ``(..., 4, 4)``) and ``W`` (shape ``(..., n + 1, 6)``),
    maps them to ``q .. q^(n+1)``, adds ``q^(n+2)`` from
    :func:`se3_top_derivative` and maps back; returns float64 of shape
    ``(..., n + 1, 6)``.
    """
    fn = _functional(functional)
    top = se3_top_derivative(fn.name, I, params, precision)
    n = 2 * fn.order - 2

    def rhs(g, W):
        if np.shape(W)[-2:] != (n + 1, N):
            raise ValueError(f"{fn.name}: expected W of shape (..., {n + 1}, 6), got {np.shape(W)}")
        xj = se3_coordinate_jets(g, W, I, precision)
        full = np.concatenate([xj, top(xj)[..., None, :]], axis=-2)
        return se3_body_jets(full, I, n + 1, precision)[..., 1, :, :].astype(float)

    return rhs
