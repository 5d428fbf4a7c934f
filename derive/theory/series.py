"""Truncated exact polynomials: the arithmetic of every computation at a point.

Every quantity of the theory check is a polynomial with rational
coefficients in a few *perturbation* generators (sympy's sparse
``PolyElement`` over ``QQ``), truncated to the order the quantity at the
point needs:

``h``, ``k``, ``m`` (``n`` each)
    displacements of the base point ``Z = (x, xdot, xddot)`` of ``T^(2)M``
    (of ``(x, xdot)`` on ``TM``);
``d`` (``3n``)
    the components of a tangent vector ``X`` (quantities linear in ``X``);
``t``, ``s``
    the parameters of curves and of two-parameter families.

A metric's Taylor polynomial of order 3 at the point determines exactly
everything evaluated there (Christoffel symbols to order 2, curvature to
order 1, the Christoffel symbols of the Sasaki metrics to order 0), so
nothing is ever expanded as a function on the manifold.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from fractions import Fraction

import sympy as sp
from sympy.polys.rings import PolyElement, ring

__all__ = ["Ring", "Poly", "Vec", "frac"]

Poly = PolyElement
Vec = list  # a list of Poly (or of Fractions)


def frac(c) -> Fraction:
    """A ground coefficient (``QQ`` element, sympy Rational, int) as a Fraction."""
    if isinstance(c, Fraction):
        return c
    r = sp.Rational(c) if not hasattr(c, "numerator") else c
    return Fraction(int(r.numerator), int(r.denominator))


class Ring:
    """A polynomial ring over ``QQ`` with named groups of generators.

    Parameters
    ----------
    n : int
        Dimension of the manifold: the groups ``h, k, m`` have ``n``
        generators, ``d`` has ``3n``, ``t`` and ``s`` one each.
    """

    def __init__(self, n: int):
        self.n = n
        sizes = {"h": n, "k": n, "m": n, "d": 3 * n, "t": 1, "s": 1}
        names, self.index = [], {}
        for g, size in sizes.items():
            self.index[g] = tuple(range(len(names), len(names) + size))
            names += [f"{g}{i}" for i in range(size)]
        # the base-point displacement as one group: its total degree is what truncates
        self.index["z"] = self.index["h"] + self.index["k"] + self.index["m"]
        self.R, *gens = ring(",".join(names), sp.QQ)
        self.gens = {g: [gens[i] for i in idx] for g, idx in self.index.items()}
        self.t = self.gens["t"][0]
        self.s = self.gens["s"][0]
        self.zero = self.R.zero

    # --- construction --------------------------------------------------------
    def const(self, c) -> Poly:
        """The constant polynomial ``c`` (Fraction, int or sympy Rational)."""
        c = frac(c)
        return self.R(sp.Rational(c.numerator, c.denominator))

    def vec(self, values: Iterable) -> Vec:
        """Constant polynomials of ``values``."""
        return [self.const(v) for v in values]

    # --- truncation and evaluation ------------------------------------------
    def trunc(self, p: Poly, **orders: int) -> Poly:
        """``p`` without the terms whose degree in a group exceeds ``orders[group]``."""
        if not orders:
            return p
        lim = [(self.index[g], o) for g, o in orders.items()]
        keep = {
            mon: c for mon, c in p.items() if all(sum(mon[i] for i in idx) <= o for idx, o in lim)
        }
        return self.R.from_dict(keep) if keep else self.zero

    def at0(self, p: Poly, *groups: str) -> Poly:
        """``p`` with the generators of ``groups`` set to zero."""
        drop = [i for g in groups for i in self.index[g]]
        keep = {mon: c for mon, c in p.items() if not any(mon[i] for i in drop)}
        return self.R.from_dict(keep) if keep else self.zero

    def value(self, p: Poly) -> Fraction:
        """The constant term of ``p``, as a Fraction."""
        return frac(p.get(self.R.zero_monom, 0))

    def values(self, v: Sequence[Poly]) -> list[Fraction]:
        return [self.value(p) for p in v]

    def coeff(self, p: Poly, group: str, i: int) -> Poly:
        """The coefficient of the ``i``-th generator of ``group`` in ``p`` (``p`` linear in it)."""
        return self.at0(p.diff(self.gens[group][i]), group)

    def dt(self, p: Poly, times: int = 1) -> Poly:
        for _ in range(times):
            p = p.diff(self.t)
        return p

    def integrate_t(self, p: Poly) -> Poly:
        """The antiderivative of ``p`` in ``t`` vanishing at ``t = 0``."""
        it = self.index["t"][0]
        out = {}
        for mon, c in p.items():
            e = list(mon)
            e[it] += 1
            out[tuple(e)] = c / e[it]
        return self.R.from_dict(out) if out else self.zero

    def compose(self, p: Poly, subs: Sequence[tuple[Poly, Poly]], **orders: int) -> Poly:
        """Simultaneous substitution ``gen -> poly``, then :meth:`trunc`."""
        return self.trunc(p.compose(list(subs)), **orders) if subs else self.trunc(p, **orders)
