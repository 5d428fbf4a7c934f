"""The SE(3) geodesic's first guess (:mod:`sasaki.bvp.geodesic_guess`): the discrete
geodesic of least energy, and the solve it starts landing on the least-energy geodesic
(the log) where Newton from the screw motion or the product curve found a faster one."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import sasaki
from sasaki import se3
from sasaki.bvp import geodesic_guess
from sasaki.bvp.problems import get_problem

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def _bench_pair(index):
    import bench_se3

    I, L = bench_se3.kirchhoff()  # noqa: E741
    g0, g1 = bench_se3.pose_pairs(index + 1, L)[index]
    return I, g0, g1


def _energy(xi, I):  # noqa: E741
    return 0.5 * xi @ I @ xi


def test_discrete_geodesic_of_a_steady_screw_is_that_screw():
    """A rotation about a principal axis with a translation along it is a geodesic of a
    diagonal metric (ad_X^T I X = 0): the discrete path is its one-parameter subgroup."""
    I = np.diag([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])  # noqa: E741
    X = np.array([0.0, 1.3, 0.0, 0.0, -0.7, 0.0])
    g0 = se3.exp(np.array([0.2, -0.1, 0.4, 1.0, 2.0, -0.5]))
    T = 2.0
    g, u = geodesic_guess.discrete_geodesic(T, g0, g0 @ se3.exp(X), I)
    t = np.linspace(0.0, 1.0, geodesic_guess.POSES + 1)
    assert np.abs(g - g0 @ se3.exp(t[:, None] * X)).max() < 1e-12
    assert np.abs(u - X / T).max() < 1e-12


@pytest.mark.parametrize("index, energy", [(0, 331.5), (6, 2245.5)])
def test_bench_geodesic_is_the_least_energy_one(index, energy):
    """Bench pairs 0 and 6: from the screw motion and the product curve Newton found
    geodesics of energy 1.6e5 and 7315 (spinning at 140 and 30 rad/s); the least ones
    have 331.4 (geomstats does not converge there; Newton from the screw motion given
    as ``initial=`` finds it on aaf2df2 too) and 2245.46 (geomstats' converged log)."""
    from baselines.geomstats_se3 import ENDPOINT_TOL, judge

    I, g0, g1 = _bench_pair(index)  # noqa: E741
    sol = sasaki.solve_bvp("geodesic", 1.0, g0, g1, group="SE3", metric=I)
    xi = sol.twist(np.array([0.0]))[0]
    assert judge(g0, xi, g1, I)[0] <= ENDPOINT_TOL
    assert _energy(xi, I) <= energy


@pytest.mark.skipif(importlib.util.find_spec("geomstats") is None,
                    reason="geomstats is not installed (the [bench] extra)")
def test_bench_geodesic_is_geomstats_log_where_that_converges():
    from baselines.geomstats_se3 import geomstats_log

    I, g0, g1 = _bench_pair(6)  # noqa: E741
    twist, ok, _ = geomstats_log(g0, g1, I)
    assert ok
    sol = sasaki.solve_bvp("geodesic", 1.0, g0, g1, group="SE3", metric=I)
    assert np.abs(sol.twist(np.array([0.0]))[0] - twist).max() <= 1e-8


def test_the_callers_own_start_is_kept():
    """``initial=``, ``segments=`` or ``continuation=False`` given: no discrete guess;
    none for a rotation alone (the product guess's own solve) nor another problem."""
    spec = get_problem("geodesic", "SE3")
    data = (1.0, np.eye(4), se3.exp(np.full(6, 0.3)))
    params = {spec.metric: np.eye(6)}
    for initial, segments, cont in ((np.sin, None, True), (None, 3, True),
                                    (None, None, False)):
        assert geodesic_guess.start(spec, data, params, initial, segments, cont) == (
            initial, segments)
    curve, M = geodesic_guess.start(spec, data, params, None, None, True)
    assert M == geodesic_guess.SEGMENTS
    Y = curve(np.array([0.0, 1.0]))
    assert np.abs(Y[0, :16] - np.eye(4).ravel()).max() < 1e-12
    assert np.abs(Y[1, :16] - data[2].ravel()).max() < 1e-12
    rotation = (1.0, np.eye(4), se3.exp(np.array([0.3, 0.2, -0.1, 0.0, 0.0, 0.0])))
    assert geodesic_guess.start(spec, rotation, params, None, None, True) == (None, None)
    cubic = get_problem("cubic", "SE3")
    assert geodesic_guess.start(cubic, data, params, None, None, True) == (None, None)
