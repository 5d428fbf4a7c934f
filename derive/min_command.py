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
same derivation holds with ``ad`` in place of the cross product: the wrench
``w = I W1 = I xidot - ad_xi^T I xi``, ``mu = wdot + lam w``, ``p = I mu``,
``q = lam p - pdot``,

    Pi = -I qdot - I ad_xi q + ad_q^T I xi,    Pidot = ad_xi^T Pi

(on so(3) ``ad_x y = x x y`` and ``ad_x^T m = m x x``, which gives the
display above).  :func:`group_min_command_system` builds it on the group's
structured chain (:class:`sasaki.derive.lie.systems.GroupChain`: every ``I
x``, bracket and ``nabla`` a named vector) with symbolic ``I``, ``Iinv``;
:func:`verify_group` checks every row exactly against the engine's
derivation of the same Lagrangian on the group
(:func:`sasaki.derive.lie.systems.engine`, through
:class:`~sasaki.derive.lie.adapter.LieJetGeometry`) with rational metrics, and
:func:`verify_group_natural` its boundary term ``b_2 = I^3 (W2 - nabla_W0 W1
+ lam W1)`` (a free wrench end: ``M = 0``).  The SO(3) system is built by
the same :func:`_top` with the cross products (its generated files unchanged).
"""
from __future__ import annotations

import random
from collections.abc import Callable
from math import comb
from typing import NamedTuple

import sympy as sp

from sasaki.layouts import LAYOUTS

from .exact import compile_exact, random_point
from .first_order import FirstOrderSystem, Param, build_system, state_symbols
from .functionals import FUNCTIONALS, param_symbol
from .lie.connection import LeftInvariant
from .lie.instances import ALGEBRAS
from .lie.metric import Metric, symbolic_metric
from .lie.systems import GroupChain, _evaluate, engine, group_fields, rational_metric
from .so3 import Inertia, cross

__all__ = ["min_command_system", "top_derivative", "group_top_derivative",
           "group_min_command_system", "verify", "verify_group", "verify_group_natural",
           "GROUP_VERIFY_METRICS",
           "LATEX"]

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


def _group_ops(chain) -> _Ops:
    """:class:`_Ops` of a group's structured chain (:class:`sasaki.derive.lie.systems`
    ``GroupChain``): every ``I x``, bracket and ``nabla`` a named, memoised vector."""
    alg, metric = chain.algebra, chain.metric

    def solve3(r):
        for i in range(3):
            r = chain.vec(f"_Iinv{i}r", metric.Iinv * r)
        return r

    return _Ops(chain.times_I, chain.bracket, lambda m, x: alg.ad(x).T * m, chain.nabla,
                solve3)


def group_top_derivative(chain: GroupChain, W: list[sp.Matrix], lam: sp.Expr) -> sp.Matrix:
    """``dW4/dt`` of the minimum-command system on a matrix Lie group, named on ``chain``.

    Parameters
    ----------
    chain : GroupChain
        The structured chain of the group's algebra and metric
        (:class:`sasaki.derive.lie.systems.GroupChain`; the metric symbolic or
        exact rational); every vector becomes one of its intermediates.
    W : list of sympy.Matrix, shape=[5][d, 1]
        The jets ``W0..W4``.
    lam : the actuator bandwidth ``1/C``.
    """
    return chain.vec("W4dot", _top(_group_ops(chain), W, lam, chain.vec))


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


def group_min_command_system(group: str, metric: Metric | None = None) -> FirstOrderSystem:
    """The first-order system ``<prefix>_min_command`` on ``group`` ("SE3", "SE2").

    ``g' = g hat(W0)``, ``W_k' = W_{k+1} - nabla_{W0} W_k`` (k < 4) and ``W4'``
    of :func:`group_top_derivative`, with symbolic ``I``, ``Iinv`` unless
    ``metric`` is given; parameters ``I``, ``Iinv``, ``C``
    (:data:`sasaki.layouts.PARAMS`).
    """
    name = f"{group.lower()}_min_command"
    algebra = ALGEBRAS[group]()
    metric = metric or symbolic_metric(algebra.dim, "I")
    fields = group_fields(name)
    W = [fields[f"W{k}"] for k in range(5)]
    chain = GroupChain(algebra, metric)
    lam, C = param_symbol("lam"), param_symbol("C")
    chain.defs.append((lam, 1 / C))
    top = group_top_derivative(chain, W, lam)
    rhs: list[sp.Expr] = list(fields["g"] * algebra.hat(W[0]))
    for k in range(4):
        rhs.extend(list(W[k + 1] - chain.nabla(W[0], W[k])))
    rhs.extend(list(top))
    layout = tuple(LAYOUTS[name])
    fn = FUNCTIONALS["min_command"]
    params = (Param("I", metric.I.shape, tuple(metric.I)),
              Param("Iinv", metric.Iinv.shape, tuple(metric.Iinv)), Param("C", (), (C,)))
    return FirstOrderSystem(
        name=name, layout=layout, state=tuple(s for f, _ in layout for s in fields[f]),
        params=params, rhs=tuple(rhs), rotations=(("g", tuple(W[0])),), label=fn.label,
        doc=(f"Minimum-command trajectories of the actuated body on {group}: critical "
             "points of 1/2 int |M|_I^2, M = I (C (W2 - nabla_W0 W1) + W1) / K."),
        extra={"intermediates": tuple(chain.defs), "source": "sasaki.derive.min_command",
               "named_jacobian": "adjoint", "algebra": algebra},
        group=group,
    )


#: the rational metrics the group systems are verified on (``make derive``); the
#: tests add the others of :func:`sasaki.derive.lie.systems.rational_metric`
GROUP_VERIFY_METRICS: dict[str, tuple[str, ...]] = {"SE3": ("spd",), "SE2": ("spd", "spd3")}


def verify_group(group: str, built: FirstOrderSystem | None = None, metrics=None,
                 points: int = 3, seed: int = 0) -> int:
    """Raise unless the built system equals the engine's derivation on ``group``, exactly.

    ``built`` (default :func:`group_min_command_system` with symbolic ``I``) is
    evaluated with each rational metric (names for
    :func:`~sasaki.derive.lie.systems.rational_metric`, default
    :data:`GROUP_VERIFY_METRICS`, or :class:`Metric` objects) substituted for
    ``I``, ``Iinv``, at ``points`` random rational states and ``C``, against
    ``g hat(W0)``, ``W_{k+1} - nabla_{W0} W_k`` and ``W5 - nabla_{W0} W4``
    with the engine's solved top jet ``W5`` (:func:`sasaki.derive.lie.systems.engine`
    of the functional ``min_command``).  Returns the points checked.
    """
    built = built or group_min_command_system(group)
    algebra = ALGEBRAS[group]()
    sym = symbolic_metric(algebra.dim, "I")
    lam, C = param_symbol("lam"), param_symbol("C")
    fields = group_fields(built.name)
    checked = 0
    for which in metrics or GROUP_VERIFY_METRICS[group]:
        metric = which if isinstance(which, Metric) else rational_metric(group, which)
        msub = {s: v for S, V in ((sym.I, metric.I), (sym.Iinv, metric.Iinv))
                for s, v in zip(S, V)}
        jets, top = engine(group, "min_command", metric)[:2]
        nabla = LeftInvariant(algebra, metric).nabla
        rng = random.Random(f"{seed} {built.name} {metric.name}")
        for _ in range(points):
            pt = {s: sp.Rational(rng.randint(-20, 20), rng.randint(1, 9)) for s in built.state}
            pt[C] = sp.Rational(rng.randint(1, 9), rng.randint(1, 5))
            Wv = [fields[f"W{k}"].xreplace(pt) for k in range(5)]
            jet_pt = {s: v for k in range(5) for s, v in zip(jets[k], Wv[k])}
            jet_pt[lam] = 1 / pt[C]
            expect = list(fields["g"].xreplace(pt) * algebra.hat(Wv[0]))
            for k in range(5):
                nxt = Wv[k + 1] if k < 4 else top.xreplace(jet_pt)
                expect.extend(list(nxt - nabla(Wv[0], Wv[k])))
            got = _evaluate(built, {**pt, **msub})
            if got != expect:
                raise AssertionError(
                    f"{built.name}: the Euler-Poincare form differs from the engine's "
                    f"derivation for metric {metric.name!r}")
            checked += 1
    return checked


def verify_group_natural(group: str, metrics=None, points: int = 3, seed: int = 0) -> int:
    """Raise unless the engine's boundary terms on ``group`` give SO(3)'s natural
    condition: ``[b_0.xi + b_1.xi' + b_2.xi'']_0^T`` with ``delta W_1 = xi''`` where
    ``xi = xi' = 0`` (fixed pose and twist) and ``b_2 = I^3 (W_2 - nabla_{W_0} W_1 +
    lam W_1) = I^2 K M / C``, exactly, so a free-wrench end has ``M = 0``.

    Checked at ``points`` random rational jets for each metric (as :func:`verify_group`);
    returns the points checked.
    """
    from .functionals import command_velocity

    checked = 0
    for which in metrics or GROUP_VERIFY_METRICS[group]:
        metric = which if isinstance(which, Metric) else rational_metric(group, which)
        var, space = engine(group, "min_command", metric)[2:]
        b = var.boundary_coefficients("xi")
        xi = var.xi
        zero = {s: 0 for k in (0, 1) for s in xi[k]}
        if len(b) != 3 or var.delta("W", 1).xreplace(zero) != xi[2]:
            raise AssertionError(f"{group} min_command: the boundary terms are not "
                                 "b_0.xi + b_1.xi' + b_2.xi'' with delta W1 = xi''")
        I3 = space.inertia.J ** 3
        diff = b[2] - I3 * command_velocity(space)
        syms = sorted(diff.free_symbols, key=sp.default_sort_key)
        rng = random.Random(f"{seed} {group} natural {metric.name}")
        for _ in range(points):
            pt = {s: sp.Rational(rng.randint(-20, 20), rng.randint(1, 9)) for s in syms}
            if diff.xreplace(pt) != sp.zeros(*diff.shape):
                raise AssertionError(f"{group} min_command: b_2 is not I^3 (W2 - nabla_W0 W1 "
                                     f"+ lam W1) for metric {metric.name!r}")
            checked += 1
    return checked
