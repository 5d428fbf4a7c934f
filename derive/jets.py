"""Covariant jet coordinates and the total time derivative on them.

A curve R(t) on SO(3) and vector fields along it (trivialised, see
:mod:`sasaki.layouts`) are described to order K by *covariant jets*:

* ``W_k = Omega^(k) = (R^T nabla^k_Rdot Rdot)^vee`` for the curve,
* ``f_k = (R^T nabla^k_Rdot f)^vee`` for a field f (``eta_1 = Lambda``).

They are coordinates on the jet bundle (each ``W_k`` is ``d^k Omega/dt^k``
plus terms of lower order), so every Lagrangian of the paper is a polynomial
in them.  The total derivative acts by the paper's recursion
``Omega^(k+1) = d/dt Omega^(k) + nabla_{Omega^(0)} Omega^(k)``:

    D(W_k) = W_{k+1} - nabla_{W_0} W_k,      D(f_k) = f_{k+1} - nabla_{W_0} f_k,

and variation jets ``xi^(m)`` (plain time derivatives) obey ``D(xi^(m)) = xi^(m+1)``.

The geometry is a seam, :class:`JetGeometry`: the dimension d of the algebra,
the metric matrix and its inverse, the connection and the bracket.  SO(3)'s
:class:`~sasaki.derive.so3.Inertia` is one implementation (d = 3, the bracket
is the cross product); :class:`sasaki.derive.lie.adapter.LieJetGeometry`
makes any :class:`~sasaki.derive.lie.LeftInvariant` metric another, so the
same engine derives the equations on SE(3), SE(2), ...
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import sympy as sp

__all__ = ["JetBase", "JetGeometry", "JetSpace"]


class JetGeometry(Protocol):
    """What the jet space and the variational engine ask of the geometry.

    Vectors are ``sympy.Matrix`` columns of length ``dim``: body-frame
    (left-trivialised) components in the algebra's basis.

    Attributes
    ----------
    dim : int
        The dimension d of the Lie algebra (3 on SO(3), 6 on SE(3)).
    J, Jinv : sympy.Matrix, shape (d, d)
        The metric matrix, ``<a, b> = a^T J b``, and its inverse.
    is_numeric : bool
        True for a concrete (rational) metric: jet expressions are then
        polynomials with rational coefficients.
    """

    @property
    def dim(self) -> int: ...

    @property
    def J(self) -> sp.Matrix: ...

    @property
    def Jinv(self) -> sp.Matrix: ...

    @property
    def is_numeric(self) -> bool: ...

    def inner(self, a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
        """``<a, b> = a^T J b``."""
        ...

    def nabla(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The Levi-Civita connection on the algebra, ``nabla_xi eta`` (d-vector)."""
        ...

    def bracket(self, xi: sp.Matrix, eta: sp.Matrix) -> sp.Matrix:
        """The Lie bracket ``[xi, eta]`` (d-vector); the cross product on so(3)."""
        ...

    def curvature(self, xi: sp.Matrix, eta: sp.Matrix, sigma: sp.Matrix) -> sp.Matrix:
        """``R(xi, eta) sigma`` for left-invariant fields (d-vector)."""
        ...


@dataclass
class JetBase:
    """A d-vector quantity with jets ``name_k`` for k = 0..order.

    ``covariant=True``: jets are covariant derivatives (D acts with the
    connection); ``covariant=False``: plain derivatives (variations).  The
    jet ``name_k`` has the components ``name{k}_0 .. name{k}_{d-1}``.
    """

    name: str
    order: int
    covariant: bool
    jets: list[sp.Matrix] = field(default_factory=list)
    dim: int = 3

    def __post_init__(self) -> None:
        self.jets = [
            sp.Matrix(sp.symbols(f"{self.name}{k}_0:{self.dim}", real=True))
            for k in range(self.order + 1)
        ]

    def __getitem__(self, k: int) -> sp.Matrix:
        return self.jets[k]


class JetSpace:
    """Jets of the curve (``W``), of free fields, and of variations.

    Parameters
    ----------
    inertia : JetGeometry
        The metric; its connection drives the total derivative.  SO(3)'s
        :class:`~sasaki.derive.so3.Inertia`, or any left-invariant metric
        through :class:`sasaki.derive.lie.adapter.LieJetGeometry`.
    order : int
        Highest jet order kept for every covariant base.
    """

    def __init__(self, inertia: JetGeometry, order: int) -> None:
        self.inertia = inertia
        self.dim = inertia.dim
        # With a concrete inertia every jet expression is a polynomial with
        # rational coefficients: expanding keeps it short.  With symbolic J,
        # Jinv expansion would blow up (J Jinv = I never cancels), so not then.
        self.expand = inertia.is_numeric
        self.params: set[sp.Symbol] = set()  # constant symbols (tensions) in expressions
        self.order = order
        self.bases: dict[str, JetBase] = {}
        self.W = self.add("W", covariant=True)

    def add(self, name: str, covariant: bool = True, order: int | None = None) -> JetBase:
        base = JetBase(name, self.order if order is None else order, covariant, dim=self.dim)
        self.bases[name] = base
        return base

    def _derivative_of(self, base: JetBase, k: int) -> sp.Matrix:
        if k + 1 > base.order:
            raise ValueError(
                f"jet order of {base.name} exceeded: D({base.name}{k}) needs order {k + 1}, "
                f"space has {base.order}; build the JetSpace with a higher order"
            )
        nxt = base[k + 1]
        if base.covariant:
            return nxt - self.inertia.nabla(self.W[0], base[k])
        return nxt

    def derivative_rules(self) -> dict[sp.Symbol, sp.Expr]:
        """``symbol -> D(symbol)`` for every jet symbol below the top order."""
        rules: dict[sp.Symbol, sp.Expr] = {}
        for base in self.bases.values():
            for k in range(base.order):
                d = self._derivative_of(base, k)
                for i in range(self.dim):
                    rules[base[k][i]] = d[i]
        return rules

    def D(self, expr):
        """Total time derivative of a scalar or a Matrix of jet expressions."""
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self.D)
        rules = self._rules()
        expr = sp.sympify(expr)
        if self.expand:
            return self._D_ring(expr)
        out = sp.Integer(0)
        for s in expr.free_symbols:
            d = rules.get(s)
            if d is None:
                if s in self._tops:
                    raise ValueError(f"D({s}) needs a jet above the space's order")
                continue  # a parameter: constant in time
            out += sp.diff(expr, s) * d
        return sp.expand(out) if self.expand else out

    def Dk(self, expr, k: int):
        for _ in range(k):
            expr = self.D(expr)
        return expr

    def _D_ring(self, expr: sp.Expr) -> sp.Expr:
        """D on an expanded polynomial, computed in a sparse polynomial ring.

        With a concrete inertia every jet expression is a polynomial with
        rational coefficients; sympy's ring arithmetic is orders of magnitude
        faster than expanding Expr trees.
        """
        ring, rules = self._ring_rules()
        extra = expr.free_symbols - set(ring.symbols)
        if extra:
            raise ValueError(f"symbols outside the jet ring: {sorted(map(str, extra))}")
        if expr.free_symbols & self._tops:
            raise ValueError("D needs a jet above the space's order")
        return self.D_poly(ring(expr)).as_expr()

    def D_poly(self, p):
        """D on an element of the jet ring (see :meth:`_D_ring`)."""
        ring, rules = self._ring_rules()
        if not hasattr(p, "diff"):
            return ring.zero
        if any(p.degree(g) > 0 for g in self._top_gens):
            raise ValueError("D needs a jet above the space's order")
        out = ring.zero
        for i, r in rules:
            d = p.diff(ring.gens[i])
            if d:
                out += d * r
        return out

    def canonical(self, expr):
        """An expanded canonical form of a polynomial expression (via the ring).

        Only meaningful with a concrete inertia; with symbolic J the expression
        is returned unchanged (expansion would blow up, see ``expand``).
        """
        if isinstance(expr, sp.MatrixBase):
            return expr.applyfunc(self.canonical)
        if not self.expand:
            return expr
        ring, _ = self._ring_rules()
        return ring(sp.sympify(expr)).as_expr()

    def _ring_rules(self):
        key = (len(self.bases), tuple(sorted(self.params, key=str)))
        if getattr(self, "_ring_key", None) != key:
            rules = self._rules()
            syms = sorted(
                {s for b in self.bases.values() for v in b.jets for s in v} | set(self.params),
                key=sp.default_sort_key,
            )
            ring = sp.polys.rings.ring(syms, sp.QQ)[0]
            index = {s: i for i, s in enumerate(syms)}
            self._ring = ring
            self._ring_r = [
                (index[s], ring(rules[s])) for s in sorted(rules, key=sp.default_sort_key)
            ]
            self._ring_key = key
            self._top_gens = [
                ring.gens[index[s]] for s in sorted(self._tops, key=sp.default_sort_key)
            ]
        return self._ring, self._ring_r

    def _rules(self) -> dict[sp.Symbol, sp.Expr]:
        if getattr(self, "_cache_n", None) != len(self.bases):
            self._cache = self.derivative_rules()
            self._tops = {b[b.order][i] for b in self.bases.values() for i in range(self.dim)}
            self._cache_n = len(self.bases)
        return self._cache
