"""The minimum-command Lagrangian in Euler-angle coordinate jets.

``min_command`` (:mod:`sasaki.derive.functionals`) is, in body components,

    ``L = 1/2 mu^T J mu``,  ``mu = taudot + lam tau``,  ``lam = 1/C``,
    ``tau = J Omegadot - (J Omega) x Omega``

(``tau`` the torque of the paper's section "Rigid Body Actuation",
``J Omegadot = J Omega x Omega + tau``; equivalently
``mu = J (W_2 - nabla_{W_0} W_1 + lam W_1)``).  It is not a sum of squared
covariant jets, so it is written here directly in the chart: the body angular
velocity is ``Omega = E(x) x'`` (:mod:`.euler_chart`), and its plain time
derivatives are the total derivatives

    ``D f = sum_{m, i} df/dx_i^(m) x_i^(m+1)``

taken symbolically (:func:`body_velocity_jets`), so ``Omega``, ``Omegadot``
and ``Omegaddot`` are functions of the jets ``x, x', x'', x'''`` alone.  The
rest is plain vector algebra in :class:`~.taylor.TaylorJet` arithmetic
(:func:`min_command_lagrangian`), on which
:func:`~.lagrangian.euler_lagrange` takes the partials and total derivatives
of the Euler-Lagrange operator.  The Lagrangian is of order 3 in ``x``; its
EL equation is of order 6 and affine in ``x^(6)``.  Nothing of the reduced
engine is used (no ``nabla``, no trivialised variations).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import cache

import sympy as sp

from sasaki import validation

from .euler_chart import _Geometry, _matvec, chart
from .jet_maps import _cross
from .taylor import MODULE, TaylorJet

__all__ = ["body_velocity_jets", "command_jets", "min_command_lagrangian"]


@cache
def _body_velocity_functions() -> Callable:
    """Lambdified ``(Omega, Omegadot, Omegaddot)`` of ``(X_0, .., X_3)`` (cached)."""
    ch = chart()
    X = [list(ch.x)] + [list(sp.symbols(f"x{m}_0:3", real=True)) for m in range(1, 4)]

    def total_derivative(f: sp.Expr) -> sp.Expr:
        # f depends on X_0..X_2 here, so X_3 is the highest jet needed
        return sum(f.diff(X[m][i]) * X[m + 1][i] for m in range(3) for i in range(3))

    omega = list(ch.E * sp.Matrix(X[1]))
    omega_d = [total_derivative(w) for w in omega]
    omega_dd = [total_derivative(w) for w in omega_d]
    args = [s for row in X for s in row]
    return sp.lambdify(args, omega + omega_d + omega_dd, modules=[MODULE], cse=True)


def body_velocity_jets(X: Sequence[Sequence]) -> tuple[list, list, list]:
    """``Omega``, ``dOmega/dt``, ``d^2 Omega/dt^2`` in coordinate jets.

    Parameters
    ----------
    X : sequence of 4 sequences of 3
        ``X[m][i] = x_i^(m)``, ``m = 0..3`` (ZYX Euler angles and their
        derivatives), as floats, numpy arrays or :class:`TaylorJet` s.

    Returns
    -------
    (Omega, Omegadot, Omegaddot) : three lists of 3
        ``Omega = E(x) x'`` and its first two total time derivatives, each a
        function of ``X`` only (no series derivative is taken).
    """
    vals = _body_velocity_functions()(*[v for row in X[:4] for v in row])
    return list(vals[:3]), list(vals[3:6]), list(vals[6:])


def command_jets(J, lam, omega: Sequence, omega_d: Sequence, omega_dd: Sequence) -> list:
    """``mu = taudot + lam tau``, ``tau = J Omegadot - (J Omega) x Omega``.

    ``J`` is a 3x3 inertia (nested lists or array), ``lam = 1/C``; the
    vectors are 3-sequences of any number type.  ``taudot`` is the product
    rule applied to ``tau``.  Returns ``mu`` as a list of 3.
    """
    J_om, J_omd = _matvec(J, omega), _matvec(J, omega_d)
    tau = [a - b for a, b in zip(J_omd, _cross(J_om, omega))]
    tau_d = [
        a - b - c
        for a, b, c in zip(_matvec(J, omega_dd), _cross(J_omd, omega), _cross(J_om, omega_d))
    ]
    return [a + lam * b for a, b in zip(tau_d, tau)]


def min_command_lagrangian(
    geo: _Geometry, params: Mapping[str, float]
) -> Callable[[list[list[TaylorJet]]], TaylorJet]:
    """The coordinate Lagrangian ``L = 1/2 mu^T J mu`` of ``min_command``.

    Parameters
    ----------
    geo : _Geometry
        The chart at inertia ``J`` in the working precision.
    params : mapping
        ``{"C": C}``, the actuator time constant, ``C > 0``; ``lam = 1/C``.

    Returns
    -------
    callable
        ``L(X)`` on jets ``X[m][i] = x_i^(m)``, ``m = 0..3`` (the form
        :func:`~.lagrangian.euler_lagrange` evaluates).
    """
    if "C" not in params:
        raise ValueError("min_command needs parameter C (the actuator time constant, > 0)")
    lam = 1 / geo.convert(validation.positive(params["C"], "C"))[()]
    J = geo.J.tolist()

    def lagrangian(X):
        mu = command_jets(J, lam, *body_velocity_jets(X))
        return sum(a * b for a, b in zip(_matvec(J, mu), mu)) / 2

    return lagrangian
