"""The minimum-command system on a matrix Lie group, verified against the engine.

On a matrix Lie group with a left-invariant metric ``I`` (SE(3), SE(2)) the
derivation of :mod:`sasaki.derive.min_command` holds with ``ad`` in place of the
cross product: the wrench ``w = I W1 = I xidot - ad_xi^T I xi``,
``mu = wdot + lam w``, ``p = I mu``, ``q = lam p - pdot``,

    Pi = -I qdot - I ad_xi q + ad_q^T I xi,    Pidot = ad_xi^T Pi

(on so(3) ``ad_x y = x x y`` and ``ad_x^T m = m x x``, which gives SO(3)'s
form).  :func:`group_min_command_system` builds it by SO(3)'s ``_top`` on the
group's structured chain (:class:`sasaki.derive.lie.systems.GroupChain`: every
``I x``, bracket and ``nabla`` a named vector) with symbolic ``I``, ``Iinv``;
:func:`verify_group` checks every row exactly against the engine's derivation of
the same Lagrangian on the group (:func:`sasaki.derive.lie.systems.engine`,
through :class:`~sasaki.derive.lie.adapter.LieJetGeometry`) with rational
metrics, and :func:`verify_group_natural` its boundary term ``b_2 = I^3 (W2 -
nabla_W0 W1 + lam W1)`` (a free wrench end: ``M = 0``).

Apart from :mod:`sasaki.derive.min_command` because it reads
:mod:`sasaki.derive.lie.systems`, which reads the SO(3) normal forms of
:mod:`sasaki.derive.pipeline`, which builds SO(3)'s minimum-command system.
"""
from __future__ import annotations

import random

import sympy as sp

from sasaki.layouts import LAYOUTS

from ..first_order import FirstOrderSystem, Param
from ..functionals import FUNCTIONALS, param_symbol
from ..min_command import _Ops, _top
from .connection import LeftInvariant
from .instances import ALGEBRAS
from .metric import Metric, symbolic_metric
from .systems import GroupChain, _evaluate, engine, group_fields, rational_metric

__all__ = ["group_top_derivative", "group_min_command_system", "verify_group",
           "verify_group_natural", "GROUP_VERIFY_METRICS"]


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
        extra={"intermediates": tuple(chain.defs), "source": "sasaki.derive.lie.min_command",
               "named_jacobian": "reverse", "algebra": algebra},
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
    from ..functionals import command_velocity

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
