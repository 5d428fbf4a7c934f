"""The corrected equation of a printed one that DIFFERS, computed by exact fitting.

The printed residual is fitted exactly (:func:`sasaki.derive.fitting.fit`) on
a library of terms in the paper's variables -- nested cross products for
bi-invariant forms (:func:`cross_library`), curvature terms for covariant
ones (:func:`covariant_library`) -- with the printed terms first, so that
the correction reads as a change of the printed coefficients, and is then
verified at fresh states.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from ..exact import ExactSO3, Vec
from ..fitting import FitError, eps_monomials, tensor_terms
from ..fitting import fit as fit_exact
from .canonical import corrected, monomials, weight_of
from .evaluate import evaluate
from .flow import Context, residuals
from .vocabulary import Printed, Rc, cross, dR, is_leaf, is_op, leaves, sort_key, split_term

#: ``target(alg, vals, leaf values) -> (3,) Fractions``: the residual to fit.
Target = Callable[[ExactSO3, dict, dict], Vec]


def _rational(c: Fraction) -> sp.Rational:
    return sp.Rational(c.numerator, c.denominator)


def fit(
    target: Target,
    library: Sequence[sp.Expr],
    ctx: Context,
    seed: int,
    verify: int = 8,
    verify_ctxs: Sequence[Context] = (),
) -> list[tuple[sp.Rational, sp.Expr]]:
    """Exact ``target = sum c_i library_i``: the nonzero ``(c_i, library_i)``.

    Fitted at ``len(library) // 3 + 6`` states of ``ctx`` and verified at
    ``verify`` fresh states of ``ctx`` and of each of ``verify_ctxs``.

    Raises
    ------
    sasaki.derive.fitting.FitError
        if the library cannot represent the target or the fit is not verified.
    """
    n_fit = len(library) // 3 + 6
    samples = (
        ([evaluate(t, alg, lv, vals) for t in library], target(alg, vals, lv))
        for alg, vals, lv in ctx.points(seed, n_fit)
    )

    def holds(x: list[Fraction]) -> bool:
        expr = sp.Add(*[_rational(c) * t for c, t in zip(x, library) if c != 0])
        for k, c in enumerate((ctx, *verify_ctxs)):
            for alg, vals, lv in c.points(seed + 1000 + k, verify):
                if tuple(target(alg, vals, lv)) != evaluate(expr, alg, lv, vals):
                    return False
        return True

    x = fit_exact(samples, len(library), holds)
    return [(_rational(c), t) for c, t in zip(x, library) if c != 0]


def covariant_library(
    atoms: Sequence[tuple[sp.Expr, int]],
    weights: Iterable[int] | None,
    eps_w: dict[sp.Symbol, int] | None = None,
) -> list[sp.Expr]:
    """Atoms, ``R(a, b)c`` and ``(nabla_x R)(a, b)c`` (a before b) of the given weights.

    ``weights=None`` keeps every weight (for the inhomogeneous 2-jet lift).
    """
    build = {"atom": lambda a: a, "R": Rc, "dR": dR}
    return [
        sp.Mul(*[s**p for s, p in eps]) * build[kind](*args)
        for eps, kind, args in tensor_terms(
            atoms, None if weights is None else set(weights), eps_w or {}
        )
    ]


def _cross_trees(
    atoms: Sequence[tuple[sp.Expr, int]], weight: int, max_degree: int
) -> dict[tuple[int, int], list[sp.Expr]]:
    """(weight, degree) -> nested cross products of the atoms, up to antisymmetry."""
    by: dict[tuple[int, int], list[sp.Expr]] = {}
    for a, w in atoms:
        by.setdefault((w, 1), []).append(a)
    for deg in range(2, max_degree + 1):
        for d1 in range(1, deg // 2 + 1):
            d2 = deg - d1
            for (w1, dd1), t1s in list(by.items()):
                if dd1 != d1:
                    continue
                for (w2, dd2), t2s in list(by.items()):
                    if dd2 != d2 or w1 + w2 > weight:
                        continue
                    for t1 in t1s:
                        for t2 in t2s:
                            if d1 == d2 and sort_key(t1) >= sort_key(t2):
                                continue
                            # created only when a tree is added: key order is tree order
                            lst = by.setdefault((w1 + w2, deg), [])
                            c = cross(t1, t2)
                            if c not in lst:
                                lst.append(c)
    return by


def cross_library(
    atoms: Sequence[tuple[sp.Expr, int]],
    weight: int,
    eps_w: dict[sp.Symbol, int] | None = None,
    max_degree: int = 5,
) -> list[sp.Expr]:
    """Nested cross products of the atoms of total weight ``weight`` (times eps monomials)."""
    by = _cross_trees(atoms, weight, max_degree)
    out = []
    for we, eps in eps_monomials(eps_w or {}, weight):
        m = sp.Mul(*[s**p for s, p in eps])
        for deg in range(1, max_degree + 1):
            out += [m * t for t in by.get((weight - we, deg), [])]
    return out


def variants(term: sp.Expr, atoms: Sequence[sp.Expr]) -> list[sp.Expr]:
    """``term`` with one leaf replaced by another atom (the typo-shaped candidates)."""
    c, vec = split_term(term)

    def subst(e):
        if is_leaf(e):
            yield from (a for a in atoms if a != e)
        elif is_op(e):
            for i, arg in enumerate(e.args):
                for new in subst(arg):
                    args = list(e.args)
                    args[i] = new
                    yield e.func(*args)

    out: list[sp.Expr] = []
    for new in subst(vec):
        t = c * new
        if monomials(t) and t not in out:
            out.append(t)
    return out


def minimal_fit(
    target: Target,
    printed: list[sp.Expr],
    var: dict[sp.Expr, sp.Expr],
    ctx: Context,
    seed: int,
    verify_ctxs: Sequence[Context],
) -> tuple[list | None, dict | None]:
    """The smallest change first: printed coefficients only, or one variant.

    Every single-variant fit is tried and the one changing the fewest
    printed terms wins (a variant that replaces the printed term it comes
    from counts as one change, a typo of one symbol); ties go to the
    earlier variant.  Returns ``(terms, replaces)`` or ``(None, None)``.
    """
    best = None
    for k, extra in enumerate([[]] + [[u] for u in var]):
        try:
            terms = fit(target, printed + extra, ctx, seed, verify=4, verify_ctxs=verify_ctxs)
        except FitError:
            continue
        coef = {t: c for c, t in terms}
        changed = {t for t in printed if coef.get(t, 0) != 0}
        score = len(changed)
        if extra:
            u = extra[0]
            if coef.get(u, 0) == 0:
                continue
            # subtracting 1 * (printed term) removes it: the variant takes its place
            replaced = var[u] in changed and coef[var[u]] == 1
            score += 0 if replaced else 1
        if best is None or score < best[0]:
            best = (score, k, terms, {u: var[u] for u in extra})
        if score <= 1:
            break
    if best is None:
        return None, None
    return best[2], best[3]


@dataclass
class Corrector:
    """Corrected equations: fit each differing printed residual on its library.

    ``libraries[name]`` is a library, or a callable ``max_degree -> library``
    tried for degrees 2, 3, ... until the fit succeeds (cross products of
    weight-0 atoms are unbounded in degree, so the smallest library wins).
    The printed terms come first, then their one-leaf variants over
    ``atoms`` (of the top's weight, if ``weights`` is given), then the
    library: with leftmost pivots the correction is then, where possible,
    a change of printed coefficients or of one printed symbol.  Fits use
    ``ctx`` and are verified on ``verify_ctxs`` too.
    """

    eqs: Sequence[Printed]
    ctx: Context
    libraries: dict
    seed: int
    verify_ctxs: Sequence[Context] = ()
    atoms: Sequence[sp.Expr] = ()
    weights: dict | None = None

    def __call__(self, names: Iterable[str]) -> list[Printed]:
        """The corrected equations of the printed ones named ``names``."""
        by_name = {e.name: e for e in self.eqs}
        return [self.correct(by_name[n]) for n in names]

    def correct(self, eq: Printed) -> Printed:
        """The corrected form of ``eq``, verified to have zero residual."""

        def target(alg, vals, lv):
            return evaluate(eq.expr, alg, lv, vals)

        printed = [t for t in dict.fromkeys([*eq.lhs, *eq.rhs]) if monomials(t)]
        printed = [t for t in printed if eq.top not in leaves(t)]
        var = self._variants(eq, printed)
        terms, replaces = minimal_fit(target, printed, var, self.ctx, self.seed, self.verify_ctxs)
        if terms is None:
            terms, replaces = self._library_fit(eq, target, printed, var), var
        fixed = corrected(eq, sp.Add(*[c * t for c, t in terms]), replaces)
        # the corrected equation must have zero residual on the derived flow
        for c in (self.ctx, *self.verify_ctxs):
            _, bad = residuals([fixed], c, self.seed + 31, 8, stop=True)
            if any(bad.values()):
                raise AssertionError(f"corrected {eq.name} still differs")
        return fixed

    def _variants(self, eq: Printed, printed: list[sp.Expr]) -> dict[sp.Expr, sp.Expr]:
        """Variant -> the printed term it comes from (of the top's weight)."""
        var: dict = {}
        for t in printed:
            for u in variants(t, self.atoms):
                if self.weights is not None and eq.top is not None:
                    if weight_of(u, self.weights) != weight_of(eq.top, self.weights):
                        continue
                if u not in printed and u not in var:
                    var[u] = t
        return var

    def _library_fit(self, eq: Printed, target: Target, printed: list, var: dict) -> list:
        make = self.libraries[eq.name]
        for k in range(2, 7) if callable(make) else [None]:
            extra = make(k) if callable(make) else make
            lib = printed + list(var) + [t for t in extra if t not in printed and t not in var]
            lib = [t for t in lib if eq.top not in leaves(t)]
            try:
                return fit(target, lib, self.ctx, self.seed, verify_ctxs=self.verify_ctxs)
            except FitError:
                continue
        raise ValueError(f"no library represents the derived equation {eq.name}")
