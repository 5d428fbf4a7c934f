"""Exact fitting (derive/fitting.py), shared by the normal forms and the paper check.

Known coefficients are planted in random exact combinations and must come
back exactly; an inconsistent system must be refused; the modular solve
must agree with an independent exact rational elimination (sympy's
``Matrix.rref`` over the rationals); the libraries must have the sizes
counted by hand.
"""

from __future__ import annotations

import random
from fractions import Fraction

import pytest

sp = pytest.importorskip("sympy")

from sasaki.derive import fitting  # noqa: E402
from sasaki.derive.exact import ExactSO3, random_spd  # noqa: E402


def _rand_frac(rng: random.Random, big: int = 9) -> Fraction:
    return Fraction(rng.randint(-big, big), rng.randint(1, 7))


def _vec(rng):
    return tuple(_rand_frac(rng) for _ in range(3))


def test_to_mod_and_reconstruct_round_trip():
    rng = random.Random(0)
    for _ in range(200):
        x = Fraction(rng.randint(-(10**9), 10**9), rng.randint(1, 10**9))
        m = fitting.to_mod(x)
        assert 0 <= m < fitting.PRIME
        assert m * x.denominator % fitting.PRIME == x.numerator % fitting.PRIME
        assert fitting.reconstruct(m) == x
    assert fitting.to_mod(-1) == fitting.PRIME - 1


def test_reconstruct_gives_only_small_rationals_of_that_residue():
    rng = random.Random(1)
    bound = int((fitting.PRIME // 2) ** 0.5)
    for _ in range(200):
        a = rng.randrange(fitting.PRIME)
        x = fitting.reconstruct(a)
        if x is not None:
            assert abs(x.numerator) <= bound and x.denominator <= bound
            assert fitting.to_mod(x) == a


def _rref_reference(rows, rhs):
    """Leftmost-pivot solution with free columns 0, by sympy's exact rref."""
    M = sp.Matrix(
        [[sp.Rational(c.numerator, c.denominator) for c in (*r, b)] for r, b in zip(rows, rhs)]
    )
    R, piv = M.rref()
    n = M.cols - 1
    if n in piv:
        return None
    x = [Fraction(0)] * n
    for i, col in enumerate(piv):
        x[col] = Fraction(int(R[i, n].p), int(R[i, n].q))
    return x


@pytest.mark.parametrize("seed", range(6))
def test_modular_solve_agrees_with_exact_rref(seed):
    """Rank-deficient systems too: the same particular solution (pivots leftmost, free = 0)."""
    rng = random.Random(seed)
    n, rank = 7, 4
    basis = [[_rand_frac(rng) for _ in range(n)] for _ in range(rank)]
    # columns 2 and 5 depend on earlier ones: their coefficients must come out 0
    for r in basis:
        r[2] = r[0] - 2 * r[1]
        r[5] = Fraction(1, 3) * r[3] + r[4]
    rows = []
    for _ in range(10):
        c = [_rand_frac(rng) for _ in range(rank)]
        rows.append([sum(ci * b[j] for ci, b in zip(c, basis)) for j in range(n)])
    x_true = [_rand_frac(rng) for _ in range(n)]
    rhs = [sum(a * b for a, b in zip(r, x_true)) for r in rows]
    ref = _rref_reference(rows, rhs)
    xm = fitting.solve_mod(
        [[fitting.to_mod(c) for c in r] for r in rows], [fitting.to_mod(b) for b in rhs], n
    )
    got = [fitting.reconstruct(v) for v in xm]
    assert got == ref
    assert got[2] == 0 and got[5] == 0
    assert all(sum(a * b for a, b in zip(r, got)) == y for r, y in zip(rows, rhs))


def test_solve_mod_refuses_an_inconsistent_system():
    rows = [[1, 1], [2, 2]]
    assert fitting.solve_mod(rows, [1, 3], 2) is None
    assert fitting.solve_mod(rows, [1, 2], 2) == [1, 0]
    assert fitting.solve_mod([[0], [0]], [0, 5], 0 + 1) is None
    assert fitting.solve_mod([[], []], [0, 0], 0) == []


def _samples(rng, n_points, n_cols, coeffs, noise=None):
    for k in range(n_points):
        cols = [_vec(rng) for _ in range(n_cols)]
        y = tuple(sum(c * col[i] for c, col in zip(coeffs, cols)) for i in range(3))
        if noise is not None and k == noise:
            y = (y[0] + 1, y[1], y[2])
        yield cols, y


def test_fit_recovers_planted_coefficients():
    rng = random.Random(4)
    coeffs = [Fraction(3, 4), Fraction(0), Fraction(-7, 2), Fraction(1, 8), Fraction(5)]
    seen = []
    x = fitting.fit(_samples(rng, 4, 5, coeffs), 5, lambda x: seen.append(x) or True)
    assert x == coeffs and seen == [coeffs]


def test_fit_flags_inconsistent_and_unverified_fits():
    rng = random.Random(5)
    coeffs = [Fraction(1, 2), Fraction(2)]
    with pytest.raises(fitting.FitError, match="cannot represent"):
        fitting.fit(_samples(rng, 4, 2, coeffs, noise=2), 2, lambda x: True)
    with pytest.raises(fitting.FitError, match="fails at a fresh point"):
        fitting.fit(_samples(rng, 4, 2, coeffs), 2, lambda x: False)
    assert issubclass(fitting.FitError, ValueError)


def test_fit_never_returns_a_wrong_large_coefficient():
    """A coefficient beyond rational reconstruction cannot come back wrong: exact
    verification at fresh samples rejects whatever the reconstruction gives."""
    rng = random.Random(7)
    coeffs = [Fraction(10**25 + 1, 3), Fraction(1, 2)]
    fresh = list(_samples(rng, 3, 2, coeffs))

    def holds(x):
        return all(
            tuple(sum(c * col[i] for c, col in zip(x, cols)) for i in range(3)) == tuple(y)
            for cols, y in fresh
        )

    with pytest.raises(fitting.FitError):
        fitting.fit(_samples(rng, 4, 2, coeffs), 2, holds)


def test_modular_algebra_agrees_with_exact_algebra():
    rng = random.Random(6)
    alg = ExactSO3(random_spd(rng))
    malg = fitting.ModularSO3(alg)
    m = lambda v: tuple(fitting.to_mod(c) for c in v)  # noqa: E731
    for _ in range(5):
        a, b, c, d = (_vec(rng) for _ in range(4))
        assert malg.nabla(m(a), m(b)) == m(alg.nabla(a, b))
        assert malg.curvature(m(a), m(b), m(c)) == m(alg.curvature(a, b, c))
        assert malg.nabla_curvature(m(d), m(a), m(b), m(c)) == m(alg.nabla_curvature(d, a, b, c))


def test_eps_monomials_enumeration():
    e, e1, e2 = sp.symbols("eps eps1 eps2")
    # eps of weight 1 up to weight 4: 1, eps^2, eps^4
    assert fitting.eps_monomials({e: 1}, 4) == [(0, ()), (2, ((e, 2),)), (4, ((e, 4),))]
    # eps1 weight 2, eps2 weight 1, up to 6: even powers p1, p2 with 2 p1 + p2 <= 6
    got = fitting.eps_monomials({e1: 2, e2: 1}, 6)
    assert [w for w, _ in got] == [0, 2, 4, 4, 6, 6]
    assert got[2:4] == [(4, ((e1, 2),)), (4, ((e2, 4),))]
    assert got[4:] == [(6, ((e1, 2), (e2, 2))), (6, ((e2, 6),))]
    assert fitting.eps_monomials({}, 5) == [(0, ())]


def test_tensor_terms_counts():
    # fields a (weight 0), b (1), c (1); total weight 2, no tension:
    # atoms: none; R(x, y) z with x < y: pairs {ab, ac, bc} x z; weights wx+wy+wz = 2
    atoms = [("a", 0), ("b", 1), ("c", 1)]
    terms = fitting.tensor_terms(atoms, {2})
    kinds = [k for _, k, _ in terms]
    r = [args for _, k, args in terms if k == "R"]
    # (a,b)+b, (a,b)+c, (a,c)+b, (a,c)+c have weight 2; (b,c)+a has weight 2; others 3
    assert sorted(r) == sorted(
        [("a", "b", "b"), ("a", "c", "b"), ("a", "b", "c"), ("a", "c", "c"), ("b", "c", "a")]
    )
    # the lowest third slot first (the paper writes R(x, y) q')
    assert r[0] == ("b", "c", "a")
    # dR(d; x, y) z of weight 2: d, z among weight-0/1 with the pair
    n_dr = sum(
        1
        for d, wd in atoms
        for i, (x, wx) in enumerate(atoms)
        for y, wy in atoms[i + 1 :]
        for z, wz in atoms
        if wd + wx + wy + wz == 2
    )
    assert kinds.count("dR") == n_dr and kinds.count("atom") == 0
    # with eps (weight 1), weight 3 adds eps^2 times every weight-1 term, after the eps^0 ones
    e = sp.Symbol("eps")
    t3 = fitting.tensor_terms(atoms, {3}, {e: 1})
    with_eps = [t for t in t3 if t[0]]
    assert with_eps[:2] == [(((e, 2),), "atom", ("b",)), (((e, 2),), "atom", ("c",))]
    assert all(not t[0] for t in t3[: len(t3) - len(with_eps)])
    # weights=None: every term, no tension factors
    everything = fitting.tensor_terms(atoms, None, {e: 1})
    assert len(everything) == 3 + 3 * 3 + 3 * 3 * 3 and all(not t[0] for t in everything)
