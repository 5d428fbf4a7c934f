"""The chart (ZYX Euler angles, position) of SE(3): metric ``A^T I A`` and Christoffel symbols.

Coordinates ``q = (psi, theta, phi, p_0, p_1, p_2)``: the rotation
``R(x) = Rz(psi) Ry(theta) Rx(phi)`` of :mod:`.euler_chart` and the position
``p`` of ``g = [[R, p], [0, 1]]``.  The body twist ``xi = (omega, v)``
(rotation first, :mod:`sasaki.layouts`) of a curve ``q(t)`` is

    ``omega = E(x) x'``,  ``v = R(x)^T p'``,  i.e. ``xi = A(q) q'``,
    ``A = blockdiag(E(x), R(x)^T)``,

read off from ``g^-1 g' = [[R^T R', R^T p'], [0, 0]]``, so a left-invariant
metric ``<xi, eta> = xi^T I eta`` is, in the chart,

    ``g(q) = A(q)^T I A(q)``,  ``g^-1 = A^-1 I^-1 A^-T``.

``A`` depends on the angles only (a translation of the base point is a left
translation), so only ``d/dx_l``, ``l < 3``, act.  The Christoffel symbols
are those of ``g`` by the Koszul formula

    ``Gamma^i_jk = 1/2 g^il (d_j g_lk + d_k g_lj - d_l g_jk)``,

with ``d_l g = dA_l^T I A + A^T I dA_l``; ``A``, its first and second
partials and ``A^-1`` are derived symbolically once (:func:`frame`) and
lambdified, and everything after them is evaluated in the arithmetic of the
point (floats, ``longdouble``, mpmath or :class:`~.taylor.TaylorJet` s), so
that the Euler-Lagrange operator can take their derivatives exactly.
Nothing of the Lie algebra's connection (:mod:`sasaki.derive.lie`) is used:
this is plain Riemannian geometry of a metric in coordinates.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from .euler_chart import _trig_reduce, chart
from .taylor import MODULE, TaylorJet, _convert, _solve

__all__ = ["Frame", "frame", "SE3Geometry", "se3_matrix", "se3_coordinates"]

#: Number of chart coordinates (and the dimension of se(3)).
N = 6
#: The angle coordinates: the only ones the metric depends on.
ANGLES = (0, 1, 2)


@dataclass(frozen=True)
class Frame:
    """The symbolic frame of the chart: ``xi = A(q) q'`` and its partials.

    Attributes
    ----------
    x : tuple of sympy.Symbol
        The angles ``(psi, theta, phi)``.
    A, Ainv : sympy.Matrix (6, 6)
        ``blockdiag(E, R^T)`` and ``blockdiag(E^-1, R)``.
    dA : list of sympy.Matrix
        ``dA[l] = dA/dx_l``, ``l = 0..2``.
    ddA : list of list of sympy.Matrix
        ``ddA[l][m] = d^2 A/dx_l dx_m``.
    """

    x: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    A: sp.Matrix
    Ainv: sp.Matrix
    dA: list
    ddA: list


@cache
def frame() -> Frame:
    """Build the symbolic frame (cached)."""
    ch = chart()
    x = ch.x
    A = sp.diag(ch.E, ch.R.T)
    Ainv = sp.diag(ch.Einv, ch.R)
    dA = [_trig_reduce(A.diff(q), x) for q in x]
    ddA = [[_trig_reduce(dA[a].diff(q), x) for q in x] for a in range(3)]
    return Frame(tuple(x), A, Ainv, dA, ddA)


@cache
def _frame_functions() -> dict[str, Callable]:
    """Lambdified frame quantities ``f(psi, theta, phi)``, flat row-major lists (cached)."""
    fr = frame()
    flat = {
        "A": list(fr.A),
        "Ainv": list(fr.Ainv),
        "dA": [e for M in fr.dA for e in M],
        "ddA": [e for row in fr.ddA for M in row for e in M],
    }
    return {k: sp.lambdify(list(fr.x), v, modules=[MODULE], cse=True) for k, v in flat.items()}


def _zero(a) -> bool:
    """An exact zero of the frame (a structural zero, skipped in products)."""
    return not isinstance(a, TaylorJet) and a == 0


def _mm(A: Sequence[Sequence], B: Sequence[Sequence]) -> list[list]:
    """Matrix product of nested lists, skipping structural zeros."""
    n, m, p = len(A), len(B), len(B[0])
    out = []
    for i in range(n):
        row = []
        for j in range(p):
            acc = 0
            for k in range(m):
                if not (_zero(A[i][k]) or _zero(B[k][j])):
                    acc = acc + A[i][k] * B[k][j]
            row.append(acc)
        out.append(row)
    return out


def _T(A: Sequence[Sequence]) -> list[list]:
    return [list(r) for r in zip(*A)]


def _add(A, B, sign: int = 1) -> list[list]:
    return [[a + sign * b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def _sym(S: Sequence[Sequence]) -> list[list]:
    """``S + S^T``."""
    return _add(S, _T(S))


def _reshape(flat: Sequence, *shape: int) -> list:
    if len(shape) == 1:
        return list(flat)
    step = len(flat) // shape[0]
    return [_reshape(flat[i * step : (i + 1) * step], *shape[1:]) for i in range(shape[0])]


def _contract(mats: Sequence, u: Sequence) -> list[list]:
    """``sum_l u^l mats[l]`` over the angle indices (``mats`` indexed by angle)."""
    out = [[0] * N for _ in range(N)]
    for m, M in enumerate(mats):
        out = [[o if _zero(e) else o + u[m] * e for o, e in zip(ro, re)] for ro, re in zip(out, M)]
    return out


class SE3Geometry:
    """The chart's metric and connection for one left-invariant metric ``I``, in one precision.

    Parameters
    ----------
    I : (6, 6) array_like
        Symmetric positive definite, body twists ``(omega, v)``.
    precision : str
        A key of :data:`~.taylor.PRECISIONS`.
    """

    def __init__(self, I, precision: str = "longdouble"):  # noqa: E741 - the metric's name
        I = np.asarray(I)  # noqa: E741
        if I.shape != (N, N):
            raise ValueError(f"I must be a 6x6 matrix, got shape {I.shape}")
        if np.any(I != I.T):
            raise ValueError("I must be symmetric")
        self.precision = precision
        self.I = _convert(I, precision)
        eye = _convert(np.eye(N), precision)
        Iinv = _solve(np.broadcast_to(self.I, (N, N, N)).copy(), eye)
        self.Iinv = (Iinv + Iinv.T) / 2
        self.fns = _frame_functions()

    def convert(self, a) -> np.ndarray:
        return _convert(a, self.precision)

    def frame_at(self, angles: Sequence) -> dict[str, list]:
        """``A``, ``A^-1``, ``dA`` and ``ddA`` at the angles (numbers or Taylor jets)."""
        f = self.fns
        return {
            "A": _reshape(f["A"](*angles), N, N),
            "Ainv": _reshape(f["Ainv"](*angles), N, N),
            "dA": _reshape(f["dA"](*angles), 3, N, N),
            "ddA": _reshape(f["ddA"](*angles), 3, 3, N, N),
        }

    def metric(self, fr: dict) -> tuple[list, list]:
        """``g = A^T I A`` and ``g^-1 = A^-1 I^-1 A^-T`` at a frame."""
        A, Ainv = fr["A"], fr["Ainv"]
        g = _mm(_T(A), _mm(self.I.tolist(), A))
        ginv = _mm(Ainv, _mm(self.Iinv.tolist(), _T(Ainv)))
        return g, ginv

    def dmetric(self, fr: dict) -> list:
        """``d_l g = S_l + S_l^T``, ``S_l = A^T I dA_l``, for the angles ``l``."""
        AtI = _mm(_T(fr["A"]), self.I.tolist())
        return [_sym(_mm(AtI, dA)) for dA in fr["dA"]]

    def christoffel(self, ginv: list, dg: list) -> list:
        """``Gamma[i][j][k] = Gamma^i_jk`` from ``g^-1`` and the angle partials ``dg``."""
        K = _koszul(dg)
        return [
            [[_half_dot(ginv[i], K, j, k) for k in range(N)] for j in range(N)] for i in range(N)
        ]

    def christoffel_rate(self, fr: dict, ginv: list, dg: list, u: Sequence) -> list:
        """``sum_m u^m d_m Gamma^i_jk``: the rate of the Christoffel symbols along ``q' = u``.

        ``d_m g^-1 = -g^-1 (d_m g) g^-1`` and ``d_m d_j g = S + S^T`` with
        ``S = A^T I ddA_mj + dA_m^T I dA_j``, contracted with ``u`` first.
        """
        Il = self.I.tolist()
        Adot = _contract(fr["dA"], u)
        gdot = _contract(dg, u)
        ginv_dot = [[-e for e in r] for r in _mm(ginv, _mm(gdot, ginv))]
        AtI, AdtI = _mm(_T(fr["A"]), Il), _mm(_T(Adot), Il)
        dg_dot = [
            _sym(_add(_mm(AtI, _contract([fr["ddA"][m][j] for m in range(3)], u)),
                      _mm(AdtI, fr["dA"][j])))
            for j in range(3)
        ]  # fmt: skip
        K, Kdot = _koszul(dg), _koszul(dg_dot)
        return [
            [
                [_half_dot(ginv_dot[i], K, j, k) + _half_dot(ginv[i], Kdot, j, k) for k in range(N)]
                for j in range(N)
            ]
            for i in range(N)
        ]


def _koszul(dg: list) -> list:
    """``K[l][j][k] = d_j g_lk + d_k g_lj - d_l g_jk`` (``d_a`` zero for positions)."""

    def d(a: int, r: int, c: int):
        return dg[a][r][c] if a < len(dg) else 0

    return [
        [[d(j, l, k) + d(k, l, j) - d(l, j, k) for k in range(N)] for j in range(N)]
        for l in range(N)  # noqa: E741 - the index of the formula
    ]


def _half_dot(row: Sequence, K: list, j: int, k: int):
    acc = 0
    for l_, r in enumerate(row):
        e = K[l_][j][k]
        if not (_zero(r) or _zero(e)):
            acc = acc + r * e
    return acc / 2


def se3_matrix(q: np.ndarray) -> np.ndarray:
    """``g = [[R(x), p], [0, 1]]`` for chart points ``q`` of shape ``(..., 6)``."""
    from .euler_chart import euler_zyx

    q = np.asarray(q, dtype=float)
    g = np.zeros(q.shape[:-1] + (4, 4))
    g[..., :3, :3] = euler_zyx(q[..., :3])
    g[..., :3, 3] = q[..., 3:]
    g[..., 3, 3] = 1.0
    return g


def se3_coordinates(g: np.ndarray) -> np.ndarray:
    """The chart point ``(psi, theta, phi, p)`` of ``g`` (shape ``(..., 4, 4)``), same dtype."""
    from .euler_chart import euler_zyx_angles

    g = np.asarray(g)
    return np.concatenate([euler_zyx_angles(g[..., :3, :3]), g[..., :3, 3]], axis=-1)
