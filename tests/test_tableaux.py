"""Independent checks of the Butcher tableau in :mod:`sasaki.tableaux`.

The order conditions are verified from first principles: the rooted trees are
enumerated here (no external library), and for each tree ``t`` the elementary
weight ``Phi(t)`` must equal ``1 / gamma(t)`` (Hairer, Norsett and Wanner, I,
sec. II.2).  scipy's copy of the DOP853 coefficients is a second source of the
numbers, and a short integration checks the order empirically.  For CF4 the
same trees check its underlying RK4, and an integration of a heavy top on
SO(3) x R^3 (exponentials by scipy's ``expm``, reference by scipy's DOP853)
checks the order on the group, which needs more than the classical conditions.
"""
from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.integrate._ivp import dop853_coefficients as scipy_dop853
from scipy.linalg import expm

from sasaki.tableaux import CF4, DOP853, DOPRI5, Tableau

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


def defects(order: int, tab: Tableau = DOP853) -> np.ndarray:
    """``|Phi(t) - 1/gamma(t)|`` of ``tab`` for every tree of ``order`` nodes."""
    return np.array(
        [abs(tab.b @ stage_weights(t, tab.a) - 1.0 / density(t)) for t in trees(order)]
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


def test_dopri5_order_conditions():
    """DOPRI5 satisfies every condition up to order 5 and fails one of order 6,
    and its embedded weights ``b - error`` are of order 4 exactly."""
    for order in range(1, 6):
        assert defects(order, DOPRI5).max() < 4e-16, order
    assert defects(6, DOPRI5).max() > 1e-4
    embedded = Tableau("DOPRI4", 4, DOPRI5.a, DOPRI5.b - DOPRI5.error)
    for order in range(1, 5):
        assert defects(order, embedded).max() < 4e-16, order
    assert defects(5, embedded).max() > 1e-4


def test_dopri5_matches_scipy():
    """The same doubles as scipy's RK45 (an independent copy); the dense output at
    theta = 1 is the step itself, and the error weights are scipy's E."""
    from scipy.integrate._ivp.rk import RK45

    np.testing.assert_array_equal(DOPRI5.a[:6, :5], RK45.A)
    np.testing.assert_array_equal(DOPRI5.a[6], DOPRI5.b)  # first same as last
    np.testing.assert_array_equal(DOPRI5.b[:6], RK45.B)
    np.testing.assert_array_equal(DOPRI5.error, RK45.E)
    np.testing.assert_array_equal(DOPRI5.dense, RK45.P)
    np.testing.assert_allclose(DOPRI5.dense.sum(axis=1), DOPRI5.b, rtol=0, atol=4e-15)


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


# --------------------------------------------------------------------------
# CF4
# --------------------------------------------------------------------------


def test_cf4_underlying_rk4_order_conditions():
    """CF4's vector parts, classical RK4: the 8 conditions of order <= 4 hold, order 5 fails."""
    assert CF4.order == CF4.rk.order == 4 and CF4.rk.stages == 4
    for n in range(1, 5):
        # sums of a few of 1/6, 1/3, 1/2: measured 1.1e-16 (order 1), 0 above
        assert defects(n, CF4.rk).max() <= 2 * np.finfo(float).eps, n
    assert defects(5, CF4.rk).max() > 1e-3  # 1/120 - 1/96 etc.


def test_cf4_exponents_sum_to_rk4():
    """Each stage's exponents, followed back through its base stages, sum to its row of
    RK4's a; the output exponents sum to b (to the rounding of 3/12 - 1/12 = 1/6)."""
    a = np.zeros_like(CF4.rk.a)
    for i, (base, alpha) in enumerate(CF4.stages, 1):
        a[i] = a[base] + alpha
    np.testing.assert_array_equal(a, CF4.rk.a)
    np.testing.assert_allclose(sum(CF4.output), CF4.rk.b, rtol=0, atol=3e-17)


def _hat(x):
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


_JT = np.diag([0.082, 0.0845, 0.1377])
_CHI = np.array([0.02, -0.01, 0.05])  # centre of mass in the body frame, times m g


def _top(R, W):
    """Heavy top: ``Rdot = R hat(W)``, ``J Wdot = J W x W + (R^T e3) x chi``."""
    return np.linalg.solve(_JT, np.cross(_JT @ W, W) + np.cross(R[2], _CHI))


def cf4_top(R, W, T, n, output):
    """``n`` CF4 steps of the heavy top, with ``output`` as the final exponents."""
    h = T / n
    for _ in range(n):
        Rs, Ws, w, k = [R], [W], [], []
        for i in range(4):
            if i:
                base, alpha = CF4.stages[i - 1]
                Rs.append(Rs[base] @ expm(h * _hat(sum(c * x for c, x in zip(alpha, w)))))
                Ws.append(W + h * sum(c * x for c, x in zip(CF4.rk.a[i], k)))
            w.append(Ws[i])
            k.append(_top(Rs[i], Ws[i]))
        for beta in output:
            R = R @ expm(h * _hat(sum(c * x for c, x in zip(beta, w))))
        W = W + h * sum(c * x for c, x in zip(CF4.rk.b, k))
    return R, W


def _observed_order(output):
    R0 = expm(_hat([0.3, -0.5, 0.8]))
    W0 = np.array([1.8, -1.4, 1.9])
    T = 1.0

    def f(_, y):
        R, W = y[:9].reshape(3, 3), y[9:]
        return np.concatenate([(R @ _hat(W)).ravel(), _top(R, W)])

    ref = solve_ivp(f, (0, T), np.concatenate([R0.ravel(), W0]), method="DOP853",
                    rtol=1e-13, atol=1e-13).y[:, -1]
    errs = []
    for n in (20, 40):
        R, W = cf4_top(R0, W0, T, n, output)
        errs.append(np.abs(np.concatenate([R.ravel(), W]) - ref).max())
    return np.log2(errs[0] / errs[1]), errs


def test_cf4_order_4_on_the_group():
    """Halving h gains ~2^4 on SO(3) x R^3; collapsing the two output exponentials into
    one, exp(h b . w) (RK4's b: the classical conditions still hold), drops to order 2,
    so the check sees the conditions beyond the classical ones."""
    # measured: CF4 order 4.02 (errors 1.9e-7, 1.2e-8, far above the reference's
    # ~1e-12); one exponential 2.00
    p, errs = _observed_order(CF4.output)
    assert 3.8 <= p <= 4.3 and errs[1] > 1e-11, (p, errs)
    p1, _ = _observed_order((CF4.rk.b,))
    assert p1 < 2.5, p1
