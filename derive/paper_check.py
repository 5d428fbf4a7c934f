"""The paper check: every equation the paper prints, transcribed and judged.

Each system of equations that Camarinha & Goodman print for the functionals of
:mod:`sasaki.derive.functionals` is transcribed below *exactly as printed*
(typos included; a comment quotes the LaTeX) as sympy expressions in a small
vocabulary of unevaluated functions:

``cross(a, b)``
    ``a x b``;
``Rc(a, b, c)``
    the curvature ``R(a, b) c`` (paper's ``\\mathcal R``);
``dR(x, a, b, c)``
    ``(nabla_x R)(a, b) c``;
``nabla_so3(a, b)``
    ``nabla^{so(3)}_a b`` (paper, section "Rigid Body Actuation");
``nabla(x)``
    ``nabla_{q'} x``, the covariant derivative along the curve;
``d(x)``
    ``dx/dt``, the plain derivative of a trivialised quantity.

Every other :class:`sympy.Symbol` is a vector, except the tension parameters
of :data:`sasaki.derive.functionals.eps_symbols`.

A verdict is *computed* against the derivation of :mod:`sasaki.derive.systems`:
at exact random rational states (:mod:`sasaki.derive.exact`) each printed
quantity is evaluated from the derived first-order system -- covariant
derivatives by ``D_t g = g' + nabla_Omega g`` and plain derivatives by the
derived flow (top jets included) -- and the residual ``lhs - rhs`` of each
printed equation is exactly zero or not.  The translation to the trivialised
algebra is that of :mod:`sasaki.layouts` (cited there): ``nabla^k_{q'} q' ->
W_k``, ``v -> eta``, ``y -> zeta`` (``y = R zeta^``), ``V -> Lambda``,
``Y -> Upsilon``; for the 2-jet lift ``v = q'``, ``y = 1/2 nabla_{q'} q'``.

Verdicts:

``MATCHES``
    the literal reading has zero residual at every checked state;
``MATCHES_UNDER_CONVENTION``
    the literal reading fails but a named convention change (identification
    of ``y`` with ``zeta``, sign of ``R``, ``eps`` versus ``eps^2``) has zero
    residual;
``DIFFERS``
    no convention reading holds; the corrected equation is *computed* by
    fitting the printed residual exactly (rational linear algebra) on a
    library of terms in the paper's variables -- nested cross products for
    bi-invariant forms, curvature terms for covariant ones -- with the
    printed terms first, so that the correction reads as a change of the
    printed coefficients; it is then verified at fresh states.

Covariant equations that hold on any Riemannian manifold are checked with
full non-diagonal rational inertias (``nabla R != 0``) and with ``J = I``;
bi-invariant forms with ``J = I``.
"""

from __future__ import annotations

import itertools
import random
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cache

import sympy as sp
from sympy.core.function import AppliedUndef

from sasaki.layouts import VELOCITY_FIELD

from .exact import ExactSO3, Vec, algebra_of, compile_exact, random_point
from .functionals import eps_symbols
from .so3 import Inertia, hat
from .so3 import cross as _mcross
from .systems import derive

__all__ = [
    "cross",
    "Rc",
    "dR",
    "nabla_so3",
    "nabla",
    "d",
    "Printed",
    "CHECKS",
    "LABELS",
    "check",
    "run",
    "to_markdown",
    "evaluate",
    "as_matrix",
    "equation_latex",
]

# -- transcription vocabulary -----------------------------------------------------
cross = sp.Function("cross")
Rc = sp.Function("Rc")
dR = sp.Function("dR")
nabla_so3 = sp.Function("nabla_so3")
nabla = sp.Function("nabla")
d = sp.Function("d")
_OPS = {"cross", "Rc", "dR", "nabla_so3"}
_JETS = {"nabla", "d"}

eps = eps_symbols["eps"]
eps1 = eps_symbols["eps1"]
eps2 = eps_symbols["eps2"]
SCALARS = frozenset(eps_symbols.values())

S = sp.Rational
half, quarter, eighth = S(1, 2), S(1, 4), S(1, 8)

# covariant notation (paper, section "Connection Maps")
qd, v, y, V, Y = sp.symbols("qdot v y V Y")
# left-trivialised notation (paper's SO(3) sections)
Omega, eta, zeta, Lam, Ups = sp.symbols("Omega eta zeta Lambda Upsilon")
Om = sp.symbols("Omega0:5")  # Omega^(alpha), eq. quintics_in_tension_left-invariant

_LATEX_NAMES = {
    "qdot": r"\dot{q}",
    "v": "v",
    "y": "y",
    "V": "V",
    "Y": "Y",
    "Omega": r"\Omega",
    "eta": r"\eta",
    "zeta": r"\zeta",
    "Lambda": r"\Lambda",
    "Upsilon": r"\Upsilon",
    **{f"Omega{k}": rf"\Omega^{{({k})}}" for k in range(5)},
}
_EPS_LATEX = {"eps": r"\varepsilon", "eps1": r"\varepsilon_1", "eps2": r"\varepsilon_2"}


def nab(x: sp.Expr, k: int = 1) -> sp.Expr:
    """``nabla^k_{q'} x``."""
    for _ in range(k):
        x = nabla(x)
    return x


def dot(x: sp.Expr, k: int = 1) -> sp.Expr:
    """``d^k x / dt^k``."""
    for _ in range(k):
        x = d(x)
    return x


# -- printed equations ------------------------------------------------------------
@dataclass(frozen=True)
class Printed:
    """One printed equation ``sum(lhs) = sum(rhs)``; terms in printed order.

    ``top`` is the highest jet the equation determines (its coefficient must
    be nonzero, so a zero residual means the printed top equals the derived
    one); ``None`` for equations that are definitions or constraints.
    """

    name: str
    latex: str
    lhs: tuple[sp.Expr, ...]
    rhs: tuple[sp.Expr, ...]
    top: sp.Expr | None = None

    @property
    def expr(self) -> sp.Expr:
        """The residual ``lhs - rhs`` as one sympy expression."""
        return sp.Add(*self.lhs) - sp.Add(*self.rhs)

    def subs(self, sub: dict) -> Printed:
        f = lambda ts: tuple(sp.sympify(t).xreplace(sub) for t in ts)  # noqa: E731
        return Printed(self.name, self.latex, f(self.lhs), f(self.rhs), self.top)

    def replace_term(self, old: sp.Expr, new: sp.Expr) -> Printed:
        f = lambda ts: tuple(new if t == old else t for t in ts)  # noqa: E731
        return Printed(self.name, self.latex, f(self.lhs), f(self.rhs), self.top)


def _P(name, latex, lhs, rhs, top=None) -> Printed:
    return Printed(name, latex, tuple(map(sp.sympify, lhs)), tuple(map(sp.sympify, rhs)), top)


# eq. (sasaki_geodesic_TM)
SASAKI_TM = (
    _P(
        "q",
        r"\nabla_{\dot q}\dot q+\mathcal R(v,\nabla_{\dot q}v)\dot q=0",
        # \nabla_{\dot q}\dot q+\mathcal R(v,\nabla_{\dot q}v)\dot q=0,
        [nab(qd), Rc(v, nab(v), qd)],
        [],
        nab(qd),
    ),
    _P(
        "v",
        r"\nabla_{\dot q}^2v=0",
        # \nabla_{\dot q}^2v=0,
        [nab(v, 2)],
        [],
        nab(v, 2),
    ),
)

# display after eq. (sasaki_geodesic_TM): the TSO(3) system (J = I)
SASAKI_TSO3 = (
    _P(
        "Omega",
        r"\dot\Omega = \frac14\,\Omega\times(\Lambda\times\eta)",
        # \dot R &= R\hat\Omega, &&\dot\Omega = \frac14\,\Omega\times(\Lambda\times\eta),\\
        [d(Omega)],
        [quarter * cross(Omega, cross(Lam, eta))],
        d(Omega),
    ),
    _P(
        "eta",
        r"\dot\eta = \Lambda+\frac12\,\eta\times\Omega",
        # \dot\eta &= \Lambda+\frac12\,\eta\times\Omega, &&\dot\Lambda =
        #     \frac12\,\Lambda\times\Omega,\\
        [d(eta)],
        [Lam, half * cross(eta, Omega)],
        d(eta),
    ),
    _P(
        "Lambda",
        r"\dot\Lambda = \frac12\,\Lambda\times\Omega",
        # (same line) &&\dot\Lambda = \frac12\,\Lambda\times\Omega,\\
        [d(Lam)],
        [half * cross(Lam, Omega)],
        d(Lam),
    ),
)

# The hat map as printed (after "\hat\Lambda=R^T\nabla_{\dot R}V"):
#   \begin{bmatrix} 0 & -z & y \\ z & 0 & -x \\ -y & x & 0 \end{bmatrix}
_hx, _hy, _hz = sp.symbols("x y z")
PRINTED_HAT = sp.Matrix([[0, -_hz, _hy], [_hz, 0, -_hx], [-_hy, _hx, 0]])

# eq. (cubic_tension)
CUBIC_TENSION = (
    _P(
        "q",
        r"\nabla_{\dot{q}}^3 \dot{q} + \mathcal{R}(\nabla_{\dot{q}} \dot{q}, \dot{q})\dot{q}"
        r" = \varepsilon^2\nabla_{\dot{q}} \dot{q}",
        # \nabla_{\dot{q}}^3 \dot{q} + \mathcal{R}(\nabla_{\dot{q}} \dot{q}, \dot{q})\dot{q}
        #     = \varepsilon^2\nabla_{\dot{q}} \dot{q}
        [nab(qd, 3), Rc(nab(qd), qd, qd)],
        [eps**2 * nab(qd)],
        nab(qd, 3),
    ),
)

# display after eq. (cubic_tension): its bi-invariant SO(3) form
CUBIC_TENSION_SO3 = (
    _P(
        "Omega",
        r"\dddot{\Omega} + \Omega \times \Omega + \frac12 \Omega \times(\Omega \times \dot{\Omega})"
        r" = \varepsilon\dot{\Omega}",
        # \dddot{\Omega} + \Omega \times \Omega + \frac12 &\Omega \times(\Omega \times \dot{\Omega})
        #     = \varepsilon\dot{\Omega}
        [dot(Omega, 3), cross(Omega, Omega), half * cross(Omega, cross(Omega, d(Omega)))],
        [eps * d(Omega)],
        dot(Omega, 3),
    ),
)

# Theorem (geodesics of the generalized Sasaki metric on T^(2)M)
GEODESIC_T2M = (
    _P(
        "first",
        r"2\nabla_{\dot{q}} \dot{q} + 2\mathcal{R}(v, V)\dot{q} + 2\mathcal{R}(y,Y)\dot{q}"
        r" + (\nabla_{v}R)(v,Y)v + \mathcal{R}(V, Y)v + \mathcal{R}(v,Y) V= 0",
        # &2\nabla_{\dot{q}} \dot{q} + 2\mathcal{R}(v, V)\dot{q} + 2\mathcal{R}(y,Y)\dot{q}
        #     + (\nabla_{v}R)(v,Y)v \\
        # &+ \mathcal{R}(V, Y)v  + \mathcal{R}(v,Y) V= 0, \\
        [2 * nab(qd), 2 * Rc(v, V, qd), 2 * Rc(y, Y, qd), dR(v, v, Y, v), Rc(V, Y, v), Rc(v, Y, V)],
        [],
        nab(qd),
    ),
    _P(
        "second",
        r"2\nabla_{\dot{q}} V +\mathcal{R}(v,Y)v + \mathcal{R}(v,\dot{q})Y = 0",
        # & 2\nabla_{\dot{q}} V +\mathcal{R}(v,Y)v + \mathcal{R}(v,\dot{q})Y = 0, \\
        [2 * nab(V), Rc(v, Y, v), Rc(v, qd, Y)],
        [],
        nab(V),
    ),
    _P(
        "third",
        r"\nabla_{\dot{q}}Y = 0",
        # &\nabla_{\dot{q}}Y = 0,
        [nab(Y)],
        [],
        nab(Y),
    ),
    _P(
        "V (definition)",
        r"V= K_1(\dot{\Gamma}) =  \nabla_{\dot{q}} v",
        # where  $V= K_1(\dot{\Gamma}) =  \nabla_{\dot{q}} v$ and
        [V],
        [nab(v)],
    ),
    _P(
        "Y (definition)",
        r"Y = K_2(\dot{\Gamma}) =  \nabla_{\dot{q}} y + \frac12 \mathcal{R}(v, \dot{q})v",
        # $Y = K_2(\dot{\Gamma}) =  \nabla_{\dot{q}} y + \frac12 \mathcal{R}(v, \dot{q})v$.
        [Y],
        [nab(y), half * Rc(v, qd, v)],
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
        # 0=& \nabla_{\dot{q}}\dot{q} + \mathcal{R}(\dot{q}, \nabla_{\dot{q}}\dot{q})\dot{q}
        #     + \frac12 \mathcal{R}(\nabla_{\dot{q}}\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q} \\
        # & + \frac14 \mathcal{R}(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\nabla_{\dot{q}}\dot{q}
        #  +\frac 1 2(\nabla_{\dot{q}} R)(\dot{q}, \nabla_{\dot{q}}^2\dot{q})\dot{q},\\
        [],
        [
            _A1,
            Rc(qd, _A1, qd),
            half * Rc(_A1, _A2, qd),
            quarter * Rc(qd, _A2, _A1),
            half * dR(qd, qd, _A2, qd),
        ],
        _A1,
    ),
    _P(
        "second",
        r"0=\nabla_{\dot{q}}^2\dot{q} + \frac14"
        r" \mathcal{R}(\dot{q},\nabla_{\dot{q}}^2\dot{q})\dot{q}",
        # 0=&\nabla_{\dot{q}}^2\dot{q} + \frac14
        #     \mathcal{R}(\dot{q},\nabla_{\dot{q}}^2\dot{q})\dot{q}, \\
        [],
        [_A2, quarter * Rc(qd, _A2, qd)],
        _A2,
    ),
    _P(
        "third",
        r"0= \nabla_{\dot{q}}^3\dot{q}",
        # 0=& \nabla_{\dot{q}}^3\dot{q}.
        [],
        [_A3],
        _A3,
    ),
)

# The T^(2)SO(3) geodesic system (after the corollary; J = I)
GEODESIC_T2SO3 = (
    _P(
        "eta",
        r"\dot \eta =\Lambda+\frac 1 2 \eta \times \Omega",
        # \dot{R} & =  R\hat{\Omega}, \; \;  \dot \eta =\Lambda+\frac 1 2 \eta \times \Omega,  \; \;
        [d(eta)],
        [Lam, half * cross(eta, Omega)],
        d(eta),
    ),
    _P(
        "zeta",
        r"\dot \zeta = \Upsilon+\frac 1 2 \zeta \times \Omega+\frac 1 8 (\eta \times \Omega)"
        r" \times \eta",
        # \dot \zeta = \Upsilon+\frac 1 2 \zeta \times \Omega+\frac 1 8 (\eta \times \Omega)
        #     \times \eta\\
        [d(zeta)],
        [Ups, half * cross(zeta, Omega), eighth * cross(cross(eta, Omega), eta)],
        d(zeta),
    ),
    _P(
        "Omega",
        r"\dot \Omega = \frac 1 4 (\eta\times\Lambda)\times \Omega +\frac 1 4 (\zeta\times\Upsilon)"
        r"\times \Omega))+\frac 1 8 (\Lambda\times\Upsilon)\times\Omega+\frac 1 8"
        r" (\eta\times\Upsilon)"
        r"\times\Lambda",
        # \dot \Omega & = \frac 1 4 (\eta\times\Lambda)\times \Omega
        #     +\frac 1 4 (\zeta\times\Upsilon)\times \Omega))+\frac 1 8
        #     (\Lambda\times\Upsilon)\times\Omega\\
        # & \quad+\frac 1 8 (\eta\times\Upsilon)\times\Lambda\\
        # (the stray "))" is a LaTeX typo with no mathematical content)
        [d(Omega)],
        [
            quarter * cross(cross(eta, Lam), Omega),
            quarter * cross(cross(zeta, Ups), Omega),
            eighth * cross(cross(Lam, Ups), Omega),
            eighth * cross(cross(eta, Ups), Lam),
        ],
        d(Omega),
    ),
    _P(
        "Lambda",
        r"\dot \Lambda = \frac 1 2 \Lambda\times\Omega +\frac 1 8 (\eta\times\Upsilon)\times \eta"
        r"+\frac 1 8 (\eta\times\Omega)\times\Upsilon",
        # \dot \Lambda & = \frac 1 2 \Lambda\times\Omega +\frac 1 8 (\eta\times\Upsilon)\times \eta
        #     +\frac 1 8 (\eta\times\Omega)\times\Upsilon, \; \;
        [d(Lam)],
        [
            half * cross(Lam, Omega),
            eighth * cross(cross(eta, Ups), eta),
            eighth * cross(cross(eta, Omega), Ups),
        ],
        d(Lam),
    ),
    _P(
        "Upsilon",
        r"\dot \Upsilon  = \frac 1 2 \Upsilon\times\Omega",
        # \dot \Upsilon  = \frac 1 2 \Upsilon\times\Omega.
        [d(Ups)],
        [half * cross(Ups, Omega)],
        d(Ups),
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
        # \nabla_{\dot{q}}^5 \dot{q} + \mathcal{R}(\nabla_{\dot{q}}\dot{q},
        #     \nabla^2_{\dot{q}}\dot{q})\dot{q}
        #     + \mathcal{R}&(\nabla_{\dot{q}}^3\dot{q}, \dot{q})\dot{q} = \\
        # &\varepsilon_2^2\nabla^3_{\dot{q}}\dot{q} +
        #     \varepsilon_2^2\mathcal{R}(\nabla_{\dot{q}}\dot{q},
        #     \dot{q})\dot{q} - \varepsilon_1^2 \nabla_{\dot{q}}\dot{q}
        [nab(qd, 5), Rc(nab(qd), nab(qd, 2), qd), Rc(nab(qd, 3), qd, qd)],
        [eps2**2 * nab(qd, 3), eps2**2 * Rc(nab(qd), qd, qd), -(eps1**2) * nab(qd)],
        nab(qd, 5),
    ),
)

# eq. (quintics_tension_biinvariant)
QUINTIC_BIINVARIANT = (
    _P(
        "Omega",
        r"\ddot{\Omega} = \eta - \frac12 \Omega \times \dot{\Omega}",
        # \dot{R} = R\hat{\Omega}, \qquad \ddot{\Omega} &= \eta - \frac12 \Omega \times
        #     \dot{\Omega},
        [dot(Omega, 2)],
        [eta, -half * cross(Omega, d(Omega))],
        dot(Omega, 2),
    ),
    _P(
        "eta",
        r"\dot{\eta} = \zeta - \frac12 \Omega \times \eta",
        # \qquad \dot{\eta} = \zeta - \frac12 \Omega \times \eta\\
        [d(eta)],
        [zeta, -half * cross(Omega, eta)],
        d(eta),
    ),
    _P(
        "zeta",
        r"\ddot{\zeta} + \Omega \times \dot{\zeta} + \frac12 \dot{\Omega} \times \zeta +"
        r" \frac12 \Omega"
        r" \times (\Omega \times \zeta) + \frac14 (\dot{\Omega} \times \eta) \times \Omega ="
        r" \varepsilon_2^2 \zeta + \varepsilon_2^2\Omega \times (\Omega \times \dot{\Omega})"
        r" - \varepsilon_1^2\dot{\Omega}",
        # \ddot{\zeta} + \Omega \times \dot{\zeta} + \frac12 \dot{\Omega}& \times \zeta
        #     + \frac12 \Omega \times (\Omega \times \zeta) + \frac14 (\dot{\Omega} \times
        #     \eta) \times \Omega = \\
        # &\qquad\qquad \varepsilon_2^2 \zeta + \varepsilon_2^2\Omega \times (\Omega \times
        #     \dot{\Omega})
        #     - \varepsilon_1^2\dot{\Omega}
        [
            dot(zeta, 2),
            cross(Omega, d(zeta)),
            half * cross(d(Omega), zeta),
            half * cross(Omega, cross(Omega, zeta)),
            quarter * cross(cross(d(Omega), eta), Omega),
        ],
        [eps2**2 * zeta, eps2**2 * cross(Omega, cross(Omega, d(Omega))), -(eps1**2) * d(Omega)],
        dot(zeta, 2),
    ),
)

# eq. (quintics_in_tension_left-invariant)
QUINTIC_LEFT_INVARIANT = tuple(
    _P(
        f"Omega^({a})",
        rf"\dot\Omega^{{({a})}} = \Omega^{{({a + 1})}} - \nabla^{{\so(3)}}_{{\Omega^{{(0)}}}}"
        rf"\Omega^{{({a})}}",
        # \dot\Omega^{(\alpha)} &= \Omega^{(\alpha+1)} -
        #     \nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(\alpha)},
        #     \qquad \alpha=0,\dots,3,\\
        [d(Om[a])],
        [Om[a + 1], -nabla_so3(Om[0], Om[a])],
        d(Om[a]),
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
        # \dot\Omega^{(4)} &+ \nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(4)}
        #     + \mathcal R(\Omega^{(1)},\Omega^{(2)})\Omega^{(0)} + \mathcal
        #     R(\Omega^{(3)},\Omega^{(0)})\Omega^{(0)} \\
        # &= \varepsilon_2^2\Omega^{(3)} + \varepsilon_2^2\mathcal
        #     R(\Omega^{(1)},\Omega^{(0)})\Omega^{(0)}
        #     - \varepsilon_1^2\Omega^{(1)}.
        [d(Om[4]), nabla_so3(Om[0], Om[4]), Rc(Om[1], Om[2], Om[0]), Rc(Om[3], Om[0], Om[0])],
        [eps2**2 * Om[3], eps2**2 * Rc(Om[1], Om[0], Om[0]), -(eps1**2) * Om[1]],
        d(Om[4]),
    ),
)

# \Omega^{(\alpha)} = \dot\Omega^{(\alpha-1)} + \nabla^{\so(3)}_{\Omega^{(0)}}\Omega^{(\alpha-1)},
# (the definition before the system; alpha = 1..4)
QUINTIC_LEFT_INVARIANT_DEFINITION = tuple(
    _P(
        f"definition Omega^({a})",
        rf"\Omega^{{({a})}} = \dot\Omega^{{({a - 1})}} + \nabla^{{\so(3)}}_{{\Omega^{{(0)}}}}"
        rf"\Omega^{{({a - 1})}}",
        [Om[a]],
        [d(Om[a - 1]), nabla_so3(Om[0], Om[a - 1])],
    )
    for a in range(1, 5)
)


# -- evaluation -------------------------------------------------------------------
def _is_vector(e: sp.Expr) -> bool:
    if isinstance(e, sp.Symbol):
        return e not in SCALARS
    return isinstance(e, AppliedUndef) and e.func.__name__ in _OPS | _JETS


def _split(term: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``term = coeff * vector`` with ``coeff`` a scalar (rationals and eps)."""
    c, vs = [], []
    for f in sp.Mul.make_args(term):
        (vs if _is_vector(f) else c).append(f)
    if len(vs) != 1:
        raise ValueError(f"term {term} is not scalar * vector")
    return sp.Mul(*c), vs[0]


def _is_leaf(e: sp.Expr) -> bool:
    return isinstance(e, sp.Symbol) or (isinstance(e, AppliedUndef) and e.func.__name__ in _JETS)


def leaves(expr: sp.Expr) -> set[sp.Expr]:
    """The vector leaves (symbols and ``nabla``/``d`` chains) of an expression."""
    out: set[sp.Expr] = set()

    def walk(e):
        if _is_leaf(e) and _is_vector(e):
            out.add(e)
        elif isinstance(e, AppliedUndef) or e.is_Add or e.is_Mul:
            for a in e.args:
                walk(a)

    walk(sp.sympify(expr))
    return out


def _fscalar(e: sp.Expr, vals: dict) -> Fraction:
    if e.is_Rational:
        return Fraction(int(e.p), int(e.q))
    if isinstance(e, sp.Symbol):
        return Fraction(vals[e])
    if e.is_Mul:
        out = Fraction(1)
        for a in e.args:
            out *= _fscalar(a, vals)
        return out
    if e.is_Add:
        return sum((_fscalar(a, vals) for a in e.args), Fraction(0))
    if e.is_Pow and e.exp.is_Integer:
        return _fscalar(e.base, vals) ** int(e.exp)
    raise ValueError(f"not a polynomial scalar: {e}")


class _ExactOps:
    """Exact evaluation on Fraction 3-tuples (:class:`ExactSO3`)."""

    def __init__(self, alg: ExactSO3):
        self.alg = alg
        self.zero: Vec = (Fraction(0),) * 3  # type: ignore[assignment]

    def add(self, a, b):
        return self.alg.add(a, b)

    def scale(self, c, a):
        return self.alg.scale(c, a)

    def scalar(self, e, vals):
        return _fscalar(e, vals)

    def op(self, name, args):
        a = self.alg
        return {
            "cross": a.cross,
            "Rc": a.curvature,
            "dR": a.nabla_curvature,
            "nabla_so3": a.nabla,
        }[name](*args)


class _SymbolicOps:
    """Evaluation to sympy 3-vectors with the symbolic algebra of :mod:`sasaki.derive.so3`."""

    def __init__(self, inertia: Inertia):
        self.inertia = inertia
        self.zero = sp.zeros(3, 1)

    def add(self, a, b):
        return a + b

    def scale(self, c, a):
        return c * a

    def scalar(self, e, vals):
        return sp.sympify(e).xreplace(vals) if vals else e

    def op(self, name, args):
        i = self.inertia
        return {
            "cross": _mcross,
            "Rc": i.curvature,
            "dR": i.nabla_curvature,
            "nabla_so3": i.nabla,
        }[name](*args)


def _evaluate(e: sp.Expr, ops, leaf: Callable[[sp.Expr], object], vals: dict):
    e = sp.sympify(e)
    if e == 0:
        return ops.zero
    if e.is_Add:
        out = ops.zero
        for t in e.args:
            out = ops.add(out, _evaluate(t, ops, leaf, vals))
        return out
    if e.is_Mul:
        c, vec = _split(e)
        return ops.scale(ops.scalar(c, vals), _evaluate(vec, ops, leaf, vals))
    if isinstance(e, AppliedUndef) and e.func.__name__ in _OPS:
        return ops.op(e.func.__name__, [_evaluate(a, ops, leaf, vals) for a in e.args])
    if _is_leaf(e) and _is_vector(e):
        return leaf(e)
    raise ValueError(f"cannot evaluate {e}")


def evaluate(expr: sp.Expr, alg: ExactSO3, leaf_values: dict, vals: dict) -> Vec:
    """Exact value of a transcribed vector expression."""
    return _evaluate(expr, _ExactOps(alg), leaf_values.__getitem__, vals)


def as_matrix(expr: sp.Expr, inertia: Inertia, leaf_matrices: dict) -> sp.Matrix:
    """The transcribed expression as a sympy 3-vector, for the symbolic algebra ``inertia``."""
    return _evaluate(expr, _SymbolicOps(inertia), leaf_matrices.__getitem__, {})


# -- the derived flow ----------------------------------------------------------------
class Flow:
    """Time derivatives of state expressions along the derived first-order system.

    ``dt(g) = sum_s dg/ds * s'`` with ``s'`` from :attr:`Derivation.vector_rhs`
    (the derived top jets included) and ``Dt(g) = dt(g) + nabla_Omega g``.
    ``top_override`` replaces the rhs of some fields (used for the
    sign-of-R reading).
    """

    def __init__(self, deriv, top_override: dict[str, sp.Matrix] | None = None):
        self.deriv = deriv
        self.inertia = deriv.space.inertia
        self.fields = {f: M for f, M in deriv.state_fields.items() if f != "R"}
        rhs = dict(deriv.vector_rhs)
        rhs.update(top_override or {})
        self.rules = {s: rhs[f][i] for f, M in self.fields.items() for i, s in enumerate(M)}
        self.omega = self.fields[VELOCITY_FIELD[deriv.functional.name]]
        self._cache: dict = {}

    def dt(self, g: sp.Matrix) -> sp.Matrix:
        out = sp.zeros(3, 1)
        for s in sorted(g.free_symbols & set(self.rules), key=sp.default_sort_key):
            out += g.diff(s) * self.rules[s]
        return out.applyfunc(sp.expand)

    def Dt(self, g: sp.Matrix) -> sp.Matrix:
        return (self.dt(g) + self.inertia.nabla(self.omega, g)).applyfunc(sp.expand)

    def chain(self, base: sp.Matrix, k: int, covariant: bool) -> sp.Matrix:
        key = (tuple(base), k, covariant)
        if key not in self._cache:
            if k == 0:
                self._cache[key] = base
            else:
                prev = self.chain(base, k - 1, covariant)
                self._cache[key] = self.Dt(prev) if covariant else self.dt(prev)
        return self._cache[key]


def _jet(e: sp.Expr) -> tuple[sp.Expr, int, str | None]:
    """``nabla^k(x)`` -> ``(x, k, 'nabla')``; a symbol -> ``(x, 0, None)``."""
    k, kind = 0, None
    while isinstance(e, AppliedUndef) and e.func.__name__ in _JETS:
        if kind is not None and e.func.__name__ != kind:
            raise ValueError("mixed jet chains are not used by the paper")
        kind = e.func.__name__
        e, k = e.args[0], k + 1
    return e, k, kind


def flow_leaves(flow: Flow, base: dict[sp.Symbol, sp.Matrix], needed: Iterable[sp.Expr]) -> dict:
    """Leaf -> state expression: symbols by ``base``, jets by the flow."""
    out = {}
    for e in needed:
        x, k, kind = _jet(e)
        out[e] = flow.chain(base[x], k, kind == "nabla") if k else base[x]
    return out


@dataclass
class Context:
    """A translation of the paper's leaves to exact values at random states."""

    leaf_exprs: dict  # leaf -> sympy Matrix in `symbols`
    inertia: Inertia
    symbols: list[sp.Symbol] = field(default_factory=list)

    def __post_init__(self) -> None:
        syms: set[sp.Symbol] = set()
        for M in self.leaf_exprs.values():
            syms |= M.free_symbols
        syms |= SCALARS  # always give every tension parameter a value
        self.symbols = sorted(syms, key=sp.default_sort_key)
        self._keys = list(self.leaf_exprs)
        flat = [c for k in self._keys for c in self.leaf_exprs[k]]
        self._f = compile_exact(self.symbols, flat)

    def points(self, seed: int, n: int):
        """``n`` exact random states: ``(alg, vals, leaf values)``."""
        rng = random.Random(seed)
        for _ in range(n):
            alg = algebra_of(self.inertia, rng)
            _, vals = random_point(rng, self.symbols, alg=alg)
            flat = self._f(*[vals[s] for s in self.symbols])
            lv = {k: tuple(flat[3 * i : 3 * i + 3]) for i, k in enumerate(self._keys)}
            yield alg, vals, lv


def _max_abs(vs: Iterable[Vec]) -> Fraction:
    return max((abs(c) for vec in vs for c in vec), default=Fraction(0))


def residuals(eqs: Sequence[Printed], ctx: Context, seed: int, n: int, stop: bool = True):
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


# -- fitting the corrected equation ---------------------------------------------------
def _rref_solve(rows: list[list[Fraction]], rhs: list[Fraction]) -> list[Fraction] | None:
    """A solution of ``rows x = rhs`` (free columns 0, pivots leftmost), or None."""
    m = len(rows[0]) if rows else 0
    A = [r[:] + [b] for r, b in zip(rows, rhs)]
    piv: list[int] = []
    r = 0
    for col in range(m):
        p = next((i for i in range(r, len(A)) if A[i][col] != 0), None)
        if p is None:
            continue
        A[r], A[p] = A[p], A[r]
        inv = 1 / A[r][col]
        A[r] = [x * inv for x in A[r]]
        for i in range(len(A)):
            if i != r and A[i][col] != 0:
                f = A[i][col]
                A[i] = [x - f * yv for x, yv in zip(A[i], A[r])]
        piv.append(col)
        r += 1
        if r == len(A):
            break
    if any(row[m] != 0 and all(x == 0 for x in row[:m]) for row in A[r:]):
        return None
    x = [Fraction(0)] * m
    for i, col in enumerate(piv):
        x[col] = A[i][m]
    return x


def _frac_to_sympy(c: Fraction) -> sp.Rational:
    return sp.Rational(c.numerator, c.denominator)


def fit(
    target: Callable[[ExactSO3, dict, dict], Vec],
    library: Sequence[sp.Expr],
    ctx: Context,
    seed: int,
    verify: int = 8,
    verify_ctxs: Sequence[Context] = (),
) -> list[tuple[sp.Rational, sp.Expr]]:
    """Exact ``target = sum c_i library_i`` (raises if impossible or unverified)."""
    n_fit = len(library) // 3 + 6
    rows, rhs = [], []
    for alg, vals, lv in ctx.points(seed, n_fit):
        cols = [evaluate(t, alg, lv, vals) for t in library]
        yv = target(alg, vals, lv)
        for i in range(3):
            rows.append([c[i] for c in cols])
            rhs.append(yv[i])
    x = _rref_solve(rows, rhs)
    if x is None:
        raise ValueError("the term library cannot represent the derived equation")
    terms = [(_frac_to_sympy(c), t) for c, t in zip(x, library) if c != 0]
    expr = sp.Add(*[c * t for c, t in terms])
    for k, c in enumerate((ctx, *verify_ctxs)):
        for alg, vals, lv in c.points(seed + 1000 + k, verify):
            if tuple(target(alg, vals, lv)) != evaluate(expr, alg, lv, vals):
                raise ValueError("fitted equation fails at a fresh state")
    return terms


def _eps_monomials(eps_w: dict[sp.Symbol, int], max_w: int):
    syms = sorted(eps_w, key=lambda s: s.name)
    ranges = [range(0, max_w // eps_w[s] + 1, 2) for s in syms]
    for pw in itertools.product(*ranges):
        w = sum(p * eps_w[s] for s, p in zip(syms, pw))
        if w <= max_w:
            yield w, sp.Mul(*[s**p for s, p in zip(syms, pw)])


def covariant_library(
    atoms: Sequence[tuple[sp.Expr, int]],
    weights: Iterable[int] | None,
    eps_w: dict[sp.Symbol, int] | None = None,
) -> list[sp.Expr]:
    """Atoms, ``R(a, b)c`` and ``(nabla_x R)(a, b)c`` (a before b) of the given weights.

    ``weights=None`` keeps every weight (for the inhomogeneous 2-jet lift).
    """
    eps_w = eps_w or {}
    ws = None if weights is None else set(weights)
    top = max(ws) if ws else 10**6
    base: list[tuple[sp.Expr, int]] = [(a, w) for a, w in atoms]
    for (a, wa), (b, wb) in itertools.combinations(atoms, 2):
        for c, wc in atoms:
            base.append((Rc(a, b, c), wa + wb + wc))
    for x, wx in atoms:
        for (a, wa), (b, wb) in itertools.combinations(atoms, 2):
            for c, wc in atoms:
                base.append((dR(x, a, b, c), wx + wa + wb + wc))
    if ws is None:
        return [t for t, _ in base]
    out = []
    for we, m in sorted(_eps_monomials(eps_w, top), key=lambda x: (x[0], str(x[1]))):
        out += [m * t for t, w in base if w + we in ws]
    return out


def cross_library(
    atoms: Sequence[tuple[sp.Expr, int]],
    weight: int,
    eps_w: dict[sp.Symbol, int] | None = None,
    max_degree: int = 5,
) -> list[sp.Expr]:
    """Nested cross products of the atoms of total weight ``weight`` (times eps monomials)."""
    eps_w = eps_w or {}
    by: dict[tuple[int, int], list[sp.Expr]] = {}  # (weight, degree) -> trees
    for a, w in atoms:
        by.setdefault((w, 1), []).append(a)
    for deg in range(2, max_degree + 1):
        for d1 in range(1, deg):
            d2 = deg - d1
            if d1 > d2:
                continue
            for (w1, dd1), t1s in list(by.items()):
                if dd1 != d1:
                    continue
                for (w2, dd2), t2s in list(by.items()):
                    if dd2 != d2 or w1 + w2 > weight:
                        continue
                    for t1 in t1s:
                        for t2 in t2s:
                            if d1 == d2 and _key(t1) >= _key(t2):
                                continue
                            lst = by.setdefault((w1 + w2, deg), [])
                            c = cross(t1, t2)
                            if c not in lst:
                                lst.append(c)
    out = []
    for we, m in sorted(_eps_monomials(eps_w, weight), key=lambda x: (x[0], str(x[1]))):
        for deg in range(1, max_degree + 1):
            out += [m * t for t in by.get((weight - we, deg), [])]
    return out


# -- canonical form and LaTeX -------------------------------------------------------
def _order(e: sp.Expr) -> int:
    """Sort order of vectors: compounds first (the paper writes ``(a x b) x c``), then leaves."""
    x, k, _ = _jet(e)
    if k or isinstance(x, sp.Symbol):
        return k
    return -100 - len(e.args)


def _key(e: sp.Expr):
    return (_order(e), sp.default_sort_key(e))


def canonical(e: sp.Expr) -> sp.Expr:
    """Expand multilinearly and use antisymmetry (cross, first two slots of R, dR)."""
    e = sp.sympify(e)
    if e == 0:
        return sp.Integer(0)
    if e.is_Add:
        return sp.Add(*[canonical(a) for a in e.args])
    if e.is_Mul:
        c, vec = _split(e)
        return sp.expand(c * canonical(vec))
    if isinstance(e, AppliedUndef) and e.func.__name__ in _OPS:
        parts = [sp.Add.make_args(canonical(a)) for a in e.args]
        out = sp.Integer(0)
        for combo in itertools.product(*parts):
            if any(t == 0 for t in combo):
                continue
            cs, vs = zip(*[_split(t) for t in combo])
            coef = sp.Mul(*cs)
            vs = list(vs)
            name = e.func.__name__
            pair = {"cross": (0, 1), "Rc": (0, 1), "dR": (1, 2)}.get(name)
            if pair is not None:
                i, j = pair
                if vs[i] == vs[j]:
                    continue
                if _key(vs[i]) > _key(vs[j]):
                    vs[i], vs[j] = vs[j], vs[i]
                    coef = -coef
            out += coef * e.func(*vs)
        return sp.expand(out)
    return e


def _monomials(e: sp.Expr) -> dict[sp.Expr, sp.Expr]:
    """Canonical vector monomial -> scalar coefficient."""
    out: dict[sp.Expr, sp.Expr] = {}
    for t in sp.Add.make_args(canonical(e)):
        if t == 0:
            continue
        c, vec = _split(t)
        out[vec] = sp.expand(out.get(vec, 0) + c)
    return {k: c for k, c in out.items() if c != 0}


def vector_latex(e: sp.Expr, wrap: bool = False) -> str:
    x, k, kind = _jet(e)
    if k:
        inner = vector_latex(x)
        if kind == "nabla":
            return (r"\nabla_{\dot{q}} " if k == 1 else rf"\nabla_{{\dot{{q}}}}^{{{k}}} ") + inner
        if k <= 3:
            return {1: r"\dot{", 2: r"\ddot{", 3: r"\dddot{"}[k] + inner + "}"
        return rf"{inner}^{{({k})}}"
    if isinstance(e, sp.Symbol):
        return _LATEX_NAMES.get(e.name, e.name)
    n = e.func.__name__
    a = e.args
    if n == "cross":
        s = rf"{vector_latex(a[0], True)} \times {vector_latex(a[1], True)}"
        return f"({s})" if wrap else s
    if n == "Rc":
        return (
            rf"\mathcal{{R}}({vector_latex(a[0])}, {vector_latex(a[1])}){vector_latex(a[2], True)}"
        )
    if n == "dR":
        return (
            rf"(\nabla_{{{vector_latex(a[0])}}}\mathcal{{R}})({vector_latex(a[1])}, "
            rf"{vector_latex(a[2])}){vector_latex(a[3], True)}"
        )
    if n == "nabla_so3":
        return rf"\nabla^{{\mathfrak{{so}}(3)}}_{{{vector_latex(a[0])}}}{vector_latex(a[1], True)}"
    raise ValueError(e)


def _scalar_latex(c: sp.Expr) -> tuple[int, str]:
    """``(sign, latex)`` of a scalar coefficient (rational times eps monomial)."""
    num, rest = sp.sympify(c).as_coeff_Mul()
    num = sp.Rational(num)
    sign = -1 if num < 0 else 1
    num = abs(num)
    parts = []
    if num != 1:
        parts.append(str(num.p) if num.q == 1 else rf"\frac{{{num.p}}}{{{num.q}}}")
    if rest != 1:
        for s, p in sorted(rest.as_powers_dict().items(), key=lambda x: str(x[0])):
            if not isinstance(s, sp.Symbol) or s not in SCALARS:
                raise ValueError(f"unexpected coefficient {c}")
            parts.append(_EPS_LATEX[s.name] + (f"^{{{p}}}" if p != 1 else ""))
    return sign, " ".join(parts)


def _side_latex(terms: Sequence[sp.Expr]) -> str:
    if not terms:
        return "0"
    out = []
    for i, t in enumerate(terms):
        c, vec = _split(t)
        sign, cl = _scalar_latex(c)
        body = (cl + " " if cl else "") + vector_latex(vec)
        out.append(("- " if sign < 0 else ("+ " if i else "")) + body)
    return " ".join(out)


def equation_latex(eq: Printed) -> str:
    """LaTeX of an equation from its term lists (``lhs = rhs``)."""
    return f"{_side_latex(eq.lhs)} = {_side_latex(eq.rhs)}"


def corrected(eq: Printed, correction: sp.Expr, replaces: dict | None = None) -> Printed:
    """``eq`` with ``correction`` subtracted from ``lhs - rhs``, in the printed layout.

    Printed terms keep their side, order and argument order (their
    coefficient changes, or they vanish).  ``replaces`` maps a new term (as
    written, e.g. a one-leaf variant) to the printed term it replaces: if
    that printed term vanishes, the new term takes its place.  Other new
    terms go to the left, except those with a tension parameter, which go
    to the right (the paper's layout), or all to the right if the printed
    left side is empty or is just the top jet (an explicit ``x' = f``).
    """
    total = _monomials(eq.expr - correction)
    seen: set = set()
    by_origin: dict = {}
    for new, old in (replaces or {}).items():
        by_origin.setdefault(old, []).append(new)

    def place(vec_form, sign):
        ((mv, mc),) = _monomials(vec_form).items()
        if mv in seen:
            return None
        seen.add(mv)
        c = total.get(mv, 0)
        return sp.expand(sign * c / mc) * vec_form if c != 0 else None

    def keep(ts, sign):
        out = []
        for t in ts:
            _, vec = _split(t)
            if not _monomials(vec):
                continue
            got = place(vec, sign)
            if got is not None:
                out.append(got)
            elif t in by_origin:
                for new in by_origin[t]:
                    got = place(_split(new)[1], sign)
                    if got is not None:
                        out.append(got)
        return out

    lhs = keep(eq.lhs, 1)
    rhs = keep(eq.rhs, -1)
    explicit = len(eq.lhs) == 1 and eq.lhs[0] == eq.top  # "top = rhs"
    for mv in sorted(total, key=_key):
        if mv in seen:
            continue
        c = total[mv]
        if not eq.lhs or explicit or (c.free_symbols & SCALARS):
            rhs.append(-c * mv)
        else:
            lhs.append(c * mv)
    return Printed(eq.name, "", tuple(lhs), tuple(rhs), eq.top)


def weight_of(term: sp.Expr, weights: dict[sp.Symbol, int]) -> int:
    """Time-rescaling weight of a term (leaf weights in ``weights``; eps weights inside)."""
    c, vec = _split(term)
    w = 0
    for s, p in sp.sympify(c).as_powers_dict().items():
        if s in weights:
            w += weights[s] * int(p)

    def vw(e):
        x, k, _ = _jet(e)
        if isinstance(x, sp.Symbol):
            return weights[x] + k
        return sum(vw(a) for a in e.args)

    return w + vw(vec)


# -- the checks --------------------------------------------------------------------------
N_POINTS = 20  # exact random states per reading and inertia
COVARIANT_KEYS = ("rational0", "rational1", "identity")
T2_KEYS = ("rational0", "rational1", "identity")


@dataclass
class Reading:
    """One reading of a printed system: how its leaves map to the derivation."""

    name: str
    convention: bool  # a convention change (may give MATCHES_UNDER_CONVENTION)
    contexts: list[Context]
    eqs: tuple[Printed, ...]
    literal: bool = False  # the paper's own reading


def _state(deriv, f):
    return deriv.state_fields[f]


def _context(deriv, base: dict, eqs: Sequence[Printed], top_override=None, extra=()) -> Context:
    flow = Flow(deriv, top_override)
    need = set(extra)
    for e in eqs:
        need |= leaves(e.expr)
    return Context(flow_leaves(flow, base, sorted(need, key=_key)), deriv.space.inertia)


def _scan(reading: Reading, seed: int) -> tuple[dict, dict]:
    """Residuals of a reading over all of its contexts: (first residuals, nonzero per eq)."""
    first, bad = None, {e.name: False for e in reading.eqs}
    for k, ctx in enumerate(reading.contexts):
        f, b = residuals(reading.eqs, ctx, seed + 7 * k, N_POINTS, stop=True)
        if first is None:
            first = f
        for n, x in b.items():
            bad[n] = bad[n] or x
        if any(bad.values()):
            break
    return first, bad


def _fmt(first: dict) -> str:
    return str(_max_abs(first.values()))


def _result(label, readings: list[Reading], seed, fitter=None, extra_detail=None, paper_latex=""):
    """Decide the verdict of ``label`` from its readings (literal first)."""
    scans = {r.name: _scan(r, seed) for r in readings}
    lit = next(r for r in readings if r.literal)
    first, bad = scans[lit.name]
    detail = {
        "readings": {
            r.name: {
                "convention": r.convention,
                "literal": r.literal,
                "residual": _fmt(scans[r.name][0]),
                "differs": sorted(n for n, b in scans[r.name][1].items() if b),
                "inertias": [c.inertia_key for c in r.contexts],
            }
            for r in readings
        }
    }
    if len(readings) > 1:
        detail["equation_holds_under"] = {
            e.name: [r.name for r in readings if not scans[r.name][1][e.name]] for e in lit.eqs
        }
    if extra_detail:
        detail.update(extra_detail)
    out = {
        "label": label,
        "verdict": "MATCHES",
        "convention": "",
        "residual": _fmt(first),
        "corrected_latex": "",
        "paper_latex": paper_latex,
        "detail": detail,
    }
    if not any(bad.values()):
        return out
    conv = [r for r in readings if r.convention and not any(scans[r.name][1].values())]
    if conv:
        out["verdict"] = "MATCHES_UNDER_CONVENTION"
        out["convention"] = conv[0].name
        return out
    out["verdict"] = "DIFFERS"
    if fitter is not None:
        fixed = fitter(lit, [n for n, b in bad.items() if b])
        out["corrected_latex"] = r" \\ ".join(equation_latex(e) for e in fixed)
        detail["corrected_equations"] = {e.name: equation_latex(e) for e in fixed}
    return out


def _ctx(deriv, key, base, eqs, top_override=None, extra=()):
    c = _context(deriv, base, eqs, top_override, extra)
    c.inertia_key = key  # type: ignore[attr-defined]
    return c


def _fix_with(
    eqs_by_name: dict,
    ctx: Context,
    libraries: dict,
    seed: int,
    verify_ctxs=(),
    atoms: Sequence[sp.Expr] = (),
    weights: dict | None = None,
):
    """Corrected equations: fit each differing printed residual on its library.

    ``libraries[name]`` is a library, or a callable ``max_degree -> library``
    tried for degrees 2, 3, ... until the fit succeeds (cross products of
    weight-0 atoms are unbounded in degree, so the smallest library wins).
    The printed terms come first, then their one-leaf variants over
    ``atoms`` (of the top's weight, if ``weights`` is given), then the
    library: with leftmost pivots the correction is then, where possible,
    a change of printed coefficients or of one printed symbol.
    """

    def fitter(lit: Reading, bad_names: list[str]) -> list[Printed]:
        out = []
        for name in bad_names:
            eq = eqs_by_name[name]

            def target(alg, vals, lv, eq=eq):
                return evaluate(eq.expr, alg, lv, vals)

            printed = [t for t in _unique([*eq.lhs, *eq.rhs]) if _monomials(t)]
            printed = [t for t in printed if eq.top not in leaves(t)]
            var: dict = {}  # variant -> the printed term it comes from
            for t in printed:
                for u in variants(t, atoms):
                    if weights is not None and eq.top is not None:
                        if weight_of(u, weights) != weight_of(eq.top, weights):
                            continue
                    if u not in printed and u not in var:
                        var[u] = t
            terms, replaces = _minimal_fit(target, printed, var, ctx, seed, verify_ctxs)
            if terms is None:
                make = libraries[name]
                degrees = range(2, 7) if callable(make) else [None]
                for k in degrees:
                    extra = make(k) if callable(make) else make
                    lib = (
                        printed
                        + list(var)
                        + [t for t in extra if t not in printed and t not in var]
                    )
                    lib = [t for t in lib if eq.top not in leaves(t)]
                    try:
                        terms = fit(target, lib, ctx, seed, verify_ctxs=verify_ctxs)
                        break
                    except ValueError:
                        continue
                replaces = var
            if terms is None:
                raise ValueError(f"no library represents the derived equation {name}")
            corr = sp.Add(*[c * t for c, t in terms])
            fixed = corrected(eq, corr, replaces)
            # the corrected equation must have zero residual on the derived flow
            for c in (ctx, *verify_ctxs):
                _, bad = residuals([fixed], c, seed + 31, 8, stop=True)
                if any(bad.values()):
                    raise AssertionError(f"corrected {name} still differs")
            out.append(fixed)
        return out

    return fitter


def _minimal_fit(target, printed, var, ctx, seed, verify_ctxs):
    """The smallest change first: printed coefficients only, or one variant.

    Every single-variant fit is tried and the one changing the fewest
    printed terms wins (a variant that replaces the printed term it comes
    from counts as one change, a typo of one symbol); ties go to the
    earlier variant.  Returns ``(terms, replaces)`` or ``(None, None)``.
    """
    best = None
    for k, extra in enumerate([[]] + [[u] for u in var]):
        try:
            terms = fit(target, printed + extra, ctx, seed, verify=4, verify_ctxs=verify_ctxs)
        except ValueError:
            continue
        coef = dict((t, c) for c, t in terms)
        changed = {t for t in printed if coef.get(t, 0) != 0}
        score = len(changed)
        if extra:
            u = extra[0]
            if coef.get(u, 0) == 0:
                continue
            score += 0 if var[u] in changed and _removes(var[u], coef[var[u]]) else 1
        if best is None or score < best[0]:
            best = (score, k, terms, {u: var[u] for u in extra})
        if score <= 1:
            break
    if best is None:
        return None, None
    return best[2], best[3]


def _removes(t, c) -> bool:
    """True if subtracting ``c * t`` removes the printed term ``t`` (``c == 1``)."""
    return c == 1


def variants(term: sp.Expr, atoms: Sequence[sp.Expr]) -> list[sp.Expr]:
    """``term`` with one leaf replaced by another atom (the typo-shaped candidates)."""
    c, vec = _split(term)
    out = []

    def subst(e, path_done):
        # yields (new expression) for every single-leaf substitution in e
        if _is_leaf(e):
            for a in atoms:
                if a != e:
                    yield a
            return
        if isinstance(e, AppliedUndef) and e.func.__name__ in _OPS:
            for i, arg in enumerate(e.args):
                for new in subst(arg, path_done):
                    args = list(e.args)
                    args[i] = new
                    yield e.func(*args)

    for new in subst(vec, ()):
        t = c * new
        if _monomials(t) and t not in out:
            out.append(t)
    return out


def _unique(ts):
    out = []
    for t in ts:
        if t not in out:
            out.append(t)
    return out


def _printed_latex(eqs) -> str:
    return r" \\ ".join(e.latex for e in eqs)


# label -> (function computing the result)
def _check_sasaki_tm(seed: int, keys=COVARIANT_KEYS) -> dict:
    eqs = SASAKI_TM
    ctxs = []
    for key in keys:
        dv = derive("sasaki_tso3", key)
        base = {qd: _state(dv, "Omega"), v: _state(dv, "eta")}
        ctxs.append(_ctx(dv, key, base, eqs, extra=[qd, v, nab(v)]))
    atoms = [(v, 0), (qd, 1), (nab(v), 1)]
    w = {v: 0, qd: 1, **{s: 0 for s in SCALARS}}
    lib = {e.name: covariant_library(atoms, {2}) for e in eqs}
    readings = [Reading("literal", False, ctxs, eqs, literal=True)]
    weights = {e.name: sorted({weight_of(t, w) for t in (*e.lhs, *e.rhs)}) for e in eqs}
    return _result(
        "eq: sasaki_geodesic_TM",
        readings,
        seed,
        _fix_with({e.name: e for e in eqs}, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": weights},
        _printed_latex(eqs),
    )


def _check_sasaki_tso3(seed: int) -> dict:
    eqs = SASAKI_TSO3
    dv = derive("sasaki_tso3", "identity")
    base = {Omega: _state(dv, "Omega"), eta: _state(dv, "eta"), Lam: _state(dv, "Lambda")}
    ctx = _ctx(dv, "identity", base, eqs)
    hat_ok = PRINTED_HAT == hat(sp.Matrix([_hx, _hy, _hz]))
    atoms = [(eta, 0), (Omega, 1), (Lam, 1)]
    lib = {
        e.name: (lambda k, w=2 if e.name != "eta" else 1: cross_library(atoms, w, max_degree=k))
        for e in eqs
    }
    readings = [Reading("literal", False, [ctx], eqs, literal=True)]
    res = _result(
        "sasaki_TSO3",
        readings,
        seed,
        _fix_with(
            {e.name: e for e in eqs},
            ctx,
            lib,
            seed,
            (),
            [a for a, _ in atoms],
            {eta: 0, Omega: 1, Lam: 1},
        ),
        {
            "hat_map_equals_layouts": hat_ok,
            "R_equation": "Rdot = R hat(Omega) is the definition of Omega (sasaki.layouts)",
        },
        r"\dot R = R\hat\Omega \\ " + _printed_latex(eqs),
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


def _check_cubic_tension(seed: int, keys=COVARIANT_KEYS) -> dict:
    eqs = CUBIC_TENSION
    ctxs = []
    for key in keys:
        dv = derive("cubic_tension", key)
        ctxs.append(_ctx(dv, key, {qd: _state(dv, "W0")}, eqs, extra=[nab(qd, 2)]))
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
    weights = {e.name: sorted({weight_of(t, w) for t in (*e.lhs, *e.rhs)}) for e in eqs}
    return _result(
        "eq: cubic_tension",
        readings,
        seed,
        _fix_with({e.name: e for e in eqs}, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": weights},
        _printed_latex(eqs),
    )


def _check_cubic_so3(seed: int) -> dict:
    eqs = CUBIC_TENSION_SO3
    dv = derive("cubic_tension", "identity")
    base = {Omega: _state(dv, "W0")}
    ctx = _ctx(dv, "identity", base, eqs, extra=[dot(Omega, 2)])
    eps_sq = tuple(e.subs({eps: eps**2}) for e in eqs)
    flip = _flip_R_override(dv, "W2")
    ctx_flip = _ctx(dv, "identity", base, eqs, flip, extra=[dot(Omega, 2)])
    typo = tuple(e.replace_term(cross(Omega, Omega), cross(Omega, dot(Omega, 2))) for e in eps_sq)
    readings = [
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
    w = {Omega: 1, eps: 1}
    atoms = [(Omega, 1), (d(Omega), 2), (dot(Omega, 2), 3)]
    lib = {"Omega": lambda k: cross_library(atoms, 4, {eps: 1}, max_degree=k)}
    weights = {e.name: [weight_of(t, w) for t in (*e.lhs, *e.rhs)] for e in eqs}
    return _result(
        "cubic_tension_SO3",
        readings,
        seed,
        _fix_with({e.name: e for e in eqs}, ctx, lib, seed, (), [a for a, _ in atoms], w),
        {"term_weights": weights},
        r"\dot{R} = R\hat{\Omega} \\ " + _printed_latex(eqs),
    )


def _t2_base(dv, zeta_scale=1, ups_scale=1):
    return {
        qd: _state(dv, "Omega"),
        v: _state(dv, "eta"),
        y: zeta_scale * _state(dv, "zeta"),
        V: _state(dv, "Lambda"),
        Y: ups_scale * _state(dv, "Upsilon"),
    }


def _check_geodesic_t2m(seed: int, keys=T2_KEYS) -> dict:
    eqs = GEODESIC_T2M
    ctxs = []
    for key in keys:
        dv = derive("sasaki_t2so3", key)
        ctxs.append(_ctx(dv, key, _t2_base(dv), eqs))
    w = {v: 0, y: 0, qd: 1, V: 1, Y: 1}
    atoms = [(v, 0), (y, 0), (qd, 1), (V, 1), (Y, 1)]
    weights = {e.name: [weight_of(t, w) for t in (*e.lhs, *e.rhs)] for e in eqs}
    lib = {e.name: covariant_library(atoms, set(weights[e.name]) | {2}) for e in eqs}
    readings = [Reading("literal", False, ctxs, eqs, literal=True)]
    hint = {
        n: "homogeneous" if len(set(ws)) == 1 else f"inhomogeneous weights {ws}"
        for n, ws in weights.items()
    }
    return _result(
        "geodesic_T2M",
        readings,
        seed,
        _fix_with({e.name: e for e in eqs}, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": weights, "time_rescaling": hint},
        _printed_latex(eqs[:3]),
    )


def _lift_equations(dv) -> tuple[dict, dict]:
    """The derived T^(2) geodesic equations on the 2-jet lift, in jets ``A_k = W_k``.

    ``E_Omega = A1 - F_Omega``, ``E_Lambda = A2 - F_Lambda``, ``E_Upsilon = A3/2 - F_Upsilon``
    with ``F_f = D_t f`` of the derivation at ``eta = A0, zeta = A1/2, Omega = A0,
    Lambda = A1, Upsilon = A2/2`` (so ``v = q'``, ``y = 1/2 nabla q'``).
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


def _check_corollary(seed: int, keys=T2_KEYS) -> dict:
    eqs = COROLLARY_2JET
    ctxs, consist = [], []
    for key in keys:
        dv = derive("sasaki_t2so3", key)
        L, cons = _lift_equations(dv)
        consist.append(all(c == 0 for M in cons.values() for c in M))
        A = L["A"]
        # residual of each printed equation: printed - derived (same normalisation)
        leaf = {qd: A[0], nab(qd): A[1], nab(qd, 2): A[2], nab(qd, 3): A[3]}
        ctx = Context(
            {**leaf, **{sp.Symbol(f"E_{n}"): E for n, E in L["E"].items()}}, dv.space.inertia
        )
        ctx.inertia_key = key  # type: ignore[attr-defined]
        ctxs.append(ctx)
    # printed "0 = P" versus derived "0 = E": residual P - E
    diff_eqs = tuple(
        Printed(e.name, e.latex, (), (*e.rhs, -sp.Symbol(f"E_{e.name}")), e.top) for e in eqs
    )
    atoms = [(qd, 1), (nab(qd), 2), (nab(qd, 2), 3), (nab(qd, 3), 4)]
    lib = {e.name: covariant_library(atoms[:3] if e.name != "third" else atoms, None) for e in eqs}
    readings = [Reading("literal", False, ctxs, diff_eqs, literal=True)]
    claim = _corollary_claim(ctxs[0])
    res = _result(
        "corollary_2jet",
        readings,
        seed,
        None,
        {"lift_consistent": all(consist), "claim": claim},
        _printed_latex(eqs),
    )
    if res["verdict"] == "DIFFERS":
        bad = res["detail"]["readings"]["literal"]["differs"]
        fixed = []
        for e in eqs:
            if e.name not in bad:
                continue

            def target(alg, vals, lv, e=e):
                return evaluate(sp.Add(*e.rhs) - sp.Symbol(f"E_{e.name}"), alg, lv, vals)

            libe = [t for t in _unique(e.rhs) if _monomials(t)] + [
                t for t in lib[e.name] if t not in e.rhs and e.top not in leaves(t)
            ]
            terms = fit(target, libe, ctxs[0], seed, verify_ctxs=ctxs[1:])
            fx = corrected(
                Printed(e.name, "", (), e.rhs, e.top), -sp.Add(*[c * t for c, t in terms])
            )
            # corrected "0 = rhs" form: rhs - E must vanish
            chk = Printed(e.name, "", (), (*fx.rhs, -sp.Symbol(f"E_{e.name}")), e.top)
            for c in ctxs:
                _, b = residuals([chk], c, seed + 31, 8)
                if any(b.values()):
                    raise AssertionError("corrected corollary equation still differs")
            fixed.append(fx)
        res["corrected_latex"] = r" \\ ".join(equation_latex(e) for e in fixed)
        res["detail"]["corrected_equations"] = {e.name: equation_latex(e) for e in fixed}
        res["detail"]["differs"] = ", ".join(f"the {n} equation" for n in bad)
    return res


def _corollary_claim(ctx: Context) -> dict:
    """The corollary's own claim, checked on the *derived* equations of the lift.

    With ``A_k = nabla^k_{q'} q'`` and the derived ``E_first, E_second, E_third``
    (see :func:`_lift_equations`), the proof needs, exactly:

    * "if": a geodesic (``A1 = A2 = A3 = 0``) satisfies ``E = 0``;
    * ``E_third = A3`` (the third equation is ``nabla^3 q' = 0``);
    * ``<E_second, q'> = <A2, q'>``, which gives eq. (eqf1bb) on solutions;
    * ``<E_first, q'> + <E_second, A1> = <A1, q'> + <A2, A1>``, which gives
      eq. (eqf1aa) on solutions.

    Then the proof's argument (differentiate (eqf1bb), use ``A3 = 0``, then
    differentiate ``<A1, q'> = 0``) gives ``|A1|^2 = 0``.  Inner products are
    those of the metric J.
    """
    out = {}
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
    zero = {}
    for k in (1, 2, 3):
        zero.update({s: 0 for s in ctx.leaf_exprs[nab(qd, k)]})
    geo = all(
        c == 0 for n in E.values() for c in ctx.leaf_exprs[n].xreplace(zero).applyfunc(sp.expand)
    )
    out["if: the lift of a geodesic is a geodesic"] = geo
    out["E_third = nabla^3 q'"] = ok["third"]
    out["<E_second, q'> = <nabla^2 q', q'>  (gives eqf1bb)"] = ok["eqf1bb"]
    out[
        "<E_first, q'> + <E_second, nabla q'> = <nabla q', q'> + <nabla^2 q', nabla q'>"
        "  (gives eqf1aa)"
    ] = ok["eqf1aa"]
    out["claim holds for the derived equations"] = geo and all(ok.values())
    return out


def _check_t2so3(seed: int) -> dict:
    eqs = GEODESIC_T2SO3
    dv = derive("sasaki_t2so3", "identity")
    sf = dv.state_fields

    def base(zs, us):
        return {
            eta: sf["eta"],
            zeta: zs * sf["zeta"],
            Omega: sf["Omega"],
            Lam: sf["Lambda"],
            Ups: us * sf["Upsilon"],
        }

    ctx_ours = _ctx(dv, "identity", base(1, 1), eqs)
    readings = [
        Reading(
            "y = 1/2 R zeta^ (the paper's text: F_{1,1} o Gamma = (R, R eta^, 1/2 R zeta^)), "
            "Upsilon = K_2(Gamma') trivialised",
            False,
            [_ctx(dv, "identity", base(2, 1), eqs)],
            eqs,
            literal=True,
        ),
        Reading(
            "y = R zeta^ (sasaki.layouts), Upsilon = K_2(Gamma') trivialised", True, [ctx_ours], eqs
        ),
        Reading(
            "y = 1/2 R zeta^, Upsilon = 2 K_2(Gamma') trivialised",
            True,
            [_ctx(dv, "identity", base(2, 2), eqs)],
            eqs,
        ),
    ]
    atoms = [(eta, 0), (zeta, 0), (Omega, 1), (Lam, 1), (Ups, 1)]
    lib = {
        e.name: (
            lambda k, w=1 if e.name in ("eta", "zeta") else 2: cross_library(atoms, w, max_degree=k)
        )
        for e in eqs
    }
    res = _result(
        "geodesic_T2SO3",
        readings,
        seed,
        None,
        {"R_equation": "Rdot = R hat(Omega): definition of Omega"},
        r"\dot{R} = R\hat{\Omega} \\ " + _printed_latex(eqs),
    )
    if res["verdict"] == "DIFFERS":
        # corrected equations in our identification (y = R zeta^), fitted on the derivation
        sc = {r.name: _scan(r, seed) for r in readings[1:2]}
        bad = [n for n, b in sc[readings[1].name][1].items() if b]
        fixed = _fix_with(
            {e.name: e for e in eqs},
            ctx_ours,
            lib,
            seed,
            (),
            [a for a, _ in atoms],
            {eta: 0, zeta: 0, Omega: 1, Lam: 1, Ups: 1},
        )(readings[1], bad)
        res["corrected_latex"] = r" \\ ".join(equation_latex(e) for e in fixed)
        res["detail"]["corrected_equations"] = {e.name: equation_latex(e) for e in fixed}
        res["detail"]["corrected_under"] = readings[1].name
        res["convention"] = (
            "the printed zeta-equation follows y = R zeta^, not the text's y = 1/2 R zeta^; "
            "corrections use y = R zeta^ (sasaki.layouts)"
        )
    return res


def _check_quintic_tension(seed: int, keys=COVARIANT_KEYS) -> dict:
    eqs = QUINTIC_TENSION
    ctxs = []
    for key in keys:
        dv = derive("quintic_tension", key)
        ctxs.append(_ctx(dv, key, {qd: _state(dv, "W0")}, eqs, extra=[nab(qd, 4)]))
    w = {qd: 1, eps1: 2, eps2: 1}
    atoms = [(nab(qd, k), k + 1) for k in range(5)]
    atoms[0] = (qd, 1)
    lib = {"q": covariant_library(atoms, {6}, {eps1: 2, eps2: 1})}
    readings = [Reading("literal", False, ctxs, eqs, literal=True)]
    weights = {e.name: sorted({weight_of(t, w) for t in (*e.lhs, *e.rhs)}) for e in eqs}
    return _result(
        "eq: quintic_tension",
        readings,
        seed,
        _fix_with({e.name: e for e in eqs}, ctxs[0], lib, seed, ctxs[1:], [a for a, _ in atoms], w),
        {"term_weights": weights},
        _printed_latex(eqs),
    )


def _check_quintic_biinvariant(seed: int) -> dict:
    eqs = QUINTIC_BIINVARIANT
    dv = derive("quintic_tension", "identity")
    sf = dv.state_fields
    base = {Omega: sf["W0"], eta: sf["W2"], zeta: sf["W3"]}
    ctx = _ctx(dv, "identity", base, eqs)
    ctx_flip = _ctx(dv, "identity", base, eqs, _flip_R_override(dv, "W4"))
    readings = [
        Reading("literal (eta = Omega^(2), zeta = Omega^(3))", False, [ctx], eqs, literal=True),
        Reading("sign of R flipped (R(A,B)C = +1/4 (A x B) x C)", True, [ctx_flip], eqs),
        Reading(
            "diagnostic: sign of R flipped and eps2^2 Omega x (Omega x Omega') read as "
            "1/4 eps2^2 Omega x (Omega x Omega')",
            False,
            [ctx_flip],
            tuple(
                e.subs(
                    {
                        eps2**2 * cross(Omega, cross(Omega, d(Omega))): quarter
                        * eps2**2
                        * cross(Omega, cross(Omega, d(Omega)))
                    }
                )
                for e in eqs
            ),
        ),
    ]
    atoms = [(Omega, 1), (d(Omega), 2), (eta, 3), (zeta, 4), (d(zeta), 5)]
    lib = {
        "Omega": cross_library([(Omega, 1), (d(Omega), 2), (eta, 3)], 3),
        "eta": cross_library([(Omega, 1), (d(Omega), 2), (eta, 3), (zeta, 4)], 4),
        "zeta": lambda k: cross_library(atoms, 6, {eps1: 2, eps2: 1}, max_degree=k),
    }
    w = {Omega: 1, eta: 3, zeta: 4, eps1: 2, eps2: 1}
    weights = {e.name: sorted({weight_of(t, w) for t in (*e.lhs, *e.rhs)}) for e in eqs}
    return _result(
        "eq: quintics_tension_biinvariant",
        readings,
        seed,
        _fix_with({e.name: e for e in eqs}, ctx, lib, seed, (), [a for a, _ in atoms], w),
        {"term_weights": weights},
        _printed_latex(eqs),
    )


def _check_quintic_left_invariant(seed: int, keys=COVARIANT_KEYS) -> dict:
    eqs = QUINTIC_LEFT_INVARIANT + QUINTIC_LEFT_INVARIANT_DEFINITION
    ctxs = []
    for key in keys:
        dv = derive("quintic_tension", key)
        base = {Om[k]: dv.state_fields[f"W{k}"] for k in range(5)}
        ctxs.append(_ctx(dv, key, base, eqs))
    atoms = [(Om[k], k + 1) for k in range(5)]
    lib = {e.name: covariant_library(atoms, {6}, {eps1: 2, eps2: 1}) for e in eqs}
    readings = [Reading("literal", False, ctxs, eqs, literal=True)]
    return _result(
        "eq: quintics_in_tension_left-invariant",
        readings,
        seed,
        _fix_with(
            {e.name: e for e in eqs},
            ctxs[0],
            lib,
            seed,
            ctxs[1:],
            [a for a, _ in atoms],
            {Om[k]: k + 1 for k in range(5)},
        ),
        None,
        r"\dot R = R\hat\Omega^{(0)} \\ " + _printed_latex(eqs),
    )


#: label -> check, in the order of the table of issue 2.
CHECKS: dict[str, Callable[[int], dict]] = {
    "eq: sasaki_geodesic_TM": _check_sasaki_tm,
    "sasaki_TSO3": _check_sasaki_tso3,
    "eq: cubic_tension": _check_cubic_tension,
    "cubic_tension_SO3": _check_cubic_so3,
    "geodesic_T2M": _check_geodesic_t2m,
    "corollary_2jet": _check_corollary,
    "geodesic_T2SO3": _check_t2so3,
    "eq: quintic_tension": _check_quintic_tension,
    "eq: quintics_tension_biinvariant": _check_quintic_biinvariant,
    "eq: quintics_in_tension_left-invariant": _check_quintic_left_invariant,
}
LABELS = tuple(CHECKS)


@cache
def check(label: str) -> dict:
    """The computed verdict of one label (deterministic: seeded by its position)."""
    t = time.perf_counter()
    out = CHECKS[label](1 + 100 * LABELS.index(label))
    out.setdefault("detail", {})["seconds"] = round(time.perf_counter() - t, 2)
    return out


_KEYS = ("label", "verdict", "convention", "residual", "corrected_latex")


def run(labels: Sequence[str] = LABELS) -> list[dict]:
    """Every verdict, in the order of the table of issue 2.

    Each dict has the keys ``label, verdict, convention, residual,
    corrected_latex`` and, additionally, ``paper_latex`` and ``detail``
    (readings checked, their residuals, time-rescaling weights, timings).
    """
    out = []
    for lab in LABELS:
        if lab in labels:
            r = dict(check(lab))
            r["detail"] = dict(r["detail"])
            r["detail"].pop("seconds", None)  # keep run() output deterministic
            out.append({k: r[k] for k in (*_KEYS, "paper_latex", "detail")})
    return out


def _md_escape(s: str) -> str:
    return s.replace("|", r"\|")


def to_markdown(results: Sequence[dict]) -> str:
    """A table: label, verdict, convention, corrected equation."""
    lines = [
        "| label | verdict | convention | corrected equation |",
        "|---|---|---|---|",
    ]
    for r in results:
        named = (r.get("detail") or {}).get("corrected_equations")
        if named:
            corr = "; ".join(f"{n}: ${t}$" for n, t in named.items())
        elif r.get("corrected_latex"):
            corr = "; ".join(f"${p.strip()}$" for p in r["corrected_latex"].split(r" \\ "))
        else:
            corr = "—"
        conv = r.get("convention") or "—"
        lines.append(
            f"| `{r['label']}` | {r['verdict']} | {_md_escape(conv)} | {_md_escape(corr)} |"
        )
    return "\n".join(lines) + "\n"
