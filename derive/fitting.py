"""Exact fitting: rational coefficients of a target in a library of terms.

Both the covariant normal forms (:mod:`sasaki.derive.normal_form`) and the
corrected equations of the paper check (:mod:`sasaki.derive.paper_check`)
are found the same way: evaluate the target and every candidate term at
random exact rational points (:mod:`sasaki.derive.exact`), stack the three
components of each point as rows of a linear system ``A x = b`` and solve it
exactly.  This module owns the pieces:

* :func:`tensor_terms`: the candidate tensorial terms of given
  time-rescaling weights -- the fields, ``R(a, b) c`` and
  ``(nabla_d R)(a, b) c`` -- times even powers of the tension parameters
  (:func:`eps_monomials`);
* :func:`solve_mod` / :func:`reconstruct`: row reduction modulo the prime
  :data:`PRIME` (leftmost pivots, free columns zero, so a dependent library
  keeps its earliest terms) and rational reconstruction of the solution;
* :class:`ModularSO3`: the exact so(3) algebra over the integers mod
  :data:`PRIME`, to evaluate terms without Fraction arithmetic;
* :func:`fit`: the whole fit, which raises :class:`FitError` unless the
  solution exists, is made of small rationals and passes the caller's
  verification at fresh points.

Working modulo a prime is what keeps the elimination fast (Fraction entries
grow with every row operation); it cannot produce a wrong answer, because the
reconstructed rationals are always verified exactly by the caller.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from fractions import Fraction
from typing import TypeVar

import sympy as sp

from .exact import ExactSO3

__all__ = [
    "PRIME",
    "FitError",
    "ModularSO3",
    "EpsMonomial",
    "to_mod",
    "reconstruct",
    "solve_mod",
    "eps_monomials",
    "tensor_terms",
    "fit",
]

PRIME = 2**127 - 1  # a Mersenne prime: modular elimination, then rational reconstruction

#: ``((symbol, power), ...)`` with positive even powers; ``()`` is the monomial 1.
EpsMonomial = tuple[tuple[sp.Symbol, int], ...]

A = TypeVar("A")


class FitError(ValueError):
    """The library cannot represent the target, or the fit failed verification."""


def to_mod(x: Fraction | int) -> int:
    """``x`` as an integer mod :data:`PRIME` (the denominator must be prime to it)."""
    if type(x) is int:
        return x % PRIME
    return x.numerator % PRIME * pow(x.denominator, -1, PRIME) % PRIME


def reconstruct(a: int) -> Fraction | None:
    """The rational ``n/d`` with ``|n|, d < sqrt(p/2)`` congruent to ``a`` mod p, if any."""
    bound = int((PRIME // 2) ** 0.5)
    r0, r1, s0, s1 = PRIME, a % PRIME, 0, 1
    while r1 > bound:
        q = r0 // r1
        r0, r1, s0, s1 = r1, r0 - q * r1, s1, s0 - q * s1
    if s1 == 0 or abs(s1) > bound:
        return None
    return Fraction(r1, s1)


def solve_mod(
    rows: Sequence[Sequence[int]], rhs: Sequence[int], n_columns: int
) -> list[int] | None:
    """A solution mod p of ``rows x = rhs``, or None if the system is inconsistent.

    Parameters
    ----------
    rows : (n_rows, n_columns) integers mod :data:`PRIME`
    rhs : (n_rows,) integers mod :data:`PRIME`
    n_columns : number of unknowns (rows may be empty)

    Returns
    -------
    (n_columns,) integers mod p: the reduced row echelon solution, pivots as
    far left as possible and free columns zero.
    """
    m = n_columns
    aug = [list(r) + [b] for r, b in zip(rows, rhs)]
    pivots: list[int] = []
    r = 0
    for col in range(m):
        piv = next((i for i in range(r, len(aug)) if aug[i][col]), None)
        if piv is None:
            continue
        aug[r], aug[piv] = aug[piv], aug[r]
        inv = pow(aug[r][col], -1, PRIME)
        aug[r] = [x * inv % PRIME for x in aug[r]]
        ar = aug[r]
        for i in range(len(aug)):
            f = aug[i][col]
            if i != r and f:
                aug[i] = [(x - f * y) % PRIME for x, y in zip(aug[i], ar)]
        pivots.append(col)
        r += 1
        if r == len(aug):
            break
    if any(row[m] for row in aug[r:]):
        return None
    x = [0] * m
    for i, col in enumerate(pivots):
        x[col] = aug[i][m]
    return x


Sample = tuple[Sequence[Sequence[Fraction | int]], Sequence[Fraction | int]]


def fit(
    samples: Iterable[Sample], n_columns: int, holds: Callable[[list[Fraction]], bool]
) -> list[Fraction]:
    """Exact coefficients ``x`` with ``sum_j x_j col_j = y`` at every sample.

    Parameters
    ----------
    samples : ``(cols, y)`` per point: ``cols`` the ``n_columns`` term values
        (each a vector, e.g. a 3-tuple) and ``y`` the target's value, as
        Fractions or integers mod :data:`PRIME`; consumed completely before
        ``holds`` is called.
    n_columns : number of library terms.
    holds : verification of the candidate coefficients at fresh points.

    Returns
    -------
    (n_columns,) Fractions, zero on the columns the elimination left free.

    Raises
    ------
    FitError
        if no combination reproduces the samples, if the solution is not made
        of small rationals, or if ``holds`` rejects it.
    """
    rows: list[list[int]] = []
    rhs: list[int] = []
    for cols, y in samples:
        for i in range(len(y)):
            rows.append([to_mod(c[i]) for c in cols])
            rhs.append(to_mod(y[i]))
    xm = solve_mod(rows, rhs, n_columns)
    if xm is None:
        raise FitError("the term library cannot represent the target")
    x = [reconstruct(v) for v in xm]
    if any(v is None for v in x):
        raise FitError("the fitted coefficients are not small rationals")
    if not holds(x):  # type: ignore[arg-type]
        raise FitError("the fitted combination fails at a fresh point")
    return x  # type: ignore[return-value]


def eps_monomials(
    eps_weights: Mapping[sp.Symbol, int], max_weight: int
) -> list[tuple[int, EpsMonomial]]:
    """Even-power monomials in the tension parameters of weight ``<= max_weight``.

    Returns ``(weight, monomial)`` pairs sorted by weight, then by the
    symbols' names and powers (the monomial 1 first).  The parameters enter
    the functionals squared, so only even powers occur.
    """
    syms = sorted(eps_weights, key=lambda s: s.name)
    ranges = [range(0, max_weight // eps_weights[s] + 1, 2) for s in syms]
    out = []
    for powers in itertools.product(*ranges):
        w = sum(p * eps_weights[s] for s, p in zip(syms, powers))
        if w <= max_weight:
            out.append((w, tuple((s, p) for s, p in zip(syms, powers) if p)))
    return sorted(out, key=lambda x: (x[0], [(s.name, p) for s, p in x[1]]))


def tensor_terms(
    atoms: Sequence[tuple[A, int]],
    weights: Collection[int] | None,
    eps_weights: Mapping[sp.Symbol, int] | None = None,
) -> list[tuple[EpsMonomial, str, tuple[A, ...]]]:
    """Every candidate tensorial term of the given weights, simplest first.

    Parameters
    ----------
    atoms : ``(atom, weight)`` pairs: the fields the terms are built from.
    weights : the admissible total weights, or None for every weight and no
        tension factors (an equation that is not homogeneous).
    eps_weights : the weight of each tension parameter.

    Returns
    -------
    ``(eps, kind, args)`` per term, with ``kind`` one of ``"atom"`` (``args =
    (a,)``), ``"R"`` (``R(a, b) c``, ``args = (a, b, c)``) and ``"dR"``
    (``(nabla_d R)(a, b) c``, ``args = (d, a, b, c)``), grouped by tension
    monomial in :func:`eps_monomials` order.  Antisymmetry keeps ``a`` before
    ``b`` in the atoms' order; other dependencies (Bianchi identities) are
    left to the elimination, which keeps the earliest of dependent terms:
    curvature terms come with the lowest ``c`` first, as the paper writes
    ``R(x, y) q'`` where it can.
    """
    if weights is None:
        monomials = [(0, ())]
        admissible: Callable[[int], bool] = lambda w: True  # noqa: E731
    else:
        ws = set(weights)
        monomials = eps_monomials(eps_weights or {}, max(ws))
        admissible = ws.__contains__
    out: list[tuple[EpsMonomial, str, tuple[A, ...]]] = []
    pairs = list(itertools.combinations(atoms, 2))
    for we, eps in monomials:
        out += [(eps, "atom", (a,)) for a, w in atoms if admissible(w + we)]
        for c, wc in atoms:
            for (a, wa), (b, wb) in pairs:
                if admissible(wa + wb + wc + we):
                    out.append((eps, "R", (a, b, c)))
        for d, wd in atoms:
            for (a, wa), (b, wb) in pairs:
                for c, wc in atoms:
                    if admissible(wd + wa + wb + wc + we):
                        out.append((eps, "dR", (d, a, b, c)))
    return out


class ModularSO3(ExactSO3):
    """:class:`ExactSO3` over the integers mod :data:`PRIME`.

    Values are ints; ``scale`` accepts ints or Fractions.  Used only to *find*
    candidate coefficients quickly; results are verified with Fractions.
    """

    def __init__(self, alg: ExactSO3):
        self.J = [[to_mod(x) for x in row] for row in alg.J]
        self.Jinv = [[to_mod(x) for x in row] for row in alg.Jinv]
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
        c = to_mod(c) if isinstance(c, Fraction) else c
        return tuple(c * x % PRIME for x in a)

    def sub(self, a, b):
        return tuple((x - y) % PRIME for x, y in zip(a, b))

    def nabla(self, x, y):
        c = self.cross
        inner = self.add(c(self.mul(self.J, x), y), c(self.mul(self.J, y), x))
        return self.scale(self.half, self.sub(c(x, y), self.mul(self.Jinv, inner)))
