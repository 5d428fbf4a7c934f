"""The fast paths of the SE(3) geodesic's first guess (:mod:`sasaki.bvp.geodesic_guess`):
the poses kept for the last iterate, and the residuals' Jacobian built from one batched
call per Jacobian kind, each against a recomputation from scratch."""
from __future__ import annotations

import numpy as np
import pytest

from sasaki import se3
from sasaki.bvp import geodesic_guess

RNG = np.random.default_rng(5)
N = 6


def _base():
    g0 = se3.exp(RNG.normal(size=6))
    X = RNG.normal(size=6) * [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    return g0 @ se3.exp(np.linspace(0.0, 1.0, N + 1)[:, None] * X)


def _steps_from_scratch(base, z):
    """``log(g_k^-1 g_{k+1})`` of ``g_k = base_k exp(d_k)``, every pose recomputed."""
    d = np.zeros((N + 1, 6))
    d[1:-1] = z.reshape(N - 1, 6)
    g = np.array([b @ se3.exp(x) for b, x in zip(base, d)])
    return np.array([se3.log(se3.inverse(a) @ b) for a, b in zip(g[:-1], g[1:])])


def test_kept_poses_follow_the_iterate():
    """Asked at ``z1``, ``z2``, then ``z1``: each answer is that iterate's; the caller's
    array changed in place after a call (as lmder reuses its arrays) changes neither
    the kept poses nor the kept ``d``; a Jacobian changed in place is not kept."""
    base = _base()
    path = geodesic_guess._Path(base, np.eye(6))
    z1, z2 = 0.1 * RNG.normal(size=6 * (N - 1)), 0.1 * RNG.normal(size=6 * (N - 1))
    for z in (z1, z2, z1):
        assert np.abs(path.at(z)[1] - _steps_from_scratch(base, z)).max() < 1e-12
    z = z1.copy()
    path.at(z)
    z[3] += 0.2  # the caller's array changed in place: not the kept iterate any more
    assert np.abs(path.at(z)[1] - _steps_from_scratch(base, z)).max() < 1e-12
    w = z2.copy()
    path.at(w)
    w[:] = z1  # the buffer reused for another iterate
    g, u, d = path.at(z2)
    assert np.array_equal(d.ravel(), z2)
    assert np.abs(u - _steps_from_scratch(base, z2)).max() < 1e-12
    J = path.jacobian(z2)
    J0 = J.copy()
    J[:] = 0.0  # lmder factorises it in place
    assert np.array_equal(path.jacobian(z2), J0)


def test_leastsq_takes_least_squares_lm_iterates():
    """The guess's ``leastsq`` call is MINPACK's lmder as ``least_squares(method="lm")``
    calls it: the same poses, bit for bit, on a benchmark-like pair."""
    from scipy.optimize import least_squares

    I = np.diag([5.46, 20.8, 23.4, 220.0, 360.0, 480.0])  # noqa: E741
    g0 = se3.exp(np.array([0.5, -1.0, 0.3, 0.2, 0.1, -0.4]))
    gT = g0 @ se3.exp(np.array([1.2, 0.4, -0.8, 2.0, -1.5, 0.7]))
    T, n = 1.0, geodesic_guess.POSES
    g, u = geodesic_guess.discrete_geodesic(T, g0, gT, I)
    X = se3.log(se3.inverse(g0) @ gT)
    base = g0 @ se3.exp(np.linspace(0.0, 1.0, n + 1)[:, None] * X)
    path = geodesic_guess._Path(base, np.sqrt(n / T) * np.linalg.cholesky(I).T)
    fit = least_squares(path.residual, np.zeros(6 * (n - 1)), jac=path.jacobian,
                        method="lm", xtol=geodesic_guess._TOL, ftol=geodesic_guess._TOL)
    assert np.array_equal(g, path.at(fit.x)[0])
    assert np.array_equal(u, path.at(fit.x)[1] * (n / T))


def test_jacobian_is_the_residuals_derivative():
    """Central differences of the residual ``Lt u_k`` in every interior coordinate."""
    base = _base()
    A = RNG.normal(size=(6, 6))
    Lt = np.linalg.cholesky(A @ A.T + 6.0 * np.eye(6)).T
    path = geodesic_guess._Path(base, Lt)
    z = 0.2 * RNG.normal(size=6 * (N - 1))
    J = geodesic_guess._jacobian(Lt, *path.at(z)[1:])
    h, fd = 1e-6, np.zeros_like(J)
    for j in range(len(z)):
        e = np.zeros_like(z)
        e[j] = h
        fd[:, j] = ((_steps_from_scratch(base, z + e) - _steps_from_scratch(base, z - e))
                    @ Lt.T).ravel() / (2 * h)
    assert J.shape == (6 * N, 6 * (N - 1))
    assert np.abs(J - fd).max() < 1e-6 * max(1.0, np.abs(fd).max())


def test_deferred_makes_its_value_once():
    from sasaki.bvp.level import Deferred

    calls = []
    d = Deferred(lambda: calls.append(1) or "curve")
    assert calls == []
    assert d.get() == "curve" and d.get() == "curve"
    assert calls == [1]
    none = Deferred(lambda: calls.append(2))  # None is a value too: made once
    assert none.get() is None and none.get() is None
    assert calls == [1, 2]


def test_product_guess_waits_for_the_ladder(monkeypatch):
    """A geodesic from the discrete guess converges on Newton's rung: the product guess
    (a rotation solve of its own) is never made; read from the problem, it is
    :func:`~sasaki.bvp.product.product_curve`'s curve."""
    import sasaki
    from sasaki.bvp import product
    from sasaki.bvp import solve as solve_module

    made = []

    def counted(*a, **k):
        made.append(a[0].name)
        return product.product_curve(*a, **k)

    monkeypatch.setattr(solve_module, "product_curve", counted)
    monkeypatch.setattr(solve_module, "product_guesses",
                        lambda *a, **k: pytest.fail("the product guesses were made"))
    I = np.diag([5.0, 20.0, 23.0, 220.0, 360.0, 480.0])  # noqa: E741
    g0, g1 = np.eye(4), se3.exp(np.array([0.4, -0.3, 0.8, 1.0, 0.5, -0.7]))
    sol = sasaki.solve_bvp("geodesic", 1.0, g0, g1, group="SE3", metric=I)
    assert made == []
    assert np.abs(sol.pose(np.array([1.0]))[0] - g1).max() < 1e-10

    captured = {}
    real_context = solve_module.Context

    def keep(*a, **k):
        captured["ctx"] = ctx = real_context(*a, **k)
        return ctx

    monkeypatch.setattr(solve_module, "Context", keep)
    sasaki.solve_bvp("geodesic", 1.0, g0, g1, group="SE3", metric=I)
    ctx = captured["ctx"]
    # the rotation's own solve (a rotation alone: its product guess is its flat guess)
    monkeypatch.setattr(solve_module, "product_guesses", product.product_guesses)
    t = np.linspace(0.0, 1.0, 5)
    curve = ctx.problem.product
    assert made == ["geodesic"]
    direct = product.product_curve(ctx.spec, ctx.params, ctx.data, ctx.budget, sasaki.solve_bvp)
    assert np.array_equal(curve(t), direct(t))
    assert ctx.problem.product is curve and made == ["geodesic"]


def test_both_right_jacobians_of_one_call_are_se3s():
    """``_right_jacobians`` (one ``q_block`` call for both kinds) against
    :func:`sasaki.se3.right_jacobian_inv` and :func:`sasaki.se3.right_jacobian`,
    bit for bit, with small and large angles."""
    x = RNG.normal(size=(12, 6))
    x[:4, :3] *= 1e-7
    x[4:8, :3] *= 2.5 / np.linalg.norm(x[4:8, :3], axis=1, keepdims=True)
    y = RNG.normal(size=(5, 6))
    inv, jac = geodesic_guess._right_jacobians(x, y)
    assert np.array_equal(inv, se3.right_jacobian_inv(x))
    assert np.array_equal(jac, se3.right_jacobian(y))


def test_se3_exp_is_its_two_so3_blocks_and_expm():
    """:func:`sasaki.se3.exp` from one angle and one set of coefficients: bit for bit
    ``[[so3.exp(w), so3.left_jacobian(w) v], [0, 1]]``, and ``expm(hat(x))``."""
    from scipy.linalg import expm

    from sasaki import so3

    x = RNG.normal(size=(4, 9, 6))
    x[0, :, :3] *= 1e-8
    x[1, :, :3] *= 1e-3
    x[2, :, :3] *= 3.1 / np.linalg.norm(x[2, :, :3], axis=-1, keepdims=True)
    x[3, 0, :3] = 0.0
    g = se3.exp(x)
    w, v = x[..., :3], x[..., 3:]
    assert np.array_equal(g[..., :3, :3], so3.exp(w))
    assert np.array_equal(g[..., :3, 3], (so3.left_jacobian(w) @ v[..., None])[..., 0])
    assert np.array_equal(g[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], g.shape[:-2] + (4,)))
    assert np.array_equal(se3.exp(x[2, 3]), g[2, 3])
    for xi, gi in zip(x.reshape(-1, 6), g.reshape(-1, 4, 4)):
        assert np.abs(gi - expm(se3.hat(xi))).max() < 1e-12 * max(1.0, np.abs(xi).max())
