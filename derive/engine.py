"""A generic reduced variational engine on a Lie group (SO(3) and beyond).

Given a Lagrangian ``L`` polynomial in the covariant jets of
:mod:`sasaki.derive.jets`, the engine

1. varies the curve by ``delta R = R hat(xi)``, which gives
   ``delta Omega = xi' + Omega x xi`` (on any group, ``delta g = g hat(xi)``
   gives ``delta W_0 = xi' + [W_0, xi]``, the bracket of the space's
   :class:`~sasaki.derive.jets.JetGeometry`) and, through the recursion
   ``W_{k+1} = W_k' + nabla_{W_0} W_k``,
   ``delta W_{k+1} = (delta W_k)' + nabla_{delta W_0} W_k + nabla_{W_0} delta W_k``;
2. varies each free field f (trivialised) either covariantly,
   ``delta f = w - nabla_xi f`` with ``w`` the trivialised covariant variation
   ``nabla_{d/ds} f`` (the paper's ``delta v``), or by components,
   ``delta f = w``;
3. writes ``delta L`` as a linear form ``sum_m c_m . xi^(m) + sum_m d_m . w^(m)``
   (Euclidean dot products of components), and integrates by parts:

       delta L = EL_xi . xi + EL_w . w + D( sum_j b_j . xi^(j) + ... ),
       EL = c_0 - D(b_0),   b_j = c_{j+1} - D(b_{j+1}).

The Euler-Lagrange equations ``EL = 0`` (one d-vector per independent
variation) and the boundary coefficients ``b_j`` are returned exactly.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from sasaki.errors import InputError

from .exact import ExactSO3, algebra_of, compile_exact, random_point
from .jets import JetBase, JetGeometry, JetSpace
from .so3 import Inertia

__all__ = ["Variational", "Solved", "solve_top_jets"]


@dataclass
class Variational:
    """The first variation of ``int L dt`` and its integration by parts.

    Parameters
    ----------
    space : JetSpace
        Must already contain every field base used by ``L``.
    L : sympy.Expr
        Lagrangian in the jets of ``space``.
    fields : list of str
        Names of the free field bases (each gets its own variation).
    covariant_fields : bool
        Covariant field variations (default, the paper's convention) or
        component variations.
    variation_order : int
        Jet order kept for the variations (must cover the highest jet in L + 1).
    """

    space: JetSpace
    L: sp.Expr
    fields: list[str]
    covariant_fields: bool = True
    variation_order: int = 4

    def __post_init__(self) -> None:
        sp_ = self.space
        self.xi = sp_.add("xi", covariant=False, order=self.variation_order)
        self.w = {
            f: sp_.add(f"w{f}", covariant=False, order=self.variation_order) for f in self.fields
        }
        self.variations: dict[str, JetBase] = {
            "xi": self.xi,
            **{f"w{f}": b for f, b in self.w.items()},
        }
        self._delta: dict[tuple[str, int], sp.Matrix] = {}
        self._bound: dict[str, tuple[list[list], list[list]]] = {}

    # -- step 1 and 2: variations of the jets -------------------------------------
    def delta(self, base: str, k: int) -> sp.Matrix:
        """Variation of jet ``base_k``, linear in the variation jets."""
        key = (base, k)
        if key in self._delta:
            return self._delta[key]
        sp_ = self.space
        nab = sp_.inertia.nabla
        W = sp_.W
        b = sp_.bases[base]
        if k == 0:
            if base == "W":
                out = self.xi[1] + sp_.inertia.bracket(W[0], self.xi[0])
            elif self.covariant_fields:
                out = self.w[base][0] - nab(self.xi[0], b[0])
            else:
                out = self.w[base][0]
        else:
            prev = self.delta(base, k - 1)
            out = sp_.D(prev) + nab(self.delta("W", 0), b[k - 1]) + nab(W[0], prev)
        out = sp_.canonical(out)
        self._delta[key] = out
        return out

    def _jet_index(self) -> dict[sp.Symbol, tuple[str, int, int]]:
        jet_of: dict[sp.Symbol, tuple[str, int, int]] = {}
        for name, base in self.space.bases.items():
            if name in self.variations:
                continue
            for k, vec in enumerate(base.jets):
                for i in range(self.space.dim):
                    jet_of[vec[i]] = (name, k, i)
        return jet_of

    def first_variation(self):
        """``delta L``, linear in variation jets.

        An unexpanded sympy expression for symbolic J; for a concrete inertia a
        sparse polynomial (element of the jet ring), where all of step 3 runs.
        """
        if hasattr(self, "_dL"):
            return self._dL
        jet_of = self._jet_index()
        used = sorted((s for s in self.L.free_symbols if s in jet_of), key=sp.default_sort_key)
        if self.space.expand:
            ring, _ = self.space._ring_rules()
            gen = dict(zip(ring.symbols, ring.gens))
            pL = ring(self.L)
            dL = ring.zero
            for s in used:
                name, k, i = jet_of[s]
                dL += pL.diff(gen[s]) * ring(self.delta(name, k)[i])
        else:
            dL = sp.Integer(0)
            for s in used:
                name, k, i = jet_of[s]
                dL += sp.diff(self.L, s) * self.delta(name, k)[i]
        self._dL = dL
        return dL

    # -- step 3: coefficients and integration by parts ----------------------------
    def _coefficients(self, var: str) -> list[list]:
        dL = self.first_variation()
        base = self.variations[var]
        if self.space.expand:
            ring, _ = self.space._ring_rules()
            gen = dict(zip(ring.symbols, ring.gens))
            cs = [[dL.diff(gen[base[m][i]]) for i in range(base.dim)]
                  for m in range(base.order + 1)]
        else:
            cs = [[sp.diff(dL, base[m][i]) for i in range(base.dim)]
                  for m in range(base.order + 1)]
        while cs and all(c == 0 for c in cs[-1]):
            cs.pop()
        if len(cs) == base.order + 1:
            raise ValueError(f"variation order {base.order} too small for {var}")
        return cs

    def _D(self, v: list) -> list:
        return [self.space.D_poly(x) if self.space.expand else self.space.D(x) for x in v]

    def _boundary(self, var: str) -> tuple[list[list], list[list]]:
        if var not in self._bound:
            cs = self._coefficients(var)
            M = len(cs) - 1
            zero = [0] * self.space.dim
            b: list[list] = [zero] * max(M, 0)
            nxt = zero
            for j in range(M - 1, -1, -1):
                d = self._D(nxt) if j < M - 1 else zero
                nxt = [c - x for c, x in zip(cs[j + 1], d)]
                b[j] = nxt
            self._bound[var] = (cs, b)
        return self._bound[var]

    def _as_matrix(self, v: list) -> sp.Matrix:
        return sp.Matrix([x.as_expr() if hasattr(x, "as_expr") else sp.sympify(x) for x in v])

    def coefficients(self, var: str) -> list[sp.Matrix]:
        """``c_m`` with ``delta L = sum_m c_m . var^(m)`` (exact, via derivatives)."""
        return [self._as_matrix(c) for c in self._boundary(var)[0]]

    def boundary_coefficients(self, var: str) -> list[sp.Matrix]:
        """``b_j``: the boundary term is ``[sum_j b_j . var^(j)]_0^T``."""
        return [self._as_matrix(b) for b in self._boundary(var)[1]]

    def euler_lagrange(self, var: str) -> sp.Matrix:
        """The Euler-Lagrange expression of variation ``var`` (``= 0`` on critical curves)."""
        cs, b = self._boundary(var)
        d = self._D(b[0]) if b else [0] * self.space.dim
        return self._as_matrix([c - x for c, x in zip(cs[0], d)])

    def all_euler_lagrange(self) -> dict[str, sp.Matrix]:
        return {v: self.euler_lagrange(v) for v in self.variations}


@dataclass
class Solved:
    """Top jets solved from the Euler-Lagrange equations."""

    solution: dict[sp.Symbol, sp.Expr]
    order: list[tuple[str, str]]  # (equation, unknown) in the order solved
    scale: dict[str, sp.Expr]  # unknown -> c with d EL / d top = c * J on J Jinv = I


def _scale_on_constraint(block: sp.Matrix, seed: int, inertia: JetGeometry, points: int = 6,
                         A: sp.Matrix | None = None) -> Fraction | None:
    """c if ``block == c A`` wherever ``Jinv = J^-1`` (exact random evaluation), else None.

    ``A`` defaults to ``J``; it may hold parameters (evaluated at the same
    random point as the block).

    The separate ``Jinv`` symbols make ``J Jinv = I`` invisible to sympy, so
    a block such as ``-J + A Jinv J B - A B`` (which is ``-J``) is decided by
    evaluating at random rational points with consistent J, Jinv.
    """
    A = inertia.J if A is None else A
    syms = sorted(block.free_symbols | A.free_symbols, key=sp.default_sort_key)
    f = compile_exact(syms, list(block) + list(A))
    rng = random.Random(seed)
    n = len(block)
    c = None
    for _ in range(points):
        alg, vals = random_point(rng, syms, alg=_exact_algebra(inertia, rng))
        out = f(*[vals[s] for s in syms])
        B, Av = out[:n], out[n:]
        cc = Fraction(B[0]) / Fraction(Av[0])  # exact: entries may come back as ints
        if c is None:
            c = cc
        if cc != c or any(B[k] != c * Av[k] for k in range(n)):
            return None
    return c if c != 0 else None


def _exact_algebra(inertia: JetGeometry, rng: random.Random) -> ExactSO3 | None:
    """The exact so(3) algebra giving the ``J_ij``/``Jinv_ij`` symbols consistent values.

    A concrete metric off so(3) holds no metric symbols, so it needs none
    (None: ``random_point`` then draws an unused one).  A symbolic metric is
    supported only as SO(3)'s :class:`~sasaki.derive.so3.Inertia`, whose
    symbol names :func:`~sasaki.derive.exact.random_point` knows.
    """
    if inertia.dim == 3 and (inertia.is_numeric or isinstance(inertia, Inertia)):
        return algebra_of(inertia, rng)
    if inertia.is_numeric:
        return None
    raise InputError(
        f"solving top jets with a symbolic {inertia.dim}x{inertia.dim} metric "
        f"{type(inertia).__name__} is not supported; give a concrete (rational) metric"
    )


def solve_top_jets(
    eqs: dict[str, sp.Matrix],
    pairing: dict[str, str],
    tops: dict[str, sp.Matrix],
    inertia: JetGeometry,
    seed: int = 0,
    canonical=lambda e: e,
    metric: tuple[sp.Matrix, sp.Matrix] | None = None,
) -> Solved:
    """Solve ``eqs`` (affine in the ``tops``) by block elimination.

    ``pairing`` names the top jet each equation is solved for.  An equation is
    eliminated once its block ``d eq / d top`` equals ``c A`` on the
    constraint ``J Jinv = I`` (decided exactly, see :func:`_scale_on_constraint`),
    with ``(A, A^-1) = metric`` (default ``(J, Jinv)``); then
    ``top = -(1/c) A^-1 rest`` keeps the solution polynomial.  Solved
    tops are substituted into the remaining equations, which is what lets a
    coupled system (E^(2): the xi-equation contains nabla Y, and the
    zeta-equation is nabla Y = 0) reduce to blocks ``c J``.  Anything else
    raises, so a system not of this form is reported, not mis-solved.
    """
    A, Ainv = (inertia.J, inertia.Jinv) if metric is None else metric
    top_syms = {s for v in tops.values() for s in v}
    for e in eqs:
        for t in tops:
            if eqs[e].jacobian(list(tops[t])).free_symbols & top_syms:
                raise ValueError(f"equation {e} is not affine in the top jet {t}")
    remaining = list(eqs)
    solution: dict[sp.Symbol, sp.Expr] = {}
    order, scale = [], {}
    while remaining:
        for e in remaining:
            t = pairing[e]
            expr = canonical(eqs[e].xreplace(solution))
            c = _scale_on_constraint(expr.jacobian(list(tops[t])), seed, inertia, A=A)
            if c is None:
                continue
            rest = expr.xreplace({s: 0 for s in tops[t]})
            sol = canonical(-(Ainv * rest) / sp.Rational(c.numerator, c.denominator))
            solution.update({tops[t][i]: sol[i] for i in range(len(sol))})
            # keep every stored solution free of tops solved later
            now = {tops[t][i]: sol[i] for i in range(len(sol))}
            solution = {k: canonical(v.xreplace(now)) for k, v in solution.items()}
            order.append((e, t))
            scale[t] = sp.Rational(c.numerator, c.denominator)
            remaining.remove(e)
            break
        else:
            raise ValueError(f"cannot eliminate the top jets of equations {remaining}")
    for v in solution.values():
        if v.free_symbols & top_syms:
            raise AssertionError("top jets left in the solution")
    return Solved(solution, order, scale)
