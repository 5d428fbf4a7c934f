"""The SE(3) equations agree with a derivation in coordinates (Euler angles, position).

:mod:`sasaki.derive.coordinates.se3_route` derives the geodesic, the cubic,
the cubic in tension and the quintic in tension on SE(3) in the chart
``q = (psi, theta, phi, p)``, from the metric ``g(q) = A^T I A`` by its
Christoffel symbols and the Euler-Lagrange operator, with nothing of the Lie
algebra's connection.  These tests check the route's pieces (the chart is the
body twist, the Christoffel symbols are the metric's, the jet maps invert
each other, the top jet solves the EL equation) and then compare its
``g'`` and ``dW_k/dt`` with the generated systems ``se3_<family>``
(``load_system(..., backend="numpy")``) at random states, for the Kirchhoff
metric with an anisotropic added mass and for a random full SPD 6x6 metric,
to :data:`TOL` relative.  The geodesic is also compared with the
Euler-Poincare (Kirchhoff) equations written out by hand.  A wrong metric
must be seen.
"""
from __future__ import annotations

import random

import numpy as np
import pytest
import sympy as sp

from sasaki import se3 as se3_rt
from sasaki.derive.coordinates import se3_chart as chart_mod
from sasaki.derive.coordinates.lagrangian import euler_lagrange
from sasaki.derive.coordinates.se3_chart import SE3Geometry, se3_coordinates, se3_matrix
from sasaki.derive.coordinates.se3_route import (
    SE3_FUNCTIONALS,
    se3_body_jets,
    se3_coordinate_jets,
    se3_lagrangian,
    se3_rhs,
    se3_top_derivative,
)
from sasaki.derive.lie import kirchhoff, spd
from sasaki.dynamics import load_system

pytestmark = pytest.mark.xdist_group("derive")

#: Relative agreement required of the two routes.  Both are exact up to
#: rounding; the coordinate route runs in x87 extended precision (1e-19), but
#: the Euler-angle jets of a state grow fast and cancel in ``dW_n/dt``: with
#: every ``W_k`` entry N(0, 1) the quintic's ``q^(6)`` reaches ~1e8 against a
#: ``dW_4/dt`` of ~10, and the route's rounding 9e-13 (worst of 24 states, the
#: full SPD metric).  So the quintics' states have ``W_k`` entries N(0, 1/4)
#: (:data:`W_SCALE`).  Measured worst over 24 states against the generated
#: systems: geodesic and cubics 1.6e-15, quintics 4.3e-15 (Kirchhoff) and
#: 1.7e-14 (full SPD).
TOL = 1e-12
W_SCALE = {"quintic": 0.5, "quintic_tension": 0.5}
N_STATES = 8
PARAMS = {
    "geodesic": {},
    "cubic": {},
    "cubic_tension": {"eps": 0.7},
    "quintic": {},
    "quintic_tension": {"eps1": 0.3, "eps2": 0.9},
}
Q = sp.Rational


def _rational(rng: random.Random, lo: int = -9, hi: int = 9, den: int = 7) -> sp.Rational:
    return Q(rng.randint(lo, hi), rng.randint(1, den))


def kirchhoff_metric():
    """A body in a fluid: full J, anisotropic full added mass M_a, added inertia J_a."""
    rng = random.Random("coordinates se3 kirchhoff")
    A = sp.Matrix(3, 3, lambda i, j: _rational(rng))
    J = A * A.T + sp.eye(3)
    M_a = sp.Matrix(
        [[Q(1, 2), Q(1, 5), Q(-1, 3)], [Q(1, 5), 3, Q(-1, 7)], [Q(-1, 3), Q(-1, 7), Q(7, 4)]]
    )
    J_a = sp.Matrix([[Q(1, 10), 0, Q(1, 20)], [0, Q(1, 5), 0], [Q(1, 20), 0, Q(1, 8)]])
    assert len(set(M_a.eigenvals())) == 3
    return kirchhoff(J, Q(5, 2), J_a, M_a)


def random_spd_metric():
    """A random full SPD 6x6 metric (every entry nonzero: rotation-translation coupling)."""
    rng = random.Random("coordinates se3 spd")
    while True:
        A = sp.Matrix(6, 6, lambda i, j: _rational(rng, -4, 4, 3))
        M = A * A.T + sp.eye(6)
        if all(x != 0 for x in M):
            return spd(M)


METRICS = {"kirchhoff": kirchhoff_metric, "spd": random_spd_metric}


def _float(M) -> np.ndarray:
    return np.array(sp.Matrix(M).tolist(), dtype=float)


def _generated_rhs(metric, name: str):
    """The generated ``se3_<name>``'s rhs at states ``(g, W)``: ``(g', (dW_0/dt .. dW_n/dt))``."""
    system = load_system(f"se3_{name}", backend="numpy")
    I, Iinv = _float(metric.I), _float(metric.Iinv)  # noqa: E741
    bound = system.bind(I=I, Iinv=Iinv, **PARAMS[name])

    def rhs(g: np.ndarray, W: np.ndarray):
        y = np.concatenate([g.reshape(len(g), 16), W.reshape(len(W), -1)], axis=1)
        out = np.array([bound.rhs(row) for row in y])
        return out[:, :16].reshape(-1, 4, 4), out[:, 16:].reshape(W.shape)

    return rhs


def random_states(rng: np.random.Generator, n_jets: int, S: int = N_STATES, scale: float = 1.0):
    """``S`` random states ``(g, W_0 .. W_{n_jets-1})``, entries of ``W`` N(0, scale^2)."""
    q = rng.normal(size=(S, 6))
    q[:, 1] = rng.uniform(-1.2, 1.2, size=S)  # inside the chart, |theta| < pi/2
    return se3_matrix(q), scale * rng.normal(size=(S, n_jets, 6))


def worst_relative(a: np.ndarray, b: np.ndarray) -> float:
    return max(float(np.abs(x - y).max() / np.abs(y).max()) for x, y in zip(a, b))


# ---------------------------------------------------------------------------
# the route's pieces
# ---------------------------------------------------------------------------


def test_chart_frame_is_the_body_twist(rng):
    """``g(q)^-1 dg/dt = hat(A(q) q')`` by central differences along random lines."""
    geo = SE3Geometry(np.eye(6), "float64")
    h = 1e-6
    for _ in range(5):
        q, u = rng.normal(size=6) * [2, 0.6, 2, 1, 1, 1], rng.normal(size=6)
        dg = (se3_matrix(q + h * u) - se3_matrix(q - h * u)) / (2 * h)
        twist = se3_rt.vee(np.linalg.inv(se3_matrix(q)) @ dg)
        A = np.array(geo.frame_at(list(q[:3]))["A"], dtype=float)
        Ainv = np.array(geo.frame_at(list(q[:3]))["Ainv"], dtype=float)
        assert np.allclose(twist, A @ u, atol=1e-8)
        assert np.allclose(A @ Ainv, np.eye(6), atol=1e-12)
        assert np.allclose(se3_coordinates(se3_matrix(q)), q, atol=1e-13) or abs(q[1]) > np.pi / 2


def test_chart_christoffel_symbols_are_the_metrics(rng):
    """Torsion-free and metric-compatible, by differences of ``g(q)``; the rate is ``d Gamma``."""
    I = _float(kirchhoff_metric().I)  # noqa: E741
    geo = SE3Geometry(I, "float64")
    h = 1e-6

    def at(q):
        fr = geo.frame_at(list(q[:3]))
        g, ginv = geo.metric(fr)
        dg = geo.dmetric(fr)
        return fr, np.array(g, float), ginv, dg, np.array(geo.christoffel(ginv, dg), float)

    for _ in range(4):
        q, u = rng.normal(size=6) * [2, 0.6, 2, 1, 1, 1], rng.normal(size=6)
        fr, g, ginv, dg, G = at(q)
        assert np.allclose(g @ np.array(ginv, float), np.eye(6), atol=1e-10)
        assert np.allclose(G, G.transpose(0, 2, 1), atol=1e-12)
        for m in range(6):
            e = np.zeros(6)
            e[m] = h
            d_g = (at(q + e)[1] - at(q - e)[1]) / (2 * h)
            # d_m g_ij = Gamma^l_mi g_lj + Gamma^l_mj g_il
            compat = np.einsum("li,lj->ij", G[:, m, :], g) + np.einsum("lj,il->ij", G[:, m, :], g)
            assert np.allclose(d_g, compat, atol=1e-6 * np.abs(g).max())
        rate = np.array(geo.christoffel_rate(fr, ginv, dg, list(u)), float)
        fd = (at(q + h * u)[4] - at(q - h * u)[4]) / (2 * h)
        assert np.allclose(rate, fd, atol=1e-6 * np.abs(G).max())


def test_jet_maps_round_trip(rng):
    I = _float(random_spd_metric().I)  # noqa: E741
    g, W = random_states(rng, 5)
    xj = se3_coordinate_jets(g, W, I)
    assert np.allclose(se3_matrix(xj[:, 0].astype(float)), g, atol=1e-14)
    back = se3_body_jets(xj, I, 5)[:, 0].astype(float)
    assert np.abs(back - W).max() < 1e-13


@pytest.mark.parametrize("name", ["cubic_tension", "quintic_tension"])
def test_top_derivative_solves_euler_lagrange(name, rng):
    I = _float(kirchhoff_metric().I)  # noqa: E741
    fn = SE3_FUNCTIONALS[name]
    k = fn.order
    xj = rng.normal(size=(4, 2 * k, 6)) * 0.5
    top = se3_top_derivative(name, I, PARAMS[name])(xj)
    geo = SE3Geometry(I, "longdouble")
    full = np.concatenate([geo.convert(xj), top[:, None, :]], axis=1)
    el = euler_lagrange(se3_lagrangian(name, geo, PARAMS[name]), k, full)
    perturbed = full.copy()
    perturbed[:, 2 * k, 0] += 1
    slope = euler_lagrange(se3_lagrangian(name, geo, PARAMS[name]), k, perturbed) - el
    assert np.abs(slope.astype(float)).max() > 1e-3  # the equation sees the top jet
    assert np.abs(el.astype(float)).max() < 1e-14 * np.abs(slope.astype(float)).max()


def test_parameters_and_shapes_checked():
    with pytest.raises(ValueError, match="needs parameter"):
        se3_top_derivative("cubic_tension", np.eye(6), {})
    with pytest.raises(ValueError, match="unknown SE\\(3\\) functional"):
        se3_rhs("quartic", np.eye(6))
    with pytest.raises(ValueError, match="6x6"):
        SE3Geometry(np.eye(3))
    with pytest.raises(ValueError, match="expected W of shape"):
        se3_rhs("cubic", np.eye(6))(np.eye(4), np.zeros((2, 6)))


# ---------------------------------------------------------------------------
# against the body-frame equations
# ---------------------------------------------------------------------------


def _kirchhoff_geodesic(I: np.ndarray, W0: np.ndarray) -> np.ndarray:  # noqa: E741
    """``W0' = I^-1 ad_{W0}^T I W0`` from Kirchhoff's equations for ``(Pi, P) = I (omega, v)``:
    ``Pi' = Pi x omega + P x v``, ``P' = P x omega``."""
    mu = I @ W0
    Pi, P, om, v = mu[:3], mu[3:], W0[:3], W0[3:]
    return np.linalg.solve(I, np.concatenate([np.cross(Pi, om) + np.cross(P, v), np.cross(P, om)]))


@pytest.mark.parametrize("metric", sorted(METRICS))
def test_geodesic_is_euler_poincare(metric, rng):
    I = _float(METRICS[metric]().I)  # noqa: E741
    g, W = random_states(rng, 1)
    coord = se3_rhs("geodesic", I)(g, W)
    by_hand = np.array([[_kirchhoff_geodesic(I, w[0])] for w in W])
    assert worst_relative(coord, by_hand) < TOL


#: ``quintic`` is ``quintic_tension`` at eps1 = eps2 = 0 and costs as much: under ``slow``.
FAMILIES = [pytest.param(n, marks=pytest.mark.slow) if n == "quintic" else n
            for n in sorted(SE3_FUNCTIONALS)]  # fmt: skip


@pytest.mark.parametrize("metric", sorted(METRICS))
@pytest.mark.parametrize("name", FAMILIES)
def test_coordinates_match_the_generated_system(name, metric, rng):
    m = METRICS[metric]()
    I = _float(m.I)  # noqa: E741
    n = 2 * SE3_FUNCTIONALS[name].order - 1
    g, W = random_states(rng, n, scale=W_SCALE.get(name, 1.0))
    coord = se3_rhs(name, I, PARAMS[name])(g, W)
    g_dot, generated = _generated_rhs(m, name)(g, W)
    err = worst_relative(coord, generated)
    assert err < TOL, f"se3_{name} ({metric}): coordinates and generated differ by {err:.3e}"
    assert np.allclose(g_dot, g @ se3_rt.hat(W[:, 0]), rtol=0, atol=1e-15 * np.abs(g_dot).max())


def test_a_wrong_metric_is_seen(rng):
    """The same comparison with the added mass left out of the coordinate metric fails."""
    m = kirchhoff_metric()
    I = _float(m.I)  # noqa: E741
    wrong = I.copy()
    wrong[3:, 3:] = np.diag(np.diag(I[3:, 3:]))
    g, W = random_states(rng, 3)
    _, generated = _generated_rhs(m, "cubic")(g, W)
    assert worst_relative(se3_rhs("cubic", I)(g, W), generated) < TOL
    assert worst_relative(se3_rhs("cubic", wrong)(g, W), generated) > 1e-3


def test_route_is_independent_of_the_lie_connection():
    """The route's modules import nothing of the Lie algebra, the engine or the jets."""
    import ast

    import sasaki.derive.coordinates.se3_route as route

    for mod in (chart_mod, route):
        tree = ast.parse(open(mod.__file__).read())
        imported = {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        for forbidden in ("lie", "engine", "jets", "so3", "functionals"):
            assert not any(forbidden in m.split(".") for m in imported), (mod.__name__, imported)
