"""The test manifolds: Riemannian metrics in coordinates that share no symmetry with SO(3).

Each :class:`Manifold` is a metric ``g(x)`` (a sympy matrix of rational
functions of the coordinates) and a sampler of exact rational points of its
chart.  The paper's results are stated for an arbitrary Riemannian manifold
``M`` ("Connection Maps"); these are the cases on which they are judged:

``S2``
    the round unit sphere in stereographic coordinates,
    ``g = 4/(1 + |x|^2)^2 I`` (curvature +1);
``H2``
    the hyperbolic plane, upper half-plane ``g = I/x_2^2`` (curvature -1);
``graph``
    the graph of ``f(x1, x2) = x1^2 x2/2 + x2^3/6 + x1 x2``,
    ``g = I + grad f grad f^T``: non-constant Gaussian curvature, no isometry;
``M3``
    a 3-manifold with the polynomial metric ``g = I + L(x) L(x)^T``
    (``L`` affine with fixed rational coefficients): generic, ``nabla R != 0``;
``SE2``
    the group SE(2) in coordinates ``(x, y, theta)``, ``g = [[R(theta), p],
    [0, 1]]``, with the left-invariant metric of a full SPD 3x3 ``I`` that
    couples rotation and translation (:data:`SE2_METRIC`): the body twist
    ``(omega, v_x, v_y) = A(theta) (x', y', theta')`` (``omega = theta'``,
    ``v = R(theta)^T p'``, the basis of :mod:`sasaki.derive.lie.instances`)
    and ``g = A^T I A``.  Not a product and not locally symmetric
    (``nabla R != 0``).  Its points have ``theta = 2 atan(u)`` with ``u``
    rational, so that ``cos theta`` and ``sin theta`` and every Taylor
    coefficient of ``g`` are rational.

Only the Taylor polynomial of order 3 of ``g`` at each point is used
(:func:`taylor`): it determines everything evaluated at the point.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from .series import Poly, Ring

__all__ = ["Manifold", "MANIFOLDS", "SE2_METRIC", "taylor", "random_rational", "exact"]

#: Order of the metric's Taylor polynomial: Christoffel symbols of the Sasaki
#: metrics need the second derivatives of those of ``g`` at the point.
TAYLOR_ORDER = 3


def random_rational(rng: random.Random, lo: int = -4, hi: int = 4, den: int = 3) -> Fraction:
    """A small random rational ``p/q`` with ``lo <= p <= hi``, ``1 <= q <= den``.

    Small entries keep the exact arithmetic cheap; Schwartz-Zippel needs only
    that the points are not chosen from the identity being tested.
    """
    return Fraction(rng.randint(lo, hi), rng.randint(1, den))


def exact(v) -> sp.Expr:
    """A point's coordinate as an exact sympy number (a Fraction, or such as ``2 atan(u)``)."""
    if isinstance(v, Fraction):
        return sp.Rational(v.numerator, v.denominator)
    return sp.sympify(v)


def _rational_value(e: sp.Expr) -> sp.Rational:
    """``e`` at a point as a rational: trigonometric values of ``2 atan(u)`` are expanded."""
    if not e.is_Rational:
        e = sp.expand_trig(e)
    return sp.Rational(e)


@dataclass(frozen=True)
class Manifold:
    """A Riemannian manifold given by a metric in one chart.

    Attributes
    ----------
    name : str
        Short identifier (the report's column).
    title : str
        What it is, for the report.
    coords : tuple of sympy.Symbol
        The chart's coordinates, length ``n``.
    metric : sympy.Matrix
        ``g(x)``, shape ``(n, n)``, symmetric positive definite on the sampled points.
    sample : callable
        ``rng -> x0``: an exact point of the chart, length ``n`` (Fractions, or
        sympy numbers where the metric's Taylor coefficients stay rational).
    constant_curvature : bool
        Whether ``nabla R = 0`` (terms in ``nabla R`` are then invisible).
    avoid : sympy.Expr
        Points where it vanishes are resampled (for the graph: the parabolic
        curve, where the curvature vanishes at the point and a check of
        curvature terms there would prove nothing).
    """

    name: str
    title: str
    coords: tuple[sp.Symbol, ...]
    metric: sp.Matrix
    sample: Callable[[random.Random], list[Fraction]]
    constant_curvature: bool
    avoid: sp.Expr = sp.Integer(1)

    @property
    def n(self) -> int:
        return len(self.coords)

    def point(self, rng: random.Random) -> list[Fraction]:
        """A random exact point of the chart, off the zero set of :attr:`avoid`."""
        for _ in range(100):
            x0 = self.sample(rng)
            at = {c: exact(v) for c, v in zip(self.coords, x0)}
            if self.avoid.subs(at) != 0:
                return x0
        raise RuntimeError(f"no point of {self.name} off {self.avoid} = 0 in 100 samples")


def _sphere() -> Manifold:
    x = sp.symbols("x1 x2", real=True)
    conf = 4 / (1 + x[0] ** 2 + x[1] ** 2) ** 2
    return Manifold(
        "S2",
        "round unit sphere, stereographic chart, g = 4/(1+|x|^2)^2 I",
        x,
        conf * sp.eye(2),
        lambda rng: [random_rational(rng, -3, 3) for _ in range(2)],
        True,
    )


def _hyperbolic() -> Manifold:
    x = sp.symbols("x1 x2", real=True)
    return Manifold(
        "H2",
        "hyperbolic plane, upper half-plane chart, g = I/x2^2",
        x,
        sp.eye(2) / x[1] ** 2,
        lambda rng: [random_rational(rng, -3, 3), Fraction(rng.randint(1, 6), rng.randint(1, 3))],
        True,
    )


def _graph() -> Manifold:
    x = sp.symbols("x1 x2", real=True)
    f = x[0] ** 2 * x[1] / 2 + x[1] ** 3 / 6 + x[0] * x[1]
    grad = sp.Matrix([sp.diff(f, c) for c in x])
    return Manifold(
        "graph",
        "graph of f = x1^2 x2/2 + x2^3/6 + x1 x2 in R^3, g = I + grad f grad f^T",
        x,
        sp.eye(2) + grad * grad.T,
        lambda rng: [random_rational(rng, -2, 2) for _ in range(2)],
        False,
        # Gaussian curvature (f11 f22 - f12^2)/(1 + |grad f|^2)^2
        sp.diff(f, x[0], 2) * sp.diff(f, x[1], 2) - sp.diff(f, x[0], x[1]) ** 2,
    )


def _three() -> Manifold:
    x = sp.symbols("x1 x2 x3", real=True)
    R = sp.Rational
    # affine L with unrelated rational coefficients: no symmetry survives
    L = sp.Matrix(
        [
            [x[0] + R(1, 2) * x[2], R(1, 3) * x[1], R(1, 2)],
            [R(1, 4) - x[2], R(2, 3) * x[0] - x[1], R(1, 5) * x[2]],
            [R(1, 3) * x[1], R(1, 2) + R(1, 2) * x[2], x[0] - R(1, 4) * x[1]],
        ]
    )
    return Manifold(
        "M3",
        "3-manifold, g = I + L(x) L(x)^T with L affine (generic, nabla R != 0)",
        x,
        (sp.eye(3) + L * L.T).applyfunc(sp.expand),
        lambda rng: [random_rational(rng, -2, 2) for _ in range(3)],
        False,
    )


#: The left-invariant metric of ``SE2`` on twists ``(omega, v_x, v_y)``: SPD (leading
#: minors 2, 23/4, 97/12), every entry nonzero, so rotation and translation couple.
SE2_METRIC = sp.Matrix(
    [
        [2, sp.Rational(1, 2), sp.Rational(-1, 3)],
        [sp.Rational(1, 2), 3, sp.Rational(1, 4)],
        [sp.Rational(-1, 3), sp.Rational(1, 4), sp.Rational(3, 2)],
    ]
)


def _se2() -> Manifold:
    x = sp.symbols("x y theta", real=True)
    c, s = sp.cos(x[2]), sp.sin(x[2])
    # rows: omega = theta', v = R(theta)^T p'
    A = sp.Matrix([[0, 0, 1], [c, s, 0], [-s, c, 0]])
    return Manifold(
        "SE2",
        "the group SE(2) in (x, y, theta), left-invariant g = A^T I A with a full SPD I "
        "coupling rotation and translation (not a product, nabla R != 0)",
        x,
        (A.T * SE2_METRIC * A).applyfunc(sp.expand),
        lambda rng: [
            random_rational(rng, -3, 3),
            random_rational(rng, -3, 3),
            2 * sp.atan(sp.Rational(rng.randint(-4, 4), rng.randint(1, 3))),
        ],
        False,
    )


#: The test manifolds, in the report's order.
MANIFOLDS: dict[str, Manifold] = {
    m.name: m for m in (_sphere(), _hyperbolic(), _graph(), _three(), _se2())
}


def _multi_indices(n: int, order: int):
    for k in range(order + 1):
        yield from itertools.combinations_with_replacement(range(n), k)


def taylor(manifold: Manifold, x0: list[Fraction], R: Ring) -> list[list[Poly]]:
    """The Taylor polynomial of order :data:`TAYLOR_ORDER` of ``g`` at ``x0``, in ``R``'s ``h``.

    Parameters
    ----------
    manifold : Manifold
    x0 : list
        The point, length ``n``, in the chart's domain (see :attr:`Manifold.sample`).
    R : Ring
        Its generators ``h`` are the displacement ``x - x0``.

    Returns
    -------
    list of list of Poly
        ``g(x0 + h)`` to order 3 in ``h``, shape ``(n, n)``.
    """
    n = manifold.n
    at = {c: exact(v) for c, v in zip(manifold.coords, x0)}
    h = R.gens["h"]
    out = [[R.zero] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            expr, p = manifold.metric[i, j], R.zero
            for alpha in _multi_indices(n, TAYLOR_ORDER):
                d = sp.diff(expr, *[manifold.coords[a] for a in alpha]) if alpha else expr
                c = _rational_value(d.subs(at))
                if c == 0:
                    continue
                counts = [alpha.count(a) for a in range(n)]
                mono = R.const(1)
                for a, e in enumerate(counts):
                    mono *= h[a] ** e
                p += (
                    R.const(Fraction(int(c.p), int(c.q)) / math.prod(map(math.factorial, counts)))
                    * mono
                )
            out[i][j] = out[j][i] = p
    return out
