"""Lagrangians in coordinate jets, the Euler-Lagrange operator and the solved top jet.

The cubic and quintic in tension (paper eqs.
``cubic_in_tension_variational_principle`` and
``quintic_in_tension_variational_principle``) as
``L = sum_m w_m g(V_m, V_m)``, ``V_m = nabla^m_q' q'`` (:func:`covariant_jets`),
and the minimum-command functional ``L = 1/2 mu^T J mu``,
``mu = taudot + tau / C`` (:mod:`.command`);
``EL_i = sum_m (-d/dt)^m dL/dx_i^(m)`` evaluated exactly in Taylor-jet
arithmetic (:func:`euler_lagrange`); its affine dependence on ``x^(2k)``
solved for the top jet (:func:`coordinate_top_derivative`) and composed with
the jet maps into ``dW_n/dt`` (:func:`trivialised_top_derivative`).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .command import min_command_lagrangian
from .euler_chart import _christoffel, _Geometry, chart
from .jet_maps import coordinate_jets, trivialised_jets
from .taylor import TaylorJet, _as_batch, _elementwise, _factorial, _series, _solve3

__all__ = [
    "COORDINATE_FUNCTIONALS",
    "CoordinateFunctional",
    "covariant_jets",
    "coordinate_lagrangian",
    "euler_lagrange",
    "coordinate_top_derivative",
    "trivialised_top_derivative",
]



@dataclass(frozen=True)
class CoordinateFunctional:
    """A Lagrangian of order ``order`` in the coordinate jets ``x, .., x^(order)``.

    Either ``L = sum_m w_m g(V_m, V_m)``, ``V_m = nabla^m_q' q'``, ``m < order``,
    with ``weights(params)`` returning ``(w_0, .., w_{order-1})``, or, if
    ``custom`` is set, the Lagrangian ``custom(geo, params)`` (a callable on
    jets ``X[m][i]``, see :func:`euler_lagrange`), and ``weights`` is unused.
    """

    name: str
    label: str
    order: int
    weights: Callable[[Mapping[str, float]], tuple[float, ...]] | None
    params: tuple[str, ...]
    custom: Callable[[_Geometry, Mapping[str, float]], Callable] | None = None

    @property
    def top_jet(self) -> int:
        """Index n of the top trivialised jet ``W_n`` of the first-order system."""
        return 2 * self.order - 2


COORDINATE_FUNCTIONALS: dict[str, CoordinateFunctional] = {
    f.name: f
    for f in (
        CoordinateFunctional(
            "cubic_tension",
            "eq: cubic_in_tension_variational_principle",
            2,
            lambda e: (e["eps"] ** 2, 1.0),
            ("eps",),
        ),
        CoordinateFunctional(
            "cubic", "eq: cubic_in_tension_variational_principle (eps = 0)", 2,
            lambda e: (0.0, 1.0), (),
        ),
        CoordinateFunctional(
            "quintic_tension",
            "eq: quintic_in_tension_variational_principle",
            3,
            lambda e: (e["eps1"] ** 2, e["eps2"] ** 2, 1.0),
            ("eps1", "eps2"),
        ),
        CoordinateFunctional(
            "quintic", "eq: quintic_in_tension_variational_principle (eps1 = eps2 = 0)", 3,
            lambda e: (0.0, 0.0, 1.0), (),
        ),
        # order 3 in x (taudot needs Omegaddot, so x^(3)), hence W_0..W_4 like the quintic
        CoordinateFunctional(
            "min_command", "min_command (sasaki.derive.functionals)", 3, None, ("C",),
            custom=min_command_lagrangian,
        ),
    )
}


def _functional(name: str | CoordinateFunctional) -> CoordinateFunctional:
    if isinstance(name, CoordinateFunctional):
        return name
    try:
        return COORDINATE_FUNCTIONALS[name]
    except KeyError:
        raise ValueError(
            f"unknown functional {name!r}; expected one of {', '.join(COORDINATE_FUNCTIONALS)}"
        ) from None


def covariant_jets(X: Sequence[Sequence], G, dG, count: int) -> list[list]:
    """``V_0..V_{count-1}``, ``V_m = nabla^m_q' q'``, in coordinate jets ``X_m = x^(m)``.

    Generic over the number type (sympy expressions or :class:`TaylorJet`);
    ``G = Gamma^i_jk(X_0)``, ``dG[l] = d_l Gamma^i_jk(X_0)``.  Implemented up
    to ``count = 3``, all the quintic needs.
    """
    if count > 3:
        raise NotImplementedError("covariant jets beyond nabla^2 q' are not needed")
    X1 = list(X[1])
    V = [X1]
    if count > 1:
        V.append([a + b for a, b in zip(X[2], _christoffel(G, X1, X1))])
    if count > 2:
        X2, X3, V1 = list(X[2]), list(X[3]), V[1]
        dGx = [
            [[sum(dG[m][i][j][k] * X1[m] for m in range(3)) for k in range(3)] for j in range(3)]
            for i in range(3)
        ]
        DV1 = [
            a + b + c + d
            for a, b, c, d in zip(
                X3, _christoffel(dGx, X1, X1), _christoffel(G, X2, X1), _christoffel(G, X1, X2)
            )
        ]
        V.append([a + b for a, b in zip(DV1, _christoffel(G, X1, V1))])
    return V


def _lagrangian_value(fn: CoordinateFunctional, weights, X, g, G, dG):
    V = covariant_jets(X, G, dG, fn.order)
    L = 0
    for w, v in zip(weights, V):
        if w == 0:
            continue
        L = L + w * sum(v[i] * g[i][j] * v[j] for i in range(3) for j in range(3))
    return L


def coordinate_lagrangian(functional: str) -> tuple[sp.Expr, list[sp.Matrix]]:
    """The Lagrangian of ``functional`` in coordinate jets, symbolically.

    Returns ``(L, X)`` with ``X[m]`` the symbols of ``x^(m)`` (``X[0]`` the
    chart angles) and the weights as symbols ``w_0, w_1, ..``.  Meant for
    inspection and small checks; the evaluation path is
    :func:`euler_lagrange`.
    """
    fn = _functional(functional)
    if fn.custom is not None:
        raise ValueError(
            f"{fn.name}: no symbolic form (only the sum-of-squares functionals have one)"
        )
    ch = chart()
    X = [sp.Matrix(ch.x)] + [
        sp.Matrix(sp.symbols(f"x{m}_0:3", real=True)) for m in range(1, fn.order + 1)
    ]
    w = sp.symbols(f"w_0:{fn.order}", real=True)
    g = [[ch.g[i, j] for j in range(3)] for i in range(3)]
    L = _lagrangian_value(fn, w, [list(v) for v in X], g, ch.gamma, ch.dgamma)
    return L, X


def euler_lagrange(
    lagrangian: Callable[[list[list[TaylorJet]]], TaylorJet], order: int, xjets: np.ndarray
) -> np.ndarray:
    """``EL_i = sum_m (-d/dt)^m dL/dx_i^(m)`` at coordinate jets ``x^(0..2*order)``.

    ``lagrangian(X)`` evaluates L on jets ``X[m][i]`` (``m = 0..order``) given
    as :class:`TaylorJet` s; ``xjets`` has shape ``(S, 2*order + 1, n)`` (``n``
    coordinates: 3 on SO(3), 6 on SE(3); any dtype of :data:`PRECISIONS`).
    The partial ``dL/dX_m^i`` is the forward derivative along parameter
    ``n m + i``, and ``(d/dt)^m`` of it at t = 0 is ``m!`` times its Taylor
    coefficient of order m along the curve, on which
    ``[t^k] x^(m)(t) = x^(m+k)/k!``.  Returns shape ``(S, n)``.
    """
    xjets = np.asarray(xjets)
    S, M, dim = xjets.shape
    if M < 2 * order + 1:
        raise ValueError(f"need jets up to x^({2 * order}), got {M - 1}")
    n = order + 1  # Taylor length: the partials are needed to order `order`
    P = dim * n
    X = []
    for m in range(n):
        row = []
        for i in range(dim):
            coeffs = np.zeros((n, S), dtype=xjets.dtype)
            for k in range(n):
                coeffs[k] = xjets[:, m + k, i] / _factorial(k)
            row.append(_series(coeffs, P, dim * m + i))
        X.append(row)
    grad = lagrangian(X).grad  # (P, n, S)
    el = np.zeros((S, dim), dtype=xjets.dtype)
    for m in range(n):
        for i in range(dim):
            el[:, i] += (-1) ** m * _factorial(m) * grad[dim * m + i, m]
    return el


def _check_params(fn: CoordinateFunctional, eps_values: Mapping[str, float]) -> None:
    missing = [p for p in fn.params if p not in eps_values]
    if missing:
        raise ValueError(f"{fn.name} needs parameter(s) {', '.join(missing)}")


def _norm(v: np.ndarray) -> np.ndarray:
    return _elementwise("sqrt", np.sum(v * v, axis=-1))


def _numeric_lagrangian(
    fn: CoordinateFunctional, geo: _Geometry, params: Mapping[str, float]
) -> Callable[[list[list[TaylorJet]]], TaylorJet]:
    """``L(X)`` of ``fn`` on Taylor jets, in the precision of ``geo``."""
    if fn.custom is not None:
        return fn.custom(geo, params)
    weights = fn.weights({k: geo.convert(v)[()] for k, v in params.items()})

    def lagrangian(X):
        x0 = X[0]
        g = geo("g", x0)
        G = geo("gamma", x0)
        dG = geo("dgamma", x0) if fn.order > 2 else None
        return _lagrangian_value(fn, weights, X, g, G, dG)

    return lagrangian


def coordinate_top_derivative(
    functional: str | CoordinateFunctional,
    J,
    eps_values: Mapping[str, float] | None = None,
    precision: str = "longdouble",
    refine: int = 2,
) -> Callable[..., np.ndarray]:
    """``x^(2k)`` from the coordinate Euler-Lagrange equations of ``functional``.

    ``functional`` is one of :data:`COORDINATE_FUNCTIONALS` (``k = 2`` for
    cubics, eq. ``cubic_in_tension_variational_principle``; ``k = 3`` for
    quintics, eq. ``quintic_in_tension_variational_principle``, and for
    ``min_command``, ``L = 1/2 mu^T J mu``, :mod:`.command`) or a
    :class:`CoordinateFunctional`, ``J`` a symmetric positive-definite 3x3
    inertia, ``eps_values`` the scalar parameters (``{"eps": ..}``,
    ``{"eps1": .., "eps2": ..}`` or ``{"C": ..}``), ``precision`` a key of
    :data:`PRECISIONS`.

    The returned callable maps coordinate jets ``x, x', .., x^(2k-1)`` (shape
    ``(..., 2k, 3)``, ZYX Euler angles, ``|theta| < pi/2``) to ``x^(2k)``
    (shape ``(..., 3)``, working precision).  The EL equation is affine in
    ``x^(2k)``; it is evaluated at ``x^(2k) = 0, e_1, e_2, e_3`` (one batch),
    solved, and the solution refined by ``refine`` Newton steps.  With
    ``return_residual=True`` the callable also returns the EL residual at the
    solution relative to the size of its two parts.
    """
    fn = _functional(functional)
    eps_values = dict(eps_values or {})
    _check_params(fn, eps_values)
    geo = _Geometry(J, precision)
    lagrangian = _numeric_lagrangian(fn, geo, eps_values)
    k = fn.order

    def top(xjets, return_residual: bool = False):
        xb, lead = _as_batch(geo.convert(xjets), (2 * k, 3))
        S = xb.shape[0]
        full = np.zeros((4, S, 2 * k + 1, 3), dtype=xb.dtype)
        full[:, :, : 2 * k] = xb[None]
        for j in range(3):
            full[1 + j, :, 2 * k, j] = 1
        el = euler_lagrange(lagrangian, k, full.reshape(4 * S, 2 * k + 1, 3)).reshape(4, S, 3)
        base = el[0]
        Mcol = (el[1:] - base[None]).transpose(1, 2, 0)  # (S, equation, unknown)
        sol = _solve3(Mcol, -base)
        # The probed slope carries the rounding of ``base`` (|base| >> |M|
        # when the jets are large); Newton steps on the exactly affine
        # residual remove that error, leaving only the rounding of EL itself.
        chk = full[0].copy()
        for _ in range(refine):
            chk[:, 2 * k] = sol
            sol = sol - _solve3(Mcol, euler_lagrange(lagrangian, k, chk))
        out = sol.reshape(lead + (3,))
        if not return_residual:
            return out
        chk[:, 2 * k] = sol
        res = euler_lagrange(lagrangian, k, chk)
        scale = _norm(base) + _norm(np.sum(Mcol * sol[:, None, :], axis=-1))
        return out, (_norm(res) / scale).reshape(lead)

    return top


def trivialised_top_derivative(
    functional: str | CoordinateFunctional,
    J,
    eps_values: Mapping[str, float] | None = None,
    method: str = "so3",
    precision: str = "longdouble",
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``dW_n/dt`` at a trivialised state ``(R, W_0..W_n)``, through coordinates.

    ``n = 2`` for cubics, ``4`` for quintics and ``min_command``.  The
    callable takes ``R`` (shape ``(..., 3, 3)``, in the Euler chart's domain) and ``W`` (shape
    ``(..., n + 1, 3)``): maps them to ``x..x^(n+1)`` (:func:`coordinate_jets`),
    adds ``x^(n+2) = x^(2k)`` from :func:`coordinate_top_derivative`, and maps
    back (:func:`trivialised_jets`), all in the working ``precision``;
    returns float64 of shape ``(..., 3)``.
    """
    fn = _functional(functional)
    top = coordinate_top_derivative(functional, J, eps_values, precision)
    n = fn.top_jet

    def rhs(R, W):
        if np.shape(W)[-2:] != (n + 1, 3):
            raise ValueError(
                f"{fn.name}: expected W of shape (..., {n + 1}, 3), got {np.shape(W)}"
            )
        xj = coordinate_jets(R, W, J, method, precision)
        full = np.concatenate([xj, top(xj)[..., None, :]], axis=-2)
        out = trivialised_jets(full, J, n + 1, method, precision)[..., n + 1, :]
        return out.astype(float)

    return rhs
