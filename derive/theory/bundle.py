"""TM and T^(2)M in coordinates, with the connection maps computed from their definitions.

Coordinates: ``(x, xdot)`` on ``TM``; ``(x, xdot, xddot)`` on ``T^(2)M``, the
2-jet at ``t = 0`` of a curve ``c`` with ``c(0) = x``, ``c'(0) = xdot``,
``c''(0) = xddot`` (coordinate derivatives).  A tangent vector of
``T^(2)M`` is ``X = (dx, da, db)``.

The maps are those of "Connection Maps" (paper, sections II.A-B), each
evaluated on a two-parameter family of curves *adapted* to its argument
(:func:`family`), never from a formula of the paper:

* ``K(X) = nabla_{d_t gamma} d_s gamma |_(0,0)`` on ``TTM`` (eq.
  ``connection_map_TM``, Dombrowski);
* ``K1 = K o tau^2_*`` and ``K2(X) = 1/2 nabla^2_{d_t gamma} d_s gamma |_(0,0)``;
* ``J(X)``: the vector the family ``beta(s, t) = gamma(st, t)`` is adapted to
  (proof of the theorem "K~ is a connection map");
* the (weighted) Sasaki metrics as pull-backs making the splittings
  orthogonal: eq. ``Sasaki_metric``, ``weighted_Sasaki_metric`` and
  ``Weighted_Sasaki_T2``, ``G = Phi^T diag(g, g/eps1^2, g/eps2^2) Phi`` with
  ``Phi = (tau^1_*, K1, K2)``.

The Christoffel symbols of ``G`` are needed only at the point: :func:`point_jet`
computes ``Phi`` and ``G`` to first order in the displacement of the base
point, from the metric's Taylor polynomial, and :class:`PointJet` gives the
geodesic acceleration ``-Gamma^G(X, X)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from .geometry import Local
from .series import Vec

__all__ = ["family", "adapted_to", "connection_maps", "J", "PointJet", "point_jet", "solve"]

HALF = Fraction(1, 2)

#: Higher-order terms added to adapted families: (power of s, power of t, seed
#: vector).  They change neither the 2-jet at ``t = 0`` nor its first
#: ``s``-derivative, so the maps must not depend on them (well-definedness).
EXTRA_TERMS = ((2, 0, (1, -2, 3)), (0, 3, (2, 1, -1)), (1, 3, (-3, 1, 2)), (2, 1, (1, 1, -2)))


def family(local: Local, Z: Sequence[Vec], X: Sequence[Vec], extra: bool = False) -> Vec:
    """A two-parameter family ``gamma(s, t)`` adapted to ``X`` at the jet ``Z``.

    Parameters
    ----------
    local : Local
    Z : sequence of Vec
        The base point's blocks ``(x - x0, xdot[, xddot])`` (polynomials).
    X : sequence of Vec
        The tangent vector's blocks ``(dx, da[, db])``, as many as ``Z``.
    extra : bool
        Add the higher-order terms :data:`EXTRA_TERMS`.

    Returns
    -------
    Vec
        ``gamma(s, t) - x0``: the jet of ``gamma(s, .)`` at ``t = 0`` is ``Z + s X + O(s^2)``.
    """
    R, n = local.R, local.n
    s, t = R.s, R.t
    out = []
    for i in range(n):
        p = R.zero
        for r, (z, dz) in enumerate(zip(Z, X)):
            p += (z[i] + s * dz[i]) * t**r * R.const(Fraction(1, 2) if r == 2 else 1)
        if extra:
            for ps, pt, seed in EXTRA_TERMS:
                p += R.const(Fraction(seed[i % 3], 1 + i)) * s**ps * t**pt
        out.append(p)
    return out


def adapted_to(local: Local, gamma: Vec, blocks: int) -> list[Vec]:
    """``d/ds|_0`` of the ``(blocks-1)``-jet of ``t -> gamma(s, t)`` at ``t = 0``."""
    R = local.R
    out = []
    for r in range(blocks):
        blk = []
        for p in gamma:
            q = R.at0(R.dt(p, r), "t")
            blk.append(R.at0(q.diff(R.s), "s"))
        out.append(blk)
    return out


def connection_maps(local: Local, gamma: Vec, **orders: int) -> tuple[Vec, Vec, Vec]:
    """``(tau^1_* X, K1(X), K2(X))`` from a family ``gamma`` adapted to ``X``.

    ``K1(X) = K(tau^2_* X) = nabla_t d_s gamma`` and
    ``K2(X) = 1/2 nabla_t^2 d_s gamma``, at ``(s, t) = (0, 0)`` (paper,
    definition before the theorem "K~ is a connection map"); for ``TM``,
    ``K1`` is Dombrowski's ``K`` (eq. ``connection_map_TM``).  ``orders``
    truncate the remaining generators (e.g. ``z=1``).
    """
    R = local.R
    c = [R.at0(p, "s") for p in gamma]  # the curve u = [gamma(0, .)]
    W = [R.at0(p.diff(R.s), "s") for p in gamma]  # d_s gamma along it
    c = [R.trunc(p, t=2, **orders) for p in c]
    W = [R.trunc(p, t=2, **orders) for p in W]
    Gam = local.gamma_along(c, t=1, **orders)
    dW = local.nabla_t(c, W, Gam, t=1, **orders)
    d2W = local.nabla_t(c, dW, Gam, t=0, **orders)
    at0 = [R.at0(p, "t") for p in W]
    return at0, [R.at0(p, "t") for p in dW], [R.at0(p, "t") * R.const(HALF) for p in d2W]


def J(local: Local, gamma: Vec) -> list[Vec]:
    """The almost tangent structure: the vector ``beta(s, t) = gamma(st, t)`` is adapted to.

    The proof of "K~ is a connection map" shows ``beta`` is adapted to
    ``J(X)`` when ``gamma`` is adapted to ``X``; returns ``J(X)`` in blocks and ``beta``.
    """
    R = local.R
    beta = [R.compose(p, [(R.s, R.s * R.t)]) for p in gamma]
    return adapted_to(local, beta, 3), beta


def solve(A: list[list[Fraction]], b: Sequence[Fraction]) -> list[Fraction]:
    """The exact solution of ``A x = b`` (Gaussian elimination; ``A`` square, invertible)."""
    n = len(b)
    M = [list(row) + [b[i]] for i, row in enumerate(A)]
    for col in range(n):
        piv = next((r for r in range(col, n) if M[r][col] != 0), None)
        if piv is None:
            raise ZeroDivisionError(f"singular matrix (column {col})")
        M[col], M[piv] = M[piv], M[col]
        for r in range(n):
            if r != col and M[r][col] != 0:
                f = M[r][col] / M[col][col]
                M[r] = [a - f * c for a, c in zip(M[r], M[col])]
    return [M[i][n] / M[i][i] for i in range(n)]


def _matvec(A, x) -> list[Fraction]:
    return [sum(a * b for a, b in zip(row, x)) for row in A]


@dataclass
class PointJet:
    """``Phi`` and ``G`` of a bundle near a point ``Z``, to first order in ``Z``'s displacement.

    Attributes
    ----------
    n, blocks : int
        Dimension of ``M``; 2 (``TM``) or 3 (``T^(2)M``): coordinates ``N = blocks * n``.
    Z : list of Fraction
        The point, length ``N`` (``x`` as displacement from ``x0``, i.e. zeros).
    M0, dM : ``Phi`` at ``Z`` (``N x N``) and ``d Phi / d Z_C`` (``[C]``, ``N x N``).
    G0, dG : the metric, the same way.
    """

    n: int
    blocks: int
    M0: list
    dM: list
    G0: list
    dG: list

    def quad(self, X: Sequence[Fraction], Y: Sequence[Fraction] | None = None) -> Fraction:
        """``G(X, Y)`` at the point."""
        Y = X if Y is None else Y
        return sum(X[a] * g * Y[b] for a, row in enumerate(self.G0) for b, g in enumerate(row))

    def acc(self, X: Sequence[Fraction]) -> list[Fraction]:
        """The acceleration ``-Gamma^G(X, X)`` of the ``G``-geodesic with velocity ``X``."""
        N = len(X)
        # first kind, contracted: w_D = sum_B X^B (d_B G X)_D - 1/2 X . d_D G . X
        w = [Fraction(0)] * N
        for B in range(N):
            if X[B]:
                col = _matvec(self.dG[B], X)
                w = [wi + X[B] * ci for wi, ci in zip(w, col)]
        for D in range(N):
            w[D] -= HALF * sum(X[a] * v for a, v in enumerate(_matvec(self.dG[D], X)))
        return [-c for c in solve(self.G0, w)]

    def phi(self, X: Sequence[Fraction]) -> list[list[Fraction]]:
        """``Phi(X)`` in blocks ``(tau_* X, K1 X[, K2 X])``."""
        v = _matvec(self.M0, X)
        return [v[r * self.n : (r + 1) * self.n] for r in range(self.blocks)]

    def phi_rate(self, X: Sequence[Fraction], A: Sequence[Fraction]) -> list[list[Fraction]]:
        """``d/dt Phi(Z'(t))`` at ``t = 0`` along a curve with ``Z' = X``, ``Z'' = A``."""
        v = _matvec(self.M0, A)
        for C, xc in enumerate(X):
            if xc:
                v = [a + xc * b for a, b in zip(v, _matvec(self.dM[C], X))]
        return [v[r * self.n : (r + 1) * self.n] for r in range(self.blocks)]


def point_jet(
    local: Local, base: Sequence[Sequence[Fraction]], eps: Sequence[Fraction]
) -> PointJet:
    """:class:`PointJet` of ``TM`` (``base = (xdot,)``) or ``T^(2)M`` (``(xdot, xddot)``) at ``x0``.

    ``eps``: the weights, ``(eps,)`` or ``(eps1, eps2)``, one per fibre block.
    """
    R, n = local.R, local.n
    blocks = len(base) + 1
    groups = ("h", "k", "m")[:blocks]
    Z = [list(R.gens["h"])] + [
        [R.const(v) + g for v, g in zip(vals, R.gens[grp])] for vals, grp in zip(base, groups[1:])
    ]
    d = R.gens["d"]
    X = [d[r * n : (r + 1) * n] for r in range(blocks)]
    rows = connection_maps(local, family(local, Z, X), z=1)[:blocks]
    N = blocks * n
    Phi = [[R.coeff(p, "d", C) for C in range(N)] for blk in rows for p in blk]
    g = local.metric_along(list(R.gens["h"]), h=1)
    weights = [Fraction(1)] + [1 / Fraction(e) ** 2 for e in eps]
    G = [[R.zero] * N for _ in range(N)]
    for r, wgt in enumerate(weights):  # G = Phi^T diag(g, g/eps1^2, ...) Phi
        gw = [[R.const(wgt) * p for p in row] for row in g]
        P = Phi[r * n : (r + 1) * n]
        gP = [[R.trunc(sum((gw[i][j] * P[j][B] for j in range(n)), R.zero), z=1)
               for B in range(N)] for i in range(n)]  # fmt: skip
        for A in range(N):
            for B in range(A, N):
                add = R.trunc(sum((P[i][A] * gP[i][B] for i in range(n)), R.zero), z=1)
                G[A][B] += add
                if B != A:
                    G[B][A] += add
    zgens = [R.gens[grp] for grp in groups]
    zlist = [zz for grp in zgens for zz in grp]

    def split(Mat):
        val = [[R.value(p) for p in row] for row in Mat]
        der = [[[R.value(p.diff(zc)) for p in row] for row in Mat] for zc in zlist]
        return val, der

    M0, dM = split(Phi)
    G0, dG = split(G)
    return PointJet(n, blocks, M0, dM, G0, dG)
