"""Each claim of the paper's general theory, as exact residuals at random points.

A claim function takes the geometry at one random point (:class:`~.geometry.Local`)
and a seeded generator and returns named residual vectors:

``printed:<name>``
    the claim (or one printed equation) as the paper states it;
``corrected:<name>``
    its corrected form, where the printed one fails;
``supporting:<name>``
    facts the check relies on (adaptedness of the families, Im J = V1, ...).

Every quantity is computed from the definitions in coordinates
(:mod:`.bundle`): the connection maps on adapted families, the metric ``G``
as the pull-back making the splitting orthogonal, geodesics of ``G`` from its
Christoffel symbols at the point.  The paper's formulas enter only as the
transcriptions being judged (:mod:`.transcriptions`).
"""

from __future__ import annotations

import functools
import random
from collections.abc import Callable, Sequence
from fractions import Fraction

from . import transcriptions as tr
from .bundle import J, PointJet, adapted_to, connection_maps, family, point_jet, solve
from .geometry import Local
from .manifolds import MANIFOLDS, random_rational
from .series import Ring, Vec

Res = dict[str, list[Fraction]]
ONE = (Fraction(1), Fraction(1))
#: Weights for the weighted claims: unrelated, neither 1 nor eps2 = eps1^2.
EPS_WEIGHTED = (Fraction(2, 3), Fraction(5, 4))
#: The corrected isometry: sigma(x, xdot, xddot) = (x, xdot/eps1^p1, xddot/eps1^p2).
SIGMA_POWERS = (1, 2)


@functools.cache
def local(manifold: str, i: int) -> Local:
    """The geometry at the ``i``-th random point of ``manifold`` (cached per process)."""
    M = MANIFOLDS[manifold]
    x0 = M.point(random.Random(f"theory point {manifold} {i}"))
    return Local(M, x0, Ring(M.n))


def rv(rng: random.Random, n: int) -> list[Fraction]:
    return [random_rational(rng) for _ in range(n)]


def _sub(a, b) -> list[Fraction]:
    return [x - y for x, y in zip(a, b)]


def _add(*vs) -> list[Fraction]:
    return [sum(c) for c in zip(*vs)]


def _scale(c, a) -> list[Fraction]:
    return [Fraction(c) * x for x in a]


def judge(L: Local, key: str, env: tr.Env, eps=ONE, derived: dict | None = None) -> Res:
    """Residuals of the printed and corrected system ``key`` (minus ``derived[name]``)."""
    out: Res = {}
    for kind, eqs in (("printed", tr.PRINTED[key]), ("corrected", tr.CORRECTED.get(key, ()))):
        for e in eqs:
            r = tr.evaluate(e, env, L.curv, L.dcurv, L.inner, eps)
            if derived is not None:
                r = _sub(r, derived[e.name])
            out[f"{kind}:{e.name}"] = r
    return out


# --- curves ------------------------------------------------------------------------
def jet_curve(L: Local, jets: Sequence[Sequence[Fraction]]) -> Vec:
    """``x(t) - x0 = sum_r jets[r-1] t^r / r!``."""
    R, t = L.R, L.R.t
    out = [R.zero] * L.n
    fact = 1
    for r, j in enumerate(jets, start=1):
        fact *= r
        out = [p + R.const(Fraction(c) / fact) * t**r for p, c in zip(out, j)]
    return out


def covariant_jets(L: Local, w: Vec, kmax: int) -> list[list[Fraction]]:
    """``nabla^k_{q'} q'`` at ``t = 0``, ``k = 0..kmax``, along ``x0 + w(t)``."""
    R = L.R
    Gam = L.gamma_along(w, t=kmax - 1) if kmax else None
    A = [R.trunc(R.dt(p), t=kmax) for p in w]
    out = [R.values([R.at0(p, "t") for p in A])]
    for k in range(1, kmax + 1):
        A = L.nabla_t(w, A, Gam, t=kmax - k)
        out.append(R.values([R.at0(p, "t") for p in A]))
    return out


def geodesic_jets(L: Local, u: Sequence[Fraction], order: int = 4) -> list[list[Fraction]]:
    """Derivatives ``1..order`` at ``t = 0`` of the geodesic of ``M`` from ``x0``, velocity ``u``.

    Picard iteration of ``x'' = -Gamma(x)(x', x')`` on polynomials in ``t``.
    """
    R, t = L.R, L.R.t
    w = [R.const(c) * t for c in u]
    for _ in range(order):
        Gam = L.gamma_along(w, t=order - 2)
        wd = [R.dt(p) for p in w]
        acc = L.conn(Gam, wd, wd, t=order - 2)
        w = [R.const(c) * t + R.integrate_t(R.integrate_t(-a)) for c, a in zip(u, acc)]
    return [R.values([R.at0(R.dt(p, r), "t") for p in w]) for r in range(1, order + 1)]


# --- T^(2)M ------------------------------------------------------------------------
def connection_map(L: Local, rng: random.Random) -> Res:
    """Theorem "K~ = (K1, K2) is a connection map": ``K1 o J = tau^1_*``, ``K2 o J = K1``."""
    R, n = L.R, L.n
    a0, b0 = rv(rng, n), rv(rng, n)
    X = [rv(rng, n) for _ in range(3)]
    Z = [R.vec([0] * n), R.vec(a0), R.vec(b0)]
    gam = family(L, Z, [R.vec(x) for x in X], extra=True)
    tau, K1, K2 = (R.values(v) for v in connection_maps(L, gam))
    _, _, K2plain = (R.values(v) for v in connection_maps(L, family(L, Z, [R.vec(x) for x in X])))
    JXp, beta = J(L, gam)
    JX = [R.values(b) for b in JXp]
    gJ = family(L, Z, [R.vec(x) for x in JX], extra=True)
    tauJ, K1J, K2J = (R.values(v) for v in connection_maps(L, gJ))
    _, K1b, K2b = (R.values(v) for v in connection_maps(L, beta))
    JJX = [R.values(b) for b in J(L, gJ)[0]]
    adapted = [R.values(b) for b in adapted_to(L, gam, 3)]
    return {
        "printed:K1 o J = tau^1_*": _sub(K1J, tau),
        "printed:K2 o J = K1": _sub(K2J, K1),
        "supporting:the family is adapted to X": _sub(sum(adapted, []), sum(X, [])),
        "supporting:K2 does not depend on the adapted family": _sub(K2, K2plain),
        "supporting:beta(s,t) = gamma(st,t) gives the same K1, K2 on J(X)": _sub(K1b, K1J)
        + _sub(K2b, K2J),
        "supporting:Im J in V1 (tau^1_* J = 0)": JX[0],
        "supporting:J^2 X in V2 (tau^2_* J^2 = 0)": JJX[0] + JJX[1],
    }


def _k_env(L: Local, rng: random.Random, eps) -> tuple[tr.Env, tr.Env]:
    """``K1, K2`` of ``Gamma'`` (definitions) and ``nabla v, nabla y`` for ``F_{eps1,eps2}``."""
    R, n, t = L.R, L.n, L.R.t
    a0, b0 = rv(rng, n), rv(rng, n)
    X = rv(rng, 3 * n)
    dx, da, db = X[:n], X[n : 2 * n], X[2 * n :]
    pj = point_jet(L, (a0, b0), ONE)
    _, K1, K2 = pj.phi(X)
    w = [R.const(c) * t for c in dx]  # Gamma(t) = P + t X
    a = [R.const(p) + R.const(c) * t for p, c in zip(a0, da)]
    b = [R.const(p) + R.const(c) * t for p, c in zip(b0, db)]
    Gam = L.gamma_along(w, t=1)
    # F_{eps1,eps2}: v = c'/eps1, y = nabla_{c'} c' / (2 eps2)
    v = [p * R.const(1 / eps[0]) for p in a]
    acc = L.conn(Gam, a, a, t=1)
    y = [(bb + g) * R.const(1 / (2 * eps[1])) for bb, g in zip(b, acc)]
    val = lambda vec: R.values([R.at0(p, "t") for p in vec])  # noqa: E731
    env = {
        "qd": dx, "v": val(v), "y": val(y), "K1": K1, "K2": K2,
        "nv": val(L.nabla_t(w, v, Gam, t=0)), "ny": val(L.nabla_t(w, y, Gam, t=0)),
    }  # fmt: skip
    # on TM: Phi(Gamma') = (q', K(Gamma')), v = xdot
    pj1 = point_jet(L, (a0,), (Fraction(1),))
    tm = {"K": pj1.phi(X[: 2 * n])[1], "nv": val(L.nabla_t(w, a, Gam, t=0))}
    return env, tm


def k_formula(L: Local, rng: random.Random, eps=ONE) -> Res:
    """``K1(Gamma') = eps1 nabla v``, ``K2(Gamma') = eps2 nabla y + eps1/2 R(v, q')v``.

    The formulas after the theorem "K~ is a connection map", for a curve with
    ``F_{eps1,eps2}(Gamma) = (q, v, y)``; at ``eps = (1, 1)`` also
    ``Phi(Gamma') = (q', nabla v)`` on ``TM`` (section II.A).
    """
    env, tm = _k_env(L, rng, eps)
    out = judge(L, "K_T2", env, eps)
    if eps == ONE:
        out.update({f"{k} (TM)": r for k, r in judge(L, "K_TM", tm).items()})
    return out


def k_formula_weighted(L: Local, rng: random.Random) -> Res:
    """:func:`k_formula` with weights :data:`EPS_WEIGHTED`."""
    return k_formula(L, rng, EPS_WEIGHTED)


def _t2_geodesic_env(L: Local, pj: PointJet, a0, b0, X, A) -> tr.Env:
    """The theorem's quantities at ``t = 0`` on the curve ``Z' = X``, ``Z'' = A`` (``F_{1,1}``)."""
    n = L.n
    dx = X[:n]
    _, V, Y = pj.phi(X)
    _, Vd, Yd = pj.phi_rate(X, A)
    return {
        "qd": dx,
        "nqd": _add(A[:n], L.conn0(dx, dx)),
        "v": list(a0),
        "y": _scale(Fraction(1, 2), _add(b0, L.conn0(a0, a0))),
        "V": V,
        "Y": Y,
        "nV": _add(Vd, L.conn0(dx, V)),
        "nY": _add(Yd, L.conn0(dx, Y)),
    }


def geodesic_t2m(L: Local, rng: random.Random) -> Res:
    """Theorem: the geodesic equations of the generalized Sasaki metric, on ``G``-geodesics.

    The printed system is square in the top jets (``2 nabla q'``, ``2 nabla V``,
    ``nabla Y``), so zero residual on every geodesic is equivalence.
    """
    n = L.n
    a0, b0, X = rv(rng, n), rv(rng, n), rv(rng, 3 * n)
    pj = point_jet(L, (a0, b0), ONE)
    A = pj.acc(X)
    return judge(L, "GEODESIC_T2M", _t2_geodesic_env(L, pj, a0, b0, X, A))


def _horizontal(L: Local, rng: random.Random, levels: int):
    """A point and a velocity with ``K2(X) = 0`` (and ``K1(X) = 0`` if ``levels == 2``)."""
    n = L.n
    a0, b0 = rv(rng, n), rv(rng, n)
    X = rv(rng, 3 * n)
    pj = point_jet(L, (a0, b0), ONE)
    for blk in range(3 - levels, 3):  # solve block blk of Phi X = 0 for X's block blk
        rows = pj.M0[blk * n : (blk + 1) * n]
        B = [row[blk * n : (blk + 1) * n] for row in rows]
        X[blk * n : (blk + 1) * n] = [Fraction(0)] * n
        rest = [sum(r[c] * X[c] for c in range(3 * n)) for r in rows]
        X[blk * n : (blk + 1) * n] = solve(B, [-c for c in rest])
    return a0, b0, X, pj


def remark_2horizontal(L: Local, rng: random.Random) -> Res:
    """Remark 1: a 2-horizontal geodesic (``Y = 0``) projects to a Sasaki geodesic of ``TM``."""
    n = L.n
    a0, _, X, pj = _horizontal(L, rng, 1)
    A = pj.acc(X)
    tm = point_jet(L, (a0,), (Fraction(1),))
    return {
        "printed:tau^2 o Gamma is a geodesic of TM": _sub(A[: 2 * n], tm.acc(X[: 2 * n])),
        "supporting:Y = 0 at t = 0": pj.phi(X)[2],
        "supporting:Y stays 0 (dY/dt = 0)": pj.phi_rate(X, A)[2],
    }


def remark_1horizontal(L: Local, rng: random.Random) -> Res:
    """Remark 2: a 1-horizontal geodesic (``V = Y = 0``) projects to a geodesic of ``M``."""
    n = L.n
    _, _, X, pj = _horizontal(L, rng, 2)
    A = pj.acc(X)
    rate = pj.phi_rate(X, A)
    return {
        "printed:tau^1 o Gamma is a geodesic of M": _add(A[:n], L.conn0(X[:n], X[:n])),
        "supporting:V = Y = 0 at t = 0": pj.phi(X)[1] + pj.phi(X)[2],
        "supporting:V, Y stay 0": rate[1] + rate[2],
    }


def lift_equations(L: Local, jets) -> tuple[dict, list]:
    """The ``G``-geodesic equations of the 2-jet lift of the curve with ``jets = (q', .., q)``.

    ``E = (tau^1_*, K1, 2 K2)(nabla^G_t Gamma')``, with
    ``nabla^G_t Gamma' = Gamma'' + Gamma^G(Gamma', Gamma')``:
    normalised as in the flat case (``E = (q'', q''', q'''')``), like the SO(3)
    check's ``lift_equations``.  Returns ``(E, [nabla^k q'], k = 0..3)``.
    """
    j1, j2, j3, j4 = jets
    pj = point_jet(L, (j1, j2), ONE)
    rho = _sub(j2 + j3 + j4, pj.acc(j1 + j2 + j3))
    tau, K1, K2 = pj.phi(rho)
    E = {"first": tau, "second": K1, "third": _scale(2, K2)}
    return E, covariant_jets(L, jet_curve(L, jets), 3)


def corollary_proof(L: Local, rng: random.Random) -> Res:
    """The equations printed in the corollary's proof against :func:`lift_equations` (``P - E``)."""
    E, A = lift_equations(L, [rv(rng, L.n) for _ in range(4)])
    env = {"qd": A[0], "A1": A[1], "A2": A[2], "A3": A[3]}
    return judge(L, "COROLLARY_2JET", env, derived=E)


def corollary_claim(L: Local, rng: random.Random) -> Res:
    """Corollary: ``j^2 q`` is a ``G``-geodesic iff ``q`` is a geodesic.

    "If": the lift of a geodesic satisfies the geodesic equation of ``G``.
    "Only if": the identities the proof uses, on the *derived* lift equations
    (inner products with ``q'`` and ``nabla q'``), and metric compatibility for
    its two differentiations; then ``|nabla q'|^2 = 0``.
    """
    n, R = L.n, L.R
    g = geodesic_jets(L, rv(rng, n))
    pj = point_jet(L, (g[0], g[1]), ONE)
    jets = [rv(rng, n) for _ in range(4)]
    E, A = lift_equations(L, jets)
    ip = L.inner
    w = jet_curve(L, jets)
    Gam = L.gamma_along(w, t=2)
    A_t = [[R.trunc(R.dt(p), t=3) for p in w]]  # nabla^k q' to order 3 - k in t
    for k in (1, 2):
        A_t.append(L.nabla_t(w, A_t[-1], Gam, t=3 - k))
    gt = L.metric_along(w, t=1)

    def rate(a, b):  # d/dt <a, b> at t = 0
        s = sum((a[i] * gt[i][j] * b[j] for i in range(n) for j in range(n)), R.zero)
        return R.value(R.dt(s))

    return {
        "printed:if: the lift of a geodesic is a G-geodesic": _sub(
            g[1] + g[2] + g[3], pj.acc(g[0] + g[1] + g[2])
        ),
        "printed:E_third = nabla^3 q'": _sub(E["third"], A[3]),
        "printed:<E_second, q'> = <nabla^2 q', q'> (eqf1bb)": [
            ip(E["second"], A[0]) - ip(A[2], A[0])
        ],
        "printed:<E_first, q'> + <E_second, nabla q'> = <nabla q', q'>"
        " + <nabla^2 q', nabla q'> (eqf1aa)": [
            ip(E["first"], A[0]) + ip(E["second"], A[1]) - ip(A[1], A[0]) - ip(A[2], A[1])
        ],
        "printed:d/dt <nabla^2 q', q'> = <nabla^3 q', q'> + <nabla^2 q', nabla q'>": [
            rate(A_t[2], A_t[0]) - ip(A[3], A[0]) - ip(A[2], A[1])
        ],
        "printed:d/dt <nabla q', q'> = <nabla^2 q', q'> + |nabla q'|^2": [
            rate(A_t[1], A_t[0]) - ip(A[2], A[0]) - ip(A[1], A[1])
        ],
    }


def jet_energy_t2(L: Local, rng: random.Random) -> Res:
    """``G_{eps1,eps2}(d/dt j^2 q) = |q'|^2 + |nabla q'|^2/eps1^2 + |nabla^2 q'|^2/(4 eps2^2)``."""
    jets = [rv(rng, L.n) for _ in range(3)]
    pj = point_jet(L, (jets[0], jets[1]), EPS_WEIGHTED)
    A = covariant_jets(L, jet_curve(L, jets), 2)
    env = {"qd": A[0], "A1": A[1], "A2": A[2], "E": [pj.quad(sum(jets, []))]}
    return judge(L, "JET_ENERGY_T2", env, EPS_WEIGHTED)


def _psi_curve(L: Local, a0, b0, X, A, eps):
    """``psi = F_{1,1}^{-1} o F_{eps1,eps2}`` along ``Z(t) = P + tX + t^2/2 A``.

    Returns its value and its first and second derivatives at ``t = 0``.
    """
    R, n, t = L.R, L.n, L.R.t
    half = R.const(Fraction(1, 2))
    blocks = [[R.const(c) for c in base] for base in ([0] * n, a0, b0)]
    Z = [[p + R.const(X[r * n + i]) * t + R.const(A[r * n + i]) * half * t**2
          for i, p in enumerate(blocks[r])] for r in range(3)]  # fmt: skip
    Gaa = L.conn(L.gamma_along(Z[0], t=2), Z[1], Z[1], t=2)
    e1, e2 = (Fraction(e) for e in eps)
    image = (
        Z[0]
        + [p * R.const(1 / e1) for p in Z[1]]
        + [p * R.const(1 / e2) + g * R.const(1 / e2 - 1 / e1**2) for p, g in zip(Z[2], Gaa)]
    )
    return [[R.value(R.dt(p, r)) for p in image] for r in range(3)]


def weighted_isometry(L: Local, rng: random.Random) -> Res:
    """ "All such metrics are isometric and induce the same geodesics (up to isometry)".

    Judged for ``psi = F_{1,1}^{-1} o F_{eps1,eps2}`` (the identification the
    text uses); corrected: ``sigma^* G_{1, eps2/eps1^2} = G_{eps1, eps2}`` for
    the jet rescaling ``sigma`` (:data:`SIGMA_POWERS`), and ``psi`` is an isometry
    when ``eps2 = eps1^2``.
    """
    n = L.n
    a0, b0, X = rv(rng, n), rv(rng, n), rv(rng, 3 * n)
    out: Res = {}
    e1 = EPS_WEIGHTED[0]
    for tag, eps in (("", EPS_WEIGHTED), (" (eps2 = eps1^2)", (e1, e1**2))):
        pjE = point_jet(L, (a0, b0), eps)
        A = pjE.acc(X)
        P, dP, d2P = _psi_curve(L, a0, b0, X, A, eps)
        pj11 = point_jet(L, (P[n : 2 * n], P[2 * n :]), ONE)
        kind = "printed" if not tag else "corrected"
        out[f"{kind}:psi^* G_11 = G_eps{tag}"] = [pj11.quad(dP) - pjE.quad(X)]
        out[f"{kind}:psi maps G_eps-geodesics to G_11-geodesics{tag}"] = _sub(d2P, pj11.acc(dP))
    pjE = point_jet(L, (a0, b0), EPS_WEIGHTED)
    A = pjE.acc(X)
    p1, p2 = SIGMA_POWERS
    sc = [Fraction(1)] * n + [1 / e1**p1] * n + [1 / e1**p2] * n
    lam = EPS_WEIGHTED[1] / e1**2
    pjL = point_jet(L, ([c / e1**p1 for c in a0], [c / e1**p2 for c in b0]), (Fraction(1), lam))
    sX = [c * s for c, s in zip(X, sc)]
    out["corrected:sigma^* G_(1,eps2/eps1^2) = G_eps"] = [pjL.quad(sX) - pjE.quad(X)]
    out["corrected:sigma maps geodesics"] = _sub([c * s for c, s in zip(A, sc)], pjL.acc(sX))
    return out


# --- TM ----------------------------------------------------------------------------
def sasaki_tm(L: Local, rng: random.Random) -> Res:
    """Eq. ``sasaki_geodesic_TM`` on geodesics of the Sasaki metric of ``TM``."""
    R, n, t = L.R, L.n, L.R.t
    a0, X = rv(rng, n), rv(rng, 2 * n)
    A = point_jet(L, (a0,), (Fraction(1),)).acc(X)
    half = R.const(Fraction(1, 2))
    w = [R.const(X[i]) * t + R.const(A[i]) * half * t**2 for i in range(n)]
    v = [R.const(a0[i]) + R.const(X[n + i]) * t + R.const(A[n + i]) * half * t**2 for i in range(n)]
    Gam = L.gamma_along(w, t=1)
    nv = L.nabla_t(w, v, Gam, t=1)
    val = lambda vec: R.values([R.at0(p, "t") for p in vec])  # noqa: E731
    env = {
        "qd": X[:n],
        "nqd": _add(A[:n], L.conn0(X[:n], X[:n])),
        "v": a0,
        "nv": val(nv),
        "n2v": val(L.nabla_t(w, nv, Gam, t=0)),
    }
    return judge(L, "SASAKI_TM", env)


def weighted_sasaki_tm(L: Local, rng: random.Random) -> Res:
    """Eq. ``weighted_Sasaki_metric``: the pull-back of the Sasaki metric through ``F_eps``."""
    n = L.n
    a0, X = rv(rng, n), rv(rng, 2 * n)
    eps = EPS_WEIGHTED[0]
    pjF = point_jet(L, ([c / eps for c in a0],), (Fraction(1),))  # Sasaki metric at F_eps(P)
    FX = X[:n] + [c / eps for c in X[n:]]
    tauX, KX = point_jet(L, (a0,), (Fraction(1),)).phi(X)
    env = {"E": [pjF.quad(FX)], "tauX": tauX, "KX": KX}
    return judge(L, "WEIGHTED_SASAKI_TM", env, (eps, Fraction(1)))


def _jet_lagrangian(L: Local, eps: Fraction):
    """``L(x, xdot, xddot) = G_eps((xdot, xddot), (xdot, xddot))`` at ``(x, xdot)``.

    The weighted Sasaki metric on the velocity of ``j^1 q``, a polynomial in ``h``
    (order 2), ``k = xdot`` and ``m = xddot``.
    """
    R, n = L.R, L.n
    h, k, m = R.gens["h"], R.gens["k"], R.gens["m"]
    gam = family(L, [list(h), list(k)], [list(k), list(m)])
    _, K, _ = connection_maps(L, gam, h=2)
    g = L.metric_along(list(h), h=2)
    q = lambda a: sum((a[i] * g[i][j] * a[j] for i in range(n) for j in range(n)), R.zero)  # noqa: E731
    return R.trunc(q(k) + q(K) * R.const(1 / eps**2), h=2)


def cubic_tension(L: Local, rng: random.Random) -> Res:
    """Eq. ``cubic_tension``: the Euler-Lagrange equation of ``E^(1)_eps[j^1 q]`` (weighted metric).

    The coordinate Euler-Lagrange expression ``dL/dx - D dL/dxdot + D^2 dL/dxddot``
    of :func:`_jet_lagrangian` is compared with the printed equation, normalised as
    in the flat case: ``E = (eps^2/2) g^{-1} EL``.
    """
    R, n = L.R, L.n
    eps = EPS_WEIGHTED[0]
    lag = _jet_lagrangian(L, eps)
    jets = [rv(rng, n) for _ in range(4)]
    w = jet_curve(L, jets)
    wd = [R.dt(p) for p in w]
    subs = (
        list(zip(R.gens["h"], w))
        + list(zip(R.gens["k"], wd))
        + list(zip(R.gens["m"], [R.dt(p) for p in wd]))
    )
    EL = []
    for i in range(n):
        parts = [R.compose(lag.diff(R.gens[grp][i]), subs, t=2) for grp in ("h", "k", "m")]
        EL.append(R.value(parts[0]) - R.value(R.dt(parts[1])) + R.value(R.dt(parts[2], 2)))
    E = _scale(eps**2 / 2, solve(L.g0, EL))
    A = covariant_jets(L, w, 3)
    env = {"qd": A[0], "A1": A[1], "A2": A[2], "A3": A[3]}
    return judge(L, "CUBIC_TENSION", env, (eps, Fraction(1)), derived={"q": E})


ClaimFn = Callable[[Local, random.Random], Res]
