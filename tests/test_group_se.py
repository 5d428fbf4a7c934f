"""The laws of the group seam (:class:`sasaki.group.Group`) on SE(3), SE(2) and
:class:`~sasaki.group.MatrixGroup`, as ``tests/test_group.py`` checks them on SO(3).

Each law is run on :class:`~sasaki.group.SE3`, :class:`~sasaki.group.SE2` and on
``MatrixGroup`` with the se(3) and se(2) bases (expm, logm and the series of
``ad``: no closed form shared with the first two).  The rotation parts of the
twists come from ``test_group``'s own sampler.
"""
from __future__ import annotations

import numpy as np
import pytest
from test_group import RNG_SEED, _vectors

from sasaki import se2, se3
from sasaki.errors import InputError
from sasaki.group import SE2, SE3, Group, MatrixGroup

GROUPS = {
    "SE3": SE3(),
    "SE2": SE2(),
    "matrix_se3": MatrixGroup(se3.hat(np.eye(6)), name="SE(3) by expm"),
    "matrix_se2": MatrixGroup(se2.hat(np.eye(3)), name="SE(2) by expm"),
}
#: the rotation part of each group's twist: 3 coordinates, or SE(2)'s one angle
ROTATION_DIM = {"SE3": 3, "SE2": 1, "matrix_se3": 3, "matrix_se2": 1}
#: logm's accuracy near pi (~1e-9 at pi - 1e-6) bounds the expm groups' round trip
LOG_TOL = {"SE3": 1e-10, "SE2": 1e-10, "matrix_se3": 1e-8, "matrix_se2": 1e-8}


@pytest.fixture(params=sorted(GROUPS))
def group(request) -> tuple[str, Group]:
    return request.param, GROUPS[request.param]


def twists(key: str, n: int, max_angle: float, seed: int = RNG_SEED,
           scale: float = 2.0) -> np.ndarray:
    """``n`` twists, rotation angles spread over ``(0, max_angle)`` (random axes or
    signs), translations normal with standard deviation ``scale`` (m)."""
    w = _vectors(n, max_angle, seed)
    rng = np.random.default_rng(seed + 1000)
    if ROTATION_DIM[key] == 1:
        w = np.linalg.norm(w, axis=1, keepdims=True) * rng.choice([-1.0, 1.0], size=(n, 1))
    v = scale * rng.normal(size=(n, GROUPS[key].dim - w.shape[1]))
    return np.concatenate((w, v), axis=1)


def elements(key: str, n: int, seed: int = RNG_SEED + 1,
             max_angle: float = np.pi - 1e-3) -> np.ndarray:
    return GROUPS[key].exp(twists(key, n, max_angle, seed))


def test_each_is_a_group_of_the_seam(group):
    key, G = group
    assert isinstance(G, Group)
    k = G.matrix_shape[0]
    assert (G.dim, G.n_mat) == ({3: 3, 4: 6}[k], k * k)
    assert np.array_equal(G.identity(), np.eye(k))
    y = np.arange(G.n_mat + 5.0)
    assert np.array_equal(G.element(y), y[: G.n_mat].reshape(k, k))


def test_exp_and_log_are_inverse(group):
    key, G = group
    x = twists(key, 100, np.pi - 1e-6)
    assert np.abs(G.log(G.exp(x)) - x).max() <= LOG_TOL[key]
    g = elements(key, 100)
    assert np.abs(G.exp(G.log(g)) - g).max() <= 1e-12
    assert np.abs(G.exp(np.zeros(G.dim)) - G.identity()).max() == 0.0


def test_compose_inverse_between_identity(group):
    key, G = group
    g, h, k = elements(key, 30, 1), elements(key, 30, 2), elements(key, 30, 3)
    eye = G.identity()
    assert np.abs(G.compose(g, G.inverse(g)) - eye).max() <= 1e-13
    assert np.abs(G.compose(G.inverse(g), g) - eye).max() <= 1e-13
    assert np.abs(G.compose(G.compose(g, h), k) - G.compose(g, G.compose(h, k))).max() <= 1e-12
    assert np.abs(G.compose(g, G.between(g, h)) - h).max() <= 1e-13
    x = twists(key, 30, 1.0, 4)
    assert np.abs(G.compose(G.exp(0.3 * x), G.exp(0.7 * x)) - G.exp(x)).max() <= 1e-13


def test_jacobians_times_their_inverses_are_the_identity(group):
    key, G = group
    x = twists(key, 100, 2 * np.pi - 0.5, 5)
    eye = np.eye(G.dim)
    for J, Ji in ((G.right_jacobian, G.right_jacobian_inv),
                  (G.left_jacobian, G.left_jacobian_inv)):
        assert np.abs(J(x) @ Ji(x) - eye).max() <= 1e-11
        assert np.abs(Ji(x) @ J(x) - eye).max() <= 1e-11
    assert np.abs(G.left_jacobian(x) - G.right_jacobian(-x)).max() <= 1e-13


@pytest.mark.parametrize("side", ["right", "left"])
def test_jacobians_against_central_differences(group, side):
    """``J_r(x) d = d/dh log(exp(x)^{-1} exp(x + h d))`` and ``J_l(x) d = d/dh
    log(exp(x + h d) exp(x)^{-1})`` at ``h = 0``, central differences, ``h = 1e-5``."""
    key, G = group
    h = 1e-5
    xs, ds = twists(key, 25, np.pi - 0.1, 7), twists(key, 25, 1.0, 8, scale=1.0)
    for x, d in zip(xs, ds):
        E = G.exp(x)

        def chart(e, E=E):
            if side == "right":
                return G.log(G.between(E, G.exp(e)))
            return G.log(G.compose(G.exp(e), G.inverse(E)))

        fd = (chart(x + h * d) - chart(x - h * d)) / (2 * h)
        J = G.right_jacobian(x) if side == "right" else G.left_jacobian(x)
        assert np.abs(fd - J @ d).max() <= 1e-7 * (1 + np.abs(x).max()), (x, d)


def test_adjoint_conjugates_the_exponential(group):
    key, G = group
    g, x = elements(key, 30, 9), twists(key, 30, 2.0, 10)
    lhs = G.compose(G.compose(g, G.exp(x)), G.inverse(g))
    rhs = G.exp((G.adjoint(g) @ x[..., None])[..., 0])
    assert np.abs(lhs - rhs).max() <= 1e-12
    # and J_l(x) = Ad_exp(x) J_r(x)
    y = twists(key, 30, 2.0, 11)
    assert np.abs(G.left_jacobian(y) - G.adjoint(G.exp(y)) @ G.right_jacobian(y)).max() <= 1e-12


def test_geodesic_joins_its_ends_along_one_exponential(group):
    key, G = group
    for a, b in zip(elements(key, 15, 12), elements(key, 15, 13)):
        assert np.abs(G.geodesic(a, b, 0.0) - a).max() <= 1e-15
        assert np.abs(G.geodesic(a, b, 1.0) - b).max() <= 1e-11
        x = G.log(G.between(a, b))
        mid = G.geodesic(a, b, 0.5)
        assert np.abs(G.log(G.between(a, mid)) - 0.5 * x).max() <= 1e-11


def test_reorthonormalise_returns_to_the_group(group):
    """The rotation block orthonormal (quadratically for Newton--Schulz), the
    bottom row ``[0, ..., 0, 1]`` again, the move of the order of the distance
    (angles below 2.5: logm's projection is ill-conditioned near pi), and
    elements of the group kept."""
    key, G = group
    g = elements(key, 10, 14, max_angle=2.5)
    k = G.matrix_shape[0] - 1
    rng = np.random.default_rng(15)
    for eps in (1e-4, 1e-6):
        near = g + eps * rng.normal(size=g.shape)
        R = near[..., :k, :k]
        before = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(k)).max()
        out = G.reorthonormalise(near)
        R = out[..., :k, :k]
        after = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(k)).max()
        assert before >= eps and after <= 10 * before**2 + 1e-14, (eps, before, after)
        assert np.abs(out[..., k, :] - np.eye(k + 1)[k]).max() <= 1e-14
        assert np.abs(out - near).max() <= 10 * np.abs(near - g).max()
    assert np.abs(G.reorthonormalise(g) - g).max() <= 1e-13


def test_blend_inertia_runs_from_an_isotropic_metric_to_the_given_one(group):
    key, G = group
    rng = np.random.default_rng(16)
    A = rng.normal(size=(G.dim, G.dim))
    J = A @ A.T + G.dim * np.eye(G.dim)
    assert np.array_equal(G.blend_inertia(J, 1.0), J)
    J0 = G.blend_inertia(J, 0.0)
    assert np.array_equal(J0, np.diag(np.diag(J0)))  # no coupling left
    for s in (0.0, 0.25, 0.5, 0.75):
        Js = G.blend_inertia(J, s)
        assert abs(np.trace(Js) - np.trace(J)) <= 1e-12
        assert np.linalg.eigvalsh(Js).min() > 0
    with pytest.raises(InputError, match="shape"):
        G.blend_inertia(np.eye(G.dim + 1), 0.5)


def test_blend_inertia_of_a_rigid_body_keeps_rotation_and_translation_apart():
    """SE(3): ``diag(tr(J)/3 I, tr(M)/3 I)`` at 0, each block of its own trace."""
    J = np.diag([1.0, 2.0, 6.0, 5.0, 5.0, 8.0])
    J[0, 4] = J[4, 0] = 0.3
    assert np.array_equal(SE3().blend_inertia(J, 0.0), np.diag([3.0] * 3 + [6.0] * 3))
    K = np.array([[2.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 3.0]])
    assert np.array_equal(SE2().blend_inertia(K, 0.0), np.diag([2.0, 2.0, 2.0]))


def test_fast_paths_agree_with_the_vectorised_methods(group):
    key, G = group
    for x in twists(key, 20, 2 * np.pi - 0.5, 17):
        for one, many in ((G.exp1, G.exp), (G.right_jacobian1, G.right_jacobian),
                          (G.right_jacobian_inv1, G.right_jacobian_inv),
                          (G.left_jacobian_inv1, G.left_jacobian_inv)):
            assert np.abs(one(x) - many(x[None])[0]).max() <= 1e-13
