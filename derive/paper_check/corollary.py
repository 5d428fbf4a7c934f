"""The corollary on 2-jet lifts: its printed equations and its claim.

For the 2-jet lift ``v = q'``, ``y = 1/2 nabla_{q'} q'`` the derived
T^(2) geodesic equations become equations in the jets ``A_k =
nabla^k_{q'} q'`` (:func:`lift_equations`); the printed ``0 = P`` is judged
by the residual ``P - E`` against the derived ``0 = E``.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..pipeline import derive
from .canonical import corrected, monomials
from .correction import covariant_library, fit
from .evaluate import evaluate
from .flow import Context, residuals
from .transcriptions import COROLLARY_2JET
from .verdict import T2_KEYS, Reading, printed_latex, set_corrected, verdict
from .vocabulary import Printed, leaves, nab, qd


def lift_equations(dv) -> tuple[dict, dict]:
    """The derived T^(2) geodesic equations on the 2-jet lift, in jets ``A_k = W_k``.

    ``E_Omega = A1 - F_Omega``, ``E_Lambda = A2 - F_Lambda``, ``E_Upsilon = A3/2 - F_Upsilon``
    with ``F_f = D_t f`` of the derivation at ``eta = A0, zeta = A1/2, Omega = A0,
    Lambda = A1, Upsilon = A2/2`` (so ``v = q'``, ``y = 1/2 nabla q'``).
    Returns ``({"A": jets, "E": equations}, consistency of eta and zeta)``.
    """
    A = [sp.Matrix(sp.symbols(f"A{k}_0:3", real=True)) for k in range(4)]
    sf = dv.state_fields
    lift = {}
    for f, val in (
        ("eta", A[0]),
        ("zeta", A[1] / 2),
        ("Omega", A[0]),
        ("Lambda", A[1]),
        ("Upsilon", A[2] / 2),
    ):
        lift.update(dict(zip(sf[f], val)))
    F = {
        f: dv.covariant_derivative(f).xreplace(lift).applyfunc(sp.expand)
        for f in ("Omega", "Lambda", "Upsilon", "eta", "zeta")
    }
    E = {
        "first": A[1] - F["Omega"],
        "second": A[2] - F["Lambda"],
        "third": (A[3] / 2 - F["Upsilon"]) * 2,  # scaled: the printed top has coefficient 1
    }
    consistency = {
        "eta": (F["eta"] - A[1]).applyfunc(sp.expand),
        "zeta": (F["zeta"] - A[2] / 2).applyfunc(sp.expand),
    }
    return {"A": A, "E": E}, consistency


def _claim_products(ctx: Context) -> dict[str, bool]:
    """The three exact identities of the proof, at random states of ``ctx``."""
    ok = {"third": True, "eqf1bb": True, "eqf1aa": True}
    E = {n: sp.Symbol(f"E_{n}") for n in ("first", "second", "third")}
    for alg, _vals, lv in ctx.points(4242, 8):
        J = alg.J

        def ip(a, b, J=J):
            return sum(a[i] * J[i][j] * b[j] for i in range(3) for j in range(3))

        A0, A1, A2, A3 = (lv[nab(qd, k)] if k else lv[qd] for k in range(4))
        if tuple(lv[E["third"]]) != tuple(A3):
            ok["third"] = False
        if ip(lv[E["second"]], A0) != ip(A2, A0):
            ok["eqf1bb"] = False
        if ip(lv[E["first"]], A0) + ip(lv[E["second"]], A1) != ip(A1, A0) + ip(A2, A1):
            ok["eqf1aa"] = False
    return ok


def corollary_claim(ctx: Context) -> dict:
    """The corollary's own claim, checked on the *derived* equations of the lift.

    With ``A_k = nabla^k_{q'} q'`` and the derived ``E_first, E_second, E_third``
    (see :func:`lift_equations`), the proof needs, exactly:

    * "if": a geodesic (``A1 = A2 = A3 = 0``) satisfies ``E = 0``;
    * ``E_third = A3`` (the third equation is ``nabla^3 q' = 0``);
    * ``<E_second, q'> = <A2, q'>``, which gives eq. (eqf1bb) on solutions;
    * ``<E_first, q'> + <E_second, A1> = <A1, q'> + <A2, A1>``, which gives
      eq. (eqf1aa) on solutions.

    Then the proof's argument (differentiate (eqf1bb), use ``A3 = 0``, then
    differentiate ``<A1, q'> = 0``) gives ``|A1|^2 = 0``.  Inner products are
    those of the metric J.
    """
    ok = _claim_products(ctx)
    E = {n: sp.Symbol(f"E_{n}") for n in ("first", "second", "third")}
    zero = {}
    for k in (1, 2, 3):
        zero.update({s: 0 for s in ctx.leaf_exprs[nab(qd, k)]})
    geo = all(
        c == 0 for n in E.values() for c in ctx.leaf_exprs[n].xreplace(zero).applyfunc(sp.expand)
    )
    return {
        "if: the lift of a geodesic is a geodesic": geo,
        "E_third = nabla^3 q'": ok["third"],
        "<E_second, q'> = <nabla^2 q', q'>  (gives eqf1bb)": ok["eqf1bb"],
        "<E_first, q'> + <E_second, nabla q'> = <nabla q', q'> + <nabla^2 q', nabla q'>"
        "  (gives eqf1aa)": ok["eqf1aa"],
        "claim holds for the derived equations": geo and all(ok.values()),
    }


def _correct(e: Printed, lib: list, ctxs: Sequence[Context], seed: int) -> Printed:
    """The corrected ``0 = rhs`` of a printed corollary equation, verified on ``ctxs``."""
    E = sp.Symbol(f"E_{e.name}")

    def target(alg, vals, lv):
        return evaluate(sp.Add(*e.rhs) - E, alg, lv, vals)

    libe = [t for t in dict.fromkeys(e.rhs) if monomials(t)] + [
        t for t in lib if t not in e.rhs and e.top not in leaves(t)
    ]
    terms = fit(target, libe, ctxs[0], seed, verify_ctxs=ctxs[1:])
    fx = corrected(Printed(e.name, "", (), e.rhs, e.top), -sp.Add(*[c * t for c, t in terms]))
    # corrected "0 = rhs" form: rhs - E must vanish
    chk = Printed(e.name, "", (), (*fx.rhs, -E), e.top)
    for c in ctxs:
        _, b = residuals([chk], c, seed + 31, 8)
        if any(b.values()):
            raise AssertionError("corrected corollary equation still differs")
    return fx


def check_corollary(seed: int, keys=T2_KEYS, eqs: tuple[Printed, ...] = COROLLARY_2JET) -> dict:
    """The corollary on 2-jet lifts: printed equations against the derived lift."""
    ctxs, consist = [], []
    for key in keys:
        dv = derive("sasaki_t2so3", key)
        L, cons = lift_equations(dv)
        consist.append(all(c == 0 for M in cons.values() for c in M))
        A = L["A"]
        leaf = {qd: A[0], nab(qd): A[1], nab(qd, 2): A[2], nab(qd, 3): A[3]}
        E = {sp.Symbol(f"E_{n}"): M for n, M in L["E"].items()}
        ctxs.append(Context({**leaf, **E}, dv.space.inertia, key))
    # printed "0 = P" versus derived "0 = E": residual P - E
    diff_eqs = tuple(
        Printed(e.name, e.latex, (), (*e.rhs, -sp.Symbol(f"E_{e.name}")), e.top) for e in eqs
    )
    res = verdict(
        "corollary_2jet",
        [Reading("literal", False, ctxs, diff_eqs, literal=True)],
        seed,
        None,
        {"lift_consistent": all(consist), "claim": corollary_claim(ctxs[0])},
        printed_latex(eqs),
    )
    if res["verdict"] == "DIFFERS":
        bad = res["detail"]["readings"]["literal"]["differs"]
        atoms = [(qd, 1), (nab(qd), 2), (nab(qd, 2), 3), (nab(qd, 3), 4)]
        fixed = [
            _correct(
                e, covariant_library(atoms[:3] if e.name != "third" else atoms, None), ctxs, seed
            )
            for e in eqs
            if e.name in bad
        ]
        set_corrected(res, fixed)
        res["detail"]["differs"] = ", ".join(f"the {n} equation" for n in bad)
    return res
