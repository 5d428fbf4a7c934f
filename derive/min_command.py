"""The minimum-command system in Euler-Poincare form, verified against the engine.

The minimum-command Lagrangian (:mod:`sasaki.derive.functionals`,
``min_command``) is ``L = 1/2 mu^T J mu`` with ``mu = taudot + lam tau``,
``tau = J Omegadot - J Omega x Omega`` (so ``mu = K M / C``, ``lam = 1/C``).
It is not tensorial in the metric, so there is no covariant normal form, and
the engine's symbolic-J derivation of its sixth-order equation takes minutes
and millions of operations.  Its Euler-Poincare form is short.  With ``p = J mu``,
``q = lam p - pdot`` and

    Pi = -J qdot - J (Omega x q) - q x J Omega

(``Pi`` is ``sum_k (-d/dt)^k dL/dOmega^(k)``, computed by integrating
``delta L = p . (delta taudot + lam delta tau)`` by parts), the equation is

    Pidot = Pi x Omega,

the Euler-Poincare equation of SO(3) (the free rigid body, ``Pi = J Omega``,
is the case ``L = 1/2 |Omega|_J^2``).  It is affine in ``Omega^(5)`` with
coefficient ``J^3``.

Nothing here is trusted: :func:`verify` evaluates ``dW4/dt`` of this form
and of the engine's derivation (:func:`sasaki.derive.pipeline.derive`, exact
rational inertias) at random rational points, exactly, and raises on any
difference.  ``make derive`` runs it before the system is rendered, the way
the normal forms of the other functionals are verified.

The plain time derivatives ``Omega^(j)`` come from the state by the jet
recursion (``sasaki.layouts``): ``dW_k/dt = W_{k+1} - nabla_{W0} W_k``,
differentiated by Leibniz's rule, every vector an intermediate of the
generated code (:attr:`~sasaki.derive.first_order.FirstOrderSystem.intermediates`),
so the system stays a few thousand operations.

On a matrix Lie group with a left-invariant metric ``I`` (SE(3), SE(2)) the
same derivation holds with ``ad`` in place of the cross product, through the
same :func:`_top` (:mod:`sasaki.derive.lie.min_command`); the SO(3) system is
built by it with the cross products (its generated files unchanged).
"""
from __future__ import annotations

import random
from collections.abc import Callable
from math import comb
from typing import NamedTuple

import sympy as sp

from sasaki.layouts import LAYOUTS

from .exact import compile_exact, random_point
from .first_order import FirstOrderSystem, build_system, state_symbols
from .functionals import FUNCTIONALS, param_symbol
from .so3 import Inertia, cross

__all__ = ["min_command_system", "top_derivative", "verify", "LATEX"]

#: The form of the equations for ``generated/equations.md`` (what :func:`verify` checks).
LATEX = (
    r"\tau = J\Omega^{(1)},\ \mu = \dot\tau + \lambda\tau,\ p = J\mu,\ "
    r"q = \lambda p - \dot p,\ \Pi = -J\dot q - J(\Omega\times q) - q\times J\Omega,\ "
    r"\dot\Pi = \Pi\times\Omega,\quad \lambda = 1/C"
)


class _Chain:
    """Ordered intermediates: each vector gets three fresh symbols."""

    def __init__(self) -> None:
        self.defs: list[tuple[sp.Symbol, sp.Expr]] = []

    def vec(self, name: str, expr: sp.Matrix) -> sp.Matrix:
        syms = sp.symbols(f"{name}_0:3", real=True)
        self.defs.extend(zip(syms, expr))
        return sp.Matrix(syms)


def _leibniz(op, a: list, b: list, j: int) -> sp.Matrix:
    """``(op(a, b))^(j)`` for a bilinear ``op`` from the jets ``a``, ``b``."""
    return sum((comb(j, i) * op(a[i], b[j - i]) for i in range(j + 1)),
               sp.zeros(len(a[0]), 1))


class _Ops(NamedTuple):
    """The algebra and metric as :func:`_top` reads them: ``times_I(x) = I x``,
    ``bracket(x, y) = ad_x y``, ``coad(m, x) = ad_x^T m`` (on SO(3) ``m x x``),
    ``nabla(x, y)`` and ``solve3(r) = I^-3 r``."""

    times_I: Callable
    bracket: Callable
    coad: Callable
    nabla: Callable
    solve3: Callable


def _so3_ops(inertia: Inertia) -> _Ops:
    J, Jinv = inertia.J, inertia.Jinv
    return _Ops(lambda x: J * x, cross, cross, inertia.nabla,
                lambda r: Jinv * (Jinv * (Jinv * r)))


def _top(ops: _Ops, W: list[sp.Matrix], lam: sp.Expr, keep) -> sp.Matrix:
    """``dW4/dt`` from the Euler-Poincare form (the module docstring), every vector
    passed through ``keep(name, vector)``; ``W = [W0..W4]``."""
    I_, nab = ops.times_I, ops.nabla
    # D[k][j] = d^j W_k / dt^j; the top dW4/dt is 0 here: W4' = -I^-3 EL|_(W4'=0)
    D = [[W[k]] for k in range(5)]
    for j in range(1, 6):
        for k in range(0, 6 - j):
            if k + j == 5 and k == 4:
                D[k].append(sp.zeros(len(W[0]), 1))
                continue
            prev = D[k + 1][j - 1] - _leibniz(nab, D[0], D[k], j - 1)
            D[k].append(keep(f"dW{k}_{j}", prev))
    Om = D[0]
    IOm = [I_(Om[j]) for j in range(5)]
    # the wrench I W1 = I Omega' - ad_Omega^T I Omega and its derivatives
    tau = [keep(f"tau{j}", I_(Om[j + 1]) - _leibniz(ops.coad, IOm, Om, j)) for j in range(5)]
    p = [keep(f"p{j}", I_(tau[j + 1] + lam * tau[j])) for j in range(4)]
    q = [keep(f"q{j}", lam * p[j] - p[j + 1]) for j in range(3)]
    # Pi = -I q' - I ad_Omega q + ad_q^T I Omega
    Pi = [
        keep(f"Pi{j}", -I_(q[j + 1]) - I_(_leibniz(ops.bracket, Om, q, j))
             + _leibniz(lambda a, b: ops.coad(b, a), q, IOm, j))
        for j in range(2)
    ]
    rest = Pi[1] - ops.coad(Pi[0], Om[0])
    return -ops.solve3(rest)


def top_derivative(inertia: Inertia, W: list[sp.Matrix], lam: sp.Expr,
                   chain: _Chain | None = None) -> sp.Matrix:
    """``dW4/dt`` of the minimum-command system at the jets ``W = [W0..W4]``.

    Parameters
    ----------
    inertia : Inertia
        The metric (symbolic or exact rational J).
    W : list of sympy.Matrix, shape=[5][3, 1]
    lam : the actuator bandwidth ``1/C``.
    chain : if given, every vector is an intermediate of it (the generated code);
        otherwise the expressions are returned inline (exact evaluation).
    """
    keep = chain.vec if chain else (lambda name, e: e)
    return _top(_so3_ops(inertia), W, lam, keep)


def min_command_system(inertia: Inertia) -> FirstOrderSystem:
    """The first-order system ``min_command`` (layout in :mod:`sasaki.layouts`)."""
    fn = FUNCTIONALS["min_command"]
    fields = state_symbols(tuple(LAYOUTS["min_command"]))
    W = [fields[f"W{k}"] for k in range(5)]
    chain = _Chain()
    lam = param_symbol("lam")
    chain.defs.append((lam, 1 / param_symbol("C")))
    top = top_derivative(inertia, W, lam, chain)
    rhs = {f"W{k}": W[k + 1] - inertia.nabla(W[0], W[k]) for k in range(4)}
    rhs["W4"] = chain.vec("W4dot", top)
    return build_system(
        "min_command", inertia, rhs, fields, fn.label, fn.doc,
        # a deep chain: its Jacobian needs named derivatives (codegen.core.jacobian_named)
        extra={"intermediates": tuple(chain.defs), "named_jacobian": True},
    )


def verify(derive, inertia_keys: tuple[str, ...] = ("rational0", "rational1", "identity"),
           points: int = 4, seed: int = 0) -> int:
    """Raise unless :func:`top_derivative` equals the engine's ``dW4/dt`` exactly.

    Returns the number of points checked.  ``derive(name, inertia_key)`` is
    the engine's derivation (:func:`sasaki.derive.pipeline.derive`, passed in:
    the pipeline imports this module); both sides are evaluated at random
    rational jets and ``lam`` with exact arithmetic.
    """
    checked = 0
    for key in inertia_keys:
        d = derive("min_command", key)
        W = [d.state_fields[f"W{k}"] for k in range(5)]
        lam = param_symbol("lam")
        chain = _Chain()
        ours = chain.vec("W4dot", top_derivative(d.space.inertia, W, lam, chain))
        engine = d.vector_rhs["W4"]
        inputs = sorted(engine.free_symbols | {lam}, key=sp.default_sort_key)
        known = list(inputs)
        steps = []
        for sym, expr in chain.defs:  # the chain evaluated in order, exactly
            steps.append((sym, compile_exact(known, [expr])))
            known.append(sym)
        f_engine = compile_exact(inputs, list(engine))
        rng = random.Random(seed + len(key))
        for _ in range(points):
            _, vals = random_point(rng, inputs)
            args = [vals[s] for s in inputs]
            for sym, fn in steps:
                args.append(fn(*args)[0])
                vals[sym] = args[-1]
            mine, theirs = [vals[s] for s in ours], f_engine(*[vals[s] for s in inputs])
            if mine != list(theirs):
                raise AssertionError(
                    f"min_command: the Euler-Poincare form differs from the engine's "
                    f"derivation for inertia {key}: {mine} != {theirs}"
                )
            checked += 1
    return checked
