"""First-order systems: what the derivation hands to the code generators.

A :class:`FirstOrderSystem` is the explicit ODE ``y' = f(y; params)`` of one
system, with ``y`` in the layout of :mod:`sasaki.layouts`.  The rotation
fields are listed with their body angular velocity, ``Rdot = R hat(omega)``,
so that Lie-group integrators can advance them with the exact SO(3)
exponential; every other field is a vector part whose rhs is given.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import sympy as sp

from sasaki.layouts import LAYOUTS, PARAMS, SIGNED_PARAMS, VELOCITY_FIELD

from .so3 import Inertia, hat

__all__ = [
    "FirstOrderSystem",
    "Param",
    "state_symbols",
    "param_symbols",
    "build_system",
    "numeric",
]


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
        For each group field, its body velocity (d expressions in the state:
        3 on SO(3)); the rhs rows of that field equal ``R hat(omega)`` (the
        algebra's ``hat`` of :attr:`group`).
    label : str
        The paper's equation this system implements.
    intermediates : tuple of (sympy.Symbol, sympy.Expr)
        (From ``extra["intermediates"]``, empty by default.)  Ordered
        definitions of auxiliary symbols that ``rhs``, ``rotations`` and any
        ``extra["outputs"]`` may read besides the state: each definition
        reads the state, the parameters and earlier auxiliaries only.  The
        code generators emit them as assignments and differentiate through
        them; :func:`numeric` evaluates them in order.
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
    #: the configuration group of the ``rotations`` fields, a key of
    #: :data:`sasaki.layouts.GROUP_SIZES`: each holds the group element's
    #: ``n_mat`` matrix entries and its velocity has the algebra's ``d`` entries
    group: str = "SO3"

    @property
    def n(self) -> int:
        return len(self.state)

    @property
    def intermediates(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        return tuple(self.extra.get("intermediates", ()))

    def field_symbols(self, name: str) -> tuple[sp.Symbol, ...]:
        i = 0
        for f, size in self.layout:
            if f == name:
                return self.state[i : i + size]
            i += size
        raise KeyError(name)


def numeric(system: FirstOrderSystem, exprs) -> Callable[[Sequence[float], dict], list[float]]:
    """A plain-float reference evaluator of ``exprs`` (in the state, the
    parameters and the system's intermediates), via ``sympy.lambdify``.

    Returns ``f(y, params) -> list of float`` with ``params`` a dict of
    parameter name -> value (matrices row-major or 3x3).  The intermediates
    are evaluated one at a time in their order, so nothing is expanded.
    """
    inputs = list(system.state)
    slots: list[tuple[str, int]] = []
    for p in system.params:
        for a, s in enumerate(p.symbols):
            if isinstance(s, sp.Symbol) and s not in inputs:
                inputs.append(s)
                slots.append((p.name, a))
    # each intermediate reads only its own symbols: a lambdify of every earlier
    # symbol would cost O(len) per step, quadratic over a long chain
    index = {s: i for i, s in enumerate(inputs)}
    steps = []
    for s, e in system.intermediates:
        args = sorted(sp.sympify(e).free_symbols & index.keys(), key=index.__getitem__)
        steps.append(([index[a] for a in args], sp.lambdify(args, e, modules="math", cse=True)))
        index[s] = len(index)
    final = sp.lambdify(list(index), list(exprs), modules="math", cse=True)

    def f(y, params):
        import numpy as np

        vals = [float(v) for v in y]
        vals += [float(np.ravel(params[name])[a]) for name, a in slots]
        for at, step in steps:
            vals.append(float(step(*[vals[i] for i in at])))
        return [float(v) for v in final(*vals)]

    return f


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
        elif name in SIGNED_PARAMS:  # off-diagonal inertia entries, disturbance torques
            syms = (sp.Symbol(name, real=True),)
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
