"""Canonical form of transcribed terms, their LaTeX, and corrected equations.

:func:`canonical` expands multilinearly and uses the antisymmetry of the
cross product and of the first two slots of ``R`` (``dR``: of its ``a, b``),
so two expressions are equal as tensors built from the same leaves iff their
canonical forms agree term by term.  :func:`corrected` writes a fitted
correction back into the printed layout, and :func:`equation_latex` renders
it as the report shows it.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import sympy as sp

from .vocabulary import (
    EPS_LATEX,
    LATEX_NAMES,
    SCALARS,
    Printed,
    is_op,
    jet,
    sort_key,
    split_term,
)

#: Operator -> the pair of antisymmetric slots.
_ANTISYMMETRIC = {"cross": (0, 1), "Rc": (0, 1), "dR": (1, 2)}


def _canonical_op(e: sp.Expr) -> sp.Expr:
    parts = [sp.Add.make_args(canonical(a)) for a in e.args]
    out = sp.Integer(0)
    for combo in itertools.product(*parts):
        if any(t == 0 for t in combo):
            continue
        cs, vs = zip(*[split_term(t) for t in combo])
        coef = sp.Mul(*cs)
        vs = list(vs)
        pair = _ANTISYMMETRIC.get(e.func.__name__)
        if pair is not None:
            i, j = pair
            if vs[i] == vs[j]:
                continue
            if sort_key(vs[i]) > sort_key(vs[j]):
                vs[i], vs[j] = vs[j], vs[i]
                coef = -coef
        out += coef * e.func(*vs)
    return sp.expand(out)


def canonical(e: sp.Expr) -> sp.Expr:
    """Expand multilinearly and use antisymmetry (cross, first two slots of R, dR)."""
    e = sp.sympify(e)
    if e == 0:
        return sp.Integer(0)
    if e.is_Add:
        return sp.Add(*[canonical(a) for a in e.args])
    if e.is_Mul:
        c, vec = split_term(e)
        return sp.expand(c * canonical(vec))
    if is_op(e):
        return _canonical_op(e)
    return e


def monomials(e: sp.Expr) -> dict[sp.Expr, sp.Expr]:
    """Canonical vector monomial -> scalar coefficient (nonzero ones only)."""
    out: dict[sp.Expr, sp.Expr] = {}
    for t in sp.Add.make_args(canonical(e)):
        if t == 0:
            continue
        c, vec = split_term(t)
        out[vec] = sp.expand(out.get(vec, 0) + c)
    return {k: c for k, c in out.items() if c != 0}


def vector_latex(e: sp.Expr, wrap: bool = False) -> str:
    """LaTeX of a vector (``wrap``: parenthesise a cross product)."""
    x, k, kind = jet(e)
    if k:
        inner = vector_latex(x)
        if kind == "nabla":
            return (r"\nabla_{\dot{q}} " if k == 1 else rf"\nabla_{{\dot{{q}}}}^{{{k}}} ") + inner
        if k <= 3:
            return {1: r"\dot{", 2: r"\ddot{", 3: r"\dddot{"}[k] + inner + "}"
        return rf"{inner}^{{({k})}}"
    if isinstance(e, sp.Symbol):
        return LATEX_NAMES.get(e.name, e.name)
    n = e.func.__name__
    a = e.args
    if n == "cross":
        s = rf"{vector_latex(a[0], True)} \times {vector_latex(a[1], True)}"
        return f"({s})" if wrap else s
    if n == "Rc":
        return (
            rf"\mathcal{{R}}({vector_latex(a[0])}, {vector_latex(a[1])}){vector_latex(a[2], True)}"
        )
    if n == "dR":
        return (
            rf"(\nabla_{{{vector_latex(a[0])}}}\mathcal{{R}})({vector_latex(a[1])}, "
            rf"{vector_latex(a[2])}){vector_latex(a[3], True)}"
        )
    if n == "nabla_so3":
        return rf"\nabla^{{\mathfrak{{so}}(3)}}_{{{vector_latex(a[0])}}}{vector_latex(a[1], True)}"
    raise ValueError(e)


def _scalar_latex(c: sp.Expr) -> tuple[int, str]:
    """``(sign, latex)`` of a scalar coefficient (rational times eps monomial)."""
    num, rest = sp.sympify(c).as_coeff_Mul()
    num = sp.Rational(num)
    sign = -1 if num < 0 else 1
    num = abs(num)
    parts = []
    if num != 1:
        parts.append(str(num.p) if num.q == 1 else rf"\frac{{{num.p}}}{{{num.q}}}")
    if rest != 1:
        for s, p in sorted(rest.as_powers_dict().items(), key=lambda x: str(x[0])):
            if not isinstance(s, sp.Symbol) or s not in SCALARS:
                raise ValueError(f"unexpected coefficient {c}")
            parts.append(EPS_LATEX[s.name] + (f"^{{{p}}}" if p != 1 else ""))
    return sign, " ".join(parts)


def _side_latex(terms: Sequence[sp.Expr]) -> str:
    if not terms:
        return "0"
    out = []
    for i, t in enumerate(terms):
        c, vec = split_term(t)
        sign, cl = _scalar_latex(c)
        body = (cl + " " if cl else "") + vector_latex(vec)
        out.append(("- " if sign < 0 else ("+ " if i else "")) + body)
    return " ".join(out)


def equation_latex(eq: Printed) -> str:
    """LaTeX of an equation from its term lists (``lhs = rhs``)."""
    return f"{_side_latex(eq.lhs)} = {_side_latex(eq.rhs)}"


class _Layout:
    """The terms of a corrected equation, placed where the printed ones were."""

    def __init__(self, total: dict, replaces: dict | None):
        self.total = total
        self.seen: set = set()
        self.by_origin: dict = {}
        for new, old in (replaces or {}).items():
            self.by_origin.setdefault(old, []).append(new)

    def place(self, vec_form: sp.Expr, sign: int) -> sp.Expr | None:
        ((mv, mc),) = monomials(vec_form).items()
        if mv in self.seen:
            return None
        self.seen.add(mv)
        c = self.total.get(mv, 0)
        return sp.expand(sign * c / mc) * vec_form if c != 0 else None

    def keep(self, ts: Sequence[sp.Expr], sign: int) -> list[sp.Expr]:
        out = []
        for t in ts:
            _, vec = split_term(t)
            if not monomials(vec):
                continue
            got = self.place(vec, sign)
            if got is not None:
                out.append(got)
            elif t in self.by_origin:
                for new in self.by_origin[t]:
                    got = self.place(split_term(new)[1], sign)
                    if got is not None:
                        out.append(got)
        return out


def corrected(eq: Printed, correction: sp.Expr, replaces: dict | None = None) -> Printed:
    """``eq`` with ``correction`` subtracted from ``lhs - rhs``, in the printed layout.

    Printed terms keep their side, order and argument order (their
    coefficient changes, or they vanish).  ``replaces`` maps a new term (as
    written, e.g. a one-leaf variant) to the printed term it replaces: if
    that printed term vanishes, the new term takes its place.  Other new
    terms go to the left, except those with a tension parameter, which go
    to the right (the paper's layout), or all to the right if the printed
    left side is empty or is just the top jet (an explicit ``x' = f``).
    """
    total = monomials(eq.expr - correction)
    layout = _Layout(total, replaces)
    lhs = layout.keep(eq.lhs, 1)
    rhs = layout.keep(eq.rhs, -1)
    explicit = len(eq.lhs) == 1 and eq.lhs[0] == eq.top  # "top = rhs"
    for mv in sorted(total, key=sort_key):
        if mv in layout.seen:
            continue
        c = total[mv]
        if not eq.lhs or explicit or (c.free_symbols & SCALARS):
            rhs.append(-c * mv)
        else:
            lhs.append(c * mv)
    return Printed(eq.name, "", tuple(lhs), tuple(rhs), eq.top)


def weight_of(term: sp.Expr, weights: dict[sp.Symbol, int]) -> int:
    """Time-rescaling weight of a term (leaf weights in ``weights``; eps weights inside)."""
    c, vec = split_term(term)
    w = 0
    for s, p in sp.sympify(c).as_powers_dict().items():
        if s in weights:
            w += weights[s] * int(p)

    def vw(e):
        x, k, _ = jet(e)
        if isinstance(x, sp.Symbol):
            return weights[x] + k
        return sum(vw(a) for a in e.args)

    return w + vw(vec)
