"""The paper's functionals as Lagrangians in covariant jets.

Each :class:`Functional` names its Lagrangian (see :mod:`sasaki.derive.jets`
for the jet coordinates ``W_k`` and field jets), its free fields, the top
jets its Euler-Lagrange equations are solved for, and the map from jets to
the state variables of its layout in :mod:`sasaki.layouts`.

Paper references:

* ``sasaki_tso3``: ``E^(1)[Gamma] = 1/2 int |q'|^2 + |nabla_q' v|^2``
  (display before eq. ``sasaki_geodesic_TM``), free ``(q, v)``.
* ``cubic_tension``: eq. ``cubic_in_tension_variational_principle``,
  ``int eps^2 |q'|^2 + |nabla_q' q'|^2``; ``cubic`` is ``eps = 0``.  It is the
  weighted E^(1) (eq. ``weighted_Sasaki_metric``) on 1-jets (``v = q'``, so
  ``Lambda = W_1``) times ``eps^2``; constant factors change nothing.  The
  jet-lift substitution itself is not implemented as a separate step.
* ``sasaki_t2so3``: ``E^(2)`` (display after eq. ``Weighted_Sasaki_T2``) with
  ``eps1 = eps2 = 1`` and free ``(q, v, y)``, ``y = R zeta^`` (see
  :mod:`sasaki.layouts`).
* ``quintic_tension``: eq. ``quintic_in_tension_variational_principle``,
  ``int eps1^2 |q'|^2 + eps2^2 |nabla q'|^2 + |nabla^2 q'|^2``; ``quintic``
  is ``eps1 = eps2 = 0``.

* ``min_command``: the minimum-command functional of the paper's actuated
  body (section "Rigid Body Actuation": ``Rdot = R hat(Omega)``, ``J Omegadot
  = J Omega x Omega + tau``, ``C taudot + tau = K M``).  Along a curve
  ``tau = J W_1`` and ``taudot = J (W_2 - nabla_{W_0} W_1)``, so the command
  is ``M = J v / K`` with ``v = C (W_2 - nabla_{W_0} W_1) + W_1`` and
  ``1/2 int |M|_J^2 = 1/(2 K^2) int (J v)^T J (J v)``.  Constant factors
  change neither the equations nor the boundary conditions, so the
  Lagrangian is ``1/2 |J v / C|_J^2``, written with the actuator bandwidth
  ``lam = 1/C`` (every expression stays a polynomial in the parameters), and
  ``K`` and ``C`` enter only the cost, ``1/2 int |M|_J^2 = (C/K)^2 int L``.
  The generated system takes ``C`` (``lam = 1/C`` is its first intermediate,
  :mod:`sasaki.derive.min_command`).  The
  Lagrangian is not tensorial in the metric alone (``J`` appears three
  times), so its system is built from the symbolic-J derivation itself, not
  a normal form (``normal_form=False``), and its top-jet block is ``J^3``
  (``top_metric``).

Every Lagrangian carries the factor 1/2 of ``E^(1)``/``E^(2)``; constant
factors change neither the equations nor the natural boundary conditions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from .jets import JetSpace
from .so3 import Inertia

__all__ = [
    "Functional",
    "FUNCTIONALS",
    "GROUP_FUNCTIONALS",
    "make_space",
    "eps_symbols",
    "param_symbol",
]

eps_symbols = {n: sp.Symbol(n, positive=True) for n in ("eps", "eps1", "eps2")}
#: every scalar parameter of a functional: the tensions and the actuator time constant C
_PARAM_SYMBOLS = {**eps_symbols, "lam": sp.Symbol("lam", positive=True),
                  "C": sp.Symbol("C", positive=True)}


def param_symbol(name: str) -> sp.Symbol:
    """The positive symbol of scalar parameter ``name`` (the one of
    :func:`sasaki.derive.first_order.param_symbols`)."""
    return _PARAM_SYMBOLS[name]


def _metric_block(inertia: Inertia) -> tuple[sp.Matrix, sp.Matrix]:
    return inertia.J, inertia.Jinv


@dataclass(frozen=True)
class Functional:
    """A Lagrangian with its fields, top jets and state map.

    ``lagrangian(space)`` builds L; ``tops`` maps a base name to the jet order
    solved for; ``state(space)`` maps layout field -> jet expression (3-vector);
    ``state_inverse(space, fields)`` maps jet symbols below the top back to
    the state fields (identity for plain jets).
    """

    name: str
    label: str
    order: int
    fields: tuple[str, ...]
    tops: dict[str, int]
    lagrangian: Callable[[JetSpace], sp.Expr]
    state: Callable[[JetSpace], dict[str, sp.Matrix]]
    variation_order: int
    doc: str
    params: tuple[str, ...] = ()
    special: dict | None = None  # name -> substitution giving a special case
    #: ``inertia -> (A, A^-1)``: each top-jet block of the Euler-Lagrange
    #: equations must be ``c A`` for a rational c (checked exactly)
    top_metric: Callable[[Inertia], tuple[sp.Matrix, sp.Matrix]] = _metric_block
    #: whether the system is built from covariant normal forms (tensorial
    #: Lagrangians) or from the symbolic-J derivation itself
    normal_form: bool = True

    def space(self, inertia: Inertia) -> JetSpace:
        s = make_space(inertia, self.order, self.fields)
        s.params = {param_symbol(p) for p in self.params}
        return s


def make_space(inertia: Inertia, order: int, fields: tuple[str, ...]) -> JetSpace:
    sp_ = JetSpace(inertia, order)
    for f in fields:
        sp_.add(f, covariant=True)
    return sp_


def _norm2(s: JetSpace, v: sp.Matrix) -> sp.Expr:
    return s.inertia.inner(v, v)


def _L_E1(s: JetSpace) -> sp.Expr:
    eta = s.bases["eta"]
    return (_norm2(s, s.W[0]) + _norm2(s, eta[1])) / 2


def _Y(s: JetSpace) -> sp.Matrix:
    """K_2 of Gamma', trivialised: ``nabla_q' y + 1/2 R(v, q') v`` with y = R zeta^."""
    eta, zeta = s.bases["eta"], s.bases["zeta"]
    return zeta[1] + s.inertia.curvature(eta[0], s.W[0], eta[0]) / 2


def _L_E2(s: JetSpace) -> sp.Expr:
    eta = s.bases["eta"]
    return (_norm2(s, s.W[0]) + _norm2(s, eta[1]) + _norm2(s, _Y(s))) / 2


def _L_cubic_tension(s: JetSpace) -> sp.Expr:
    e = eps_symbols["eps"]
    return (e**2 * _norm2(s, s.W[0]) + _norm2(s, s.W[1])) / 2


def _L_quintic_tension(s: JetSpace) -> sp.Expr:
    e1, e2 = eps_symbols["eps1"], eps_symbols["eps2"]
    return (e1**2 * _norm2(s, s.W[0]) + e2**2 * _norm2(s, s.W[1]) + _norm2(s, s.W[2])) / 2


def command_velocity(s: JetSpace) -> sp.Matrix:
    """``v / C = J^-1 K M / C = (W_2 - nabla_{W_0} W_1) + lam W_1``, ``lam = 1/C``
    (``tau = J W_1``, ``taudot = J (W_2 - nabla_{W_0} W_1)``; the module docstring)."""
    return s.W[2] - s.inertia.nabla(s.W[0], s.W[1]) + param_symbol("lam") * s.W[1]


def _L_min_command(s: JetSpace) -> sp.Expr:
    Jv = s.inertia.J * command_velocity(s)
    return _norm2(s, Jv) / 2


def _min_command_block(inertia: Inertia) -> tuple[sp.Matrix, sp.Matrix]:
    J, Jinv = inertia.J, inertia.Jinv
    return J * J * J, Jinv * Jinv * Jinv


def _L_geodesic(s: JetSpace) -> sp.Expr:
    return _norm2(s, s.W[0]) / 2


def _jets_state(n: int) -> Callable[[JetSpace], dict[str, sp.Matrix]]:
    return lambda s: {f"W{k}": s.W[k] for k in range(n)}


FUNCTIONALS: dict[str, Functional] = {
    f.name: f
    for f in (
        Functional(
            name="sasaki_tso3",
            label="eq: sasaki_geodesic_TM",
            order=2,
            fields=("eta",),
            tops={"W": 1, "eta": 2},
            lagrangian=_L_E1,
            state=lambda s: {
                "eta": s.bases["eta"][0],
                "Omega": s.W[0],
                "Lambda": s.bases["eta"][1],
            },
            variation_order=2,
            doc=(
                "Geodesics of the Sasaki metric on TSO(3): "
                "critical points of E^(1) with free (q, v)."
            ),
        ),
        Functional(
            name="sasaki_t2so3",
            label="geodesic_T2M",
            order=2,
            fields=("eta", "zeta"),
            tops={"W": 1, "eta": 2, "zeta": 2},
            lagrangian=_L_E2,
            state=lambda s: {
                "eta": s.bases["eta"][0],
                "zeta": s.bases["zeta"][0],
                "Omega": s.W[0],
                "Lambda": s.bases["eta"][1],
                "Upsilon": _Y(s),
            },
            variation_order=2,
            doc=(
                "Geodesics of the generalized Sasaki metric on T^(2)SO(3) (eps1 = eps2 = 1): "
                "critical points of E^(2) with free (q, v, y), y = R zeta^."
            ),
        ),
        Functional(
            name="cubic_tension",
            label="eq: cubic_tension",
            order=3,
            fields=(),
            tops={"W": 3},
            lagrangian=_L_cubic_tension,
            state=_jets_state(3),
            variation_order=3,
            doc="Riemannian cubics in tension: critical points of int eps^2|q'|^2 + |nabla q'|^2.",
            params=("eps",),
            special={"cubic": {eps_symbols["eps"]: 0}},
        ),
        Functional(
            name="quintic_tension",
            label="eq: quintic_tension",
            order=5,
            fields=(),
            tops={"W": 5},
            lagrangian=_L_quintic_tension,
            state=_jets_state(5),
            variation_order=4,
            doc=(
                "Riemannian quintics in tension: critical points of "
                "int eps1^2|q'|^2 + eps2^2|nabla q'|^2 + |nabla^2 q'|^2."
            ),
            params=("eps1", "eps2"),
            special={"quintic": {eps_symbols["eps1"]: 0, eps_symbols["eps2"]: 0}},
        ),
        Functional(
            name="min_command",
            label="min_command",
            order=5,
            fields=(),
            tops={"W": 5},
            lagrangian=_L_min_command,
            state=_jets_state(5),
            variation_order=4,
            doc=(
                "Minimum-command trajectories of the actuated rigid body: critical points of "
                "1/2 int |M|_J^2, M = J (C (W2 - nabla_W0 W1) + W1) / K."
            ),
            params=("lam",),
            top_metric=_min_command_block,
            normal_form=False,
        ),
    )
}

#: Functionals derived only on the groups other than SO(3)
#: (:mod:`sasaki.derive.lie.systems`): the plain geodesic, critical points of
#: ``1/2 int |q'|^2``, i.e. ``D_t W_0 = 0`` (the Euler-Poincare equation
#: ``I W_0' = ad_{W_0}^T I W_0``).  Kept out of :data:`FUNCTIONALS`, whose
#: every entry is an SO(3) system.
GROUP_FUNCTIONALS: dict[str, Functional] = {
    "geodesic": Functional(
        name="geodesic",
        label="geodesic",
        order=1,
        fields=(),
        tops={"W": 1},
        lagrangian=_L_geodesic,
        state=_jets_state(1),
        variation_order=2,
        doc="Geodesics of a left-invariant metric: critical points of 1/2 int |q'|^2.",
    ),
}
