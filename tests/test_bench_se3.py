"""The baselines of ``benchmarks/bench_se3.py`` (``benchmarks/baselines/``), checked on
their own terms: closed forms, geodesics, boundary data, and geomstats' measured
conventions. geomstats' checks run only where it is installed (the ``[bench]``
extra)."""
from __future__ import annotations

import functools
import importlib.util
import sys
from pathlib import Path

import numpy as np
import numpy.polynomial.polynomial as P
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from baselines import belta_kumar, cost, naive_spline  # noqa: E402

from sasaki import se3, so3  # noqa: E402
from sasaki.group import SE3  # noqa: E402
from sasaki.lie_flow import integrate_geodesic  # noqa: E402

# a Kirchhoff metric in principal axes: inertia plus added inertia, mass plus an
# anisotropic added mass (rotation and translation couple in its geodesics)
KIRCHHOFF = np.diag([1.0, 2.0, 2.5, 3.0, 6.0, 11.0])


def _spd(rng, n=6):
    A = rng.normal(size=(n, n))
    return A @ A.T + 0.5 * np.eye(n)


def _poly_curve(T=2.0, N=401):
    """A rotation about the body's principal axis e3 by ``theta(t)`` and a
    polynomial world position: ``t``, poses, ``theta``'s and ``p``'s coefficients."""
    t = np.linspace(0.0, T, N)
    th = np.array([0.1, 0.4, -0.3, 0.2])  # theta = sum th_i t^i
    pc = np.array([[0.0, 1.0, -0.5], [0.3, 0.0, 0.2], [0.5, -1.0, 0.1], [0.0, 0.2, 0.3],
                   [-0.05, 0.0, 0.04]])  # p = sum pc_i t^i
    g = np.zeros((N, 4, 4))
    g[:, :3, :3] = so3.exp(P.polyval(t, th)[:, None] * np.array([0.0, 0.0, 1.0]))
    g[:, :3, 3] = P.polyval(t, pc).T
    g[:, 3, 3] = 1.0
    return t, g, th, pc


def test_cost_of_a_decoupled_curve_is_its_closed_form():
    """With I = diag(J, m 1) and a rotation about a principal axis, W1 = (theta'' e3,
    R^T p''): the cost is 1/2 int J33 theta''^2 + m |p''|^2 dt, a polynomial's integral.
    A wrong sign of the connection's term (W1 = v' - omega x v) changes it."""
    J, m = np.diag([1.0, 2.0, 3.0]), 4.0
    I = np.zeros((6, 6))  # noqa: E741
    I[:3, :3], I[3:, 3:] = J, m * np.eye(3)
    t, g, th, pc = _poly_curve()
    dd_th = P.polyder(th, 2)
    dd_p = P.polyder(pc, 2)
    squares = [J[2, 2] * P.polymul(dd_th, dd_th)]
    squares += [m * P.polymul(dd_p[:, i], dd_p[:, i]) for i in range(3)]
    integrand = functools.reduce(P.polyadd, squares)
    F = P.polyint(integrand)
    exact = 0.5 * (P.polyval(t[-1], F) - P.polyval(t[0], F))
    assert cost.acceleration_cost(t, g, I) == pytest.approx(exact, rel=1e-9)


def test_twists_of_a_sampled_curve_are_its_body_twists():
    """omega = theta' e3 and v = R^T p', at every sample, ends included."""
    t, g, th, pc = _poly_curve()
    xi, dxi = cost.twists(t, g)
    R = g[:, :3, :3]
    v = np.einsum("kji,kj->ki", R, P.polyval(t, P.polyder(pc)).T)
    assert np.abs(xi[:, 2] - P.polyval(t, P.polyder(th))).max() < 1e-10
    assert np.abs(xi[:, :2]).max() < 1e-10
    assert np.abs(xi[:, 3:] - v).max() < 1e-10
    assert np.abs(dxi[:, 2] - P.polyval(t, P.polyder(th, 2))).max() < 1e-8


@pytest.mark.parametrize("metric", ["kirchhoff", "spd"])
def test_a_geodesic_costs_nothing_and_another_metrics_geodesic_does(metric):
    """W1 = 0 along a geodesic of I (coupled), to the integration's accuracy; the
    geodesic of another metric from the same start costs a finite amount under I."""
    rng = np.random.default_rng(3)
    I = KIRCHHOFF if metric == "kirchhoff" else _spd(rng)  # noqa: E741
    g0, xi0 = se3.exp(rng.normal(size=6)), rng.normal(size=6)
    geo = integrate_geodesic(SE3(), I, g0, xi0, 2.0, 400)
    other = integrate_geodesic(SE3(), np.eye(6), g0, xi0, 2.0, 400)
    scale = 0.5 * np.einsum("ki,ij,kj->k", geo.xi, I, geo.xi).mean() * 2.0
    assert cost.acceleration_cost(geo.t, geo.g, I) < 1e-12 * scale
    assert cost.acceleration_cost(other.t, other.g, I) > 1e-3 * scale


def test_belta_kumar_meets_the_boundary_data_on_se3():
    rng = np.random.default_rng(5)
    T = 1.5
    g0, gT = se3.exp(rng.normal(size=6)), se3.exp(rng.normal(size=6))
    xi0, xiT = rng.normal(size=6), rng.normal(size=6)
    t = np.linspace(0.0, T, 301)
    g = belta_kumar.belta_kumar_cubic(T, g0, gT, xi0, xiT, KIRCHHOFF, t)
    R = g[:, :3, :3]
    assert np.abs(np.einsum("kji,kjl->kil", R, R) - np.eye(3)).max() < 1e-13
    assert np.linalg.det(R).min() > 0
    assert np.abs(g[0] - g0).max() < 1e-13 and np.abs(g[-1] - gT).max() < 1e-13
    xi, _ = cost.twists(t, g)
    assert np.abs(xi[0] - xi0).max() < 1e-7 and np.abs(xi[-1] - xiT).max() < 1e-7


def test_belta_kumar_without_rotation_is_the_euclidean_cubic():
    """Fixed attitude, a translation only: the projection is exact and the cost is
    that of the Hermite cubic, 1/2 m int |p''|^2 = m (6 |dp - T(v0 + vT)/2|^2 ... )
    computed here from its coefficients."""
    m = 3.0
    I = np.diag([1.0, 1.0, 1.0, m, m, m])  # noqa: E741
    T = 2.0
    R0 = so3.exp(np.array([0.3, -0.2, 0.5]))
    g0, gT = np.eye(4), np.eye(4)
    g0[:3, :3] = gT[:3, :3] = R0
    gT[:3, 3] = [1.0, -2.0, 0.5]
    v0, vT = np.array([0.2, 0.0, 0.1]), np.array([0.0, 0.4, -0.3])
    t = np.linspace(0.0, T, 401)
    g = belta_kumar.belta_kumar_cubic(T, g0, gT, np.r_[0, 0, 0, v0], np.r_[0, 0, 0, vT], I, t)
    assert np.abs(g[:, :3, :3] - R0).max() < 1e-13
    # p(t) = p0 + R0 v0 t + a t^2 + b t^3 with p(T), p'(T) matched
    dp, w0, wT = gT[:3, 3], R0 @ v0, R0 @ vT
    A = np.array([[T**2, T**3], [2 * T, 3 * T**2]])
    a, b = np.linalg.solve(A, np.stack([dp - w0 * T, wT - w0]))
    exact = 0.5 * m * sum((4 * a[i] ** 2 * T + 12 * a[i] * b[i] * T**2 + 12 * b[i] ** 2 * T**3)
                          for i in range(3))
    assert cost.acceleration_cost(t, g, I) == pytest.approx(exact, rel=1e-9)


def test_projection_fixes_rotations_and_takes_the_polar_factor():
    rng = np.random.default_rng(2)
    R = so3.exp(rng.normal(size=(5, 3)))
    Sigma = belta_kumar.second_moment(np.diag([1.0, 2.0, 2.5]))
    assert np.abs(belta_kumar.project(R, Sigma) - R).max() < 1e-14
    S = _spd(rng, 3)
    assert np.abs(belta_kumar.project(R @ S, np.eye(3)) - R).max() < 1e-12
    with pytest.raises(ValueError, match="triangle inequality"):
        belta_kumar.second_moment(np.diag([1.0, 1.0, 3.0]))


def test_naive_spline_interpolates_with_natural_ends():
    rng = np.random.default_rng(4)
    knots = np.array([0.0, 0.7, 1.5, 2.1, 3.0])
    poses = se3.exp(rng.normal(size=(5, 6)))
    g = naive_spline.naive_spline(knots, poses, knots)
    assert np.abs(g - poses).max() < 1e-12
    t = np.linspace(0.0, 3.0, 601)
    g = naive_spline.naive_spline(knots, poses, t)
    h = t[1] - t[0]
    p = g[:, :3, 3]
    for end in (p[:4], p[::-1][:4]):  # p''(end), second order one-sided
        assert np.abs(2 * end[0] - 5 * end[1] + 4 * end[2] - end[3]).max() / h**2 < 1e-3


# --- geomstats (the [bench] extra) -------------------------------------------------

def _geomstats():
    if importlib.util.find_spec("geomstats") is None:  # imported only through load()
        pytest.skip("geomstats is not installed (the [bench] extra)")
    from baselines import geomstats_se3

    return geomstats_se3


def test_geomstats_basis_is_ours_in_our_order():
    gm = _geomstats()
    SpecialEuclidean, _ = gm.load()
    basis = np.asarray(SpecialEuclidean(3).lie_algebra.basis)
    assert np.array_equal(basis, se3.hat(np.eye(6)))


def test_geomstats_exp_with_the_converted_metric_is_the_kirchhoff_geodesic():
    """geomstats' own exp (RK45, rtol 1e-3: 2e-3 off here) lands near the accurate
    geodesic of I with A = S^-1 I S^-1; with I passed unchanged it lands elsewhere
    (the factor 2 of the rotation generators)."""
    gm = _geomstats()
    rng = np.random.default_rng(7)
    g0, xi = se3.exp(rng.normal(size=6)), 0.6 * rng.normal(size=6)
    ref = integrate_geodesic(SE3(), KIRCHHOFF, g0, xi, 1.0, 2000).g[-1]
    assert np.abs(gm.geomstats_exp(g0, xi, KIRCHHOFF) - ref).max() < 1e-2
    SpecialEuclidean, InvariantMetric = gm.load()
    space = SpecialEuclidean(3)
    space.equip_with_metric(InvariantMetric, metric_mat_at_identity=KIRCHHOFF, left=True)
    wrong = np.asarray(space.metric.exp(g0 @ se3.hat(xi), g0))
    assert np.abs(wrong - ref).max() > 5e-2


def test_geomstats_ignores_an_off_diagonal_metric_so_it_is_refused():
    gm = _geomstats()
    rng = np.random.default_rng(8)
    full = _spd(rng)
    with pytest.raises(ValueError, match="diagonal"):
        gm.geomstats_matrix(full)
    SpecialEuclidean, InvariantMetric = gm.load()
    space = SpecialEuclidean(3)
    space.equip_with_metric(InvariantMetric, metric_mat_at_identity=full, left=True)
    from geomstats.numerics.ivp import ScipySolveIVP

    space.metric.exp_solver.integrator = ScipySolveIVP(atol=1e-12, rtol=1e-12, point_ndim=2)
    xi = 0.5 * rng.normal(size=6)
    got = np.asarray(space.metric.exp(se3.hat(xi), np.eye(4)))
    frobenius = integrate_geodesic(SE3(), np.diag([2.0] * 3 + [1.0] * 3), np.eye(4), xi,
                                   1.0, 2000).g[-1]
    assert np.abs(got - frobenius).max() < 1e-9


def test_geomstats_log_converges_on_a_geodesic_and_its_check_sees_a_wrong_twist():
    gm = _geomstats()
    rng = np.random.default_rng(9)
    g0, xi = se3.exp(rng.normal(size=6)), 0.5 * rng.normal(size=6)
    g1 = integrate_geodesic(SE3(), KIRCHHOFF, g0, xi, 1.0, 2000).g[-1]
    twist, ok, seconds = gm.geomstats_log(g0, g1, KIRCHHOFF)
    assert ok and seconds > 0
    assert np.abs(twist - xi).max() < 1e-8
    assert gm.endpoint_error(g0, twist + 1e-4, g1, KIRCHHOFF) > 1e-5
    assert gm.endpoint_error(g0, np.full(6, np.nan), g1, KIRCHHOFF) == np.inf


# --- benchmarks/bench_se3.py: its data and its report without an SE(3) solver --------

def _bench():
    import bench_se3

    return bench_se3


def test_bench_metric_is_a_coupled_diagonal_kirchhoff_body():
    """Diagonal (geomstats takes it), anisotropic in translation (coupled geodesics),
    a body's inertia (Belta-Kumar's second moment exists)."""
    B = _bench()
    I, L = B.kirchhoff()  # noqa: E741
    assert np.array_equal(I, np.diag(np.diag(I))) and L > 0
    assert np.ptp(np.diag(I)[3:]) > 0.1 * np.diag(I)[3:].min()
    belta_kumar.second_moment(I[:3, :3])


def test_bench_pairs_span_rotations_and_translations():
    B = _bench()
    _, L = B.kirchhoff()
    pairs = B.pose_pairs(100, L)
    ang = [np.degrees(np.linalg.norm(so3.log(a[:3, :3].T @ b[:3, :3]))) for a, b in pairs]
    move = [np.linalg.norm(b[:3, 3] - a[:3, 3]) / (2 * L) for a, b in pairs]
    assert 120 < max(ang) <= 150 and min(ang) < 20
    assert 3 < max(move) <= 4
    tw = B.end_twists(100, L)
    assert np.linalg.norm(tw[..., :3], axis=-1).max() <= 1 + 1e-12
    assert np.linalg.norm(tw[..., 3:], axis=-1).max() <= L + 1e-12


def test_bench_report_says_what_was_not_run():
    B = _bench()
    r = dict(date="2026-12-24 11:00 UTC", machine="a CPU, 2 cores", load_start="1.00/1.00/1.00",
             load_end="1.00/1.00/1.00", commit="abc1234", pairs=2, metric=[1.0] * 6, L=0.5,
             why="no generated SE(3) systems",
             geodesic=dict(n=2, ours_ok=0, geomstats_ok=1, both=0, agree_median=np.nan,
                           agree_max=np.nan, same=0, ours_s=np.nan, geomstats_s=0.25,
                           ratio=np.nan))
    text = B.report(r)
    assert "not run (no generated SE(3) systems)" in text and "| 1/2 |" in text
    assert "a CPU, 2 cores" in text and "2026-12-24" in text and "abc1234" in text


def test_bench_speed_takes_the_best_of_repeat_solves(capsys):
    """``--repeat N``: the speed part's times are the best of N solves (its report says
    so); fewer than 1 is a usage error naming the value."""
    B = _bench()
    with pytest.raises(SystemExit) as e:
        B.main(["--parts", "speed", "--repeat", "0"])
    assert e.value.code == 2 and "--repeat 0" in capsys.readouterr().err
    calls = []

    def solve(*a, **k):
        calls.append(k.get("group", "SO3"))

    real = B.solve_bvp
    B.solve_bvp = solve
    try:
        I, L = B.kirchhoff()  # noqa: E741
        s = B.speed(B.pose_pairs(2, L), B.end_twists(2, L), I, n=2, repeat=4)
    finally:
        B.solve_bvp = real
    # per pair, metric and group: one warm-up and 4 timed solves
    assert s["repeat"] == 4 and calls.count("SE3") == calls.count("SO3") == 2 * 2 * 5
    # the two alternating, so that both minima come from the same seconds of the load
    assert calls == ["SE3", "SO3"] * (2 * 2 * 5)
    r = dict(date="2026-12-24 11:00 UTC", machine="a CPU, 2 cores",
             load_start="1.00/1.00/1.00", load_end="1.00/1.00/1.00", commit="abc1234",
             pairs=2, metric=[1.0] * 6, L=0.5, why="", speed=s)
    assert "2 pairs, best of 4 |" in B.report(r)


# --- the judge of benchmarks/bench_se3.py: its own error ---------------------------

def _spinning_geodesic():
    """A geodesic of the bench's metric spinning at about 60 rad/s (the bench's
    solutions spin at up to 240): its start, twist and the two RKMK4 ends at 10,000
    and 20,000 steps (RKMK4's error falls 16-fold between them)."""
    B = _bench()
    I, _ = B.kirchhoff()  # noqa: E741
    g0 = se3.exp(np.array([0.3, -0.2, 0.5, 0.1, 0.4, -0.3]))
    xi = np.array([25.0, -40.0, 35.0, 1.5, -0.8, 1.1])
    ends = [integrate_geodesic(SE3(), I, g0, xi, 1.0, n).g[-1] for n in (10000, 20000)]
    return I, g0, xi, ends


def test_judge_error_is_below_1e_9_where_500_rkmk4_steps_miss_by_far_more():
    """The judge's end pose is RKMK4's converged one within 1e-9 (the two resolutions
    agree to 1e-9, so the finer is within 1e-9 / 15 of the geodesic), and its own
    error estimate says so; the first judge, RKMK4 at 500 steps, misses the same end
    by more than the bench's 1e-6 tolerance."""
    from baselines import geomstats_se3 as gm

    I, g0, xi, (fine, finer) = _spinning_geodesic()  # noqa: E741
    assert np.linalg.norm(se3.log(se3.inverse(fine) @ finer)) < 1e-9
    err, own = gm.judge(g0, xi, finer, I)
    assert err < 1e-9 and own < 1e-9
    coarse = integrate_geodesic(SE3(), I, g0, xi, 1.0, 500).g[-1]
    assert np.linalg.norm(se3.log(se3.inverse(coarse) @ finer)) > gm.ENDPOINT_TOL


def test_judge_fails_a_wrong_twist_and_refuses_a_diverged_one():
    from baselines import geomstats_se3 as gm

    I, g0, xi, (_, finer) = _spinning_geodesic()  # noqa: E741
    assert gm.endpoint_error(g0, xi + 1e-6, finer, I) > gm.ENDPOINT_TOL
    assert gm.judge(g0, np.full(6, 2e4), finer, I) == (np.inf, 0.0)
