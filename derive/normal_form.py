"""Covariant normal forms: the derived equations rewritten in curvature terms.

The engine's solved equations are exact but long: with ``J`` and ``Jinv``
independent symbols, ``J Jinv = I`` never cancels.  Every equation of the
paper is *tensorial*, so the covariant derivative of each state field,

    D_t f = f' + nabla_{Omega} f,

must be a combination, with rational coefficients, of tensorial terms in the
state fields: the fields themselves, ``R(a, b) c`` and ``(nabla_d R)(a, b) c``,
times even powers of the tension parameters.  Time rescaling ``t -> c t``
leaves every functional homogeneous, which fixes a weight for each field and
parameter (``W_k``: k+1, ``eta``, ``zeta``: 0, ``Lambda``, ``Upsilon``: 1,
``eps``, ``eps2``: 1, ``eps1``: 2) and limits the candidate terms.

:func:`fit` finds the coefficients by exact linear algebra
(:mod:`sasaki.derive.fitting`, shared with the paper check) on values at
random rational points (:mod:`sasaki.derive.exact`) and then *verifies* the
normal form against the raw derivation at fresh random points, exactly.  A
library too small to represent the derivation therefore raises; it cannot
produce a wrong normal form.  The normal forms feed the code generators (they
are short) and the paper check (they read like the paper).
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from . import fitting
from .exact import ExactSO3, Vec, algebra_of, compile_exact, random_point
from .fitting import ModularSO3, tensor_terms, to_mod
from .so3 import Inertia

__all__ = ["Atom", "Term", "NormalForm", "library", "fit"]


@dataclass(frozen=True)
class Atom:
    """A state field as a building block: name, LaTeX, weight, symbols."""

    name: str
    latex: str
    weight: int
    symbols: tuple[sp.Symbol, ...]


@dataclass(frozen=True)
class Term:
    """One tensorial term: ``kind`` in {"atom", "R", "dR"}, its atoms and eps monomial."""

    kind: str
    atoms: tuple[Atom, ...]
    eps: tuple[tuple[sp.Symbol, int], ...]  # (symbol, power)

    def eps_factor(self) -> sp.Expr:
        return sp.Mul(*[s**p for s, p in self.eps])

    def build(self, inertia: Inertia) -> sp.Matrix:
        v = [sp.Matrix(a.symbols) for a in self.atoms]
        if self.kind == "atom":
            out = v[0]
        elif self.kind == "R":
            out = inertia.curvature(v[0], v[1], v[2])
        else:
            out = inertia.nabla_curvature(v[0], v[1], v[2], v[3])
        return out * self.eps_factor()

    def exact(self, alg: ExactSO3, vals: dict) -> Vec:
        v = [tuple(vals[s] for s in a.symbols) for a in self.atoms]
        if self.kind == "atom":
            out = v[0]
        elif self.kind == "R":
            out = alg.curvature(*v)
        else:
            out = alg.nabla_curvature(*v)
        e = 1
        for s, p in self.eps:
            e *= vals[s] ** p
        return alg.scale(e, out)

    def latex(self) -> str:
        names = {"eps": r"\varepsilon", "eps1": r"\varepsilon_1", "eps2": r"\varepsilon_2"}
        eps = " ".join(f"{names[s.name]}^{{{p}}}" if p != 1 else names[s.name] for s, p in self.eps)
        a = [x.latex for x in self.atoms]
        if self.kind == "atom":
            body = a[0]
        elif self.kind == "R":
            body = rf"\mathcal{{R}}({a[0]}, {a[1]}){a[2]}"
        else:
            body = rf"(\nabla_{{{a[0]}}}\mathcal{{R}})({a[1]}, {a[2]}){a[3]}"
        return f"{eps} {body}".strip()


def library(atoms: list[Atom], weight: int, eps_weights: dict[sp.Symbol, int]) -> list[Term]:
    """Every candidate term of total ``weight``, simplest first (:func:`fitting.tensor_terms`)."""
    pairs = [(a, a.weight) for a in atoms]
    return [Term(kind, args, eps) for eps, kind, args in tensor_terms(pairs, {weight}, eps_weights)]


@dataclass
class NormalForm:
    """``target = sum_i coeff_i * term_i``, verified against the derivation."""

    terms: list[tuple[Fraction, Term]]
    checked_points: int

    def build(self, inertia: Inertia) -> sp.Matrix:
        out = sp.zeros(3, 1)
        for c, t in self.terms:
            out += sp.Rational(c.numerator, c.denominator) * t.build(inertia)
        return out

    def substitute(self, values: dict[sp.Symbol, sp.Expr]) -> NormalForm:
        """Drop terms whose eps factor vanishes under ``values`` (special cases eps = 0)."""
        keep = [(c, t) for c, t in self.terms if t.eps_factor().xreplace(values) != 0]
        return NormalForm(keep, self.checked_points)

    def latex(self) -> str:
        if not self.terms:
            return "0"
        parts = []
        for c, t in self.terms:
            sign = "-" if c < 0 else "+"
            a = abs(c)
            coef = (
                ""
                if a == 1
                else (
                    rf"\tfrac{{{a.numerator}}}{{{a.denominator}}}"
                    if a.denominator != 1
                    else str(a.numerator)
                )
            )
            parts.append(f"{sign} {coef}{t.latex()}")
        s = " ".join(parts)
        return s[2:] if s.startswith("+ ") else s


def _value(nf: NormalForm, alg: ExactSO3, vals: dict) -> Vec:
    z: Vec = (Fraction(0),) * 3  # type: ignore[assignment]
    for c, t in nf.terms:
        z = alg.add(z, alg.scale(c, t.exact(alg, vals)))
    return z


def _symbols(nf_terms: list[Term], target_symbols: list[sp.Symbol]) -> list[sp.Symbol]:
    return sorted(
        set(target_symbols)
        | {s for t in nf_terms for a in t.atoms for s in a.symbols}
        | {s for t in nf_terms for s, _ in t.eps},
        key=sp.default_sort_key,
    )


def fit(
    target: Callable[[dict], Vec],
    target_symbols: list[sp.Symbol],
    terms: list[Term],
    alg: ExactSO3,
    seed: int,
    verify_points: int = 8,
) -> NormalForm:
    """Exact coefficients of ``target`` in ``terms`` for the inertia of ``alg``.

    Fitted at ``len(terms) // 3 + 4`` random integer points (terms evaluated
    mod p, :class:`sasaki.derive.fitting.ModularSO3`) and verified with
    Fractions at ``verify_points`` fresh rational points.

    Raises
    ------
    sasaki.derive.fitting.FitError
        if no combination reproduces the target at the fitting points, or if
        the fitted combination fails at a fresh point.
    """
    rng = random.Random(seed)
    syms = _symbols(terms, target_symbols)
    malg = ModularSO3(alg)

    def samples():
        for _ in range(len(terms) // 3 + 4):
            _, vals = random_point(rng, syms, alg=alg, integers=True)
            mvals = {k: to_mod(v) for k, v in vals.items()}
            yield [t.exact(malg, mvals) for t in terms], target(vals)

    def holds(x: list[Fraction]) -> bool:
        nf = NormalForm([(c, t) for c, t in zip(x, terms) if c != 0], verify_points)
        for _ in range(verify_points):
            _, vals = random_point(rng, syms, alg=alg)
            if tuple(target(vals)) != _value(nf, alg, vals):
                return False
        return True

    x = fitting.fit(samples(), len(terms), holds)
    return NormalForm([(c, t) for c, t in zip(x, terms) if c != 0], verify_points)


def check(
    nf: NormalForm,
    target: Callable[[dict], Vec],
    target_symbols: list[sp.Symbol],
    inertia: Inertia,
    seed: int,
    points: int = 6,
) -> None:
    """Raise unless ``nf`` equals ``target`` at random exact points for ``inertia``."""
    rng = random.Random(seed)
    syms = _symbols([t for _, t in nf.terms], target_symbols)
    for _ in range(points):
        alg = algebra_of(inertia, rng)
        _, vals = random_point(rng, syms, alg=alg)
        y, z = tuple(target(vals)), _value(nf, alg, vals)
        if y != z:
            raise ValueError(f"normal form differs from the derivation: {y} != {z}")


def exact_target(expr: sp.Matrix) -> tuple[Callable[[dict], Vec], list[sp.Symbol]]:
    """Exact evaluator ``vals -> Vec`` of a 3-vector expression, and its symbols."""
    syms = sorted(expr.free_symbols, key=sp.default_sort_key)
    f = compile_exact(syms, list(expr))
    return (lambda vals: tuple(f(*[vals[s] for s in syms]))), syms
