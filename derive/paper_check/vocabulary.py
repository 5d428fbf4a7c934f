"""The vocabulary of the transcriptions: unevaluated operators, symbols, terms.

The printed equations (:mod:`.transcriptions`) are sympy expressions in

``cross(a, b)``
    ``a x b``;
``Rc(a, b, c)``
    the curvature ``R(a, b) c`` (paper's ``\\mathcal R``);
``dR(x, a, b, c)``
    ``(nabla_x R)(a, b) c``;
``nabla_so3(a, b)``
    ``nabla^{so(3)}_a b`` (paper, section "Rigid Body Actuation");
``nabla(x)``
    ``nabla_{q'} x``, the covariant derivative along the curve;
``d(x)``
    ``dx/dt``, the plain derivative of a trivialised quantity.

Every other :class:`sympy.Symbol` is a vector, except the tension parameters
of :data:`sasaki.derive.functionals.eps_symbols`.  A *term* is a scalar
(rationals and tension parameters) times one vector; a *leaf* is a vector
symbol or a ``nabla``/``d`` chain of one.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.core.function import AppliedUndef

from ..functionals import eps_symbols

cross = sp.Function("cross")
Rc = sp.Function("Rc")
dR = sp.Function("dR")
nabla_so3 = sp.Function("nabla_so3")
nabla = sp.Function("nabla")
d = sp.Function("d")
OPS = frozenset({"cross", "Rc", "dR", "nabla_so3"})
JETS = frozenset({"nabla", "d"})

eps = eps_symbols["eps"]
eps1 = eps_symbols["eps1"]
eps2 = eps_symbols["eps2"]
SCALARS = frozenset(eps_symbols.values())

S = sp.Rational
half, quarter, eighth = S(1, 2), S(1, 4), S(1, 8)

# covariant notation (paper, section "Connection Maps")
qd, v, y, V, Y = sp.symbols("qdot v y V Y")
# left-trivialised notation (paper's SO(3) sections)
Omega, eta, zeta, Lam, Ups = sp.symbols("Omega eta zeta Lambda Upsilon")
Om = sp.symbols("Omega0:5")  # Omega^(alpha), eq. quintics_in_tension_left-invariant

LATEX_NAMES = {
    "qdot": r"\dot{q}",
    "v": "v",
    "y": "y",
    "V": "V",
    "Y": "Y",
    "Omega": r"\Omega",
    "eta": r"\eta",
    "zeta": r"\zeta",
    "Lambda": r"\Lambda",
    "Upsilon": r"\Upsilon",
    **{f"Omega{k}": rf"\Omega^{{({k})}}" for k in range(5)},
}
EPS_LATEX = {"eps": r"\varepsilon", "eps1": r"\varepsilon_1", "eps2": r"\varepsilon_2"}


def nab(x: sp.Expr, k: int = 1) -> sp.Expr:
    """``nabla^k_{q'} x``."""
    for _ in range(k):
        x = nabla(x)
    return x


def dot(x: sp.Expr, k: int = 1) -> sp.Expr:
    """``d^k x / dt^k``."""
    for _ in range(k):
        x = d(x)
    return x


@dataclass(frozen=True)
class Printed:
    """One printed equation ``sum(lhs) = sum(rhs)``; terms in printed order.

    ``latex`` is the equation on one line (as the report shows it) and
    ``source`` the lines of the paper's LaTeX source it is read from,
    verbatim (leading blanks dropped).  ``top`` is the highest jet the
    equation determines (its coefficient must be nonzero, so a zero residual
    means the printed top equals the derived one); ``None`` for equations
    that are definitions or constraints.
    """

    name: str
    latex: str
    lhs: tuple[sp.Expr, ...]
    rhs: tuple[sp.Expr, ...]
    top: sp.Expr | None = None
    source: tuple[str, ...] = ()

    @property
    def expr(self) -> sp.Expr:
        """The residual ``lhs - rhs`` as one sympy expression."""
        return sp.Add(*self.lhs) - sp.Add(*self.rhs)

    def subs(self, sub: dict) -> Printed:
        """The equation with ``sub`` applied to every term (a reading of its symbols)."""
        f = lambda ts: tuple(sp.sympify(t).xreplace(sub) for t in ts)  # noqa: E731
        return Printed(self.name, self.latex, f(self.lhs), f(self.rhs), self.top, self.source)

    def replace_term(self, old: sp.Expr, new: sp.Expr) -> Printed:
        """The equation with the printed term ``old`` read as ``new``."""
        f = lambda ts: tuple(new if t == old else t for t in ts)  # noqa: E731
        return Printed(self.name, self.latex, f(self.lhs), f(self.rhs), self.top, self.source)


def is_vector(e: sp.Expr) -> bool:
    """True for vector symbols and applied operators (not tension parameters)."""
    if isinstance(e, sp.Symbol):
        return e not in SCALARS
    return isinstance(e, AppliedUndef) and e.func.__name__ in OPS | JETS


def split_term(term: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``term = coeff * vector`` with ``coeff`` a scalar (rationals and eps)."""
    c, vs = [], []
    for f in sp.Mul.make_args(term):
        (vs if is_vector(f) else c).append(f)
    if len(vs) != 1:
        raise ValueError(f"term {term} is not scalar * vector")
    return sp.Mul(*c), vs[0]


def is_leaf(e: sp.Expr) -> bool:
    """True for symbols and ``nabla``/``d`` chains."""
    return isinstance(e, sp.Symbol) or (isinstance(e, AppliedUndef) and e.func.__name__ in JETS)


def is_op(e: sp.Expr) -> bool:
    """True for an applied ``cross``, ``Rc``, ``dR`` or ``nabla_so3``."""
    return isinstance(e, AppliedUndef) and e.func.__name__ in OPS


def leaves(expr: sp.Expr) -> set[sp.Expr]:
    """The vector leaves (symbols and ``nabla``/``d`` chains) of an expression."""
    out: set[sp.Expr] = set()

    def walk(e):
        if is_leaf(e) and is_vector(e):
            out.add(e)
        elif isinstance(e, AppliedUndef) or e.is_Add or e.is_Mul:
            for a in e.args:
                walk(a)

    walk(sp.sympify(expr))
    return out


def jet(e: sp.Expr) -> tuple[sp.Expr, int, str | None]:
    """``nabla^k(x)`` -> ``(x, k, 'nabla')``; a symbol -> ``(x, 0, None)``."""
    k, kind = 0, None
    while isinstance(e, AppliedUndef) and e.func.__name__ in JETS:
        if kind is not None and e.func.__name__ != kind:
            raise ValueError("mixed jet chains are not used by the paper")
        kind = e.func.__name__
        e, k = e.args[0], k + 1
    return e, k, kind


def order(e: sp.Expr) -> int:
    """Sort order of vectors: compounds first (the paper writes ``(a x b) x c``), then leaves."""
    x, k, _ = jet(e)
    if k or isinstance(x, sp.Symbol):
        return k
    return -100 - len(e.args)


def sort_key(e: sp.Expr):
    """The canonical order of vectors (antisymmetric slots, library and report order)."""
    return (order(e), sp.default_sort_key(e))
