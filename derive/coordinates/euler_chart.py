"""The ZYX Euler-angle chart of SO(3): metric ``g = E^T J E`` and Christoffel symbols.

``R(x) = Rz(psi) Ry(theta) Rx(phi)``; ``E(x)`` is read off symbolically from
``hat(E(x) x') = R^T dR/dt``, the metric of inertia ``J`` is
``g(x) = E(x)^T J E(x)`` and ``Gamma^i_jk`` and ``d_l Gamma^i_jk`` are
derived from it symbolically (:func:`chart`), then lambdified for numeric and
:class:`~sasaki.derive.coordinates.taylor.TaylorJet` evaluation
(:class:`_Geometry`).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from .taylor import MODULE, _convert, _elementwise

__all__ = ["Chart", "chart", "euler_zyx", "euler_zyx_angles"]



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


def _matvec(M, v):
    return [sum(M[i][j] * v[j] for j in range(3)) for i in range(3)]


def _christoffel(G, u, v):
    """``Gamma(u, v)^i = Gamma^i_jk u^j v^k``."""
    return [sum(G[i][j][k] * u[j] * v[k] for j in range(3) for k in range(3)) for i in range(3)]
