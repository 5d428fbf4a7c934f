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
    (``L`` affine with fixed rational coefficients): generic, ``nabla R != 0``.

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

__all__ = ["Manifold", "MANIFOLDS", "taylor", "random_rational"]

#: Order of the metric's Taylor polynomial: Christoffel symbols of the Sasaki
#: metrics need the second derivatives of those of ``g`` at the point.
TAYLOR_ORDER = 3


def random_rational(rng: random.Random, lo: int = -4, hi: int = 4, den: int = 3) -> Fraction:
    """A small random rational ``p/q`` with ``lo <= p <= hi``, ``1 <= q <= den``.

    Small entries keep the exact arithmetic cheap; Schwartz-Zippel needs only
    that the points are not chosen from the identity being tested.
    """
    return Fraction(rng.randint(lo, hi), rng.randint(1, den))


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
        ``rng -> x0``: an exact rational point of the chart, length ``n``.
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
            at = {c: sp.Rational(v.numerator, v.denominator) for c, v in zip(self.coords, x0)}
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


#: The test manifolds, in the report's order.
MANIFOLDS: dict[str, Manifold] = {m.name: m for m in (_sphere(), _hyperbolic(), _graph(), _three())}


def _multi_indices(n: int, order: int):
    for k in range(order + 1):
        yield from itertools.combinations_with_replacement(range(n), k)


def taylor(manifold: Manifold, x0: list[Fraction], R: Ring) -> list[list[Poly]]:
    """The Taylor polynomial of order :data:`TAYLOR_ORDER` of ``g`` at ``x0``, in ``R``'s ``h``.

    Parameters
    ----------
    manifold : Manifold
    x0 : list of Fraction
        The point, length ``n``, in the chart's domain.
    R : Ring
        Its generators ``h`` are the displacement ``x - x0``.

    Returns
    -------
    list of list of Poly
        ``g(x0 + h)`` to order 3 in ``h``, shape ``(n, n)``.
    """
    n = manifold.n
    at = {c: sp.Rational(v.numerator, v.denominator) for c, v in zip(manifold.coords, x0)}
    h = R.gens["h"]
    out = [[R.zero] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            expr, p = manifold.metric[i, j], R.zero
            for alpha in _multi_indices(n, TAYLOR_ORDER):
                d = sp.diff(expr, *[manifold.coords[a] for a in alpha]) if alpha else expr
                c = sp.Rational(d.subs(at))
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
