"""The paper's general-manifold equations, transcribed as data, and their corrections.

An :class:`Equation` is a sum of :class:`Term`\\ s that the paper says is zero
(``lhs - rhs``), each a rational coefficient times powers of the weights
``eps1, eps2`` (``eps`` on ``TM``) times one of

``vec(a)``
    a vector named ``a``;
``R(a, b, c)``
    ``R(a, b)c``, the curvature (paper's sign, :mod:`.geometry`);
``dR(d, a, b, c)``
    ``(nabla_d R)(a, b)c``;
``sq(a)``
    the scalar ``|a|^2``.

The names are those of the paper (:data:`LATEX`).  Printed equations keep the
paper's coefficients and arguments exactly (quoted in ``source``); corrected
ones are named ``<claim>.<equation>``.  Changing one coefficient of a
transcription must change a verdict (``tests/test_theory_check.py``).
"""

# The paper's LaTeX is kept on one line, so that it reads as printed.
# ruff: noqa: E501

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction

__all__ = ["Term", "Equation", "evaluate", "latex", "PRINTED", "CORRECTED", "LATEX", "corrupt"]

#: LaTeX of every vector name (``q' = qd``, ``nabla^k_{q'} q' = Ak``).
LATEX = {
    "qd": r"\dot q",
    "nqd": r"\nabla_{\dot q}\dot q",
    "v": "v",
    "y": "y",
    "V": "V",
    "Y": "Y",
    "nv": r"\nabla_{\dot q}v",
    "n2v": r"\nabla_{\dot q}^2v",
    "ny": r"\nabla_{\dot q}y",
    "nV": r"\nabla_{\dot q}V",
    "nY": r"\nabla_{\dot q}Y",
    "K": r"K(\dot\Gamma)",
    "K1": r"K_1(\dot\Gamma)",
    "K2": r"K_2(\dot\Gamma)",
    "A1": r"\nabla_{\dot q}\dot q",
    "A2": r"\nabla_{\dot q}^2\dot q",
    "A3": r"\nabla_{\dot q}^3\dot q",
    "E": "E",
}


@dataclass(frozen=True)
class Term:
    """``coef * eps1**e1 * eps2**e2 * op(args)``."""

    coef: Fraction
    op: str
    args: tuple[str, ...]
    eps: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class Equation:
    """``sum(terms) = 0``; ``source``: the paper's text it transcribes (printed ones)."""

    name: str
    terms: tuple[Term, ...]
    source: str = ""


def T(coef, op: str, *args: str, eps: tuple[int, int] = (0, 0)) -> Term:
    return Term(Fraction(coef), op, tuple(args), eps)


def vec(name: str, coef=1, eps=(0, 0)) -> Term:
    return T(coef, "vec", name, eps=eps)


H, Q = Fraction(1, 2), Fraction(1, 4)

# --- TM (section II.A) -------------------------------------------------------------
SASAKI_TM = (
    Equation(
        "q",
        (vec("nqd"), T(1, "R", "v", "nv", "qd")),
        r"\nabla_{\dot q}\dot q+\mathcal R(v,\nabla_{\dot q}v)\dot q=0",
    ),
    Equation("v", (vec("n2v"),), r"\nabla_{\dot q}^2v=0"),
)
K_TM = (
    Equation(
        "K", (vec("K"), vec("nv", -1)), r"\Phi(\dot\Gamma(t))=(\dot q(t),\nabla_{\dot q}v(t))"
    ),
)
WEIGHTED_SASAKI_TM = (
    Equation(
        "metric",
        (vec("E"), T(-1, "sq", "tauX"), T(-1, "sq", "KX", eps=(-2, 0))),
        r"\langle \tau_{TM*}X,\tau_{TM*}Y\rangle + \frac1{\varepsilon^2}\langle K(X),K(Y)\rangle",
    ),
)
CUBIC_TENSION = (
    Equation(
        "q",
        (vec("A3"), T(1, "R", "A1", "qd", "qd"), vec("A1", -1, eps=(2, 0))),
        r"\nabla_{\dot{q}}^3 \dot{q} + \mathcal{R}(\nabla_{\dot{q}} \dot{q}, \dot{q})\dot{q}"
        r" = \varepsilon^2\nabla_{\dot{q}} \dot{q}",
    ),
)

# --- T^(2)M (section II.B) ---------------------------------------------------------
K_T2 = (
    Equation(
        "K1",
        (vec("K1"), vec("nv", -1, eps=(1, 0))),
        r"K_1(\dot\Gamma)=\varepsilon_1\nabla_{\dot q}v",
    ),
    Equation(
        "K2",
        (vec("K2"), vec("ny", -1, eps=(0, 1)), T(-H, "R", "v", "qd", "v", eps=(1, 0))),
        r"K_2(\dot\Gamma)=\varepsilon_2\nabla_{\dot q}y+\frac{\varepsilon_1}2\,\mathcal R(v,\dot q)v",
    ),
)
GEODESIC_T2M = (
    Equation(
        "first",
        (
            vec("nqd", 2),
            T(2, "R", "v", "V", "qd"),
            T(2, "R", "y", "Y", "qd"),
            T(1, "dR", "v", "v", "Y", "v"),
            T(1, "R", "V", "Y", "v"),
            T(1, "R", "v", "Y", "V"),
        ),
        r"2\nabla_{\dot{q}} \dot{q} + 2\mathcal{R}(v, V)\dot{q} + 2\mathcal{R}(y,Y)\dot{q}"
        r" + (\nabla_{v}R)(v,Y)v + \mathcal{R}(V, Y)v  + \mathcal{R}(v,Y) V= 0",
    ),
    Equation(
        "second",
        (vec("nV", 2), T(1, "R", "v", "Y", "v"), T(1, "R", "v", "qd", "Y")),
        r"2\nabla_{\dot{q}} V +\mathcal{R}(v,Y)v + \mathcal{R}(v,\dot{q})Y = 0",
    ),
    Equation("third", (vec("nY"),), r"\nabla_{\dot{q}}Y = 0"),
)
COROLLARY_2JET = (
    Equation(
        "first",
        (
            vec("A1"),
            T(1, "R", "qd", "A1", "qd"),
            T(H, "R", "A1", "A2", "qd"),
            T(Q, "R", "qd", "A2", "A1"),
            T(H, "dR", "qd", "qd", "A2", "qd"),
        ),
        r"0= \nabla_{\dot{q}}\dot{q} + \mathcal{R}(\dot{q}, \nabla_{\dot{q}}\dot{q})\dot{q}"
        r" + \frac12 \mathcal{R}(\nabla_{\dot{q}}\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q}"
        r" + \frac14 \mathcal{R}(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\nabla_{\dot{q}}\dot{q}"
        r" +\frac 1 2(\nabla_{\dot{q}} R)(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q}",
    ),
    Equation(
        "second",
        (vec("A2"), T(Q, "R", "qd", "A2", "qd")),
        r"0=\nabla_{\dot{q}}^2\dot{q} + \frac14 \mathcal{R}(\dot{q},\nabla_{\dot{q}}^2\dot{q})\dot{q}",
    ),
    Equation("third", (vec("A3"),), r"0= \nabla_{\dot{q}}^3\dot{q}"),
)
JET_ENERGY_T2 = (
    Equation(
        "energy",
        (
            vec("E"),
            T(-1, "sq", "qd"),
            T(-1, "sq", "A1", eps=(-2, 0)),
            T(-Q, "sq", "A2", eps=(0, -2)),
        ),
        r"\|\dot{q}\|^2 + \frac1{\varepsilon_1^2}\|\nabla_{\dot{q}} \dot{q}\|^2"
        r" + \frac1{4\varepsilon_2^2} \|\nabla_{\dot{q}}^2 \dot{q}\|^2",
    ),
)

#: Printed systems by name.
PRINTED: dict[str, tuple[Equation, ...]] = {
    "SASAKI_TM": SASAKI_TM,
    "K_TM": K_TM,
    "WEIGHTED_SASAKI_TM": WEIGHTED_SASAKI_TM,
    "CUBIC_TENSION": CUBIC_TENSION,
    "K_T2": K_T2,
    "GEODESIC_T2M": GEODESIC_T2M,
    "COROLLARY_2JET": COROLLARY_2JET,
    "JET_ENERGY_T2": JET_ENERGY_T2,
}


def _swap(eqs: Sequence[Equation], name: str, index: int, term: Term) -> Equation:
    e = next(e for e in eqs if e.name == name)
    terms = list(e.terms)
    terms[index] = term
    return Equation(e.name, tuple(terms))


#: Corrected equations (only those that fail as printed), by printed system.
CORRECTED: dict[str, tuple[Equation, ...]] = {
    # R(v, q')v enters K2 through q' = eps1 v: the weight is eps1^2 (see claims.k_formula)
    "K_T2": (_swap(K_T2, "K2", 2, T(-H, "R", "v", "qd", "v", eps=(2, 0))),),
    # the SO(3) check's corrections (generated/paper_check.md, geodesic_T2M)
    "GEODESIC_T2M": (
        _swap(GEODESIC_T2M, "first", 3, T(1, "dR", "v", "v", "Y", "qd")),
        _swap(GEODESIC_T2M, "second", 1, T(1, "R", "v", "Y", "qd")),
    ),
    # the SO(3) check's correction (corollary_2jet): 1/2 -> 1/4
    "COROLLARY_2JET": (_swap(COROLLARY_2JET, "first", 4, T(Q, "dR", "qd", "qd", "A2", "qd")),),
}


def corrupt(eq: Equation, index: int, factor: Fraction = Fraction(2)) -> Equation:
    """``eq`` with the coefficient of term ``index`` multiplied by ``factor`` (for tests)."""
    terms = list(eq.terms)
    terms[index] = replace(terms[index], coef=terms[index].coef * factor)
    return replace(eq, terms=tuple(terms))


Env = dict[str, list[Fraction]]


def evaluate(
    eq: Equation,
    env: Env,
    curv: Callable,
    dcurv: Callable,
    inner: Callable,
    eps: Sequence[Fraction] = (Fraction(1), Fraction(1)),
) -> list[Fraction]:
    """``sum(terms)`` at a point: a vector, or a 1-list for scalar (``sq``) equations.

    ``curv(a, b, c) = R(a, b)c``, ``dcurv(d, a, b, c) = (nabla_d R)(a, b)c`` and
    ``inner`` are those at the point; ``env`` maps names to exact vectors.
    """
    out: list[Fraction] | None = None
    for t in eq.terms:
        args = [env[a] for a in t.args]
        if t.op == "vec":
            val = args[0]
        elif t.op == "R":
            val = curv(*args)
        elif t.op == "dR":
            val = dcurv(*args)
        elif t.op == "sq":
            val = [inner(args[0], args[0])]
        else:
            raise ValueError(f"unknown operator {t.op!r}; expected vec, R, dR or sq")
        c = t.coef * Fraction(eps[0]) ** t.eps[0] * Fraction(eps[1]) ** t.eps[1]
        val = [c * x for x in val]
        out = val if out is None else [a + b for a, b in zip(out, val)]
    assert out is not None, f"equation {eq.name} has no terms"
    return out


def _coef_latex(t: Term, eps_names: tuple[str, str]) -> str:
    """``|coef| * eps powers`` as LaTeX: empty for 1, a fraction for negative powers."""
    c = t.coef
    up = [str(abs(c.numerator))] if abs(c.numerator) != 1 else []
    down = [str(c.denominator)] if c.denominator != 1 else []
    for name, p in zip(eps_names, t.eps):
        if p:
            (up if p > 0 else down).append(name + (f"^{abs(p)}" if abs(p) > 1 else ""))
    top = " ".join(up)
    return rf"\frac{{{top or 1}}}{{{' '.join(down)}}}" if down else top


def _op_latex(t: Term) -> str:
    a = [LATEX.get(x, x) for x in t.args]
    if t.op == "vec":
        return a[0]
    if t.op == "R":
        return rf"\mathcal R({a[0]}, {a[1]}){a[2]}"
    if t.op == "dR":
        return rf"(\nabla_{{{a[0]}}}\mathcal R)({a[1]}, {a[2]}){a[3]}"
    return rf"\|{a[0]}\|^2"


def latex(eq: Equation, tm: bool = False) -> str:
    """``sum(terms) = 0`` as LaTeX (``tm``: the single weight is written ``eps``)."""
    names = (r"\varepsilon", r"\varepsilon_2") if tm else (r"\varepsilon_1", r"\varepsilon_2")
    out = ""
    for i, t in enumerate(eq.terms):
        sign = "-" if t.coef < 0 else "+"
        body = (_coef_latex(t, names) + " " + _op_latex(t)).strip()
        out += (("-" if sign == "-" else "") if i == 0 else f" {sign} ") + body
    return out + " = 0"
