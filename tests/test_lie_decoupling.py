"""Exact decoupling of the SE(3) equations for a product metric, and its failure under coupling.

For ``I = diag(J, m I3)`` the kinetic-energy metric of a rigid body about its
centre of mass is the product of SO(3)'s metric of ``J`` and ``m`` times the
Euclidean metric, so an SE(3) cubic (quintic in tension, ...) is an SO(3)
cubic of ``J`` together with a Euclidean curve ``p(t)`` of the same
functional.  The Euclidean law is derived here from the functional
``int sum_m w_m |p^(m+1)|^2`` by :func:`sympy.calculus.euler.euler_equations`
(:func:`euclidean_law`): ``p'''' = 0`` for the cubic,
``p'''' = eps^2 p''`` in tension, ``p^(6) = eps2^2 p^(4) - eps1^2 p''`` for the
quintic in tension.

Every check is exact: the world-frame jets ``p, p', ..`` of the body-frame
system ``g' = g hat(W0)``, ``W_k' = ...`` are the Taylor coefficients of its
solution at a rational state (:func:`sasaki.derive.coordinates.taylor.ode_jets`
on the vector field compiled to Fractions), so a law holds when its residual
is exactly 0 and fails when it is not.

* the position of a rigid body's curve satisfies the Euclidean law, and the
  rotational jets' right-hand side is SO(3)'s system with ``J``
  (``sasaki.derive.pipeline.first_order_system``);
* with ``rigid_body(J_c, m, offset=c)`` the centre of mass ``p - R c``
  satisfies the law and the reference point ``p`` does not;
* with an anisotropic added mass (Kirchhoff) the position's law fails; with
  an isotropic one (a product again) it holds.

The equations are the generated systems': the first-order systems
``se3_<family>`` of :func:`sasaki.derive.lie.systems.group_system`, with
symbolic ``I`` and ``Iinv`` (what ``generated/numpy_se3_*.py`` is rendered
from), the metric substituted exactly.
"""
from __future__ import annotations

import functools
import random
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from sympy.calculus.euler import euler_equations

from sasaki.derive.coordinates.taylor import ode_jets
from sasaki.derive.exact import compile_exact
from sasaki.derive.functionals import eps_symbols
from sasaki.derive.lie import kirchhoff, rigid_body

pytestmark = pytest.mark.xdist_group("derive")

Q = sp.Rational
EPS = {
    "cubic": {},
    "cubic_tension": {"eps": Fraction(2, 3)},
    "quintic_tension": {"eps1": Fraction(3, 5), "eps2": Fraction(5, 4)},
}
#: The weights ``w_m`` of ``sum_m w_m |W_m|^2`` (as the paper's functionals).
WEIGHTS = {
    "cubic": lambda e: (0, 1),
    "cubic_tension": lambda e: (e["eps"] ** 2, 1),
    "quintic_tension": lambda e: (e["eps1"] ** 2, e["eps2"] ** 2, 1),
}
POINTS = 3


def _r(rng: random.Random, lo: int = -5, hi: int = 5, den: int = 4) -> Fraction:
    return Fraction(rng.randint(lo, hi), rng.randint(1, den))


def _inertia(rng: random.Random) -> sp.Matrix:
    """A full rational SPD 3x3 inertia."""
    A = sp.Matrix(3, 3, lambda i, j: Q(rng.randint(-4, 4), rng.randint(1, 3)))
    return A * A.T + sp.eye(3)


def _rotation(rng: random.Random) -> sp.Matrix:
    """A rational rotation: the Cayley transform of a rational axis."""
    a = [Q(rng.randint(-4, 4), rng.randint(1, 4)) for _ in range(3)]
    S = sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = (sp.eye(3) - S).inv() * (sp.eye(3) + S)
    assert R.T * R == sp.eye(3) and R.det() == 1
    return R


# --- the Euclidean law, from the functional -------------------------------------------------


def euclidean_law(weights) -> dict[int, sp.Expr]:
    """``{k: c_k}`` with ``sum_k c_k p^(k) = 0`` the EL equation of ``sum_m w_m (p^(m+1))^2``,
    normalised to ``c_top = 1``."""
    t = sp.Symbol("t")
    p = sp.Function("p")(t)
    L = sum(w * sp.diff(p, t, m + 1) ** 2 for m, w in enumerate(weights))
    (eq,) = euler_equations(L, [p], t)
    expr = sp.expand(eq.lhs - eq.rhs)
    top = 2 * len(weights)
    D = {k: sp.Symbol(f"d{k}") for k in range(top + 1)}
    for k in range(top, 0, -1):
        expr = expr.subs(sp.diff(p, t, k), D[k])
    coeffs = {k: expr.coeff(D[k]) for k in range(1, top + 1)}
    lead = coeffs[top]
    return {k: sp.nsimplify(c / lead) for k, c in coeffs.items() if c != 0}


def test_euclidean_laws_are_the_functionals():
    e, e1, e2 = sp.symbols("e e1 e2", positive=True)
    assert euclidean_law((0, 1)) == {4: 1}
    assert euclidean_law((e**2, 1)) == {4: 1, 2: -(e**2)}
    # by parts: -2 eps1^2 p'' + 2 eps2^2 p'''' - 2 p^(6) = 0
    assert euclidean_law((e1**2, e2**2, 1)) == {6: 1, 4: -(e2**2), 2: e1**2}


def law_residual(law: dict[int, sp.Expr], jets) -> list[Fraction]:
    """``sum_k c_k p^(k)`` for world-frame jets ``jets[k]`` (3-vectors of Fractions)."""
    out = [Fraction(0)] * 3
    for k, c in law.items():
        c = Fraction(int(sp.Rational(c).p), int(sp.Rational(c).q))
        out = [o + c * x for o, x in zip(out, jets[k])]
    return out


# --- the body-frame system and its exact jets -----------------------------------------------

@functools.cache
def _built(system: str):
    """The first-order system ``system`` with symbolic ``I``, as ``generated/`` renders it."""
    from sasaki.derive.lie.systems import group_system

    return group_system(system)


def _sequence(steps: list[tuple[sp.Symbol, sp.Expr]], args: list[sp.Symbol]):
    """``f(*args) -> dict`` evaluating ``sym = expr`` in order, each compiled exactly.

    The structured system's intermediates are kept as they are (inlining them
    would expand the metric's products); each step reads the arguments and the
    steps before it."""
    compiled = []
    for sym, expr in steps:
        free = sorted(expr.free_symbols, key=sp.default_sort_key)
        compiled.append((sym, free, compile_exact(free, [expr])))

    def run(*values):
        env = dict(zip(args, values))
        for sym, free, f in compiled:
            env[sym] = f(*[env[a] for a in free])[0]
        return env

    return run


@functools.cache
def _field(name: str, I: tuple, Iinv: tuple):  # noqa: E741
    built = _built(f"se3_{name}")
    values = {}
    for par in built.params:
        M = {"I": I, "Iinv": Iinv}.get(par.name)
        if M is not None:
            values.update(zip(par.symbols, M))
    eps = [eps_symbols[k] for k in EPS[name]]
    outs = sp.symbols(f"_rhs0:{len(built.rhs)}")
    steps = [(sym, sp.sympify(e).xreplace(values)) for sym, e in built.intermediates]
    steps += [(o, sp.sympify(r).xreplace(values)) for o, r in zip(outs, built.rhs)]
    run = _sequence(steps, list(built.state) + eps)

    def f(*y):
        env = run(*y)
        return [env[o] for o in outs]

    return list(built.state), f, len(built.layout) - 1


def se3_field(metric, name: str):
    """``(state symbols, exact rhs, number of jets)`` of the generated system ``se3_<name>``
    with ``metric`` substituted for its symbolic ``I`` and ``Iinv``: layout
    ``(g: 16, W0 .. Wn: 6 each)``."""
    return _field(name, tuple(metric.I), tuple(metric.Iinv))


def world_jets(metric, name: str, rng: random.Random, order: int):
    """``(R^(k), p^(k))``, ``k = 0..order``, along the solution from a random rational state."""
    state, f, n_jets = se3_field(metric, name)
    R0 = _rotation(rng)
    g0 = [Fraction(0)] * 16
    for i in range(3):
        for j in range(3):
            g0[4 * i + j] = Fraction(int(R0[i, j].p), int(R0[i, j].q))
        g0[4 * i + 3] = _r(rng)
    g0[15] = Fraction(1)
    y0 = np.array(g0 + [_r(rng) for _ in range(6 * n_jets)], dtype=object)
    eps = list(EPS[name].values())
    jets = ode_jets(lambda y: f(*y, *eps), y0, order)
    R = [[[jets[k][4 * i + j] for j in range(3)] for i in range(3)] for k in range(order + 1)]
    p = [[jets[k][4 * i + 3] for i in range(3)] for k in range(order + 1)]
    return R, p


def law_of(name: str) -> dict[int, sp.Expr]:
    return euclidean_law(WEIGHTS[name](EPS[name]))


# --- the checks ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["cubic", "cubic_tension", "quintic_tension"])
def test_rigid_body_position_follows_the_euclidean_law(name):
    rng = random.Random(f"decoupling {name}")
    metric = rigid_body(_inertia(rng), Q(7, 3))
    law = law_of(name)
    for _ in range(POINTS):
        _, p = world_jets(metric, name, rng, max(law))
        assert law_residual(law, p) == [0, 0, 0]
        assert any(x != 0 for k in (2, 3) for x in p[k])  # a curved path, not a line


def _so3_rhs(name: str, J: sp.Matrix):
    """SO(3)'s system ``name`` (``first_order_system``) with ``J``: ``f(R, W, eps) -> W rhs``."""
    from sasaki.derive.pipeline import first_order_system

    system = first_order_system(name)
    values = {}
    for par in system.params:
        M = {"J": J, "Jinv": J.inv()}.get(par.name)
        if M is not None:
            values.update({s: v for s, v in zip(par.symbols, M) if isinstance(s, sp.Symbol)})
    rhs = [sp.sympify(r).xreplace(values) for r in system.rhs[9:]]
    eps = [eps_symbols[k] for k in EPS[name]]
    return compile_exact(list(system.state) + eps, rhs)


@pytest.mark.parametrize("name", ["cubic", "quintic_tension"])
def test_rigid_body_rotation_is_the_so3_system_of_J(name):
    """The rotational rows of ``W_k'`` are SO(3)'s with ``J``, whatever the translation jets."""
    rng = random.Random(f"decoupling rotation {name}")
    J = _inertia(rng)
    state, f, n_jets = se3_field(rigid_body(J, Q(7, 3)), name)
    so3 = _so3_rhs(name, J)
    eps = list(EPS[name].values())
    for _ in range(POINTS):
        R0 = _rotation(rng)
        g0 = [Fraction(0)] * 16
        for i in range(3):
            for j in range(3):
                g0[4 * i + j] = Fraction(int(R0[i, j].p), int(R0[i, j].q))
        g0[15] = Fraction(1)
        W = [[_r(rng) for _ in range(6)] for _ in range(n_jets)]
        se3_out = f(*g0, *[x for w in W for x in w], *eps)[16:]
        R9 = [g0[4 * i + j] for i in range(3) for j in range(3)]
        so3_out = so3(*R9, *[x for w in W for x in w[:3]], *eps)
        assert [se3_out[6 * k + i] for k in range(n_jets) for i in range(3)] == so3_out


@pytest.mark.parametrize("name", ["cubic", "quintic_tension"])
def test_offset_centre_of_mass_follows_the_law_and_the_reference_point_does_not(name):
    rng = random.Random(f"decoupling offset {name}")
    c = sp.Matrix([Q(1, 2), Q(-1, 3), Q(2, 5)])
    metric = rigid_body(_inertia(rng), Q(3, 2), offset=c)
    law = law_of(name)
    cf = [Fraction(int(x.p), int(x.q)) for x in c]
    for _ in range(POINTS):
        R, p = world_jets(metric, name, rng, max(law))
        # p_cm = p - R c: the centre of mass sits at -c from the reference point
        p_cm = [[p[k][i] - sum(R[k][i][j] * cf[j] for j in range(3)) for i in range(3)]
                for k in range(len(p))]  # fmt: skip
        assert law_residual(law, p_cm) == [0, 0, 0]
        assert law_residual(law, p) != [0, 0, 0]


def test_anisotropic_added_mass_couples_the_position():
    rng = random.Random("decoupling kirchhoff")
    J, J_a = _inertia(rng), sp.diag(Q(1, 5), Q(1, 3), Q(1, 7))
    M_a = sp.Matrix([[Q(1, 2), Q(1, 5), 0], [Q(1, 5), 3, Q(-1, 7)], [0, Q(-1, 7), Q(7, 4)]])
    assert len(set(M_a.eigenvals())) == 3
    law = law_of("cubic")
    coupled = kirchhoff(J, Q(2), J_a, M_a)
    product = kirchhoff(J, Q(2), J_a, Q(3, 4) * sp.eye(3))  # isotropic: a product again
    for _ in range(POINTS):
        _, p = world_jets(coupled, "cubic", rng, 4)
        assert law_residual(law, p) != [0, 0, 0]
        _, p = world_jets(product, "cubic", rng, 4)
        assert law_residual(law, p) == [0, 0, 0]
