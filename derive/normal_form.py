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

:func:`fit` finds the coefficients by exact linear algebra on values at
random rational points (:mod:`sasaki.derive.exact`) and then *verifies* the
normal form against the raw derivation at fresh random points, exactly.  A
library too small to represent the derivation therefore raises; it cannot
produce a wrong normal form.  The normal forms feed the code generators (they
are short) and the paper check (they read like the paper).
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from .exact import ExactSO3, Vec, compile_exact, random_point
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


def _eps_monomials(eps_weights: dict[sp.Symbol, int], max_weight: int):
    """Even-power monomials in the tension parameters with weight <= max_weight."""
    syms = sorted(eps_weights, key=lambda s: s.name)
    ranges = [range(0, max_weight // eps_weights[s] + 1, 2) for s in syms]
    for powers in itertools.product(*ranges):
        w = sum(p * eps_weights[s] for s, p in zip(syms, powers))
        if w <= max_weight:
            yield w, tuple((s, p) for s, p in zip(syms, powers) if p)


def library(atoms: list[Atom], weight: int, eps_weights: dict[sp.Symbol, int]) -> list[Term]:
    """Every candidate term of total ``weight``, simplest first.

    Antisymmetry ``R(a, b) = -R(b, a)`` is used to keep ``a < b``; other
    dependencies (Bianchi identities) are left to the exact elimination.
    """
    out: list[Term] = []
    idx = {a.name: i for i, a in enumerate(atoms)}
    for we, eps in sorted(
        _eps_monomials(eps_weights, weight), key=lambda x: (x[0], [(s.name, p) for s, p in x[1]])
    ):
        w = weight - we
        out += [Term("atom", (a,), eps) for a in atoms if a.weight == w]
        # R(., .)c with the lowest c first: the paper writes R(x, y) q' where it can
        for c in atoms:
            for a, b in itertools.combinations(atoms, 2):
                if a.weight + b.weight + c.weight == w:
                    out.append(Term("R", (a, b, c), eps))
        for d in atoms:
            for a, b in itertools.combinations(atoms, 2):
                for c in atoms:
                    if d.weight + a.weight + b.weight + c.weight == w:
                        out.append(Term("dR", (d, a, b, c), eps))
    assert all(idx[t.atoms[1].name] < idx[t.atoms[2].name] for t in out if t.kind == "dR")
    return out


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


PRIME = 2**127 - 1  # a Mersenne prime: modular elimination, then rational reconstruction


def _mod(x: Fraction) -> int:
    return x.numerator % PRIME * pow(x.denominator, -1, PRIME) % PRIME


class _ModAlgebra(ExactSO3):
    """:class:`ExactSO3` over the integers mod :data:`PRIME` (fast fitting).

    Values are ints; ``scale`` accepts ints.  Used only to *find* candidate
    coefficients; the normal form is then verified with exact Fractions.
    """

    def __init__(self, alg: ExactSO3):
        self.J = [[_mod(x) for x in row] for row in alg.J]
        self.Jinv = [[_mod(x) for x in row] for row in alg.Jinv]
        self.half = pow(2, -1, PRIME)

    @staticmethod
    def cross(a, b):
        p = PRIME
        return (
            (a[1] * b[2] - a[2] * b[1]) % p,
            (a[2] * b[0] - a[0] * b[2]) % p,
            (a[0] * b[1] - a[1] * b[0]) % p,
        )

    @staticmethod
    def mul(M, a):
        return tuple((M[i][0] * a[0] + M[i][1] * a[1] + M[i][2] * a[2]) % PRIME for i in range(3))

    @staticmethod
    def add(*vs):
        return tuple(sum(v[i] for v in vs) % PRIME for i in range(3))

    @staticmethod
    def scale(c, a):
        c = _mod(c) if isinstance(c, Fraction) else c
        return tuple(c * x % PRIME for x in a)

    def sub(self, a, b):
        return tuple((x - y) % PRIME for x, y in zip(a, b))

    def nabla(self, x, y):
        c = self.cross
        inner = self.add(c(self.mul(self.J, x), y), c(self.mul(self.J, y), x))
        return self.scale(self.half, self.sub(c(x, y), self.mul(self.Jinv, inner)))


def _reconstruct(a: int) -> Fraction | None:
    """The rational n/d with |n|, d < sqrt(p/2) congruent to a mod p, if any."""
    bound = int((PRIME // 2) ** 0.5)
    r0, r1, s0, s1 = PRIME, a % PRIME, 0, 1
    while r1 > bound:
        q = r0 // r1
        r0, r1, s0, s1 = r1, r0 - q * r1, s1, s0 - q * s1
    if s1 == 0 or abs(s1) > bound:
        return None
    return Fraction(r1, s1)


def _solve_mod(rows: list[list[int]], rhs: list[int]) -> list[int] | None:
    """A solution mod p of ``rows x = rhs`` (free columns 0), or None if inconsistent."""
    m = len(rows[0])
    A = [r[:] + [b] for r, b in zip(rows, rhs)]
    pivots: list[int] = []
    r = 0
    for col in range(m):
        piv = next((i for i in range(r, len(A)) if A[i][col]), None)
        if piv is None:
            continue
        A[r], A[piv] = A[piv], A[r]
        inv = pow(A[r][col], -1, PRIME)
        A[r] = [x * inv % PRIME for x in A[r]]
        Ar = A[r]
        for i in range(len(A)):
            f = A[i][col]
            if i != r and f:
                A[i] = [(x - f * y) % PRIME for x, y in zip(A[i], Ar)]
        pivots.append(col)
        r += 1
        if r == len(A):
            break
    if any(row[m] for row in A[r:]):
        return None
    x = [0] * m
    for i, col in enumerate(pivots):
        x[col] = A[i][m]
    return x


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

    Raises if no combination reproduces the target at the fitting points, or
    if the fitted combination fails at fresh points.
    """
    rng = random.Random(seed)
    syms = _symbols(terms, target_symbols)
    n_fit = len(terms) // 3 + 4
    rows: list[list[int]] = []
    rhs: list[int] = []
    malg = _ModAlgebra(alg)
    for _ in range(n_fit):
        _, vals = random_point(rng, syms, alg=alg, integers=True)
        mvals = {k: _mod(v) for k, v in vals.items()}
        cols = [t.exact(malg, mvals) for t in terms]
        y = target(vals)
        for i in range(3):
            rows.append([c[i] for c in cols])
            rhs.append(_mod(y[i]))
    xm = _solve_mod(rows, rhs) if terms else []
    if xm is None or (not terms and any(rhs)):
        raise ValueError("the term library cannot represent the derived equation")
    x = [_reconstruct(v) for v in xm]
    if any(v is None for v in x):
        raise ValueError("normal-form coefficients are not small rationals")
    nf = NormalForm([(c, t) for c, t in zip(x, terms) if c != 0], verify_points)
    for _ in range(verify_points):
        _, vals = random_point(rng, syms, alg=alg)
        if tuple(target(vals)) != _value(nf, alg, vals):
            raise ValueError("normal form fails verification at a fresh random point")
    return nf


def check(
    nf: NormalForm,
    target: Callable[[dict], Vec],
    target_symbols: list[sp.Symbol],
    inertia: Inertia,
    seed: int,
    points: int = 6,
) -> None:
    """Raise unless ``nf`` equals ``target`` at random exact points for ``inertia``."""
    from .exact import algebra_of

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
