"""Independent checks of the Butcher tableau in :mod:`sasaki.tableaux`.

The order conditions are verified from first principles: the rooted trees are
enumerated here (no external library), and for each tree ``t`` the elementary
weight ``Phi(t)`` must equal ``1 / gamma(t)`` (Hairer, Norsett and Wanner, I,
sec. II.2).  scipy's copy of the DOP853 coefficients is a second source of the
numbers, and a short integration checks the order empirically.
"""
from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from scipy.integrate._ivp import dop853_coefficients as scipy_dop853

from sasaki.tableaux import DOP853

pytestmark = pytest.mark.numpy_only

#: Number of rooted trees of order 1..9 (OEIS A000081).
TREE_COUNTS = [1, 1, 2, 4, 9, 20, 48, 115, 286]


def _grow(t: tuple) -> set[tuple]:
    """All trees obtained from ``t`` by attaching one leaf to one of its nodes.

    A tree is the sorted tuple of its root's subtrees, so equal trees compare
    equal and a set removes the duplicates.
    """
    out = {tuple(sorted((*t, ())))}  # leaf on the root
    for i, child in enumerate(t):
        for g in _grow(child):
            out.add(tuple(sorted((*t[:i], g, *t[i + 1 :]))))
    return out


@cache
def trees(order: int) -> tuple[tuple, ...]:
    """The rooted trees with ``order`` nodes, each exactly once."""
    if order == 1:
        return ((),)
    return tuple(sorted({g for t in trees(order - 1) for g in _grow(t)}))


def density(t: tuple) -> int:
    """``gamma(t)``: the order of ``t`` times the densities of its subtrees."""
    gamma, nodes = 1, 1
    for u in t:
        gamma *= density(u)
        nodes += _order(u)
    return gamma * nodes


def _order(t: tuple) -> int:
    return 1 + sum(_order(u) for u in t)


def stage_weights(t: tuple, a: np.ndarray) -> np.ndarray:
    """``Phi_i(t)`` for every stage: the product over subtrees ``u`` of ``a @ Phi(u)``."""
    w = np.ones(a.shape[0])
    for u in t:
        w = w * (a @ stage_weights(u, a))  # a @ 1 = c, so c enters through the leaves
    return w


def defects(order: int) -> np.ndarray:
    """``|Phi(t) - 1/gamma(t)|`` of DOP853 for every tree of ``order`` nodes."""
    return np.array(
        [abs(DOP853.b @ stage_weights(t, DOP853.a) - 1.0 / density(t)) for t in trees(order)]
    )


def test_tree_counts():
    """The enumeration gives A000081: 200 trees up to order 8, 286 of order 9."""
    assert [len(trees(n)) for n in range(1, 10)] == TREE_COUNTS
    assert sum(TREE_COUNTS[:8]) == 200
    assert all(_order(t) == n for n in range(1, 10) for t in trees(n))


def test_dop853_order_conditions_up_to_8():
    """Every one of the 200 order conditions of order <= 8 holds to rounding."""
    # Measured max defect: 1.0e-15 (4.5 eps), at order 8.  The naive a-priori
    # bound eps * |b| @ |a|^k ... grows to ~3e13 * eps at order 8 (entries up
    # to 43, 12 stages) and is useless; in fact the nested a @ Phi keeps every
    # intermediate O(1) (the stage weights nearly satisfy c^k / k), so the
    # rounding stays at a few eps.  1e-14 is the tightest power of ten with
    # headroom (10x) for another BLAS summation order; it is still 9 decades
    # below the order-9 defect and catches a 1e-12 relative error in the
    # largest coefficients (a[8, 7] perturbed that way gives 1.8e-11).
    assert DOP853.order == 8
    for n in range(1, 9):
        assert defects(n).max() <= 1e-14, n


def test_dop853_not_order_9():
    """At least one order-9 condition fails clearly (max defect 2.7e-5)."""
    assert defects(9).max() > 1e-6


def test_dop853_matches_scipy():
    """The coefficients equal scipy's DOP853 copy (a second, independent source)."""
    s = DOP853.stages
    assert s == 12
    # A and B are the same 17-digit decimals, so they parse to the same doubles.
    np.testing.assert_array_equal(DOP853.a, scipy_dop853.A[:s, :s])
    np.testing.assert_array_equal(DOP853.b, scipy_dop853.B)
    # c = a.sum(1) is recomputed, scipy's C is stored: rounding of the row
    # sums only (measured 1.0e-15).
    np.testing.assert_allclose(DOP853.c, scipy_dop853.C[:s], rtol=0.0, atol=1e-15)


def rk_solve(f, y0, t_end: float, n: int):
    """``n`` plain explicit RK steps of DOP853 for ``y' = f(y)`` from 0 to ``t_end``."""
    a, b, h = DOP853.a, DOP853.b, t_end / n
    y = np.asarray(y0, dtype=float)
    for _ in range(n):
        k = np.zeros((DOP853.stages, *y.shape))
        for i in range(DOP853.stages):
            k[i] = f(y + h * np.tensordot(a[i, :i], k[:i], axes=1))
        y = y + h * np.tensordot(b, k, axes=1)
    return y


def test_dop853_observed_order():
    """``y' = y^2, y(0) = 1`` to ``t = 1/2`` (exact 2): halving h gains ~2^8."""
    # Nonlinear, so all elementary differentials (not just the tall trees of
    # a linear problem) contribute.  n = 3 -> 6 gives errors 7.8e-9 and
    # 3.6e-11, well above rounding (~1e-15), and an observed order of 7.77
    # (n = 2 -> 4 is still pre-asymptotic at 7.53).
    errors = [abs(rk_solve(lambda y: y * y, 1.0, 0.5, n) - 2.0) for n in (3, 6)]
    assert 1e-11 < errors[1] < errors[0] < 1e-6
    observed = np.log2(errors[0] / errors[1])
    assert 7.5 <= observed <= 8.7, observed
