"""Evaluation of transcribed expressions: exactly at a point, or as sympy 3-vectors.

One recursive walk (:func:`_evaluate`) over the vocabulary of
:mod:`.vocabulary`, with two arithmetics: exact Fractions in the hat-free
algebra :class:`sasaki.derive.exact.ExactSO3`, and sympy matrices in the
symbolic algebra of :mod:`sasaki.derive.so3`.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction

import sympy as sp

from ..exact import ExactSO3, Vec
from ..so3 import Inertia
from ..so3 import cross as matrix_cross
from .vocabulary import is_leaf, is_op, is_vector, split_term


def _fscalar(e: sp.Expr, vals: dict) -> Fraction:
    if e.is_Rational:
        return Fraction(int(e.p), int(e.q))
    if isinstance(e, sp.Symbol):
        return Fraction(vals[e])
    if e.is_Mul:
        out = Fraction(1)
        for a in e.args:
            out *= _fscalar(a, vals)
        return out
    if e.is_Add:
        return sum((_fscalar(a, vals) for a in e.args), Fraction(0))
    if e.is_Pow and e.exp.is_Integer:
        return _fscalar(e.base, vals) ** int(e.exp)
    raise ValueError(f"not a polynomial scalar: {e}")


class _ExactOps:
    """Exact evaluation on Fraction 3-tuples (:class:`ExactSO3`)."""

    def __init__(self, alg: ExactSO3):
        self.alg = alg
        self.zero: Vec = (Fraction(0),) * 3  # type: ignore[assignment]

    def add(self, a, b):
        return self.alg.add(a, b)

    def scale(self, c, a):
        return self.alg.scale(c, a)

    def scalar(self, e, vals):
        return _fscalar(e, vals)

    def op(self, name, args):
        a = self.alg
        return {
            "cross": a.cross,
            "Rc": a.curvature,
            "dR": a.nabla_curvature,
            "nabla_so3": a.nabla,
        }[name](*args)


class _SymbolicOps:
    """Evaluation to sympy 3-vectors with the symbolic algebra of :mod:`sasaki.derive.so3`."""

    def __init__(self, inertia: Inertia):
        self.inertia = inertia
        self.zero = sp.zeros(3, 1)

    def add(self, a, b):
        return a + b

    def scale(self, c, a):
        return c * a

    def scalar(self, e, vals):
        return sp.sympify(e).xreplace(vals) if vals else e

    def op(self, name, args):
        i = self.inertia
        return {
            "cross": matrix_cross,
            "Rc": i.curvature,
            "dR": i.nabla_curvature,
            "nabla_so3": i.nabla,
        }[name](*args)


def _evaluate(e: sp.Expr, ops, leaf: Callable[[sp.Expr], object], vals: dict):
    e = sp.sympify(e)
    if e == 0:
        return ops.zero
    if e.is_Add:
        out = ops.zero
        for t in e.args:
            out = ops.add(out, _evaluate(t, ops, leaf, vals))
        return out
    if e.is_Mul:
        c, vec = split_term(e)
        return ops.scale(ops.scalar(c, vals), _evaluate(vec, ops, leaf, vals))
    if is_op(e):
        return ops.op(e.func.__name__, [_evaluate(a, ops, leaf, vals) for a in e.args])
    if is_leaf(e) and is_vector(e):
        return leaf(e)
    raise ValueError(f"cannot evaluate {e}")


def evaluate(expr: sp.Expr, alg: ExactSO3, leaf_values: dict, vals: dict) -> Vec:
    """Exact value of a transcribed vector expression.

    Parameters
    ----------
    expr : a vector expression in the vocabulary of :mod:`.vocabulary`.
    alg : the exact algebra of the inertia.
    leaf_values : leaf -> (3,) Fractions.
    vals : tension parameter -> Fraction.

    Returns
    -------
    (3,) Fractions.
    """
    return _evaluate(expr, _ExactOps(alg), leaf_values.__getitem__, vals)


def as_matrix(expr: sp.Expr, inertia: Inertia, leaf_matrices: dict) -> sp.Matrix:
    """The transcribed expression as a sympy (3, 1) vector, for the symbolic algebra ``inertia``."""
    return _evaluate(expr, _SymbolicOps(inertia), leaf_matrices.__getitem__, {})
