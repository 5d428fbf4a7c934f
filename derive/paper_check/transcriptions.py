"""Every equation the paper prints, transcribed exactly as printed (typos kept).

Each record is a :class:`~.vocabulary.Printed`: its name within the system,
the equation on one line (``latex``, as the report shows it), the lines of
the paper's LaTeX source it is read from (``source``, verbatim), the sympy
transcription (``lhs``, ``rhs``, in printed order, in the vocabulary of
:mod:`.vocabulary`) and the top jet it determines.  The readings under which
each system is judged (conventions, identifications) are those of
:mod:`.checks`.  Equation labels are the paper's ``\\label``s.
"""

# The paper's source lines are kept whole, so that they compare verbatim.
# ruff: noqa: E501

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from .vocabulary import (
    Lam,
    Om,
    Omega,
    Printed,
    Rc,
    Ups,
    V,
    Y,
    cross,
    d,
    dot,
    dR,
    eighth,
    eps,
    eps1,
    eps2,
    eta,
    half,
    nab,
    nabla_so3,
    qd,
    quarter,
    v,
    y,
    zeta,
)


def _P(
    name: str,
    latex: str,
    lhs: Sequence,
    rhs: Sequence,
    top: sp.Expr | None = None,
    source: Sequence[str] = (),
) -> Printed:
    return Printed(
        name, latex, tuple(map(sp.sympify, lhs)), tuple(map(sp.sympify, rhs)), top, tuple(source)
    )


# eq. (sasaki_geodesic_TM)
SASAKI_TM = (
    _P(
        "q",
        r"\nabla_{\dot q}\dot q+\mathcal R(v,\nabla_{\dot q}v)\dot q=0",
        [nab(qd), Rc(v, nab(v), qd)],
        [],
        nab(qd),
        [r"\nabla_{\dot q}\dot q+\mathcal R(v,\nabla_{\dot q}v)\dot q=0,"],
    ),
    _P(
        "v",
        r"\nabla_{\dot q}^2v=0",
        [nab(v, 2)],
        [],
        nab(v, 2),
        [r"\nabla_{\dot q}^2v=0,"],
    ),
)

# display after eq. (sasaki_geodesic_TM): the TSO(3) system (J = I)
SASAKI_TSO3 = (
    _P(
        "Omega",
        r"\dot\Omega = \frac14\,\Omega\times(\Lambda\times\eta)",
        [d(Omega)],
        [quarter * cross(Omega, cross(Lam, eta))],
        d(Omega),
        [r"\dot R &= R\hat\Omega, &&\dot\Omega = \frac14\,\Omega\times(\Lambda\times\eta),\\"],
    ),
    _P(
        "eta",
        r"\dot\eta = \Lambda+\frac12\,\eta\times\Omega",
        [d(eta)],
        [Lam, half * cross(eta, Omega)],
        d(eta),
        [
            r"\dot\eta &= \Lambda+\frac12\,\eta\times\Omega, &&\dot\Lambda = \frac12\,\Lambda\times\Omega,\\"
        ],
    ),
    _P(
        "Lambda",
        r"\dot\Lambda = \frac12\,\Lambda\times\Omega",
        [d(Lam)],
        [half * cross(Lam, Omega)],
        d(Lam),
        [
            r"\dot\eta &= \Lambda+\frac12\,\eta\times\Omega, &&\dot\Lambda = \frac12\,\Lambda\times\Omega,\\"
        ],
    ),
)

# The hat map as printed (after "\hat\Lambda=R^T\nabla_{\dot R}V"):
#   \begin{bmatrix} 0 & -z & y \\ z & 0 & -x \\ -y & x & 0 \end{bmatrix}
HAT_SYMBOLS = sp.symbols("x y z")
_hx, _hy, _hz = HAT_SYMBOLS
PRINTED_HAT = sp.Matrix([[0, -_hz, _hy], [_hz, 0, -_hx], [-_hy, _hx, 0]])

# eq. (cubic_tension)
CUBIC_TENSION = (
    _P(
        "q",
        r"\nabla_{\dot{q}}^3 \dot{q} + \mathcal{R}(\nabla_{\dot{q}} \dot{q}, \dot{q})\dot{q}"
        r" = \varepsilon^2\nabla_{\dot{q}} \dot{q}",
        [nab(qd, 3), Rc(nab(qd), qd, qd)],
        [eps**2 * nab(qd)],
        nab(qd, 3),
        [
            r"\nabla_{\dot{q}}^3 \dot{q} + \mathcal{R}(\nabla_{\dot{q}} \dot{q}, \dot{q})\dot{q} = \varepsilon^2\nabla_{\dot{q}} \dot{q}"
        ],
    ),
)

# display after eq. (cubic_tension): its bi-invariant SO(3) form
CUBIC_TENSION_SO3 = (
    _P(
        "Omega",
        r"\dddot{\Omega} + \Omega \times \Omega + \frac12 \Omega \times(\Omega \times \dot{\Omega})"
        r" = \varepsilon\dot{\Omega}",
        [dot(Omega, 3), cross(Omega, Omega), half * cross(Omega, cross(Omega, d(Omega)))],
        [eps * d(Omega)],
        dot(Omega, 3),
        [
            r"\dddot{\Omega} + \Omega \times \Omega + \frac12 &\Omega \times(\Omega \times \dot{\Omega}) = \varepsilon\dot{\Omega}"
        ],
    ),
)

# Theorem (geodesics of the generalized Sasaki metric on T^(2)M)
GEODESIC_T2M = (
    _P(
        "first",
        r"2\nabla_{\dot{q}} \dot{q} + 2\mathcal{R}(v, V)\dot{q} + 2\mathcal{R}(y,Y)\dot{q}"
        r" + (\nabla_{v}R)(v,Y)v + \mathcal{R}(V, Y)v + \mathcal{R}(v,Y) V= 0",
        [2 * nab(qd), 2 * Rc(v, V, qd), 2 * Rc(y, Y, qd), dR(v, v, Y, v), Rc(V, Y, v), Rc(v, Y, V)],
        [],
        nab(qd),
        [
            r"&2\nabla_{\dot{q}} \dot{q} + 2\mathcal{R}(v, V)\dot{q} + 2\mathcal{R}(y,Y)\dot{q} + (\nabla_{v}R)(v,Y)v \\",
            r"&+ \mathcal{R}(V, Y)v  + \mathcal{R}(v,Y) V= 0, \\",
        ],
    ),
    _P(
        "second",
        r"2\nabla_{\dot{q}} V +\mathcal{R}(v,Y)v + \mathcal{R}(v,\dot{q})Y = 0",
        [2 * nab(V), Rc(v, Y, v), Rc(v, qd, Y)],
        [],
        nab(V),
        [r"& 2\nabla_{\dot{q}} V +\mathcal{R}(v,Y)v + \mathcal{R}(v,\dot{q})Y = 0, \\"],
    ),
    _P(
        "third",
        r"\nabla_{\dot{q}}Y = 0",
        [nab(Y)],
        [],
        nab(Y),
        [r"&\nabla_{\dot{q}}Y = 0,"],
    ),
    _P(
        "V (definition)",
        r"V= K_1(\dot{\Gamma}) =  \nabla_{\dot{q}} v",
        [V],
        [nab(v)],
        None,
        [
            r"where  $V= K_1(\dot{\Gamma}) =  \nabla_{\dot{q}} v$ and $Y = K_2(\dot{\Gamma}) =  \nabla_{\dot{q}} y + \frac12 \mathcal{R}(v, \dot{q})v$."
        ],
    ),
    _P(
        "Y (definition)",
        r"Y = K_2(\dot{\Gamma}) =  \nabla_{\dot{q}} y + \frac12 \mathcal{R}(v, \dot{q})v",
        [Y],
        [nab(y), half * Rc(v, qd, v)],
        None,
        [
            r"where  $V= K_1(\dot{\Gamma}) =  \nabla_{\dot{q}} v$ and $Y = K_2(\dot{\Gamma}) =  \nabla_{\dot{q}} y + \frac12 \mathcal{R}(v, \dot{q})v$."
        ],
    ),
)

# Proof of the corollary on 2-jet lifts: "Then, Gamma satisfies the geodesic equations"
_A1, _A2, _A3 = nab(qd), nab(qd, 2), nab(qd, 3)
COROLLARY_2JET = (
    _P(
        "first",
        r"0= \nabla_{\dot{q}}\dot{q} + \mathcal{R}(\dot{q}, \nabla_{\dot{q}}\dot{q})\dot{q}"
        r" + \frac12 \mathcal{R}(\nabla_{\dot{q}}\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q}"
        r" + \frac14 \mathcal{R}(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\nabla_{\dot{q}}\dot{q}"
        r" +\frac 1 2(\nabla_{\dot{q}} R)(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q}",
        [],
        [
            _A1,
            Rc(qd, _A1, qd),
            half * Rc(_A1, _A2, qd),
            quarter * Rc(qd, _A2, _A1),
            half * dR(qd, qd, _A2, qd),
        ],
        _A1,
        [
            r"0=& \nabla_{\dot{q}}\dot{q} + \mathcal{R}(\dot{q}, \nabla_{\dot{q}}\dot{q})\dot{q} + \frac12 \mathcal{R}(\nabla_{\dot{q}}\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q} \\",
            r"&",
            r"+ \frac14 \mathcal{R}(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\nabla_{\dot{q}}\dot{q}",
            r"+\frac 1 2(\nabla_{\dot{q}} R)(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q},\\",
        ],
    ),
    _P(
        "second",
        r"0=\nabla_{\dot{q}}^2\dot{q} + \frac14"
        r" \mathcal{R}(\dot{q},\nabla_{\dot{q}}^2\dot{q})\dot{q}",
        [],
        [_A2, quarter * Rc(qd, _A2, qd)],
        _A2,
        [
            r"0=&\nabla_{\dot{q}}^2\dot{q} + \frac14 \mathcal{R}(\dot{q},\nabla_{\dot{q}}^2\dot{q})\dot{q}, \\"
        ],
    ),
    _P(
        "third",
        r"0= \nabla_{\dot{q}}^3\dot{q}",
        [],
        [_A3],
        _A3,
        [r"0=& \nabla_{\dot{q}}^3\dot{q}."],
    ),
)

# The T^(2)SO(3) geodesic system (after the corollary; J = I).  In the Omega
# equation the stray "))" is a LaTeX typo with no mathematical content.
GEODESIC_T2SO3 = (
    _P(
        "eta",
        r"\dot \eta =\Lambda+\frac 1 2 \eta \times \Omega",
        [d(eta)],
        [Lam, half * cross(eta, Omega)],
        d(eta),
        [
            r"\dot{R} & =  R\hat{\Omega}, \; \;  \dot \eta =\Lambda+\frac 1 2 \eta \times \Omega,  \; \;"
        ],
    ),
    _P(
        "zeta",
        r"\dot \zeta = \Upsilon+\frac 1 2 \zeta \times \Omega+\frac 1 8 (\eta \times \Omega)"
        r" \times \eta",
        [d(zeta)],
        [Ups, half * cross(zeta, Omega), eighth * cross(cross(eta, Omega), eta)],
        d(zeta),
        [
            r"\dot \zeta = \Upsilon+\frac 1 2 \zeta \times \Omega+\frac 1 8 (\eta \times \Omega) \times \eta\\"
        ],
    ),
    _P(
        "Omega",
        r"\dot \Omega = \frac 1 4 (\eta\times\Lambda)\times \Omega +\frac 1 4 (\zeta\times\Upsilon)"
        r"\times \Omega))+\frac 1 8 (\Lambda\times\Upsilon)\times\Omega+\frac 1 8"
        r" (\eta\times\Upsilon)"
        r"\times\Lambda",
        [d(Omega)],
        [
            quarter * cross(cross(eta, Lam), Omega),
            quarter * cross(cross(zeta, Ups), Omega),
            eighth * cross(cross(Lam, Ups), Omega),
            eighth * cross(cross(eta, Ups), Lam),
        ],
        d(Omega),
        [
            r"\dot \Omega & = \frac 1 4 (\eta\times\Lambda)\times \Omega +\frac 1 4 (\zeta\times\Upsilon)\times \Omega))+\frac 1 8 (\Lambda\times\Upsilon)\times\Omega\\",
            r"& \quad+\frac 1 8 (\eta\times\Upsilon)\times\Lambda\\",
        ],
    ),
    _P(
        "Lambda",
        r"\dot \Lambda = \frac 1 2 \Lambda\times\Omega +\frac 1 8 (\eta\times\Upsilon)\times \eta"
        r"+\frac 1 8 (\eta\times\Omega)\times\Upsilon",
        [d(Lam)],
        [
            half * cross(Lam, Omega),
            eighth * cross(cross(eta, Ups), eta),
            eighth * cross(cross(eta, Omega), Ups),
        ],
        d(Lam),
        [
            r"\dot \Lambda & = \frac 1 2 \Lambda\times\Omega +\frac 1 8 (\eta\times\Upsilon)\times \eta+\frac 1 8 (\eta\times\Omega)\times\Upsilon, \; \; \dot \Upsilon  = \frac 1 2 \Upsilon\times\Omega."
        ],
    ),
    _P(
        "Upsilon",
        r"\dot \Upsilon  = \frac 1 2 \Upsilon\times\Omega",
        [d(Ups)],
        [half * cross(Ups, Omega)],
        d(Ups),
        [
            r"\dot \Lambda & = \frac 1 2 \Lambda\times\Omega +\frac 1 8 (\eta\times\Upsilon)\times \eta+\frac 1 8 (\eta\times\Omega)\times\Upsilon, \; \; \dot \Upsilon  = \frac 1 2 \Upsilon\times\Omega."
        ],
    ),
)

# eq. (quintic_tension)
QUINTIC_TENSION = (
    _P(
        "q",
        r"\nabla_{\dot{q}}^5 \dot{q} + \mathcal{R}(\nabla_{\dot{q}}\dot{q},"
        r" \nabla^2_{\dot{q}}\dot{q})"
        r"\dot{q} + \mathcal{R}(\nabla_{\dot{q}}^3\dot{q}, \dot{q})\dot{q} = \varepsilon_2^2"
        r"\nabla^3_{\dot{q}}\dot{q} + \varepsilon_2^2\mathcal{R}(\nabla_{\dot{q}}\dot{q}, \dot{q})"
        r"\dot{q} - \varepsilon_1^2 \nabla_{\dot{q}}\dot{q}",
        [nab(qd, 5), Rc(nab(qd), nab(qd, 2), qd), Rc(nab(qd, 3), qd, qd)],
        [eps2**2 * nab(qd, 3), eps2**2 * Rc(nab(qd), qd, qd), -(eps1**2) * nab(qd)],
        nab(qd, 5),
        [
            r"\nabla_{\dot{q}}^5 \dot{q} + \mathcal{R}(\nabla_{\dot{q}}\dot{q}, \nabla^2_{\dot{q}}\dot{q})\dot{q} + \mathcal{R}&(\nabla_{\dot{q}}^3\dot{q}, \dot{q})\dot{q} = \\",
            r"&\varepsilon_2^2\nabla^3_{\dot{q}}\dot{q} + \varepsilon_2^2\mathcal{R}(\nabla_{\dot{q}}\dot{q}, \dot{q})\dot{q} - \varepsilon_1^2 \nabla_{\dot{q}}\dot{q}",
        ],
    ),
)

# eq. (quintics_tension_biinvariant)
_BIINVARIANT_FIRST_LINE = (
    r"\dot{R} = R\hat{\Omega}, \qquad \ddot{\Omega} &= \eta - \frac12 \Omega \times \dot{\Omega},"
    r" \qquad \dot{\eta} = \zeta - \frac12 \Omega \times \eta\\"
)
QUINTIC_BIINVARIANT = (
    _P(
        "Omega",
        r"\ddot{\Omega} = \eta - \frac12 \Omega \times \dot{\Omega}",
        [dot(Omega, 2)],
        [eta, -half * cross(Omega, d(Omega))],
        dot(Omega, 2),
        [_BIINVARIANT_FIRST_LINE],
    ),
    _P(
        "eta",
        r"\dot{\eta} = \zeta - \frac12 \Omega \times \eta",
        [d(eta)],
        [zeta, -half * cross(Omega, eta)],
        d(eta),
        [_BIINVARIANT_FIRST_LINE],
    ),
    _P(
        "zeta",
        r"\ddot{\zeta} + \Omega \times \dot{\zeta} + \frac12 \dot{\Omega} \times \zeta +"
        r" \frac12 \Omega"
        r" \times (\Omega \times \zeta) + \frac14 (\dot{\Omega} \times \eta) \times \Omega ="
        r" \varepsilon_2^2 \zeta + \varepsilon_2^2\Omega \times (\Omega \times \dot{\Omega})"
        r" - \varepsilon_1^2\dot{\Omega}",
        [
            dot(zeta, 2),
            cross(Omega, d(zeta)),
            half * cross(d(Omega), zeta),
            half * cross(Omega, cross(Omega, zeta)),
            quarter * cross(cross(d(Omega), eta), Omega),
        ],
        [eps2**2 * zeta, eps2**2 * cross(Omega, cross(Omega, d(Omega))), -(eps1**2) * d(Omega)],
        dot(zeta, 2),
        [
            r"\ddot{\zeta} + \Omega \times \dot{\zeta} + \frac12 \dot{\Omega}& \times \zeta + \frac12 \Omega \times (\Omega \times \zeta) + \frac14 (\dot{\Omega} \times \eta) \times \Omega = \\",
            r"&\qquad\qquad \varepsilon_2^2 \zeta + \varepsilon_2^2\Omega \times (\Omega \times \dot{\Omega}) - \varepsilon_1^2\dot{\Omega}",
        ],
    ),
)

# eq. (quintics_in_tension_left-invariant); alpha = 0..3 is one printed line
QUINTIC_LEFT_INVARIANT = tuple(
    _P(
        f"Omega^({a})",
        rf"\dot\Omega^{{({a})}} = \Omega^{{({a + 1})}} - \nabla^{{\so(3)}}_{{\Omega^{{(0)}}}}"
        rf"\Omega^{{({a})}}",
        [d(Om[a])],
        [Om[a + 1], -nabla_so3(Om[0], Om[a])],
        d(Om[a]),
        [
            r"\dot\Omega^{(\alpha)}",
            r"&=",
            r"\Omega^{(\alpha+1)}",
            r"-",
            r"\nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(\alpha)},",
            r"\qquad \alpha=0,\dots,3,\\",
        ],
    )
    for a in range(4)
) + (
    _P(
        "Omega^(4)",
        r"\dot\Omega^{(4)} + \nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(4)} + \mathcal R(\Omega^{(1)},"
        r"\Omega^{(2)})\Omega^{(0)} + \mathcal R(\Omega^{(3)},\Omega^{(0)})\Omega^{(0)} ="
        r" \varepsilon_2^2"
        r"\Omega^{(3)} + \varepsilon_2^2\mathcal R(\Omega^{(1)},\Omega^{(0)})\Omega^{(0)} -"
        r" \varepsilon_1^2"
        r"\Omega^{(1)}",
        [d(Om[4]), nabla_so3(Om[0], Om[4]), Rc(Om[1], Om[2], Om[0]), Rc(Om[3], Om[0], Om[0])],
        [eps2**2 * Om[3], eps2**2 * Rc(Om[1], Om[0], Om[0]), -(eps1**2) * Om[1]],
        d(Om[4]),
        [
            r"\dot\Omega^{(4)}",
            r"&+",
            r"\nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(4)}",
            r"+",
            r"\mathcal R(\Omega^{(1)},\Omega^{(2)})\Omega^{(0)}",
            r"+",
            r"\mathcal R(\Omega^{(3)},\Omega^{(0)})\Omega^{(0)} \\",
            r"&=",
            r"\varepsilon_2^2\Omega^{(3)}",
            r"+",
            r"\varepsilon_2^2\mathcal R(\Omega^{(1)},\Omega^{(0)})\Omega^{(0)}",
            r"-",
            r"\varepsilon_1^2\Omega^{(1)}.",
        ],
    ),
)

# the definition before eq. (quintics_in_tension_left-invariant); alpha = 1..4
QUINTIC_LEFT_INVARIANT_DEFINITION = tuple(
    _P(
        f"definition Omega^({a})",
        rf"\Omega^{{({a})}} = \dot\Omega^{{({a - 1})}} + \nabla^{{\so(3)}}_{{\Omega^{{(0)}}}}"
        rf"\Omega^{{({a - 1})}}",
        [Om[a]],
        [d(Om[a - 1]), nabla_so3(Om[0], Om[a - 1])],
        None,
        [
            r"\Omega^{(\alpha)}",
            r"=",
            r"\dot\Omega^{(\alpha-1)}",
            r"+",
            r"\nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(\alpha-1)},",
        ],
    )
    for a in range(1, 5)
)

#: Every printed system, by the name the checks use.
SYSTEMS: dict[str, tuple[Printed, ...]] = {
    "SASAKI_TM": SASAKI_TM,
    "SASAKI_TSO3": SASAKI_TSO3,
    "CUBIC_TENSION": CUBIC_TENSION,
    "CUBIC_TENSION_SO3": CUBIC_TENSION_SO3,
    "GEODESIC_T2M": GEODESIC_T2M,
    "COROLLARY_2JET": COROLLARY_2JET,
    "GEODESIC_T2SO3": GEODESIC_T2SO3,
    "QUINTIC_TENSION": QUINTIC_TENSION,
    "QUINTIC_BIINVARIANT": QUINTIC_BIINVARIANT,
    "QUINTIC_LEFT_INVARIANT": QUINTIC_LEFT_INVARIANT,
    "QUINTIC_LEFT_INVARIANT_DEFINITION": QUINTIC_LEFT_INVARIANT_DEFINITION,
}
