"""The actuator identities on SE(3), by finite differences along a generated trajectory.

Along a trajectory of the generated ``se3_quintic_tension`` (its jets ``W0 = xi``,
``W1``, ``W2``), :func:`sasaki.command.wrench` and :func:`sasaki.command.command`
(``group=SE3()``) must satisfy the Euler-Poincare plant ``I xi' = ad_xi^T I xi + w``
and the lag ``C w' + w = K M``, and ``u = I^-1 w' + nabla_xi (I^-1 w)`` must be
``W2``; the residuals of the 4th-order central differences fall ~16x when the
step halves (the differences, not the identities, make them).  A copy of the
command with one sign flipped fails the same check.
"""
from __future__ import annotations

import numpy as np
import pytest

from sasaki.command import command, wrench
from sasaki.connection import nabla_basis
from sasaki.dynamics import load_system
from sasaki.group import SE3

G = SE3()
C, K = 0.2, 1.5
EPS = {"eps1": 0.3, "eps2": 0.2}


def _metric(rng: np.random.Generator) -> np.ndarray:
    A = rng.normal(size=(6, 6))
    return A @ A.T + 6.0 * np.eye(6)


def _nabla(I: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:  # noqa: E741
    return np.einsum("mi,ijk,mk->mj", a, nabla_basis(G, I), b)


def _ddt(X: np.ndarray, h: float) -> np.ndarray:
    """4th-order central differences (rows 2..-2), error ~ h^4 |X^(5)| / 30."""
    return (X[:-4] - 8 * X[1:-3] + 8 * X[3:-1] - X[4:]) / (12 * h)


def _jets(rng: np.random.Generator, I: np.ndarray, h: float):  # noqa: E741
    """``W0, W1, W2`` along one se3_quintic_tension trajectory, at step ``h``, to t = 0.4."""
    system = load_system("se3_quintic_tension")
    y0 = np.zeros(system.n)
    y0[:16] = G.exp(rng.normal(size=6)).ravel()
    y0[16:] = 0.5 * rng.normal(size=system.n - 16)
    Y = system.integrate_fixed(y0, 0.0, h, int(round(0.4 / h)), "rk8", I=I,
                               Iinv=np.linalg.inv(I), **EPS)
    return tuple(Y[:, 16 + 6 * k: 22 + 6 * k] for k in range(3))


def _residuals(I, W0, W1, W2, h, M_of=None):  # noqa: E741
    """max |.| of the plant, the lag and the proxy-input identities."""
    w = wrench(I, W1)
    M = (M_of or (lambda *a: command(*a, group=G)))(I, C, K, W0, W1, W2)
    xi, wdot = W0[2:-2], _ddt(w, h)
    ad = np.array([G.ad(x) for x in xi])
    plant = _ddt(W0, h) @ I.T - np.einsum("mji,mj->mi", ad, xi @ I.T) - w[2:-2]
    lag = C * wdot + w[2:-2] - K * M[2:-2]
    Iinv = np.linalg.inv(I)
    u = wdot @ Iinv.T + _nabla(I, xi, w[2:-2] @ Iinv.T)
    return np.array([np.abs(plant).max(), np.abs(lag).max(), np.abs(u - W2[2:-2]).max()])


def test_the_identities_hold_to_the_order_of_the_differences():
    I = _metric(np.random.default_rng(3))  # noqa: E741
    res = []
    for h in (2e-3, 1e-3):
        W0, W1, W2 = _jets(np.random.default_rng(7), I, h)
        scale = np.abs(wrench(I, W1)).max()
        res.append(_residuals(I, W0, W1, W2, h) / scale)
    assert (res[1] < 1e-10).all(), res
    # 4th-order differences: halving h divides each residual by ~16
    assert (res[0] / res[1] > 10).all(), res


def test_a_flipped_sign_in_the_command_is_caught():
    I = _metric(np.random.default_rng(3))  # noqa: E741
    W0, W1, W2 = _jets(np.random.default_rng(7), I, 1e-3)

    def corrupted(I, C, K, W0, W1, W2):  # noqa: E741
        return (C * (W2 + _nabla(I, W0, W1)) + W1) @ I.T / K  # + nabla, not - nabla

    good = _residuals(I, W0, W1, W2, 1e-3)
    bad = _residuals(I, W0, W1, W2, 1e-3, corrupted)
    scale = np.abs(wrench(I, W1)).max()
    assert good[1] < 1e-10 * scale
    assert bad[1] > 1e-3 * scale


def test_so3_calls_are_unchanged(rng):
    from sasaki import so3
    from sasaki.group import SO3

    A = rng.normal(size=(3, 3))
    J = A @ A.T + np.eye(3)
    W0, W1, W2 = rng.normal(size=(3, 5, 3))
    expect = (C * (W2 - so3.nabla(J, W0, W1)) + W1) @ J.T / K
    assert np.array_equal(command(J, C, K, W0, W1, W2), expect)
    assert np.array_equal(command(J, C, K, W0, W1, W2, group=SO3()), expect)
    # on SO(3) the group's connection is the same map (to rounding)
    np.testing.assert_allclose(_so3_nabla_basis(J, W0, W1), so3.nabla(J, W0, W1),
                               rtol=1e-12, atol=1e-12)


def _so3_nabla_basis(J, a, b):
    from sasaki.group import SO3

    return np.einsum("mi,ijk,mk->mj", a, nabla_basis(SO3(), J), b)


def test_a_metric_of_the_wrong_size_is_refused():
    W = np.zeros((2, 6))
    with pytest.raises(ValueError, match="I must be a 6x6"):
        command(np.eye(3), C, K, W, W, W, group=G)
