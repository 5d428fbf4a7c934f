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

Every Lagrangian carries the factor 1/2 of ``E^(1)``/``E^(2)``; constant
factors change neither the equations nor the natural boundary conditions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from .jets import JetSpace
from .so3 import Inertia

__all__ = ["Functional", "FUNCTIONALS", "make_space", "eps_symbols"]

eps_symbols = {n: sp.Symbol(n, positive=True) for n in ("eps", "eps1", "eps2")}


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

    def space(self, inertia: Inertia) -> JetSpace:
        s = make_space(inertia, self.order, self.fields)
        s.params = {eps_symbols[p] for p in self.params}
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
    )
}
