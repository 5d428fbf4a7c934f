"""The variational engine on any Lie algebra, through :class:`LieJetGeometry`.

Every expected value is derived by hand from the group's structure (the
cross product of so(3), the Kirchhoff equations of se(3), the flat
Euler-Lagrange law of a translating body), never read back from the engine,
and every comparison is exact: polynomials with rational coefficients,
evaluated at random rational points.
"""

from __future__ import annotations

import random

import pytest
import sympy as sp

from sasaki.derive.engine import Variational, solve_top_jets
from sasaki.derive.functionals import FUNCTIONALS, eps_symbols, make_space
from sasaki.derive.lie import LeftInvariant, kirchhoff, rigid_body, se3, so3, spd, symbolic_metric
from sasaki.derive.lie.adapter import LieJetGeometry
from sasaki.derive.so3 import cross, rational_inertia
from sasaki.errors import InputError

R = sp.Rational


def _rational(rng: random.Random) -> sp.Rational:
    return R(rng.randint(-20, 20), rng.randint(1, 9))


def _random_spd(rng: random.Random) -> sp.Matrix:
    """A full (no zero entry) rational SPD 3x3 matrix, ``A A^T + I``."""
    while True:
        A = sp.Matrix(3, 3, lambda i, j: _rational(rng))
        J = A * A.T + sp.eye(3)
        if all(x != 0 for x in J):
            return J


def _random_symmetric(rng: random.Random) -> sp.Matrix:
    A = sp.Matrix(3, 3, lambda i, j: R(rng.randint(-5, 5), rng.randint(1, 9)))
    return (A + A.T) / 4


def _derive(geometry, name: str):
    """The Euler-Lagrange expression of functional ``name`` and its solved top jets."""
    fn = FUNCTIONALS[name]
    space = fn.space(geometry)
    var = Variational(space, fn.lagrangian(space), [], True, fn.variation_order)
    el = var.euler_lagrange("xi")
    tops = {"W": space.bases["W"][fn.tops["W"]]}
    solved = solve_top_jets({"xi": el}, {"xi": "W"}, tops, geometry, canonical=space.canonical)
    return space, el, solved


def _same_at_rational_points(a: sp.Matrix, b: sp.Matrix, seed: int, points: int = 4) -> bool:
    syms = sorted(a.free_symbols | b.free_symbols, key=sp.default_sort_key)
    rng = random.Random(seed)
    for _ in range(points):
        point = {s: _rational(rng) for s in syms}
        if a.xreplace(point) != b.xreplace(point):
            return False
    return True


@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_so3_through_the_adapter_gives_inertias_top_jet_equations(name: str) -> None:
    rng = random.Random(f"so3-{name}")
    J = _random_spd(rng)
    via_inertia = _derive(rational_inertia(J), name)
    via_lie = _derive(LieJetGeometry(LeftInvariant(so3(), spd(J))), name)
    (s_a, el_a, sol_a), (s_b, el_b, sol_b) = via_inertia, via_lie
    assert [list(v) for v in s_a.W.jets] == [list(v) for v in s_b.W.jets]
    assert _same_at_rational_points(el_a, el_b, seed=1)
    assert sp.expand(el_a - el_b) == sp.zeros(3, 1)
    top = list(s_a.W[FUNCTIONALS[name].tops["W"]])
    assert set(sol_a.solution) == set(top) == set(sol_b.solution)
    solved_a = sp.Matrix([sol_a.solution[t] for t in top])
    solved_b = sp.Matrix([sol_b.solution[t] for t in top])
    assert _same_at_rational_points(solved_a, solved_b, seed=2)
    assert sol_a.scale == sol_b.scale


def test_so3_adapter_bracket_is_the_cross_product() -> None:
    geometry = LieJetGeometry(LeftInvariant(so3(), spd(sp.eye(3))))
    a, b = sp.Matrix([1, 2, 3]), sp.Matrix([-2, R(1, 2), 5])
    assert geometry.dim == 3
    assert geometry.bracket(a, b) == cross(a, b)


def _se3_cubic(eps: bool):
    rng = random.Random("se3-cubic")
    J, m = _random_spd(rng), R(5, 2)
    geometry = LieJetGeometry(LeftInvariant(se3(), rigid_body(J, m)))
    space, el, solved = _derive(geometry, "cubic_tension")
    if not eps:
        cubic = FUNCTIONALS["cubic_tension"].special["cubic"]
        el = el.xreplace(cubic)
    return J, m, space, el, solved


def _constant_rotation() -> sp.Matrix:
    """A rational rotation (Cayley transform of a rational axis)."""
    S = sp.Matrix([[0, -3, 2], [3, 0, -1], [-2, 1, 0]]) / 5
    Q = (sp.eye(3) - S).inv() * (sp.eye(3) + S)
    assert Q.T * Q == sp.eye(3)
    return Q


def test_se3_cubic_on_a_pure_translation_is_the_flat_law() -> None:
    """R constant, p(t) a polynomial: omega = 0, v = R^T p', and on translations
    the connection vanishes, so ``W_k = (0, R^T p^(k+1))``.  The Euler-Lagrange
    expression of ``1/2 (eps^2 m |v|^2 + m |v'|^2)`` is by hand
    ``(0, m (v''' - eps^2 v')) = (0, m R^T (p'''' - eps^2 p''))``."""
    J, m, space, el, solved = _se3_cubic(eps=True)
    eps = eps_symbols["eps"]
    t = sp.Symbol("t")
    p = sp.Matrix([t**5 / 3 - 2 * t**2, R(1, 7) * t**4 + t, 3 * t**5 - t**3 + R(1, 2)])
    Rot = _constant_rotation()
    for t0, e0 in ((R(1, 3), R(2)), (R(-5, 4), R(1, 3)), (R(2), R(0))):
        point = {eps: e0}
        for k in range(4):
            jet = Rot.T * sp.diff(p, t, k + 1).subs(t, t0)
            point.update({space.W[k][i]: 0 for i in range(3)})
            point.update({space.W[k][3 + i]: jet[i] for i in range(3)})
        flat = m * Rot.T * (sp.diff(p, t, 4) - e0**2 * sp.diff(p, t, 2)).subs(t, t0)
        assert el.xreplace(point) == sp.Matrix([0, 0, 0, *flat])
        # the solved top jet: v''' = eps^2 v' when the rotation is still
        top = [solved.solution[space.W[3][i]].xreplace(point) for i in range(6)]
        expected_top = Rot.T * (e0**2 * sp.diff(p, t, 2)).subs(t, t0)
        assert top == [0, 0, 0, *expected_top]


def test_se3_cubic_without_translation_is_so3s_with_J() -> None:
    J, m, space, el, _ = _se3_cubic(eps=True)
    still = {space.W[k][3 + i]: 0 for k in range(4) for i in range(3)}
    rot = el.xreplace(still)
    _, el_so3, _ = _derive(rational_inertia(J), "cubic_tension")
    # SE(3)'s rotational jets W{k}_0..2 are SO(3)'s jet symbols
    assert _same_at_rational_points(rot[:3, 0], el_so3, seed=3)
    assert sp.expand(rot[:3, 0] - el_so3) == sp.zeros(3, 1)
    assert sp.expand(rot[3:, 0]) == sp.zeros(3, 1)


def _kirchhoff_geometry() -> LieJetGeometry:
    rng = random.Random("kirchhoff")
    J = _random_spd(rng)
    M_a = sp.diag(R(1, 2), R(3), R(7, 4)) + _random_symmetric(rng) / 10
    J_a = _random_symmetric(rng) / 10
    assert len(set(M_a.eigenvals())) == 3  # anisotropic added mass
    return LieJetGeometry(LeftInvariant(se3(), kirchhoff(J, R(2), J_a, M_a)))


def _kirchhoff_rhs(metric: sp.Matrix, xi: sp.Matrix) -> sp.Matrix:
    """``ad_xi^T I xi`` written from se(3)'s bracket: with ``(Pi, P) = I (omega, v)``,
    ``Pi' = Pi x omega + P x v`` and ``P' = P x omega`` (Kirchhoff's equations)."""
    mu = metric * xi
    Pi, P, omega, v = mu[:3, 0], mu[3:, 0], xi[:3, 0], xi[3:, 0]
    return sp.Matrix([*(cross(Pi, omega) + cross(P, v)), *cross(P, omega)])


def test_se3_geodesic_is_w1_zero_covariantly() -> None:
    """``1/2 int |W_0|^2``: ``delta L = <W_0, xi' + [W_0, xi]>`` integrates to
    ``-(I W_0' - ad_{W_0}^T I W_0) = -I W_1`` (W_1 = W_0' - ad*_{W_0} W_0)."""
    geometry = _kirchhoff_geometry()
    space = make_space(geometry, 1, ())
    W = space.W
    var = Variational(space, geometry.inner(W[0], W[0]) / 2, [], True, 2)
    el = var.euler_lagrange("xi")
    assert sp.expand(el + geometry.J * W[1]) == sp.zeros(6, 1)


def test_se3_geodesic_plain_form_is_euler_poincare() -> None:
    """On ``W_1 = 0`` the engine's total derivative gives ``xi-dot``; times I it
    is Kirchhoff's ``ad_xi^T I xi``, and so is ``I ad*_xi xi`` of derive.lie."""
    geometry = _kirchhoff_geometry()
    space = make_space(geometry, 1, ())
    W = space.W
    xi_dot = space.D(W[0]).xreplace({s: 0 for s in W[1]})
    expected = _kirchhoff_rhs(geometry.J, W[0])
    assert sp.expand(geometry.J * xi_dot - expected) == sp.zeros(6, 1)
    assert sp.expand(geometry.J * geometry.ad_star(W[0], W[0]) - expected) == sp.zeros(6, 1)
    assert _same_at_rational_points(geometry.J * xi_dot, expected, seed=4)


def test_solving_top_jets_with_a_symbolic_metric_off_so3_is_refused() -> None:
    geometry = LieJetGeometry(LeftInvariant(se3(), symbolic_metric(6)))
    space = make_space(geometry, 1, ())
    eq = geometry.J * space.W[1]
    with pytest.raises(InputError, match="symbolic 6x6 metric"):
        solve_top_jets({"xi": eq}, {"xi": "W"}, {"W": space.W[1]}, geometry)
