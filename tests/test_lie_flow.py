"""Geodesics of left-invariant metrics (`sasaki.lie_flow`): conservation, order,
Euler's equations on SO(3), the decoupled straight line on SE(3), and input errors."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sasaki import so3
from sasaki.errors import InputError, SasakiError
from sasaki.group import SE2, SE3, SO3, MatrixGroup
from sasaki.lie_flow import LieGeodesic, integrate_geodesic

RNG_SEED = 20261224


def _kirchhoff() -> np.ndarray:
    """diag(J + J_a, m I + M_a): a body in an ideal fluid, anisotropic added mass."""
    J, J_a = np.diag([1.0, 2.0, 3.0]), np.diag([0.3, 0.1, 0.5])
    m, M_a = 4.0, np.diag([1.0, 3.0, 0.2])
    metric = np.zeros((6, 6))
    metric[:3, :3], metric[3:, 3:] = J + J_a, m * np.eye(3) + M_a
    return metric


def _random_spd(rng, d) -> np.ndarray:
    A = rng.normal(size=(d, d))
    return A @ A.T + d * np.eye(d)


def _se3_start(rng):
    return SE3().exp(rng.normal(size=6)), np.array([0.3, -0.8, 0.5, 1.0, -0.4, 0.7])


def _drift(a: np.ndarray) -> float:
    return float(np.abs(a - a[0]).max())


def test_spatial_momentum_and_energy_are_conserved_on_se3_with_added_mass():
    rng = np.random.default_rng(RNG_SEED)
    G, metric = SE3(), _kirchhoff()
    g0, xi0 = _se3_start(rng)
    geo = integrate_geodesic(G, metric, g0, xi0, 3.0, 400)
    P = geo.spatial_momentum()
    scale = float(np.abs(P[0]).max())
    assert _drift(P) < 1e-8 * scale
    E = geo.energy()
    assert _drift(E) < 1e-8 * E[0]
    # the twist itself moves, so a constant P is not a constant xi
    assert _drift(geo.xi) > 0.1
    # Ad*_{g^-1} = Ad_{g^-1}^T is the conserved one; the untransposed Ad_{g^-1}
    # and Ad_g^T, applied to the same body momentum, are not
    mu = geo.body_momentum()
    untransposed = np.einsum("kij,kj->ki", G.adjoint(G.inverse(geo.g)), mu)
    other = np.einsum("kji,kj->ki", G.adjoint(geo.g), mu)
    assert _drift(untransposed) > 1e-2 * scale
    assert _drift(other) > 1e-2 * scale


def test_spatial_momentum_and_energy_are_conserved_on_se2_with_a_full_metric():
    rng = np.random.default_rng(RNG_SEED + 1)
    G, metric = SE2(), _random_spd(rng, 3)
    assert np.abs(metric[0, 1:]).min() > 1e-3  # rotation and translation coupled
    g0, xi0 = G.exp(rng.normal(size=3)), np.array([1.2, -0.5, 0.8])
    geo = integrate_geodesic(G, metric, g0, xi0, 4.0, 400)
    P = geo.spatial_momentum()
    assert _drift(P) < 1e-8 * float(np.abs(P[0]).max())
    assert _drift(geo.energy()) < 1e-8 * geo.energy()[0]
    assert _drift(geo.xi) > 0.1
    untransposed = np.einsum("kij,kj->ki", G.adjoint(G.inverse(geo.g)), geo.body_momentum())
    assert _drift(untransposed) > 1e-2 * float(np.abs(P[0]).max())


def _pose_error(G, g, h) -> float:
    return float(np.linalg.norm(G.log(G.between(h, g))))


@pytest.mark.parametrize("G, metric", [(SE3(), _kirchhoff()),
                                  (SE2(), _random_spd(np.random.default_rng(RNG_SEED + 2), 3))],
                         ids=["se3-kirchhoff", "se2-full"])
def test_rkmk4_is_of_order_four(G, metric):
    rng = np.random.default_rng(RNG_SEED + 3)
    g0, xi0 = G.exp(rng.normal(size=G.dim)), rng.normal(size=G.dim)
    T, steps = 3.0, [20, 40, 80, 160]
    ref = integrate_geodesic(G, metric, g0, xi0, T, 8 * steps[-1]).g[-1]
    err = [_pose_error(G, integrate_geodesic(G, metric, g0, xi0, T, n).g[-1], ref) for n in steps]
    order = np.polyfit(np.log(T / np.array(steps)), np.log(err), 1)[0]
    assert 3.6 < order < 4.4, (order, err)


def _euler_rhs(J: np.ndarray):
    Jinv = np.linalg.inv(J)

    def rhs(_t, y):
        R, w = y[:9].reshape(3, 3), y[9:]
        # Euler's equations of the free rigid body, J w' = (J w) x w, and R' = R hat(w)
        return np.concatenate([(R @ so3.hat(w)).ravel(), Jinv @ np.cross(J @ w, w)])

    return rhs


def test_so3_geodesic_is_eulers_free_rigid_body():
    rng = np.random.default_rng(RNG_SEED + 4)
    J = _random_spd(rng, 3)
    R0, w0 = so3.exp(rng.normal(size=3)), np.array([0.4, 1.1, -0.7])
    T, n = 3.0, 300
    geo = integrate_geodesic(SO3(), J, R0, w0, T, n)
    ref = solve_ivp(_euler_rhs(J), (0.0, T), np.concatenate([R0.ravel(), w0]),
                    method="DOP853", rtol=1e-12, atol=1e-14, t_eval=geo.t)
    assert ref.success
    w_ref, R_ref = ref.y[9:].T, ref.y[:9].T.reshape(-1, 3, 3)
    assert np.abs(geo.xi - w_ref).max() < 1e-8
    assert np.abs(geo.g - R_ref).max() < 1e-8
    assert _drift(geo.xi) > 0.1  # a tumbling body: the comparison is not of constants
    # the group's poses stay rotations
    assert np.abs(np.swapaxes(geo.g, 1, 2) @ geo.g - np.eye(3)).max() < 1e-12


def test_so3_spatial_momentum_is_the_world_angular_momentum():
    rng = np.random.default_rng(RNG_SEED + 5)
    J = np.diag([1.0, 2.0, 3.0])
    R0, w0 = so3.exp(rng.normal(size=3)), np.array([0.1, 1.0, 0.3])
    geo = integrate_geodesic(SO3(), J, R0, w0, 2.0, 200)
    world = np.einsum("kij,kj->ki", geo.g, geo.xi @ J)  # R (J w)
    assert np.abs(geo.spatial_momentum() - world).max() < 1e-14
    assert _drift(world) < 1e-9


def test_se3_decoupled_metric_moves_the_position_on_a_straight_line():
    rng = np.random.default_rng(RNG_SEED + 6)
    metric = np.zeros((6, 6))
    metric[:3, :3], metric[3:, 3:] = np.diag([1.0, 2.0, 3.0]), 2.0 * np.eye(3)
    g0, xi0 = _se3_start(rng)
    geo = integrate_geodesic(SE3(), metric, g0, xi0, 3.0, 400)
    line = g0[:3, 3] + geo.t[:, None] * (g0[:3, :3] @ xi0[3:])
    assert np.abs(geo.g[:, :3, 3] - line).max() < 1e-9
    # the body frame turns, so the straight line is not the body velocity held fixed
    assert _drift(geo.g[:, :3, :3].reshape(-1, 9)) > 0.1
    # with added mass the same start leaves that line
    coupled = integrate_geodesic(SE3(), _kirchhoff(), g0, xi0, 3.0, 400)
    assert np.abs(coupled.g[:, :3, 3] - line).max() > 1e-2


def test_the_result_is_typed_and_read_only():
    geo = integrate_geodesic(SE2(), np.eye(3), np.eye(3), [1.0, 0.0, 0.0], 1.0, 4)
    assert isinstance(geo, LieGeodesic)
    assert geo.t.shape == (5,) and geo.g.shape == (5, 3, 3) and geo.xi.shape == (5, 3)
    assert geo.t[0] == 0.0 and geo.t[-1] == 1.0 and geo.method == "rkmk4"
    with pytest.raises(ValueError):
        geo.xi[0, 0] = 2.0
    with pytest.raises(AttributeError):
        geo.method = "other"  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, needle", [
    ({"group": "SE3"}, "group must be a sasaki.group.Group"),
    ({"I": np.eye(3)}, "I must have shape (6, 6)"),
    ({"I": np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])}, "I must be positive definite"),
    ({"I": np.eye(6) + np.triu(np.ones((6, 6)), 1)}, "I must be symmetric"),
    ({"I": np.full((6, 6), np.nan)}, "I must be finite"),
    ({"g0": np.eye(3)}, "g0 must have shape (4, 4)"),
    ({"xi0": [1.0, 2.0, 3.0]}, "xi0 must have shape (6,)"),
    ({"xi0": ["a"] * 6}, "xi0 must be"),
    ({"T": 0.0}, "T must be a finite number > 0"),
    ({"n_steps": 2.5}, "n_steps must be an integer >= 1"),
    ({"method": "rk4"}, "method must be one of 'rkmk4'"),
])
def test_bad_input_is_an_input_error_naming_the_value(kwargs, needle):
    args = {"group": SE3(), "I": np.eye(6), "g0": np.eye(4), "xi0": np.ones(6),
            "T": 1.0, "n_steps": 2}
    kwargs = dict(kwargs)
    method = kwargs.pop("method", "rkmk4")
    args.update(kwargs)
    with pytest.raises(InputError) as err:
        integrate_geodesic(args["group"], args["I"], args["g0"], args["xi0"],
                           args["T"], args["n_steps"], method=method)
    assert needle in str(err.value)
    assert isinstance(err.value, SasakiError) and isinstance(err.value, ValueError)
    assert "\n" not in str(err.value)


def test_a_matrix_group_from_a_basis_gives_the_closed_form_groups_geodesic():
    rng = np.random.default_rng(RNG_SEED + 7)
    metric = _random_spd(rng, 3)
    G = SE2()
    g0, xi0 = G.exp(rng.normal(size=3)), np.array([0.9, 0.4, -1.1])
    closed = integrate_geodesic(G, metric, g0, xi0, 2.0, 40)
    generic = integrate_geodesic(MatrixGroup(G.hat(np.eye(3)), name="se(2) by basis"),
                                 metric, g0, xi0, 2.0, 40)
    assert np.abs(generic.g - closed.g).max() < 1e-10
    assert np.abs(generic.xi - closed.xi).max() < 1e-10
    assert _drift(closed.xi) > 0.1
