"""The paper's leaves on the derived flow, and exact residuals at random states.

A printed equation is judged against the derivation of
:mod:`sasaki.derive.pipeline`: each leaf (``q'``, ``nabla^k_{q'} v``,
``d^k Omega / dt^k``, ...) becomes a state expression of the derived
first-order system -- covariant derivatives by ``D_t g = g' + nabla_Omega g``
and plain derivatives by the derived flow, top jets included -- and the
residual ``lhs - rhs`` is evaluated exactly at random rational states.
"""

from __future__ import annotations

import random
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

from sasaki.layouts import VELOCITY_FIELD

from ..exact import ExactSO3, Vec, algebra_of, compile_exact, random_point
from ..so3 import Inertia
from .evaluate import evaluate
from .vocabulary import SCALARS, Printed, jet


class Flow:
    """Time derivatives of state expressions along the derived first-order system.

    ``dt(g) = sum_s dg/ds * s'`` with ``s'`` from :attr:`Derivation.vector_rhs`
    (the derived top jets included) and ``Dt(g) = dt(g) + nabla_Omega g``.
    ``top_override`` replaces the rhs of some fields (used for the
    sign-of-R reading).
    """

    def __init__(self, deriv, top_override: dict[str, sp.Matrix] | None = None):
        self.inertia = deriv.space.inertia
        self.fields = {f: M for f, M in deriv.state_fields.items() if f != "R"}
        rhs = dict(deriv.vector_rhs)
        rhs.update(top_override or {})
        self.rules = {s: rhs[f][i] for f, M in self.fields.items() for i, s in enumerate(M)}
        self.omega = self.fields[VELOCITY_FIELD[deriv.functional.name]]
        self._cache: dict = {}

    def dt(self, g: sp.Matrix) -> sp.Matrix:
        """``dg/dt`` of a (3, 1) state expression along the flow."""
        out = sp.zeros(3, 1)
        for s in sorted(g.free_symbols & set(self.rules), key=sp.default_sort_key):
            out += g.diff(s) * self.rules[s]
        return out.applyfunc(sp.expand)

    def Dt(self, g: sp.Matrix) -> sp.Matrix:
        """``D_t g = g' + nabla_Omega g`` of a (3, 1) state expression."""
        return (self.dt(g) + self.inertia.nabla(self.omega, g)).applyfunc(sp.expand)

    def chain(self, base: sp.Matrix, k: int, covariant: bool) -> sp.Matrix:
        """``D_t^k base`` (``covariant``) or ``d^k base / dt^k``, cached."""
        key = (tuple(base), k, covariant)
        if key not in self._cache:
            if k == 0:
                self._cache[key] = base
            else:
                prev = self.chain(base, k - 1, covariant)
                self._cache[key] = self.Dt(prev) if covariant else self.dt(prev)
        return self._cache[key]


def flow_leaves(flow: Flow, base: dict[sp.Symbol, sp.Matrix], needed: Iterable[sp.Expr]) -> dict:
    """Leaf -> state expression: symbols by ``base``, jets by the flow."""
    out = {}
    for e in needed:
        x, k, kind = jet(e)
        out[e] = flow.chain(base[x], k, kind == "nabla") if k else base[x]
    return out


@dataclass
class Context:
    """A translation of the paper's leaves to exact values at random states.

    ``leaf_exprs`` maps each leaf to a sympy (3, 1) matrix in the state
    symbols, for the inertia named ``inertia_key`` (a key of
    :func:`sasaki.derive.pipeline.inertia_of`).
    """

    leaf_exprs: dict
    inertia: Inertia
    inertia_key: str
    symbols: list[sp.Symbol] = field(init=False)

    def __post_init__(self) -> None:
        syms: set[sp.Symbol] = set()
        for M in self.leaf_exprs.values():
            syms |= M.free_symbols
        syms |= SCALARS  # always give every tension parameter a value
        self.symbols = sorted(syms, key=sp.default_sort_key)
        self._keys = list(self.leaf_exprs)
        flat = [c for k in self._keys for c in self.leaf_exprs[k]]
        self._f = compile_exact(self.symbols, flat)

    def points(self, seed: int, n: int) -> Iterator[tuple[ExactSO3, dict, dict]]:
        """``n`` exact random states: ``(alg, vals, leaf values)``."""
        rng = random.Random(seed)
        for _ in range(n):
            alg = algebra_of(self.inertia, rng)
            _, vals = random_point(rng, self.symbols, alg=alg)
            flat = self._f(*[vals[s] for s in self.symbols])
            lv = {k: tuple(flat[3 * i : 3 * i + 3]) for i, k in enumerate(self._keys)}
            yield alg, vals, lv


def max_abs(vs: Iterable[Vec]) -> Fraction:
    """The largest absolute component of some vectors (0 for none)."""
    return max((abs(c) for vec in vs for c in vec), default=Fraction(0))


def residuals(
    eqs: Sequence[Printed], ctx: Context, seed: int, n: int, stop: bool = True
) -> tuple[dict[str, Vec] | None, dict[str, bool]]:
    """Exact residuals of each equation at ``n`` states.

    Returns ``(first, nonzero)``: the residual vectors at the first state and,
    per equation name, whether any state gave a nonzero residual.  With
    ``stop`` the scan ends at the first nonzero residual (a certain DIFFERS).
    """
    first = None
    bad = {e.name: False for e in eqs}
    for i, (alg, vals, lv) in enumerate(ctx.points(seed, n)):
        rs = {e.name: evaluate(e.expr, alg, lv, vals) for e in eqs}
        if i == 0:
            first = rs
        for k, r in rs.items():
            if any(r):
                bad[k] = True
        if stop and any(bad.values()):
            break
    return first, bad
