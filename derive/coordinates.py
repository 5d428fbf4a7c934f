"""Cubics and quintics in tension in local coordinates: an independent check of the engine.

This module derives the Euler-Lagrange equations of

* the cubic in tension, paper eq. ``cubic_in_tension_variational_principle``,
  ``L = eps^2 |q'|^2 + |nabla_q' q'|^2`` (``cubic``: ``eps = 0``), and
* the quintic in tension, paper eq. ``quintic_in_tension_variational_principle``,
  ``L = eps1^2 |q'|^2 + eps2^2 |nabla_q' q'|^2 + |nabla^2_q' q'|^2``
  (``quintic``: ``eps1 = eps2 = 0``),

a second way, with nothing from the reduced engine (:mod:`sasaki.derive.engine`,
:mod:`sasaki.derive.jets`, :mod:`sasaki.derive.so3`): plain Riemannian
geometry in a chart of SO(3).

Chart
    ZYX Euler angles ``x = (psi, theta, phi)``,
    ``R(x) = Rz(psi) Ry(theta) Rx(phi)``, regular for ``cos(theta) != 0``.
    ``E(x)`` is read off symbolically from ``hat(E(x) x') = R^T dR/dt``, so
    the body angular velocity (:mod:`sasaki.layouts`) is ``Omega = E(x) x'``.
Metric and connection
    The left-invariant metric of inertia ``J`` in the chart is
    ``g(x) = E(x)^T J E(x)``, with inverse ``E^{-1} J^{-1} E^{-T}``.  The
    Christoffel symbols are computed from ``g`` symbolically,
    ``Gamma^i_jk = 1/2 g^il (d_j g_lk + d_k g_lj - d_l g_jk)``, and so are
    their first derivatives ``d_l Gamma^i_jk``.
Lagrangian
    In the jet variables ``X_m = x^(m)`` the covariant jets are
    ``V_0 = X_1``, ``V_1 = nabla_q' q' = X_2 + Gamma(X_1, X_1)`` and
    ``V_2 = nabla^2_q' q' = D V_1 + Gamma(X_1, V_1)`` with the total derivative
    ``D V_1 = X_3 + (d_l Gamma X_1^l)(X_1, X_1) + Gamma(X_2, X_1) + Gamma(X_1, X_2)``,
    and ``L = sum_m w_m g(V_m, V_m)`` with the weights of the functional.
Euler-Lagrange operator
    ``EL_i = sum_m (-d/dt)^m dL/dx_i^(m)``, the operator of
    :func:`sympy.calculus.euler.euler_equations`.  Done symbolically it is far
    too large (the cubic alone takes minutes and ~2.5e5 operations per
    component), so it is applied *exactly in arithmetic*: the partials
    ``dL/dX_m`` are forward-mode derivatives and the total derivatives
    ``(d/dt)^m`` are Taylor coefficients along the curve (truncated power
    series), both carried by :class:`TaylorJet`.  No step is approximate: the
    result is the EL expression evaluated at a jet, up to rounding.  The
    operator is checked against ``euler_equations`` itself on small
    Lagrangians of orders 2 and 3 (``tests/test_coordinates.py``).  The EL
    equation of order ``2k`` is affine in ``x^(2k)``; its evaluations at
    ``x^(2k) = 0, e_1, e_2, e_3`` give it, it is solved for ``x^(2k)``, and
    Newton steps on the (exactly affine) residual remove the rounding that
    the probed slope inherits from the large constant term.
Precision
    The coordinate jets of a trivialised state grow fast (``x^(6)`` ~ 1e5
    for ``|W_k|`` ~ 1) and the EL terms cancel heavily, so the default
    working precision is ``numpy.longdouble`` (x87 extended on x86-64 Linux,
    3 more digits than float64); ``"float64"`` and ``"mpmath"`` (reference,
    slow) are available, see :data:`PRECISIONS`.
Trivialised jets
    ``W_k = Omega^(k) = (R^T nabla^k_Rdot Rdot)^vee`` (:mod:`sasaki.layouts`)
    are computed along the coordinate curve either by the recursion
    ``W_0 = E(x) x'``, ``W_{k+1} = dW_k/dt + nabla^{so(3)}_{W_0} W_k`` with the
    body connection of the paper's section "Rigid Body Actuation"
    (:func:`nabla_so3`, written out here), or from the coordinate covariant
    derivative, ``W_k = E(x) (D_t^k x')``, ``(D_t V)^i = V'^i + Gamma^i_jk x'^j V^k``.
    Both are triangular (``W_k = E(x) x^(k+1) + lower``), so a trivialised
    state ``(R, W_0, .., W_n)`` is mapped to ``(x, .., x^(n+1))`` exactly
    (:func:`coordinate_jets`), and back (:func:`trivialised_jets`).

:func:`coordinate_top_derivative` returns ``x^(2k)`` as a function of the
lower coordinate jets; :func:`trivialised_top_derivative` composes it with
the jet maps into ``dW_n/dt`` at a trivialised state (``n = 2`` for cubics,
``4`` for quintics), which ``tests/test_coordinates.py`` compares with the
engine's first-order systems.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

__all__ = [
    "COORDINATE_FUNCTIONALS",
    "TaylorJet",
    "MODULE",
    "CoordinateFunctional",
    "Chart",
    "chart",
    "euler_zyx",
    "euler_zyx_angles",
    "nabla_so3",
    "PRECISIONS",
    "covariant_jets",
    "trivialised_jets",
    "coordinate_jets",
    "coordinate_lagrangian",
    "euler_lagrange",
    "coordinate_top_derivative",
    "trivialised_top_derivative",
]


# ---------------------------------------------------------------------------
# Truncated Taylor series with first-order sensitivities
# ---------------------------------------------------------------------------


def _conv(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Truncated Cauchy product along axis -2 (the Taylor order)."""
    n = u.shape[-2]
    out = np.zeros(np.broadcast_shapes(u.shape, w.shape), dtype=np.result_type(u, w))
    for i in range(n):
        out[..., i:, :] += u[..., i : i + 1, :] * w[..., : n - i, :]
    return out


class TaylorJet:
    """A scalar along a curve: truncated Taylor series in t, with gradients.

    ``c`` has shape ``(1 + P, N + 1, S)``: row 0 holds the Taylor coefficients
    ``f_n = f^(n)(0)/n!`` of the value, rows ``1..P`` those of its partial
    derivatives with respect to P independent parameters (forward mode), for a
    batch of S points.  Arithmetic is exact up to rounding for every retained
    order, so sympy expressions lambdified with :data:`MODULE` evaluate on it.
    """

    __slots__ = ("c",)
    __array_ufunc__ = None  # numpy scalars defer to the reflected operators

    def __init__(self, c: np.ndarray):
        self.c = c

    # -- construction -----------------------------------------------------
    @classmethod
    def variable(cls, coeffs: np.ndarray, n_params: int = 0, param: int | None = None):
        """A series with coefficients ``coeffs`` (shape ``(N+1, S)``).

        With ``param = p`` its derivative with respect to parameter p is 1.
        """
        c = np.zeros((1 + n_params,) + coeffs.shape, dtype=coeffs.dtype)
        c[0] = coeffs
        if param is not None:
            c[1 + param, 0] = 1.0
        return cls(c)

    # -- helpers ----------------------------------------------------------
    def _lift(self, other) -> TaylorJet:
        if isinstance(other, TaylorJet):
            return other
        c = np.zeros_like(self.c)
        c[0, 0] = other
        return TaylorJet(c)

    @property
    def value(self) -> np.ndarray:
        """Taylor coefficients of the value, shape ``(N+1, S)``."""
        return self.c[0]

    @property
    def grad(self) -> np.ndarray:
        """Taylor coefficients of the partials, shape ``(P, N+1, S)``."""
        return self.c[1:]

    def derivative(self) -> TaylorJet:
        """``d/dt`` (the top coefficient becomes unknown and is set to 0)."""
        n = self.c.shape[1]
        c = np.zeros_like(self.c)
        c[:, :-1] = self.c[:, 1:] * np.arange(1, n)[None, :, None]
        return TaylorJet(c)

    # -- arithmetic -------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, TaylorJet):
            return TaylorJet(self.c + other.c)
        c = self.c.copy()
        c[0, 0] += other
        return TaylorJet(c)

    __radd__ = __add__

    def __neg__(self):
        return TaylorJet(-self.c)

    def __pos__(self):
        return self

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if not isinstance(other, TaylorJet):
            return TaylorJet(self.c * other)
        a, b = self.c, other.c
        val = _conv(a[:1], b[:1])
        grad = _conv(a[:1], b[1:]) + _conv(a[1:], b[:1])
        return TaylorJet(np.concatenate([val, grad]))

    __rmul__ = __mul__

    def reciprocal(self) -> TaylorJet:
        v = self.c[0]
        r = np.zeros_like(v)
        r[0] = 1.0 / v[0]
        for k in range(1, v.shape[0]):
            r[k] = -np.sum(v[1 : k + 1] * r[k - 1 :: -1][: k], axis=0) * r[0]
        grad = -_conv(_conv(r[None], r[None]), self.c[1:])
        return TaylorJet(np.concatenate([r[None], grad]))

    def __truediv__(self, other):
        if not isinstance(other, TaylorJet):
            return TaylorJet(self.c / other)
        return self * other.reciprocal()

    def __rtruediv__(self, other):
        return self.reciprocal() * other

    def __pow__(self, n):
        if int(n) != n:
            raise TypeError("TaylorJet supports integer powers only")
        n = int(n)
        if n < 0:
            return self.reciprocal() ** (-n)
        out, base = self._lift(1.0), self
        while n:
            if n & 1:
                out = out * base
            n >>= 1
            if n:
                base = base * base
        return out

    def sincos(self) -> tuple[TaylorJet, TaylorJet]:
        v = self.c[0]
        s, c = np.zeros_like(v), np.zeros_like(v)
        s[0], c[0] = _elementwise("sin", v[0]), _elementwise("cos", v[0])
        for k in range(1, v.shape[0]):
            j = np.arange(1, k + 1)[:, None]
            s[k] = np.sum(j * v[1 : k + 1] * c[k - 1 :: -1][:k], axis=0) / k
            c[k] = -np.sum(j * v[1 : k + 1] * s[k - 1 :: -1][:k], axis=0) / k
        gs = _conv(c[None], self.c[1:])
        gc = -_conv(s[None], self.c[1:])
        return (
            TaylorJet(np.concatenate([s[None], gs])),
            TaylorJet(np.concatenate([c[None], gc])),
        )


def _elementwise(name: str, *args):
    """``numpy.<name>``, or ``mpmath.<name>`` elementwise on object arrays."""
    arrs = [np.asarray(a) for a in args]
    if any(a.dtype == object for a in arrs):
        import mpmath

        fn = {"arctan2": mpmath.atan2}.get(name) or getattr(mpmath, name)
        return np.frompyfunc(fn, len(args), 1)(*arrs)
    return getattr(np, name)(*arrs)


def _sin(a):
    return a.sincos()[0] if isinstance(a, TaylorJet) else _elementwise("sin", a)


def _cos(a):
    return a.sincos()[1] if isinstance(a, TaylorJet) else _elementwise("cos", a)


#: lambdify namespace that evaluates sympy expressions on :class:`TaylorJet`.
MODULE = {"sin": _sin, "cos": _cos}


def _series(coeffs: np.ndarray, n_params: int = 0, param: int | None = None) -> TaylorJet:
    return TaylorJet.variable(np.asarray(coeffs), n_params, param)


#: Working precisions: name -> numpy dtype.  ``longdouble`` is the x87 80-bit
#: format on x86-64 Linux (3 more digits than float64); ``mpmath`` uses object
#: arrays of ``mpmath.mpf`` at the current ``mpmath.mp.dps`` (slow, reference).
PRECISIONS = {"float64": np.float64, "longdouble": np.longdouble, "mpmath": object}


def _convert(a, precision: str) -> np.ndarray:
    """``a`` as an array of the working ``precision`` (exact from float64)."""
    try:
        dtype = PRECISIONS[precision]
    except KeyError:
        raise ValueError(
            f"unknown precision {precision!r}; expected one of {', '.join(PRECISIONS)}"
        ) from None
    a = np.asarray(a)
    if dtype is object:
        import mpmath

        conv = mpmath.mpf if a.dtype == object else (lambda v: mpmath.mpf(float(v)))
        out = np.empty(a.shape, dtype=object)
        for idx in np.ndindex(a.shape):
            out[idx] = conv(a[idx])
        return out
    return a.astype(dtype)


def _solve3(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``M x = b`` for a batch of 3x3 systems (Cramer's rule, any dtype).

    ``M`` has shape ``(S, 3, 3)``, ``b`` shape ``(S, 3)``.
    """
    def det(A):
        return (
            A[:, 0, 0] * (A[:, 1, 1] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 1])
            - A[:, 0, 1] * (A[:, 1, 0] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 0])
            + A[:, 0, 2] * (A[:, 1, 0] * A[:, 2, 1] - A[:, 1, 1] * A[:, 2, 0])
        )

    d = det(M)
    out = np.empty(b.shape, dtype=np.result_type(M, b))
    for j in range(3):
        Mj = M.copy()
        Mj[:, :, j] = b
        out[:, j] = det(Mj) / d
    return out


# ---------------------------------------------------------------------------
# The chart: ZYX Euler angles, metric, Christoffel symbols (symbolic)
# ---------------------------------------------------------------------------


def _rz(q):
    return sp.Matrix([[sp.cos(q), -sp.sin(q), 0], [sp.sin(q), sp.cos(q), 0], [0, 0, 1]])


def _ry(q):
    return sp.Matrix([[sp.cos(q), 0, sp.sin(q)], [0, 1, 0], [-sp.sin(q), 0, sp.cos(q)]])


def _rx(q):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(q), -sp.sin(q)], [0, sp.sin(q), sp.cos(q)]])


def _vee(M: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([M[2, 1], M[0, 2], M[1, 0]])


def _sym3(name: str) -> sp.Matrix:
    s = {
        (i, j): sp.Symbol(f"{name}_{min(i, j)}{max(i, j)}", real=True)
        for i in range(3)
        for j in range(3)
    }
    return sp.Matrix(3, 3, lambda i, j: s[(i, j)])


def _trig_reduce(M: sp.Matrix, angles) -> sp.Matrix:
    """Normal form of a matrix of polynomials in sin/cos of ``angles``.

    Exact: writes ``s_q = sin(q)``, ``c_q = cos(q)``, reduces modulo the
    ideal of ``s_q^2 + c_q^2 - 1`` (a Groebner basis already: the leading
    terms are coprime) and substitutes back.  Much cheaper than ``trigsimp``.
    """
    s = {q: sp.Dummy(f"s_{q}") for q in angles}
    c = {q: sp.Dummy(f"c_{q}") for q in angles}
    to_poly = {sp.sin(q): s[q] for q in angles} | {sp.cos(q): c[q] for q in angles}
    back = {s[q]: sp.sin(q) for q in angles} | {c[q]: sp.cos(q) for q in angles}
    gens = [v for q in angles for v in (s[q], c[q])]
    ideal = [s[q] ** 2 + c[q] ** 2 - 1 for q in angles]

    def red(e):
        e = sp.expand(e.xreplace(to_poly))
        if e == 0:
            return sp.S(0)
        _, r = sp.reduced(e, ideal, *gens, order="lex")
        return r.xreplace(back)

    return M.applyfunc(red)


@dataclass(frozen=True)
class Chart:
    """ZYX Euler-angle chart of SO(3) with a symbolic left-invariant metric.

    All fields are sympy objects in ``x = (psi, theta, phi)`` and the
    symmetric symbols ``J_ij``, ``Jinv_ij`` (i <= j).  ``gamma[i][j][k]`` is
    ``Gamma^i_jk``; ``dgamma[l][i][j][k]`` is ``d_l Gamma^i_jk``.
    """

    x: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    J: sp.Matrix
    Jinv: sp.Matrix
    R: sp.Matrix
    E: sp.Matrix
    Einv: sp.Matrix
    g: sp.Matrix
    ginv: sp.Matrix
    gamma: list
    dgamma: list

    @property
    def params(self) -> list[sp.Symbol]:
        """``J``, ``Jinv`` entries (upper triangles): the parameters of the lambdified functions."""
        return [self.J[i, j] for i in range(3) for j in range(i, 3)] + [
            self.Jinv[i, j] for i in range(3) for j in range(i, 3)
        ]


@cache
def chart() -> Chart:
    """Build the symbolic chart (cached)."""
    x = sp.symbols("psi theta phi", real=True)
    psi, theta, phi = x
    R = _rz(psi) * _ry(theta) * _rx(phi)
    # hat(E x') = R^T dR/dt: column q of E is vee(R^T dR/dq).
    E = sp.Matrix.hstack(*[_vee(_trig_reduce(R.T * R.diff(q), x)) for q in x])
    det = _trig_reduce(sp.Matrix([E.det()]), x)[0]  # -cos(theta)
    Einv = _trig_reduce(E.adjugate(), x) / det
    J, Jinv = _sym3("J"), _sym3("Jinv")
    g = E.T * J * E
    ginv = Einv * Jinv * Einv.T
    dg = [g.diff(q) for q in x]
    gamma = [
        [
            [
                sum(ginv[i, m] * (dg[j][m, k] + dg[k][m, j] - dg[m][j, k]) for m in range(3)) / 2
                for k in range(3)
            ]
            for j in range(3)
        ]
        for i in range(3)
    ]
    dgamma = [
        [[[gamma[i][j][k].diff(q) for k in range(3)] for j in range(3)] for i in range(3)]
        for q in x
    ]
    return Chart(tuple(x), J, Jinv, R, E, Einv, g, ginv, gamma, dgamma)


@cache
def _chart_functions() -> dict[str, Callable]:
    """Lambdified chart quantities ``f(psi, theta, phi, *params)`` (cached)."""
    ch = chart()
    args = list(ch.x) + ch.params
    flat = {
        "R": list(ch.R),
        "E": list(ch.E),
        "g": list(ch.g),
        "ginv": list(ch.ginv),
        "gamma": [e for a in ch.gamma for b in a for e in b],
        "dgamma": [e for a in ch.dgamma for b in a for c in b for e in c],
    }
    return {k: sp.lambdify(args, v, modules=[MODULE], cse=True) for k, v in flat.items()}


def _inv3(A: np.ndarray) -> np.ndarray:
    """Inverse of one 3x3 matrix by its adjugate (any dtype)."""
    cof = np.empty_like(A)
    for i in range(3):
        for j in range(3):
            r = [k for k in range(3) if k != i]
            c = [k for k in range(3) if k != j]
            minor = A[r[0], c[0]] * A[r[1], c[1]] - A[r[0], c[1]] * A[r[1], c[0]]
            cof[i, j] = minor if (i + j) % 2 == 0 else -minor
    det = sum(A[0, j] * cof[0, j] for j in range(3))
    return cof.T / det


def _reshape(flat: Sequence, *shape: int) -> list:
    if len(shape) == 1:
        return list(flat)
    step = len(flat) // shape[0]
    return [_reshape(flat[i * step : (i + 1) * step], *shape[1:]) for i in range(shape[0])]


_SHAPES = {
    "R": (3, 3),
    "E": (3, 3),
    "g": (3, 3),
    "ginv": (3, 3),
    "gamma": (3, 3, 3),
    "dgamma": (3, 3, 3, 3),
}


class _Geometry:
    """Chart quantities of inertia ``J`` at a (series-valued) point, in one precision."""

    def __init__(self, J, precision: str):
        J = np.asarray(J)
        if J.shape != (3, 3):
            raise ValueError("J must be a 3x3 matrix")
        J = _convert(J, precision)
        if np.any(J != J.T):
            raise ValueError("J must be symmetric")
        self.precision = precision
        self.J = J
        self.Jinv = _inv3(J)
        self.Jinv = (self.Jinv + self.Jinv.T) / 2
        self.params = [self.J[i, j] for i in range(3) for j in range(i, 3)]
        self.params += [self.Jinv[i, j] for i in range(3) for j in range(i, 3)]
        self.fns = _chart_functions()

    def convert(self, a) -> np.ndarray:
        return _convert(a, self.precision)

    def __call__(self, name: str, x: Sequence) -> list:
        return _reshape(self.fns[name](*x, *self.params), *_SHAPES[name])


def euler_zyx(x: np.ndarray) -> np.ndarray:
    """``R = Rz(psi) Ry(theta) Rx(phi)`` for angles ``x`` of shape ``(..., 3)``."""
    x = np.asarray(x, dtype=float)
    cps, sps = np.cos(x[..., 0]), np.sin(x[..., 0])
    cth, sth = np.cos(x[..., 1]), np.sin(x[..., 1])
    cph, sph = np.cos(x[..., 2]), np.sin(x[..., 2])
    R = np.empty(x.shape[:-1] + (3, 3))
    R[..., 0, 0] = cps * cth
    R[..., 0, 1] = cps * sth * sph - sps * cph
    R[..., 0, 2] = cps * sth * cph + sps * sph
    R[..., 1, 0] = sps * cth
    R[..., 1, 1] = sps * sth * sph + cps * cph
    R[..., 1, 2] = sps * sth * cph - cps * sph
    R[..., 2, 0] = -sth
    R[..., 2, 1] = cth * sph
    R[..., 2, 2] = cth * cph
    return R


def euler_zyx_angles(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_zyx` on the chart domain ``|theta| < pi/2`` (keeps the dtype)."""
    R = np.asarray(R)
    if R.dtype.kind not in "fO":
        R = R.astype(float)
    psi = _elementwise("arctan2", R[..., 1, 0], R[..., 0, 0])
    theta = _elementwise(
        "arctan2", -R[..., 2, 0], _elementwise("hypot", R[..., 2, 1], R[..., 2, 2])
    )
    phi = _elementwise("arctan2", R[..., 2, 1], R[..., 2, 2])
    return np.stack([psi, theta, phi], axis=-1)


# ---------------------------------------------------------------------------
# Jet maps between coordinates and the trivialised jets W_k
# ---------------------------------------------------------------------------


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _matvec(M, v):
    return [sum(M[i][j] * v[j] for j in range(3)) for i in range(3)]


def nabla_so3(xi, eta, J, Jinv):
    """``nabla^{so(3)}_xi eta = 1/2 (xi x eta - J^{-1}(J xi x eta + J eta x xi))``.

    The body connection of the paper's section "Rigid Body Actuation",
    written out independently of :mod:`sasaki.derive.so3`; works on floats,
    numpy arrays and :class:`TaylorJet` components.
    """
    J, Jinv = np.asarray(J).tolist(), np.asarray(Jinv).tolist()
    s = [p + q for p, q in zip(_cross(_matvec(J, xi), eta), _cross(_matvec(J, eta), xi))]
    return [(a - b) / 2 for a, b in zip(_cross(xi, eta), _matvec(Jinv, s))]


def _christoffel(G, u, v):
    """``Gamma(u, v)^i = Gamma^i_jk u^j v^k``."""
    return [sum(G[i][j][k] * u[j] * v[k] for j in range(3) for k in range(3)) for i in range(3)]


def _curve_series(xjets: np.ndarray, length: int) -> list[TaylorJet]:
    """The curve ``x(t)`` from jets ``x^(m)`` (shape ``(S, M, 3)``) as series."""
    S, M, _ = xjets.shape
    coeffs = np.zeros((3, length, S), dtype=xjets.dtype)
    for m in range(min(M, length)):
        coeffs[:, m, :] = xjets[:, m, :].T / _factorial(m)
    return [_series(coeffs[i]) for i in range(3)]


def _factorial(m: int) -> int:
    out = 1
    for i in range(2, m + 1):
        out *= i
    return out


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


def _as_batch(a: np.ndarray, tail: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    lead = a.shape[: a.ndim - len(tail)]
    if a.shape[a.ndim - len(tail) :] != tail:
        raise ValueError(f"expected trailing shape {tail}, got {a.shape}")
    return a.reshape((-1,) + tail), lead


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


@dataclass(frozen=True)
class CoordinateFunctional:
    """``L = sum_m w_m g(V_m, V_m)``, ``V_m = nabla^m_q' q'``, ``m < order``.

    ``weights(eps_values)`` returns ``(w_0, .., w_{order-1})``.
    """

    name: str
    label: str
    order: int
    weights: Callable[[Mapping[str, float]], tuple[float, ...]]
    params: tuple[str, ...]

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
    )
}


def _functional(name: str) -> CoordinateFunctional:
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
    as :class:`TaylorJet` s; ``xjets`` has shape ``(S, 2*order + 1, 3)`` (any
    dtype of :data:`PRECISIONS`).  The partial ``dL/dX_m^i`` is the forward
    derivative along parameter ``3m + i``, and ``(d/dt)^m`` of it at t = 0 is
    ``m!`` times its Taylor coefficient of order m along the curve, on which
    ``[t^k] x^(m)(t) = x^(m+k)/k!``.  Returns shape ``(S, 3)``.
    """
    xjets = np.asarray(xjets)
    S, M, _ = xjets.shape
    if M < 2 * order + 1:
        raise ValueError(f"need jets up to x^({2 * order}), got {M - 1}")
    n = order + 1  # Taylor length: the partials are needed to order `order`
    P = 3 * n
    X = []
    for m in range(n):
        row = []
        for i in range(3):
            coeffs = np.zeros((n, S), dtype=xjets.dtype)
            for k in range(n):
                coeffs[k] = xjets[:, m + k, i] / _factorial(k)
            row.append(_series(coeffs, P, 3 * m + i))
        X.append(row)
    grad = lagrangian(X).grad  # (P, n, S)
    el = np.zeros((S, 3), dtype=xjets.dtype)
    for m in range(n):
        for i in range(3):
            el[:, i] += (-1) ** m * _factorial(m) * grad[3 * m + i, m]
    return el


def _check_params(fn: CoordinateFunctional, eps_values: Mapping[str, float]) -> None:
    missing = [p for p in fn.params if p not in eps_values]
    if missing:
        raise ValueError(f"{fn.name} needs parameter(s) {', '.join(missing)}")


def _norm(v: np.ndarray) -> np.ndarray:
    return _elementwise("sqrt", np.sum(v * v, axis=-1))


def coordinate_top_derivative(
    functional: str,
    J,
    eps_values: Mapping[str, float] | None = None,
    precision: str = "longdouble",
    refine: int = 2,
) -> Callable[..., np.ndarray]:
    """``x^(2k)`` from the coordinate Euler-Lagrange equations of ``functional``.

    ``functional`` is one of :data:`COORDINATE_FUNCTIONALS` (``k = 2`` for
    cubics, eq. ``cubic_in_tension_variational_principle``; ``k = 3`` for
    quintics, eq. ``quintic_in_tension_variational_principle``), ``J`` a
    symmetric positive-definite 3x3 inertia, ``eps_values`` the tension
    parameters (``{"eps": ..}`` or ``{"eps1": .., "eps2": ..}``), ``precision``
    a key of :data:`PRECISIONS`.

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
    eps = {k: geo.convert(v)[()] for k, v in eps_values.items()}
    weights = fn.weights(eps)
    k = fn.order

    def lagrangian(X):
        x0 = X[0]
        g = geo("g", x0)
        G = geo("gamma", x0)
        dG = geo("dgamma", x0) if k > 2 else None
        return _lagrangian_value(fn, weights, X, g, G, dG)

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
    functional: str,
    J,
    eps_values: Mapping[str, float] | None = None,
    method: str = "so3",
    precision: str = "longdouble",
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``dW_n/dt`` at a trivialised state ``(R, W_0..W_n)``, through coordinates.

    ``n = 2`` for cubics and ``4`` for quintics.  The callable takes ``R``
    (shape ``(..., 3, 3)``, in the Euler chart's domain) and ``W`` (shape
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
            raise ValueError(f"{functional}: expected W of shape (..., {n + 1}, 3)")
        xj = coordinate_jets(R, W, J, method, precision)
        full = np.concatenate([xj, top(xj)[..., None, :]], axis=-2)
        out = trivialised_jets(full, J, n + 1, method, precision)[..., n + 1, :]
        return out.astype(float)

    return rhs
