"""Every generated system's right-hand side as a :class:`casadi.Function`.

:func:`casadi_dynamics` traces the generated numpy right-hand side
(``generated/numpy_<name>.py``, the code :func:`sasaki.load_system` runs with
``backend="numpy"``) with CasADi symbols in place of the state: the same
expressions, after the same common-subexpression pass, so the function agrees
with the numpy ``rhs`` to rounding at every state.  The generated code calls
numpy only for ``sqrt``, ``greater_equal`` and ``select`` (the saturation of
the closed loops); :class:`_CasadiNumpy` gives their CasADi equivalents.

The function's input ``y`` and output ``ydot`` are in the layout of
:mod:`sasaki.layouts` (each rotation as 9 row-major entries).  With it a user
writes their own optimal-control problems on the paper's systems in CasADi
(for the SO(3) transcription, :mod:`sasaki.ocp.collocation`).
"""
from __future__ import annotations

import types
from collections.abc import Sequence
from typing import Any

from ..backends import load_numpy_module
from ..dynamics import check_params
from ..errors import InputError
from ..layouts import PARAMS, SYSTEM_NAMES
from .collocation import casadi_module

__all__ = ["casadi_dynamics"]


class _CasadiNumpy:
    """The numpy names the generated right-hand sides call, as CasADi operations."""

    nan = float("nan")

    def __init__(self, ca: Any) -> None:
        self._ca = ca

    def sqrt(self, x: Any) -> Any:
        return self._ca.sqrt(x)

    @staticmethod
    def greater_equal(a: Any, b: Any) -> Any:
        return a >= b

    def select(self, condlist: Sequence[Any], choicelist: Sequence[Any],
               default: Any = nan) -> Any:
        """``numpy.select``: the first choice whose condition holds (a literal
        ``True`` ends the chain)."""
        out = default
        for cond, value in reversed(list(zip(condlist, choicelist))):
            out = value if cond is True else self._ca.if_else(cond, value, out)
        return out


def casadi_dynamics(name: str, **params: Any) -> Any:
    """The right-hand side ``ydot = f(y)`` of the generated system ``name`` as a
    CasADi function.

    Parameters
    ----------
    name : str
        A system of :data:`sasaki.layouts.SYSTEM_NAMES` (``"cubic"``,
        ``"min_command"``, ``"tracking_cubic_plant"``, ...).
    **params
        Its parameters, as :meth:`sasaki.dynamics.System.rhs` takes them and
        validated the same way (``J`` (3, 3) SPD in kg m^2, ``Jinv`` optional,
        the scalars of :data:`sasaki.layouts.PARAMS`); they are constants of the
        function.

    Returns
    -------
    casadi.Function
        Named ``name``, one input ``y`` (n,) and one output ``ydot`` (n,), ``n``
        the system's state size; SX inside, so it can be called on SX, MX or
        numbers, differentiated, and mapped.

    Raises
    ------
    sasaki.errors.InputError
        For an unknown ``name``; ``ValueError``/``TypeError`` for bad parameters
        (:func:`sasaki.dynamics.check_params`).

    Examples
    --------
    >>> import numpy as np
    >>> from sasaki.dynamics import load_system
    >>> J = np.diag([1.0, 2.0, 3.0])                  # kg m^2
    >>> f = casadi_dynamics("cubic", J=J)
    >>> y = np.concatenate((np.eye(3).ravel(), [0.1, 0.2, 0.3], np.zeros(6)))
    >>> ydot = np.asarray(f(y)).ravel()               # in load_system("cubic").layout
    >>> ydot.shape, bool(np.allclose(ydot, load_system("cubic").rhs(y, J=J)))
    ((18,), True)
    """
    if name not in SYSTEM_NAMES:
        raise InputError(f"unknown system {name!r}; expected one of {', '.join(SYSTEM_NAMES)}")
    ca = casadi_module()
    p = check_params(name, params)
    mod = load_numpy_module(name)
    core = mod._rhs_core
    traced = types.FunctionType(core.__code__, {**vars(mod), "numpy": _CasadiNumpy(ca)},
                                core.__name__)
    # in the order of the generated signature, the matrices as nested lists of floats
    args = [mod._mat(p[k]) if shape else p[k] for k, shape in PARAMS[name]]
    y = ca.SX.sym("y", mod.N)
    ydot = ca.vertcat(*traced([y[i] for i in range(mod.N)], *args))
    return ca.Function(name, [y], [ydot], ["y"], ["ydot"])
