"""The Levi-Civita geometry of a metric near one point, exactly.

:class:`Local` holds, for a manifold and an exact point ``x0``, the Taylor
polynomials in the displacement ``h = x - x0`` of the metric (order 3), its
inverse and Christoffel symbols (order 2) and the curvature tensor
(order 1), and the exact values at ``x0`` of the curvature and of its
covariant derivative.  Covariant derivatives along polynomial curves
(:meth:`Local.nabla_t`) are exact at ``t = 0`` to the order the truncation
allows.

Curvature follows the paper ("Rigid Body Actuation"):
``R(X, Y)Z = nabla_X nabla_Y Z - nabla_Y nabla_X Z - nabla_[X,Y] Z``, so that
in coordinates ``R(d_i, d_j) d_k = R^m_ijk d_m`` with
``R^m_ijk = d_i G^m_jk - d_j G^m_ik + G^m_il G^l_jk - G^m_jl G^l_ik``.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import sympy as sp

from .manifolds import Manifold, taylor
from .series import Poly, Ring, Vec

__all__ = ["Local"]


def _mat_inverse(M: list[list[Fraction]]) -> list[list[Fraction]]:
    inv = sp.Matrix([[sp.Rational(x.numerator, x.denominator) for x in r] for r in M]).inv()
    return [[Fraction(int(x.p), int(x.q)) for x in inv.row(i)] for i in range(inv.rows)]


class Local:
    """The geometry of ``manifold`` near ``x0`` as truncated polynomials in ``R``'s ``h``.

    Parameters
    ----------
    manifold : Manifold
    x0 : list of Fraction
        The point, length ``n``.
    R : Ring
        The ring every quantity lives in (its ``h`` are ``x - x0``).
    """

    def __init__(self, manifold: Manifold, x0: Sequence[Fraction], R: Ring):
        self.manifold, self.x0, self.R, self.n = manifold, list(x0), R, manifold.n
        n, h = self.n, R.gens["h"]
        self.g = taylor(manifold, self.x0, R)
        self.g0 = [[R.value(p) for p in row] for row in self.g]
        self.g0inv = _mat_inverse(self.g0)
        self.ginv = self._inverse(order=2)
        dg = [[[R.trunc(self.g[i][j].diff(h[a]), h=2) for a in range(n)] for j in range(n)]
              for i in range(n)]  # fmt: skip
        self.Gam = [
            [
                [
                    R.trunc(
                        sum(
                            (self.ginv[k][c] * (dg[c][j][i] + dg[c][i][j] - dg[i][j][c])
                             for c in range(n)),
                            R.zero,
                        ) * R.const(Fraction(1, 2)),
                        h=2,
                    )
                    for j in range(n)
                ]
                for i in range(n)
            ]
            for k in range(n)
        ]  # fmt: skip
        self.Gam0 = [[[R.value(p) for p in row] for row in blk] for blk in self.Gam]
        self.Rm = self._curvature()
        self.Rm0 = [[[[R.value(p) for p in r] for r in b] for b in c] for c in self.Rm]
        self.dRm0 = self._nabla_curvature()

    # --- construction ---------------------------------------------------------
    def _inverse(self, order: int) -> list[list[Poly]]:
        """``g^{-1}`` to ``order`` in ``h``: the Neumann series of ``g0^{-1} (g - g0)``."""
        R, n = self.R, self.n
        inv0 = [[R.const(x) for x in row] for row in self.g0inv]
        delta = [[R.trunc(self.g[i][j] - R.const(self.g0[i][j]), h=order) for j in range(n)]
                 for i in range(n)]  # fmt: skip
        # N = -g0^{-1} delta; g^{-1} = sum_k N^k g0^{-1}
        N = [[-sum((inv0[i][a] * delta[a][j] for a in range(n)), R.zero) for j in range(n)]
             for i in range(n)]  # fmt: skip
        term, out = inv0, inv0
        for _ in range(order):
            term = [[R.trunc(sum((N[i][a] * term[a][j] for a in range(n)), R.zero), h=order)
                     for j in range(n)] for i in range(n)]  # fmt: skip
            out = [[out[i][j] + term[i][j] for j in range(n)] for i in range(n)]
        return out

    def _curvature(self) -> list:
        """``R^m_ijk`` to order 1 in ``h``, indexed ``[m][i][j][k]``."""
        R, n, h, G = self.R, self.n, self.R.gens["h"], self.Gam
        out = [[[[R.zero] * n for _ in range(n)] for _ in range(n)] for _ in range(n)]
        for m in range(n):
            for i in range(n):
                for j in range(n):
                    for k in range(n):
                        p = G[m][j][k].diff(h[i]) - G[m][i][k].diff(h[j])
                        for c in range(n):
                            p += G[m][i][c] * G[c][j][k] - G[m][j][c] * G[c][i][k]
                        out[m][i][j][k] = R.trunc(p, h=1)
        return out

    def _nabla_curvature(self) -> list:
        """``(nabla_p R)^m_ijk`` at ``x0``, indexed ``[p][m][i][j][k]`` (exact)."""
        R, n, h = self.R, self.n, self.R.gens["h"]
        G, Rm = self.Gam0, self.Rm0
        rng = range(n)
        out = []
        for p in rng:
            blk = [[[[R.value(self.Rm[m][i][j][k].diff(h[p])) for k in rng] for j in rng]
                    for i in rng] for m in rng]  # fmt: skip
            for m in rng:
                for i in rng:
                    for j in rng:
                        for k in rng:
                            blk[m][i][j][k] += sum(
                                G[m][p][c] * Rm[c][i][j][k]
                                - G[c][p][i] * Rm[m][c][j][k]
                                - G[c][p][j] * Rm[m][i][c][k]
                                - G[c][p][k] * Rm[m][i][j][c]
                                for c in rng
                            )
            out.append(blk)
        return out

    # --- exact tensors at x0 -----------------------------------------------------
    def inner(self, a: Sequence[Fraction], b: Sequence[Fraction]) -> Fraction:
        """``<a, b>`` at ``x0``."""
        n = self.n
        return sum(a[i] * self.g0[i][j] * b[j] for i in range(n) for j in range(n))

    def curv(self, a, b, c) -> list[Fraction]:
        """``R(a, b)c`` at ``x0``."""
        r = range(self.n)
        return [sum(self.Rm0[m][i][j][k] * a[i] * b[j] * c[k] for i in r for j in r for k in r)
                for m in r]  # fmt: skip

    def dcurv(self, d, a, b, c) -> list[Fraction]:
        """``(nabla_d R)(a, b)c`` at ``x0``."""
        r = range(self.n)
        return [
            sum(self.dRm0[p][m][i][j][k] * d[p] * a[i] * b[j] * c[k]
                for p in r for i in r for j in r for k in r)
            for m in r
        ]  # fmt: skip

    def conn0(self, a, b) -> list[Fraction]:
        """``Gamma(a, b)^k = Gamma^k_ij a^i b^j`` at ``x0``."""
        r = range(self.n)
        return [sum(self.Gam0[k][i][j] * a[i] * b[j] for i in r for j in r) for k in r]

    # --- along curves ------------------------------------------------------------
    def gamma_along(self, w: Vec, **orders: int) -> list:
        """The Christoffel symbols at ``x0 + w`` (``w`` polynomials), truncated by ``orders``."""
        R, h = self.R, self.R.gens["h"]
        subs = list(zip(h, w))
        return [[[R.compose(p, subs, **orders) for p in row] for row in blk] for blk in self.Gam]

    def conn(self, Gam: list, a: Vec, b: Vec, **orders: int) -> Vec:
        """``Gamma(a, b)`` with the Christoffel symbols ``Gam`` (polynomials)."""
        R, r = self.R, range(self.n)
        tr = R.trunc
        out = []
        for k in r:  # contract one index at a time, truncating each product: no blow-up
            Ga = [tr(sum((tr(Gam[k][i][j] * a[i], **orders) for i in r), R.zero), **orders)
                  for j in r]  # fmt: skip
            out.append(tr(sum((tr(Ga[j] * b[j], **orders) for j in r), R.zero), **orders))
        return out

    def metric_along(self, w: Vec, **orders: int) -> list[list[Poly]]:
        """``g`` at ``x0 + w``, truncated by ``orders``."""
        subs = list(zip(self.R.gens["h"], w))
        return [[self.R.compose(p, subs, **orders) for p in row] for row in self.g]

    def nabla_t(self, w: Vec, W: Vec, Gam_w: list | None = None, **orders: int) -> Vec:
        """``nabla_t W = dW/dt + Gamma(w)(dw/dt, W)`` along the curve ``x0 + w(t)``.

        ``Gam_w``: :meth:`gamma_along` of ``w`` if already computed.
        """
        R = self.R
        if Gam_w is None:
            Gam_w = self.gamma_along(w, **orders)
        wd = [R.dt(p) for p in w]
        G = self.conn(Gam_w, wd, W, **orders)
        return [R.trunc(R.dt(W[k]) + G[k], **orders) for k in range(self.n)]
