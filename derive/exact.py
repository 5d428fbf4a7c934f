"""Exact rational evaluation: the pipeline's way of deciding identities.

Two polynomial expressions that agree at random exact rational points agree
identically with overwhelming probability (Schwartz-Zippel); a disagreement
is certain.  This module provides

* :func:`compile_exact`: a sympy expression (list) -> a Python function on
  :class:`fractions.Fraction` inputs, evaluated after one ``cse`` pass;
* :class:`ExactSO3`: hat-free so(3) algebra (cross, J-products, the
  connection, curvature and its covariant derivative) on Fraction 3-tuples,
  an implementation independent of the symbolic one in
  :mod:`sasaki.derive.so3`;
* :func:`random_point`: a seeded random rational SPD inertia, its exact
  inverse, and rational values for any list of symbols.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Iterable, Sequence
from fractions import Fraction

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["compile_exact", "ExactSO3", "algebra_of", "random_spd", "random_point", "Vec"]

Vec = tuple[Fraction, Fraction, Fraction]


class _FractionPrinter(PythonCodePrinter):
    """Prints rationals as exact Fractions (PythonCodePrinter gives floats)."""

    def _print_Rational(self, expr: sp.Rational) -> str:
        return f"_F({expr.p}, {expr.q})"

    def _print_Integer(self, expr: sp.Integer) -> str:
        return str(expr.p)

    def _print_Half(self, expr) -> str:
        return "_F(1, 2)"

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        b, e = expr.as_base_exp()
        if e.is_Integer and e > 0:
            return f"({self._print(b)})**{e}"
        if e.is_Integer and e < 0:
            return f"(1/_F({self._print(b)}))**{-e}"
        raise ValueError(f"non-polynomial power {expr} in exact evaluation")


def compile_exact(args: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Callable[..., list]:
    """Compile ``exprs`` (in ``args``) to ``f(*values) -> list`` of exact values."""
    reps, reduced = sp.cse(list(exprs), order="canonical", symbols=sp.numbered_symbols("_c"))
    pr = _FractionPrinter()
    names = [f"_a{i}" for i in range(len(args))]
    sub = dict(zip(args, sp.symbols(names)))
    lines = [f"def _f({', '.join(names)}):"]
    for s, e in reps:
        lines.append(f"    {s} = {pr.doprint(e.xreplace(sub))}")
    lines.append(f"    return [{', '.join(pr.doprint(e.xreplace(sub)) for e in reduced)}]")
    ns: dict = {"_F": Fraction}
    exec("\n".join(lines), ns)  # noqa: S102 - code generated from our own expressions
    return ns["_f"]


def random_spd(rng: random.Random, identity: bool = False) -> list[list[Fraction]]:
    """A random full symmetric positive-definite rational 3x3 matrix (or I)."""
    if identity:
        return [[Fraction(int(i == j)) for j in range(3)] for i in range(3)]
    A = [[Fraction(rng.randint(-9, 9), rng.randint(1, 7)) for _ in range(3)] for _ in range(3)]
    return [
        [
            sum(A[i][k] * A[j][k] for k in range(3)) + (Fraction(1) if i == j else 0)
            for j in range(3)
        ]
        for i in range(3)
    ]


def _inv3(M: list[list[Fraction]]) -> list[list[Fraction]]:
    a, b, c = M[0]
    d, e, f = M[1]
    g, h, i = M[2]
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if det == 0:
        raise ZeroDivisionError("singular matrix")
    adj = [
        [e * i - f * h, c * h - b * i, b * f - c * e],
        [f * g - d * i, a * i - c * g, c * d - a * f],
        [d * h - e * g, b * g - a * h, a * e - b * d],
    ]
    return [[x / det for x in row] for row in adj]


class ExactSO3:
    """so(3) with metric J on exact rational 3-tuples (paper, "Rigid Body Actuation")."""

    def __init__(self, J: list[list[Fraction]]):
        self.J = J
        self.Jinv = _inv3(J)

    @staticmethod
    def cross(a: Vec, b: Vec) -> Vec:
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    @staticmethod
    def mul(M, a: Vec) -> Vec:
        return tuple(M[i][0] * a[0] + M[i][1] * a[1] + M[i][2] * a[2] for i in range(3))  # type: ignore[return-value]

    @staticmethod
    def add(*vs: Vec) -> Vec:
        return tuple(sum(v[i] for v in vs) for i in range(3))  # type: ignore[return-value]

    @staticmethod
    def scale(c, a: Vec) -> Vec:
        return (c * a[0], c * a[1], c * a[2])

    def sub(self, a: Vec, b: Vec) -> Vec:
        return (a[0] - b[0], a[1] - b[1], a[2] - b[2])

    def nabla(self, x: Vec, y: Vec) -> Vec:
        c = self.cross
        inner = self.add(c(self.mul(self.J, x), y), c(self.mul(self.J, y), x))
        return self.scale(Fraction(1, 2), self.sub(c(x, y), self.mul(self.Jinv, inner)))

    def curvature(self, x: Vec, y: Vec, z: Vec) -> Vec:
        n = self.nabla
        return self.sub(self.sub(n(x, n(y, z)), n(y, n(x, z))), n(self.cross(x, y), z))

    def nabla_curvature(self, d: Vec, a: Vec, b: Vec, c: Vec) -> Vec:
        n, R = self.nabla, self.curvature
        out = n(d, R(a, b, c))
        for t in (R(n(d, a), b, c), R(a, n(d, b), c), R(a, b, n(d, c))):
            out = self.sub(out, t)
        return out


def algebra_of(inertia, rng: random.Random) -> ExactSO3:
    """The exact algebra of a concrete inertia, or of a random one if it is symbolic."""
    if inertia.is_numeric:
        return ExactSO3(
            [
                [Fraction(int(sp.fraction(x)[0]), int(sp.fraction(x)[1])) for x in row]
                for row in inertia.J.tolist()
            ]
        )
    return ExactSO3(random_spd(rng))


def random_point(
    rng: random.Random,
    symbols: Iterable[sp.Symbol],
    identity: bool = False,
    alg: ExactSO3 | None = None,
    integers: bool = False,
) -> tuple[ExactSO3, dict[sp.Symbol, Fraction]]:
    """Random exact values: inertia (``J_ij``/``Jinv_ij`` symbols set consistently) and the rest.

    Symbols named ``J_ij`` / ``Jinv_ij`` get the entries of a random SPD J and
    its exact inverse; ``eps*`` and other positive symbols (the parameters) get
    positive rationals; all others get random
    rationals.
    """
    if alg is None:
        alg = ExactSO3(random_spd(rng, identity))
    vals: dict[sp.Symbol, Fraction] = {}
    for s in symbols:
        n = s.name
        if n.startswith("Jinv_"):
            vals[s] = alg.Jinv[int(n[5])][int(n[6])]
        elif n.startswith("J_"):
            vals[s] = alg.J[int(n[2])][int(n[3])]
        elif n.startswith("eps") or s.is_positive:
            vals[s] = Fraction(rng.randint(1, 9), 1 if integers else rng.randint(1, 5))
        elif integers:  # small integers keep exact arithmetic cheap when fitting
            vals[s] = Fraction(rng.randint(-9, 9))
        else:
            vals[s] = Fraction(rng.randint(-20, 20), rng.randint(1, 9))
    return alg, vals
