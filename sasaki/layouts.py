"""State layouts and parameter signatures of every first-order system.

This module is the single definition of the layouts; the derivation
(``sasaki.derive``), the code generators, the generated code and the runtime
all read them from here.  It depends on nothing but the standard library, so
the runtime can import it without sympy.

Conventions (defined once here, cited everywhere else)
-------------------------------------------------------
hat map
    ``hat([x, y, z]) = [[0, -z, y], [z, 0, -x], [-y, x, 0]]`` (the paper's
    display after the Sasaki metric on TSO(3)); ``vee`` is its inverse.
left trivialisation
    A vector ``V`` at ``R`` in SO(3) is stored by its body components
    ``v = (R^T V)^vee``.  So ``Omega = (R^T Rdot)^vee``, ``eta = (R^T v)^vee``.
metric
    The left-invariant metric of a symmetric positive-definite inertia ``J``:
    ``<a, b>_J = a^T J b``; ``J = I`` is the bi-invariant case.
jets
    ``W_k = Omega^(k) = (R^T nabla^k_Rdot Rdot)^vee`` for ``k = 0..4`` (paper,
    definition before eq. ``quintics_in_tension_left-invariant``), so
    ``W0 = Omega`` and ``W_{k+1} = dW_k/dt + nabla_{W0} W_k``.
TSO(3) variables
    ``eta = (R^T v)^vee`` and ``Lambda = (R^T nabla_Rdot v)^vee`` (paper,
    section "The Geometry of the Tangent Bundle").
T^(2)SO(3) variables
    With ``F_{1,1}(Gamma) = (q, v, y)``: ``eta = (R^T v)^vee`` and
    ``zeta = (R^T y)^vee``, i.e. ``y = R zeta^``.  The paper's text writes
    ``y = 1/2 R zeta^``; the paper check (``generated/paper_check.md``)
    shows that the printed T^(2)SO(3) geodesic system follows ``y = R zeta^``,
    so that is the identification used throughout.  Then
    ``Lambda = (R^T K_1(Gamma'))^vee = D_t eta`` and
    ``Upsilon = (R^T K_2(Gamma'))^vee = D_t zeta + 1/2 R(eta, Omega) eta``.
storage
    ``R`` is stored as its 9 entries in row-major order, each other field as
    a 3-vector, concatenated in the order listed below.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "Layout",
    "LAYOUTS",
    "PARAMS",
    "VELOCITY_FIELD",
    "SYSTEM_NAMES",
    "layout",
    "slices",
    "state_size",
]

#: field name -> size, in storage order, for every system.
LAYOUTS: Mapping[str, tuple[tuple[str, int], ...]] = {
    "sasaki_tso3": (("R", 9), ("eta", 3), ("Omega", 3), ("Lambda", 3)),
    "sasaki_t2so3": (
        ("R", 9),
        ("eta", 3),
        ("zeta", 3),
        ("Omega", 3),
        ("Lambda", 3),
        ("Upsilon", 3),
    ),
    "cubic": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3)),
    "cubic_tension": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3)),
    "quintic": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3), ("W3", 3), ("W4", 3)),
    "quintic_tension": (
        ("R", 9),
        ("W0", 3),
        ("W1", 3),
        ("W2", 3),
        ("W3", 3),
        ("W4", 3),
    ),
}

#: Runtime parameters of every system: name -> shape.  ``J`` and its inverse
#: ``Jinv`` are both passed, so the generated code never inverts a matrix.
_INERTIA = (("J", (3, 3)), ("Jinv", (3, 3)))
PARAMS: Mapping[str, tuple[tuple[str, tuple[int, ...]], ...]] = {
    "sasaki_tso3": _INERTIA,
    "sasaki_t2so3": _INERTIA,
    "cubic": _INERTIA,
    "cubic_tension": _INERTIA + (("eps", ()),),
    "quintic": _INERTIA,
    "quintic_tension": _INERTIA + (("eps1", ()), ("eps2", ())),
}

#: The field that is the body angular velocity, Rdot = R hat(field).
VELOCITY_FIELD: Mapping[str, str] = {
    "sasaki_tso3": "Omega",
    "sasaki_t2so3": "Omega",
    "cubic": "W0",
    "cubic_tension": "W0",
    "quintic": "W0",
    "quintic_tension": "W0",
}

SYSTEM_NAMES: tuple[str, ...] = tuple(LAYOUTS)


@dataclass(frozen=True)
class Layout:
    """A state layout: ordered ``(field, size)`` pairs."""

    name: str
    fields: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.fields)

    def slices(self) -> dict[str, slice]:
        out, i = {}, 0
        for f, n in self.fields:
            out[f] = slice(i, i + n)
            i += n
        return out


def layout(name: str) -> Layout:
    """Return the :class:`Layout` of system ``name`` (one of ``SYSTEM_NAMES``)."""
    try:
        return Layout(name, tuple(LAYOUTS[name]))
    except KeyError:
        raise ValueError(
            f"unknown system {name!r}; expected one of {', '.join(SYSTEM_NAMES)}"
        ) from None


def slices(name: str) -> dict[str, slice]:
    """Field name -> slice into the flat state of system ``name``."""
    return layout(name).slices()


def state_size(name: str) -> int:
    """Length of the flat state vector of system ``name``."""
    return layout(name).size
