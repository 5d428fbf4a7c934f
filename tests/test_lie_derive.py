"""The generic Lie-algebra engine (sasaki.derive.lie): exact checks at random rational points.

so(3) through the generic engine against sasaki.derive.so3, the Levi-Civita
identities and curvature symmetries on so(3), se(3), se(2), the brackets read
off the matrix bases against the hand-known ones, the decoupling of the
rigid-body metric, and the offset metric as the Ad-transform of the
centre-of-mass metric.
"""

from __future__ import annotations

import random

import pytest
import sympy as sp

from sasaki.derive import so3 as so3_derive
from sasaki.derive.lie import (
    LeftInvariant,
    from_matrices,
    from_structure_constants,
    identity_metric,
    kirchhoff,
    rigid_body,
    se2,
    se3,
    so3,
    spd,
    symbolic_metric,
)
from sasaki.errors import InputError

ALGEBRAS = {"so3": so3, "se3": se3, "se2": se2}


def _q(rng: random.Random) -> sp.Rational:
    return sp.Rational(rng.randint(-9, 9), rng.randint(1, 7))


def _vec(rng: random.Random, n: int) -> sp.Matrix:
    return sp.Matrix([_q(rng) for _ in range(n)])


def _spd(rng: random.Random, n: int) -> sp.Matrix:
    """A full random SPD rational matrix, A A^T + I."""
    A = sp.Matrix(n, n, lambda i, j: _q(rng))
    return A * A.T + sp.eye(n)


def _rotation(rng: random.Random) -> sp.Matrix:
    """An exact rational rotation (Cayley transform of a rational skew matrix)."""
    A = so3_derive.hat(_vec(rng, 3))
    return (sp.eye(3) + A) * (sp.eye(3) - A).inv()


def _pose(R: sp.Matrix, p: sp.Matrix) -> sp.Matrix:
    g = sp.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    return g


def _zero(M: sp.Matrix) -> bool:
    return all(sp.expand(e) == 0 for e in M)


# --- so(3) through the generic engine equals derive/so3.py ---------------------


def test_so3_bracket_is_the_cross_product():
    g = so3()
    a, b = g.vector("a"), g.vector("b")
    assert _zero(g.bracket(a, b) - so3_derive.cross(a, b))
    assert g.hat(a) == so3_derive.hat(a)  # the hat basis of sasaki.layouts


def test_so3_nabla_equals_derive_so3_for_a_symbolic_inertia():
    """Same symbols J_ij, Jinv_ij: the two connections agree as polynomials."""
    L = LeftInvariant(so3(), symbolic_metric(3, "J"))
    inertia = so3_derive.symbolic_inertia()
    assert L.metric.I == inertia.J and L.metric.Iinv == inertia.Jinv
    xi, eta = so3().vector("xi"), so3().vector("eta")
    generic = L.nabla(xi, eta)
    assert generic.free_symbols >= set(inertia.Jinv) - {0}  # the metric terms are there
    assert _zero(generic - inertia.nabla(xi, eta))


@pytest.mark.parametrize("seed", range(4))
def test_so3_nabla_and_curvature_equal_derive_so3_at_rational_points(seed):
    rng = random.Random(seed)
    J = _spd(rng, 3)
    L = LeftInvariant(so3(), spd(J, name="J"))
    inertia = so3_derive.rational_inertia(J)
    x, y, z = (_vec(rng, 3) for _ in range(3))
    assert L.nabla(x, y) == inertia.nabla(x, y)
    assert L.curvature(x, y, z) == inertia.curvature(x, y, z)
    assert L.curvature(x, y, z) != sp.zeros(3, 1)


def test_so3_curvature_equals_derive_so3_for_a_symbolic_inertia():
    rng = random.Random(11)
    L = LeftInvariant(so3(), symbolic_metric(3, "J"))
    inertia = so3_derive.symbolic_inertia()
    x, y, z = (_vec(rng, 3) for _ in range(3))
    assert _zero(L.curvature(x, y, z) - inertia.curvature(x, y, z))


def test_so3_bi_invariant_curvature_is_minus_a_quarter_double_bracket():
    g = so3()
    L = LeftInvariant(g, identity_metric(3))
    x, y, z = g.vector("x"), g.vector("y"), g.vector("z")
    assert _zero(L.nabla(x, y) - g.bracket(x, y) / 2)
    assert _zero(L.curvature(x, y, z) + g.bracket(g.bracket(x, y), z) / 4)


# --- the Levi-Civita identities and the curvature's symmetries ------------------


def _random_left_invariant(name: str, seed: int) -> tuple[LeftInvariant, random.Random]:
    rng = random.Random(seed)
    g = ALGEBRAS[name]()
    return LeftInvariant(g, spd(_spd(rng, g.dim))), rng


@pytest.mark.parametrize("name", sorted(ALGEBRAS))
def test_nabla_is_torsion_free_and_metric(name):
    L, rng = _random_left_invariant(name, 3)
    for _ in range(3):
        x, y, z = (_vec(rng, L.dim) for _ in range(3))
        assert L.nabla(x, y) - L.nabla(y, x) == L.algebra.bracket(x, y)
        assert L.inner(L.nabla(x, y), z) + L.inner(y, L.nabla(x, z)) == 0


def test_metric_identity_sees_a_connection_that_is_not_levi_civita():
    """1/2 [x, y] is torsion-free but not metric for a se(3) metric: the check fails on it."""
    L, rng = _random_left_invariant("se3", 5)
    x, y, z = (_vec(rng, 6) for _ in range(3))
    half = L.algebra.bracket
    assert L.inner(half(x, y) / 2, z) + L.inner(y, half(x, z) / 2) != 0


@pytest.mark.parametrize("name", sorted(ALGEBRAS))
def test_curvature_symmetries(name):
    L, rng = _random_left_invariant(name, 7)
    R, ip = L.curvature, L.inner
    x, y, z, w = (_vec(rng, L.dim) for _ in range(4))
    assert R(x, y, z) == -R(y, x, z)
    assert ip(R(x, y, z), w) == -ip(R(x, y, w), z)
    assert R(x, y, z) + R(y, z, x) + R(z, x, y) == sp.zeros(L.dim, 1)  # first Bianchi
    assert ip(R(x, y, z), w) == ip(R(z, w, x), y)  # pair symmetry, from the three above
    assert R(x, y, z) != sp.zeros(L.dim, 1)


def test_symbolic_metric_substituted_equals_the_concrete_metric():
    rng = random.Random(13)
    g = se2()
    value = _spd(rng, 3)
    symbolic = LeftInvariant(g, symbolic_metric(3))
    concrete = LeftInvariant(g, spd(value))
    x, y = _vec(rng, 3), _vec(rng, 3)
    sub = symbolic.metric.substitute(value)
    assert symbolic.nabla(x, y).subs(sub) == concrete.nabla(x, y)


# --- structure constants from the matrix bases ----------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_se3_brackets_are_the_hand_known_ones(seed):
    rng = random.Random(seed)
    g = se3()
    x, y = _vec(rng, 6), _vec(rng, 6)
    w1, v1, w2, v2 = x[:3, 0], x[3:, 0], y[:3, 0], y[3:, 0]
    cross = so3_derive.cross
    expected = sp.Matrix([*cross(w1, w2), *(cross(w1, v2) - cross(w2, v1))])
    assert g.bracket(x, y) == expected
    assert g.hat(g.bracket(x, y)) == g.hat(x) * g.hat(y) - g.hat(y) * g.hat(x)
    assert g.hat(x)[:3, 3] == v1 and g.hat(x)[:3, :3] == so3_derive.hat(w1)


def test_se3_basis_brackets():
    g = se3()
    e = [sp.Matrix([int(k == i) for k in range(6)]) for i in range(6)]
    assert g.bracket(e[0], e[1]) == e[2]  # [omega_x, omega_y] = omega_z
    assert g.bracket(e[0], e[4]) == e[5]  # [omega_x, v_y] = v_z
    assert g.bracket(e[4], e[0]) == -e[5]
    assert g.bracket(e[3], e[4]) == sp.zeros(6, 1)  # translations commute


def test_se2_brackets_are_the_hand_known_ones():
    g = se2()
    e = [sp.Matrix([int(k == i) for k in range(3)]) for i in range(3)]
    assert g.bracket(e[0], e[1]) == e[2]
    assert g.bracket(e[0], e[2]) == -e[1]
    assert g.bracket(e[1], e[2]) == sp.zeros(3, 1)
    rng = random.Random(2)
    x, y = _vec(rng, 3), _vec(rng, 3)
    Jrot = sp.Matrix([[0, -1], [1, 0]])
    expected = sp.Matrix([0, *(x[0] * Jrot * y[1:, 0] - y[0] * Jrot * x[1:, 0])])
    assert g.bracket(x, y) == expected


def test_structure_constants_round_trip_and_Ad_is_an_automorphism():
    rng = random.Random(4)
    g = se3()
    abstract = from_structure_constants(g.structure.tolist(), name="se3 abstract")
    x, y = _vec(rng, 6), _vec(rng, 6)
    assert abstract.bracket(x, y) == g.bracket(x, y)
    Ad = g.Ad(_pose(_rotation(rng), _vec(rng, 3)))
    assert Ad * g.bracket(x, y) == g.bracket(Ad * x, Ad * y)


def test_bad_bases_and_constants_are_refused_by_name():
    E01, E10 = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([[0, 0], [1, 0]])
    with pytest.raises(InputError, match="not closed under the commutator"):  # diag(1, -1)
        from_matrices([E01, E10], name="pair")
    with pytest.raises(InputError, match="linearly dependent"):
        from_matrices([E01, 2 * E01])
    with pytest.raises(InputError, match="square matrices"):
        from_matrices([sp.Matrix([[1, 2]])])
    C = [[[0] * 3 for _ in range(3)] for _ in range(3)]
    C[0][1][2] = 1  # not antisymmetric
    with pytest.raises(InputError, match="antisymmetric"):
        from_structure_constants(C)
    C[1][0][2] = -1
    C[0][2][0], C[2][0][0] = 1, -1  # [e0, e1] = e2, [e0, e2] = e0: Jacobi fails
    with pytest.raises(InputError, match="Jacobi"):
        from_structure_constants(C)
    with pytest.raises(InputError, match="no matrix basis"):
        from_structure_constants(se2().structure.tolist()).hat(sp.Matrix([1, 0, 0]))


# --- the rigid-body metrics on se(3) --------------------------------------------


def test_rigid_body_decouples_and_its_rotation_block_is_so3():
    """diag(J, m I3): nabla of translations is 0, the rotation part is SO(3)'s with J.

    For full twists: the rotation part of nabla_xi eta is nabla^J_{w1} w2 and the
    translation part w1 x v2 (the flat connection of the position, in the body frame).
    """
    inertia = so3_derive.symbolic_inertia()
    m = sp.Symbol("m", positive=True)
    L = LeftInvariant(se3(), rigid_body(inertia.J, m, Jinv=inertia.Jinv))
    x, y = se3().vector("x"), se3().vector("y")
    w1, v1, w2, v2 = x[:3, 0], x[3:, 0], y[:3, 0], y[3:, 0]
    zero3 = sp.zeros(3, 1)
    assert _zero(L.nabla(sp.Matrix([*zero3, *v1]), sp.Matrix([*zero3, *v2])))
    n = L.nabla(x, y)
    assert _zero(n[:3, 0] - inertia.nabla(w1, w2))
    assert _zero(n[3:, 0] - so3_derive.cross(w1, v2))


def test_anisotropic_added_mass_couples_translations():
    rng = random.Random(8)
    J, J_a, M_a = _spd(rng, 3), _spd(rng, 3), _spd(rng, 3)
    metric = kirchhoff(J, 3, J_a, M_a)
    assert metric.I == sp.diag(J + J_a, 3 * sp.eye(3) + M_a)
    assert metric.I * metric.Iinv == sp.eye(6)
    L = LeftInvariant(se3(), metric)
    v1, v2 = sp.Matrix([0, 0, 0, *_vec(rng, 3)]), sp.Matrix([0, 0, 0, *_vec(rng, 3)])
    assert L.nabla(v1, v2) != sp.zeros(6, 1)
    isotropic = LeftInvariant(se3(), kirchhoff(J, 3, J_a, 2 * sp.eye(3)))
    assert isotropic.nabla(v1, v2) == sp.zeros(6, 1)


def test_offset_metric_is_the_centre_of_mass_metric_seen_from_the_offset():
    """I_offset = Ad_h^T I_cm Ad_h with h = (I, c); h^-1 = (I, -c) does not give it.

    The reference frame is g = g_cm h (the reference point at c from the centre
    of mass, body frame), so its twist xi maps to the centre of mass's Ad_h xi.
    """
    rng = random.Random(9)
    J = _spd(rng, 3)
    m = sp.Symbol("m", positive=True)
    c = sp.Matrix(sp.symbols("c_0:3", real=True))
    offset, cm = rigid_body(J, m, offset=c), rigid_body(J, m)
    g = se3()
    Ad_h, Ad_hinv = g.Ad(_pose(sp.eye(3), c)), g.Ad(_pose(sp.eye(3), -c))
    assert _zero(offset.I - Ad_h.T * cm.I * Ad_h)
    assert not _zero(offset.I - Ad_hinv.T * cm.I * Ad_hinv)
    # the parallel-axis theorem in the rotation block
    assert _zero(offset.I[:3, :3] - (J + m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)))
    assert _zero(offset.I * offset.Iinv - sp.eye(6))


def test_offset_connection_is_the_ad_transform_of_the_centre_of_mass_one():
    rng = random.Random(10)
    J, c = _spd(rng, 3), _vec(rng, 3)
    g = se3()
    Ad_h = g.Ad(_pose(sp.eye(3), c))
    L_off = LeftInvariant(g, rigid_body(J, 2, offset=c))
    L_cm = LeftInvariant(g, rigid_body(J, 2))
    x, y = _vec(rng, 6), _vec(rng, 6)
    assert L_off.nabla(x, y) == Ad_h.inv() * L_cm.nabla(Ad_h * x, Ad_h * y)
    assert L_off.nabla(x, y) != L_cm.nabla(x, y)  # the offset does couple


# --- validation ----------------------------------------------------------------


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: spd([[1, 2], [3, 4]], name="Q"), r"Q must be symmetric: entry \(0, 1\)"),
        (lambda: spd([[1, 2], [2, 1]], name="Q"),
         r"Q must be positive definite: .* 2x2 minor is -3"),
        (lambda: spd([[1.5, 0], [0, 1]]), "float entry 1.5"),
        (lambda: spd([[1, 0, 0]]), "must be square"),
        (lambda: spd([[1, sp.I], [sp.I, 1]]), "non-real entry I"),
        (lambda: identity_metric(0), "positive integer, got 0"),
        (lambda: rigid_body(sp.eye(3), -1), "rigid_body: m must be a positive mass"),
        (lambda: rigid_body(sp.diag(1, 2, -3), 1), r"rigid_body: J must be positive definite"),
        (lambda: rigid_body(sp.eye(3), 1, offset=[1, 2]), "offset must be a 3-vector"),
        (lambda: kirchhoff(sp.eye(3), 1, sp.eye(3), [[1, 1, 0], [0, 1, 0], [0, 0, 1]]),
         "kirchhoff: M_a must be symmetric"),
        (lambda: kirchhoff(sp.eye(3), 1, sp.eye(3), -2 * sp.eye(3)),
         r"kirchhoff: m I3 \+ M_a must be positive definite"),
        (lambda: LeftInvariant(se3(), identity_metric(3)), "give a 6x6 metric"),
        (lambda: symbolic_metric(2).substitute([[1, 0], [0, 0]]), "value of I must be positive"),
        (lambda: spd(sp.eye(2), Iinv=2 * sp.eye(2)), "is not its inverse"),
    ],
)
def test_bad_metrics_are_refused_by_name(call, message):
    with pytest.raises(InputError, match=message):
        call()
