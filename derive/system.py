"""First-order systems: what the derivation hands to the code generators.

A :class:`FirstOrderSystem` is the explicit ODE ``y' = f(y; params)`` of one
system, with ``y`` in the layout of :mod:`sasaki.layouts`.  The rotation
fields are listed with their body angular velocity, ``Rdot = R hat(omega)``,
so that Lie-group integrators can advance them with the exact SO(3)
exponential; every other field is a vector part whose rhs is given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from sasaki.layouts import LAYOUTS, PARAMS, VELOCITY_FIELD

from .so3 import Inertia, hat

__all__ = ["FirstOrderSystem", "Param", "state_symbols", "param_symbols", "build_system"]


@dataclass(frozen=True)
class Param:
    """A runtime parameter: its name, shape and symbols (row-major if a matrix)."""

    name: str
    shape: tuple[int, ...]
    symbols: tuple[sp.Symbol, ...]


@dataclass(frozen=True)
class FirstOrderSystem:
    """An explicit first-order system ``y' = f(y; params)``.

    Attributes
    ----------
    name : str
        Key into :data:`sasaki.layouts.LAYOUTS`.
    layout : tuple of (str, int)
        ``(field, size)`` in storage order.
    state : tuple of sympy.Symbol
        One symbol per entry of ``y``, in storage order (R row-major).
    params : tuple of Param
    rhs : tuple of sympy.Expr
        ``f(y)``, one expression per entry of ``y``.
    rotations : tuple of (str, tuple of sympy.Expr)
        For each SO(3) field, its body angular velocity (3 expressions in the
        state); the rhs rows of that field equal ``R hat(omega)``.
    label : str
        The paper's equation this system implements.
    doc : str
        One-paragraph description for headers and docstrings.
    """

    name: str
    layout: tuple[tuple[str, int], ...]
    state: tuple[sp.Symbol, ...]
    params: tuple[Param, ...]
    rhs: tuple[sp.Expr, ...]
    rotations: tuple[tuple[str, tuple[sp.Expr, ...]], ...]
    label: str
    doc: str
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def n(self) -> int:
        return len(self.state)

    def field_symbols(self, name: str) -> tuple[sp.Symbol, ...]:
        i = 0
        for f, size in self.layout:
            if f == name:
                return self.state[i : i + size]
            i += size
        raise KeyError(name)


def state_symbols(layout: tuple[tuple[str, int], ...]) -> dict[str, sp.Matrix]:
    """Symbols for each field: ``R`` as a 3x3 matrix ``R_0..R_8``, vectors as columns."""
    out: dict[str, sp.Matrix] = {}
    for f, size in layout:
        syms = sp.symbols(f"{f}_0:{size}", real=True)
        out[f] = sp.Matrix(3, 3, syms) if size == 9 else sp.Matrix(syms)
    return out


def param_symbols(system: str, inertia: Inertia) -> tuple[Param, ...]:
    """The :class:`Param` list of ``system``, reusing the symbols of ``inertia``."""
    out = []
    for name, shape in PARAMS[system]:
        if name == "J":
            syms = tuple(inertia.J)
        elif name == "Jinv":
            syms = tuple(inertia.Jinv)
        else:
            syms = (sp.Symbol(name, positive=True),)
        out.append(Param(name, tuple(shape), syms))
    return tuple(out)


def build_system(
    name: str,
    inertia: Inertia,
    vector_rhs: dict[str, sp.Matrix],
    fields: dict[str, sp.Matrix],
    label: str,
    doc: str,
    extra: dict | None = None,
) -> FirstOrderSystem:
    """Assemble a :class:`FirstOrderSystem` from the rhs of its vector fields.

    ``fields`` are the state symbols from :func:`state_symbols`; the rotation
    rows ``R hat(omega)`` are added here, with ``omega`` the field named in
    :data:`sasaki.layouts.VELOCITY_FIELD`.
    """
    layout = tuple(LAYOUTS[name])
    omega = fields[VELOCITY_FIELD[name]]
    rhs: list[sp.Expr] = []
    for f, size in layout:
        if size == 9:
            rhs.extend(list(fields[f] * hat(omega)))  # row-major, as stored
        else:
            rhs.extend(list(vector_rhs[f]))
    state = tuple(s for f, _ in layout for s in fields[f])
    return FirstOrderSystem(
        name=name,
        layout=layout,
        state=state,
        params=param_symbols(name, inertia),
        rhs=tuple(rhs),
        rotations=(("R", tuple(omega)),),
        label=label,
        doc=doc,
        extra=extra or {},
    )
