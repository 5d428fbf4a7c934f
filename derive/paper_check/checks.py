"""The ten checks: each printed system, its readings, and its correction library.

Covariant equations that hold on any Riemannian manifold are checked with
full non-diagonal rational inertias (``nabla R != 0``) and with ``J = I``;
bi-invariant forms with ``J = I``.  The translation to the trivialised
algebra is that of :mod:`sasaki.layouts`: ``nabla^k_{q'} q' -> W_k``,
``v -> eta``, ``y -> zeta`` (``y = R zeta^``), ``V -> Lambda``, ``Y ->
Upsilon``.  Each check takes the printed system as an argument (by default
its transcription), so a corrupted transcription can be judged too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import sympy as sp

from sasaki.layouts import VELOCITY_FIELD

from ..pipeline import derive
from ..so3 import hat
from .corollary import check_corollary
from .correction import Corrector, covariant_library, cross_library
from .transcriptions import (
    CUBIC_TENSION,
    CUBIC_TENSION_SO3,
    GEODESIC_T2M,
    GEODESIC_T2SO3,
    HAT_SYMBOLS,
    PRINTED_HAT,
    QUINTIC_BIINVARIANT,
    QUINTIC_LEFT_INVARIANT,
    QUINTIC_LEFT_INVARIANT_DEFINITION,
    QUINTIC_TENSION,
    SASAKI_TM,
    SASAKI_TSO3,
)
from .verdict import (
    COVARIANT_KEYS,
    T2_KEYS,
    Reading,
    context,
    printed_latex,
    set_corrected,
    term_weights,
    verdict,
)
from .vocabulary import (
    SCALARS,
    Lam,
    Om,
    Omega,
    Printed,
    Ups,
    V,
    Y,
    cross,
    d,
    dot,
    eps,
    eps1,
    eps2,
    eta,
    nab,
    qd,
    quarter,
    v,
    y,
    zeta,
)


def _cross_degrees(atoms, weight: int, eps_w: dict | None = None) -> Callable[[int], list]:
    """``max_degree -> cross_library(...)``, for :class:`.correction.Corrector`."""
    return lambda k: cross_library(atoms, weight, eps_w, max_degree=k)


def _contexts(functional: str, keys: Sequence[str], base_of, eqs, extra=()) -> list:
    """One context per inertia key, symbols by ``base_of(derivation)``."""
    out = []
    for key in keys:
        dv = derive(functional, key)
        out.append(context(dv, base_of(dv), eqs, extra=extra))
    return out


def check_sasaki_tm(seed: int, keys=COVARIANT_KEYS, eqs: tuple[Printed, ...] = SASAKI_TM) -> dict:
    """eq. (sasaki_geodesic_TM) on the TSO(3) derivation."""
    sf = lambda dv: {qd: dv.state_fields["Omega"], v: dv.state_fields["eta"]}  # noqa: E731
    ctxs = _contexts("sasaki_tso3", keys, sf, eqs, extra=[qd, v, nab(v)])
    atoms = [(v, 0), (qd, 1), (nab(v), 1)]
    w = {v: 0, qd: 1, **{s: 0 for s in SCALARS}}
    lib = {e.name: covariant_library(atoms, {2}) for e in eqs}
    fix = Corrector(eqs, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w)
    return verdict(
        "eq: sasaki_geodesic_TM",
        [Reading("literal", False, ctxs, eqs, literal=True)],
        seed,
        fix,
        {"term_weights": term_weights(eqs, w)},
        printed_latex(eqs),
    )


def check_sasaki_tso3(seed: int, eqs: tuple[Printed, ...] = SASAKI_TSO3) -> dict:
    """The TSO(3) display after eq. (sasaki_geodesic_TM), and the printed hat map."""
    dv = derive("sasaki_tso3", "identity")
    sf = dv.state_fields
    ctx = context(dv, {Omega: sf["Omega"], eta: sf["eta"], Lam: sf["Lambda"]}, eqs)
    hat_ok = PRINTED_HAT == hat(sp.Matrix(HAT_SYMBOLS))
    atoms = [(eta, 0), (Omega, 1), (Lam, 1)]
    lib = {e.name: _cross_degrees(atoms, 2 if e.name != "eta" else 1) for e in eqs}
    w = {eta: 0, Omega: 1, Lam: 1}
    res = verdict(
        "sasaki_TSO3",
        [Reading("literal", False, [ctx], eqs, literal=True)],
        seed,
        Corrector(eqs, ctx, lib, seed, (), [a for a, _ in atoms], w),
        {
            "hat_map_equals_layouts": hat_ok,
            "R_equation": "Rdot = R hat(Omega) is the definition of Omega (sasaki.layouts)",
        },
        r"\dot R = R\hat\Omega \\ " + printed_latex(eqs),
    )
    if not hat_ok:
        res["verdict"] = "DIFFERS"
    return res


def _flip_R_override(deriv, field_name: str) -> dict[str, sp.Matrix]:
    """Rhs of ``field_name`` with the curvature sign flipped (J = I only).

    With ``J = I`` the derived ``D_t f`` is ``(atoms) + (curvature terms)``,
    and the curvature terms are exactly its part of degree 3 in the state
    vectors; negating that part is ``R -> -R``.
    """
    if not deriv.space.inertia.is_identity:
        raise ValueError("the sign-of-R reading is defined for J = I")
    fields = {f: M for f, M in deriv.state_fields.items() if f != "R"}
    state = [s for M in fields.values() for s in M]
    Dt = deriv.covariant_derivative(field_name).applyfunc(sp.expand)
    out = sp.zeros(3, 1)
    for i in range(3):
        p = sp.Poly(Dt[i], *state)
        for mon, c in p.terms():
            deg = sum(mon)
            if deg not in (1, 3):
                raise ValueError(f"unexpected degree {deg} in D_t {field_name}")
            out[i] += (-c if deg == 3 else c) * sp.Mul(*[s**k for s, k in zip(state, mon)])
    omega = fields[VELOCITY_FIELD[deriv.functional.name]]
    rhs = out - deriv.space.inertia.nabla(omega, fields[field_name])
    return {field_name: rhs.applyfunc(sp.expand)}


def check_cubic_tension(
    seed: int, keys=COVARIANT_KEYS, eqs: tuple[Printed, ...] = CUBIC_TENSION
) -> dict:
    """eq. (cubic_tension), with ``eps^2`` read as printed and as ``eps``."""
    sf = lambda dv: {qd: dv.state_fields["W0"]}  # noqa: E731
    ctxs = _contexts("cubic_tension", keys, sf, eqs, extra=[nab(qd, 2)])
    w = {qd: 1, eps: 1}
    atoms = [(qd, 1), (nab(qd), 2), (nab(qd, 2), 3)]
    lib = {"q": covariant_library(atoms, {4}, {eps: 1})}
    readings = [
        Reading("literal", False, ctxs, eqs, literal=True),
        Reading(
            "eps^2 in the printed equation read as eps (functional eps |q'|^2)",
            True,
            ctxs,
            tuple(e.subs({eps: sp.sqrt(eps)}) for e in eqs),
        ),
    ]
    return verdict(
        "eq: cubic_tension",
        readings,
        seed,
        Corrector(eqs, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": term_weights(eqs, w)},
        printed_latex(eqs),
    )


def _cubic_so3_readings(dv, eqs) -> list[Reading]:
    base = {Omega: dv.state_fields["W0"]}
    ctx = context(dv, base, eqs, extra=[dot(Omega, 2)])
    eps_sq = tuple(e.subs({eps: eps**2}) for e in eqs)
    ctx_flip = context(dv, base, eqs, _flip_R_override(dv, "W2"), extra=[dot(Omega, 2)])
    typo = tuple(e.replace_term(cross(Omega, Omega), cross(Omega, dot(Omega, 2))) for e in eps_sq)
    return [
        Reading("literal", False, [ctx], eqs, literal=True),
        Reading("eps read as eps^2", True, [ctx], eps_sq),
        Reading(
            "eps read as eps^2, sign of R flipped (R(A,B)C = +1/4 (A x B) x C)",
            True,
            [ctx_flip],
            eps_sq,
        ),
        Reading(
            "diagnostic: eps -> eps^2 and Omega x Omega -> Omega x ddot Omega", False, [ctx], typo
        ),
        Reading(
            "diagnostic: eps -> eps^2, Omega x Omega -> Omega x ddot Omega, sign of R flipped",
            False,
            [ctx_flip],
            typo,
        ),
    ]


def check_cubic_so3(seed: int, eqs: tuple[Printed, ...] = CUBIC_TENSION_SO3) -> dict:
    """The bi-invariant SO(3) form after eq. (cubic_tension)."""
    dv = derive("cubic_tension", "identity")
    readings = _cubic_so3_readings(dv, eqs)
    w = {Omega: 1, eps: 1}
    atoms = [(Omega, 1), (d(Omega), 2), (dot(Omega, 2), 3)]
    lib = {"Omega": _cross_degrees(atoms, 4, {eps: 1})}
    return verdict(
        "cubic_tension_SO3",
        readings,
        seed,
        Corrector(eqs, readings[0].contexts[0], lib, seed, (), [a for a, _ in atoms], w),
        {"term_weights": term_weights(eqs, w, distinct=False)},
        r"\dot{R} = R\hat{\Omega} \\ " + printed_latex(eqs),
    )


def _t2_base(dv) -> dict:
    sf = dv.state_fields
    return {qd: sf["Omega"], v: sf["eta"], y: sf["zeta"], V: sf["Lambda"], Y: sf["Upsilon"]}


def check_geodesic_t2m(seed: int, keys=T2_KEYS, eqs: tuple[Printed, ...] = GEODESIC_T2M) -> dict:
    """The theorem on geodesics of the generalized Sasaki metric on T^(2)M."""
    ctxs = _contexts("sasaki_t2so3", keys, _t2_base, eqs)
    w = {v: 0, y: 0, qd: 1, V: 1, Y: 1}
    atoms = [(v, 0), (y, 0), (qd, 1), (V, 1), (Y, 1)]
    weights = term_weights(eqs, w, distinct=False)
    lib = {e.name: covariant_library(atoms, set(weights[e.name]) | {2}) for e in eqs}
    hint = {
        n: "homogeneous" if len(set(ws)) == 1 else f"inhomogeneous weights {ws}"
        for n, ws in weights.items()
    }
    return verdict(
        "geodesic_T2M",
        [Reading("literal", False, ctxs, eqs, literal=True)],
        seed,
        Corrector(eqs, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": weights, "time_rescaling": hint},
        printed_latex(eqs[:3]),
    )


def _t2so3_readings(dv, eqs) -> list[Reading]:
    sf = dv.state_fields

    def ctx(zeta_scale, ups_scale):
        base = {
            eta: sf["eta"],
            zeta: zeta_scale * sf["zeta"],
            Omega: sf["Omega"],
            Lam: sf["Lambda"],
            Ups: ups_scale * sf["Upsilon"],
        }
        return context(dv, base, eqs)

    return [
        Reading(
            "y = 1/2 R zeta^ (the paper's text: F_{1,1} o Gamma = (R, R eta^, 1/2 R zeta^)), "
            "Upsilon = K_2(Gamma') trivialised",
            False,
            [ctx(2, 1)],
            eqs,
            literal=True,
        ),
        Reading(
            "y = R zeta^ (sasaki.layouts), Upsilon = K_2(Gamma') trivialised",
            True,
            [ctx(1, 1)],
            eqs,
        ),
        Reading("y = 1/2 R zeta^, Upsilon = 2 K_2(Gamma') trivialised", True, [ctx(2, 2)], eqs),
    ]


def check_t2so3(seed: int, eqs: tuple[Printed, ...] = GEODESIC_T2SO3) -> dict:
    """The T^(2)SO(3) geodesic system after the corollary (J = I)."""
    dv = derive("sasaki_t2so3", "identity")
    readings = _t2so3_readings(dv, eqs)
    res = verdict(
        "geodesic_T2SO3",
        readings,
        seed,
        None,
        {"R_equation": "Rdot = R hat(Omega): definition of Omega"},
        r"\dot{R} = R\hat{\Omega} \\ " + printed_latex(eqs),
    )
    if res["verdict"] == "DIFFERS":
        # corrected equations in our identification (y = R zeta^), fitted on the derivation
        ours = readings[1]
        differs = res["detail"]["readings"][ours.name]["differs"]
        atoms = [(eta, 0), (zeta, 0), (Omega, 1), (Lam, 1), (Ups, 1)]
        lib = {e.name: _cross_degrees(atoms, 1 if e.name in ("eta", "zeta") else 2) for e in eqs}
        w = {eta: 0, zeta: 0, Omega: 1, Lam: 1, Ups: 1}
        fix = Corrector(eqs, ours.contexts[0], lib, seed, (), [a for a, _ in atoms], w)
        set_corrected(res, fix([e.name for e in eqs if e.name in differs]))
        res["detail"]["corrected_under"] = ours.name
        res["convention"] = (
            "the printed zeta-equation follows y = R zeta^, not the text's y = 1/2 R zeta^; "
            "corrections use y = R zeta^ (sasaki.layouts)"
        )
    return res


def check_quintic_tension(
    seed: int, keys=COVARIANT_KEYS, eqs: tuple[Printed, ...] = QUINTIC_TENSION
) -> dict:
    """eq. (quintic_tension)."""
    sf = lambda dv: {qd: dv.state_fields["W0"]}  # noqa: E731
    ctxs = _contexts("quintic_tension", keys, sf, eqs, extra=[nab(qd, 4)])
    w = {qd: 1, eps1: 2, eps2: 1}
    atoms = [(nab(qd, k), k + 1) for k in range(5)]
    atoms[0] = (qd, 1)
    lib = {"q": covariant_library(atoms, {6}, {eps1: 2, eps2: 1})}
    return verdict(
        "eq: quintic_tension",
        [Reading("literal", False, ctxs, eqs, literal=True)],
        seed,
        Corrector(eqs, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": term_weights(eqs, w)},
        printed_latex(eqs),
    )


def _biinvariant_readings(dv, eqs) -> list[Reading]:
    sf = dv.state_fields
    base = {Omega: sf["W0"], eta: sf["W2"], zeta: sf["W3"]}
    ctx = context(dv, base, eqs)
    ctx_flip = context(dv, base, eqs, _flip_R_override(dv, "W4"))
    tension = eps2**2 * cross(Omega, cross(Omega, d(Omega)))
    return [
        Reading("literal (eta = Omega^(2), zeta = Omega^(3))", False, [ctx], eqs, literal=True),
        Reading("sign of R flipped (R(A,B)C = +1/4 (A x B) x C)", True, [ctx_flip], eqs),
        Reading(
            "diagnostic: sign of R flipped and eps2^2 Omega x (Omega x Omega') read as "
            "1/4 eps2^2 Omega x (Omega x Omega')",
            False,
            [ctx_flip],
            tuple(e.subs({tension: quarter * tension}) for e in eqs),
        ),
    ]


def check_quintic_biinvariant(seed: int, eqs: tuple[Printed, ...] = QUINTIC_BIINVARIANT) -> dict:
    """eq. (quintics_tension_biinvariant)."""
    dv = derive("quintic_tension", "identity")
    readings = _biinvariant_readings(dv, eqs)
    atoms = [(Omega, 1), (d(Omega), 2), (eta, 3), (zeta, 4), (d(zeta), 5)]
    lib = {
        "Omega": cross_library([(Omega, 1), (d(Omega), 2), (eta, 3)], 3),
        "eta": cross_library([(Omega, 1), (d(Omega), 2), (eta, 3), (zeta, 4)], 4),
        "zeta": _cross_degrees(atoms, 6, {eps1: 2, eps2: 1}),
    }
    w = {Omega: 1, eta: 3, zeta: 4, eps1: 2, eps2: 1}
    return verdict(
        "eq: quintics_tension_biinvariant",
        readings,
        seed,
        Corrector(eqs, readings[0].contexts[0], lib, seed, (), [a for a, _ in atoms], w),
        {"term_weights": term_weights(eqs, w)},
        printed_latex(eqs),
    )


def check_quintic_left_invariant(
    seed: int,
    keys=COVARIANT_KEYS,
    eqs: tuple[Printed, ...] = QUINTIC_LEFT_INVARIANT + QUINTIC_LEFT_INVARIANT_DEFINITION,
) -> dict:
    """eq. (quintics_in_tension_left-invariant) and the definition before it."""
    sf = lambda dv: {Om[k]: dv.state_fields[f"W{k}"] for k in range(5)}  # noqa: E731
    ctxs = _contexts("quintic_tension", keys, sf, eqs)
    atoms = [(Om[k], k + 1) for k in range(5)]
    lib = {e.name: covariant_library(atoms, {6}, {eps1: 2, eps2: 1}) for e in eqs}
    w = {Om[k]: k + 1 for k in range(5)}
    return verdict(
        "eq: quintics_in_tension_left-invariant",
        [Reading("literal", False, ctxs, eqs, literal=True)],
        seed,
        Corrector(eqs, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        None,
        r"\dot R = R\hat\Omega^{(0)} \\ " + printed_latex(eqs),
    )


#: label -> check, in the order of the report's table.
CHECKS: dict[str, Callable[[int], dict]] = {
    "eq: sasaki_geodesic_TM": check_sasaki_tm,
    "sasaki_TSO3": check_sasaki_tso3,
    "eq: cubic_tension": check_cubic_tension,
    "cubic_tension_SO3": check_cubic_so3,
    "geodesic_T2M": check_geodesic_t2m,
    "corollary_2jet": check_corollary,
    "geodesic_T2SO3": check_t2so3,
    "eq: quintic_tension": check_quintic_tension,
    "eq: quintics_tension_biinvariant": check_quintic_biinvariant,
    "eq: quintics_in_tension_left-invariant": check_quintic_left_invariant,
}
LABELS = tuple(CHECKS)
