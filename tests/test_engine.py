"""The symbolic core: so(3) geometry, the variational engine, known results.

Identities that need ``J Jinv = I`` are decided exactly at random rational
points (``sasaki.derive.exact``): a nonzero polynomial vanishes at a random
rational point with negligible probability, and a wrong identity fails for
certain, so these tests can fail.
"""

from __future__ import annotations

import random
from fractions import Fraction

import pytest
import sympy as sp

from sasaki.derive.engine import Variational
from sasaki.derive.exact import ExactSO3, compile_exact, random_point, random_spd
from sasaki.derive.jets import JetSpace
from sasaki.derive.pipeline import derive, normal_forms
from sasaki.derive.so3 import cross, identity_inertia, symbolic_inertia, vec

# shares the derivation caches with the other derive-heavy tests (conftest.py)
pytestmark = pytest.mark.xdist_group("derive")


def _zero_on_constraint(exprs, seed=0, points=5, identity=False):
    exprs = list(exprs)
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=sp.default_sort_key)
    if not syms:
        return all(e == 0 for e in exprs)
    f = compile_exact(syms, exprs)
    rng = random.Random(seed)
    for _ in range(points):
        _, vals = random_point(rng, syms, identity=identity)
        if any(v != 0 for v in f(*[vals[s] for s in syms])):
            return False
    return True


I = symbolic_inertia()  # noqa: E741 - the paper calls the inertia I when J = I
a, b, c, d = vec("a"), vec("b"), vec("c"), vec("d")


def test_bi_invariant_identities_exact():
    """J = I: nabla = 1/2 x and R(A,B)C = -1/4 (A x B) x C (paper, TSO(3) section)."""
    E = identity_inertia()
    assert (E.nabla(a, b) - cross(a, b) / 2).applyfunc(sp.expand) == sp.zeros(3, 1)
    R = E.curvature(a, b, c) + cross(cross(a, b), c) / 4
    assert R.applyfunc(sp.expand) == sp.zeros(3, 1)


def test_general_J_reduces_to_bi_invariant():
    sub = {**I.substitute(sp.eye(3))}
    assert (I.nabla(a, b).xreplace(sub) - cross(a, b) / 2).applyfunc(sp.expand) == sp.zeros(3, 1)


def test_metric_compatibility_and_torsion_free():
    """<nabla_a b, c>_J + <b, nabla_a c>_J = 0 and nabla_a b - nabla_b a = a x b."""
    compat = I.inner(I.nabla(a, b), c) + I.inner(b, I.nabla(a, c))
    assert _zero_on_constraint([compat])
    torsion = I.nabla(a, b) - I.nabla(b, a) - cross(a, b)
    assert torsion.applyfunc(sp.expand) == sp.zeros(3, 1)  # holds without J Jinv = I


def test_curvature_symmetries():
    R = I.curvature
    assert _zero_on_constraint(list(R(a, b, c) + R(b, a, c)))  # antisymmetry
    assert _zero_on_constraint(list(R(a, b, c) + R(b, c, a) + R(c, a, b)))  # Bianchi
    pair = I.inner(R(a, b, c), d) - I.inner(R(c, d, a), b)  # pair symmetry
    skew = I.inner(R(a, b, c), d) + I.inner(R(a, b, d), c)
    assert _zero_on_constraint([pair, skew])


def test_symmetries_can_fail():
    """The exact check rejects a false identity (a test that cannot fail is a defect)."""
    R = I.curvature
    assert not _zero_on_constraint(list(R(a, b, c) - R(b, a, c)))


def test_exact_algebra_matches_symbolic():
    rng = random.Random(3)
    J = random_spd(rng)
    alg = ExactSO3(J)
    Jm = sp.Matrix(3, 3, lambda i, j: sp.Rational(J[i][j].numerator, J[i][j].denominator))
    sub = I.substitute(Jm)
    vals = {s: Fraction(rng.randint(-9, 9), rng.randint(1, 5)) for v in (a, b, c, d) for s in v}
    tv = {n: tuple(vals[s] for s in v) for n, v in zip("abcd", (a, b, c, d))}
    sym = I.nabla_curvature(d, a, b, c).xreplace(sub).xreplace(vals)
    ex = alg.nabla_curvature(tv["d"], tv["a"], tv["b"], tv["c"])
    assert tuple(Fraction(int(sp.fraction(x)[0]), int(sp.fraction(x)[1])) for x in sym) == ex


def test_euler_equation_from_kinetic_energy():
    """1/2 int |Omega|_J^2 gives Euler's equation J Omega' = J Omega x Omega (symbolic J)."""
    S = JetSpace(I, 2)
    W = S.W
    V = Variational(S, I.inner(W[0], W[0]) / 2, [], variation_order=2)
    EL = V.euler_lagrange("xi")
    Om, Omdot = W[0], W[1] - I.nabla(W[0], W[0])  # D(W0) = W1 - nabla_W0 W0 = Omega'
    assert (EL - (cross(I.J * Om, Om) - I.J * Omdot)).applyfunc(sp.expand) == sp.zeros(3, 1)


@pytest.mark.parametrize(
    "name",
    # the symbolic-J quintic derivation takes ~40 s: make test-slow
    ["cubic_tension", "sasaki_tso3", pytest.param("quintic_tension", marks=pytest.mark.slow)],
)
def test_symbolic_J_derivation_matches_normal_form(name):
    """The fully symbolic-J derivation agrees with the verified normal forms."""
    from sasaki.derive.pipeline import verify_normal_forms

    verify_normal_forms(name, normal_forms(name), "symbolic", points=3)


def test_every_system_reduces_to_bi_invariant_form():
    """J = I: the engine's own J = I derivation equals the normal forms at J = I."""
    from sasaki.derive.pipeline import verify_normal_forms

    for name in ("cubic_tension", "sasaki_tso3", "quintic_tension"):
        verify_normal_forms(name, normal_forms(name), "identity", points=3)


def test_cubic_bi_invariant_closed_form():
    """J = I cubic in tension: Omega''' + Omega x Omega'' = eps^2 Omega' (known result)."""
    d = derive("cubic_tension", "identity")
    W0, W1, W2 = (d.state_fields[f] for f in ("W0", "W1", "W2"))
    eps = sp.Symbol("eps", positive=True)
    # plain derivatives along the derived flow
    rhs = d.vector_rhs

    def D(e):
        out = sp.zeros(3, 1)
        for f, v in (("W0", W0), ("W1", W1), ("W2", W2)):
            out += e.jacobian(list(v)) * rhs[f]
        return out

    Om1 = rhs["W0"]
    Om2 = D(Om1)
    Om3 = D(Om2)
    res = (Om3 + cross(W0, Om2) - eps**2 * Om1).applyfunc(sp.expand)
    assert res == sp.zeros(3, 1)


def test_fixed_axis_quintic_reduces_to_scalar_ode():
    """Motion about one axis: theta^(6) = eps2^2 theta^(4) - eps1^2 theta^(2)."""
    d = derive("quintic_tension", "identity")
    th = sp.symbols("th1:6")
    axis = sp.Matrix([0, 0, 1])
    sub = {s: (th[k] * axis)[i] for k in range(5) for i, s in enumerate(d.state_fields[f"W{k}"])}
    e1, e2 = sp.Symbol("eps1", positive=True), sp.Symbol("eps2", positive=True)
    w4dot = d.vector_rhs["W4"].xreplace(sub).applyfunc(sp.expand)
    # W_k = theta^(k+1) e3 (J = I, nabla_W0 W_k = 0 for parallel vectors)
    assert w4dot == (e2**2 * th[3] - e1**2 * th[1]) * axis


def test_natural_boundary_conditions():
    from sasaki.derive.equations import natural_boundary_conditions

    lines = natural_boundary_conditions()
    assert any("Omega^{(2)}(0)" in s for s in lines)


def test_quintic_normal_form_is_the_covariant_equation():
    """D_t W4 is the theorem's right side rewritten (Bianchi), recomputed here."""
    nf = normal_forms("quintic_tension")["W4"]
    kinds = sorted((t.kind, tuple(x.name for x in t.atoms)) for _, t in nf.terms)
    assert all(k in ("atom", "R") for k, _ in kinds)  # no nabla R terms for quintics
