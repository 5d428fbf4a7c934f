"""The SE(3) cubic's first solve no dearer than Belta & Kumar's projected cubic, nor than
the product guess (:mod:`sasaki.bvp.least_cost`), on the pairs of
``benchmarks/bench_se3.py --parts cubic`` where Newton from the product guess landed on
a dearer stationary curve; and the product guess's cost in the true metric, the bound
that decides it, against the cost read off its sampled poses alone."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_se3  # noqa: E402
from baselines import cost as costs  # noqa: E402
from baselines.belta_kumar import belta_kumar_cubic  # noqa: E402

from sasaki import se3  # noqa: E402
from sasaki.bvp import solve as solve_module  # noqa: E402
from sasaki.bvp import solve_bvp  # noqa: E402
from sasaki.bvp.budget import TimeBudget  # noqa: E402
from sasaki.bvp.least_cost import curve_cost  # noqa: E402
from sasaki.bvp.product import product_curve  # noqa: E402

T = bench_se3.T_CUBIC
METRIC, L = bench_se3.kirchhoff()
PAIRS, TWISTS = bench_se3.pose_pairs(100, L), bench_se3.end_twists(100, L)
SAMPLES = np.linspace(0.0, T, bench_se3.SAMPLES)
# the bench's pairs where the first solve of 654dbc9 cost more than Belta-Kumar's:
# 27275 against 8753 (#12, a cubic turning 38 rad), 762 against 486 (#81), 4766
# against 3755 (#83)
DEARER = (12, 81, 83)


def _data(k: int) -> tuple:
    return (T, *PAIRS[k], TWISTS[k][0], TWISTS[k][1])


def _sampled_cost(poses) -> float:
    """The benchmark's judge: the cost read off the sampled poses alone."""
    return costs.acceleration_cost(SAMPLES, np.asarray(poses), METRIC)


def _product(k: int | None, name: str = "cubic", data: tuple | None = None,
             metric: np.ndarray = METRIC, eps: float | None = None):
    """``(spec, params, the product curve)`` of pair ``k``'s data (else ``data``)."""
    spec, _ = solve_module._problem(name, "SE3", None)
    data, params, _ = solve_module._boundary(spec, (*(data or _data(k)), None, None),
                                             (metric, eps, None, None), None, None, None, None)
    return spec, params, product_curve(spec, params, data, TimeBudget(20.0), solve_bvp)


@pytest.mark.parametrize("k", DEARER)
def test_first_solve_costs_no_more_than_belta_kumar_where_newton_found_a_dearer_cubic(k):
    pytest.importorskip("casadi")  # the direct rung finds the cheaper cubic
    sol = solve_bvp("cubic", *_data(k), group="SE3", metric=METRIC)
    bk = belta_kumar_cubic(T, *PAIRS[k], TWISTS[k][0], TWISTS[k][1], METRIC, SAMPLES)
    ours = _sampled_cost(sol.pose(SAMPLES))
    assert sol.residual < 1e-8
    assert ours <= _sampled_cost(bk)
    spec, params, curve = _product(k)
    assert ours <= curve_cost(spec, params, curve, T)
    # where Newton's first cubic is the dearer one (12 and 81; on 83 the coarse steps of
    # the metric rate find the cheaper one at once) the cheaper one is returned
    if k != 83:
        assert [r.stage.value for r in sol.stages] == ["newton", "direct"]
        assert [r.chosen for r in sol.stages] == [False, True]


@pytest.mark.parametrize("k", (10, 81))
def test_product_guess_cost_in_the_true_metric_matches_its_sampled_poses(k):
    spec, params, curve = _product(k)
    poses = curve(SAMPLES)[:, :16].reshape(-1, 4, 4)
    assert curve_cost(spec, params, curve, T) == pytest.approx(_sampled_cost(poses), rel=1e-6)
    # the product metric's own jets would not do: the anisotropic mass changes W1
    P = curve.metric
    assert not np.allclose(P, METRIC)
    Y = curve(SAMPLES)
    naive = 0.5 * np.trapezoid(np.einsum("mi,ij,mj->m", Y[:, 22:28], METRIC, Y[:, 22:28]),
                               SAMPLES)
    assert abs(naive / _sampled_cost(poses) - 1.0) > 1e-3


def test_newton_alone_where_its_cubic_costs_less_than_the_product_guess():
    sol = solve_bvp("cubic", *_data(10), group="SE3", metric=METRIC)
    spec, params, curve = _product(10)
    assert sol.cost < curve_cost(spec, params, curve, T)
    assert [r.stage.value for r in sol.stages] == ["newton"]


def test_a_given_initial_curve_keeps_its_branch():
    # the user's initial= chooses the stationary curve: no least-cost check.  On 4x the
    # default coarse steps Newton from the product curve lands on the dearer cubic (on
    # the default ones it fails, and the direct rung rescues the solve)
    spec, params, curve = _product(12)
    sol = solve_bvp("cubic", *_data(12), group="SE3", metric=METRIC,
                    initial=lambda t: curve(t), steps_per_unit=2.0)
    assert [r.stage.value for r in sol.stages] == ["newton"]
    assert sol.cost > curve_cost(spec, params, curve, T)


@pytest.mark.parametrize("name, kw", [("cubic", {}), ("cubic_tension", {"eps": 1.5})])
def test_where_the_product_guess_is_exact_its_cost_is_the_solution_s_and_newton_stands(name, kw):
    # diag(J, m I3): the product curve is the solution, so the two costs agree to the
    # quadratures' error, far inside the check's margin
    I = np.diag([5.46, 20.8, 23.4, 300.0, 300.0, 300.0])  # noqa: E741
    g0 = PAIRS[0][0]
    g1 = g0 @ se3.exp(np.array([1.0, 0.5, -0.7, 2.0, -1.0, 0.5]))
    xi0, xiT = np.array([0.2, 0.0, 0.1, 0.3, 0.0, 0.0]), np.zeros(6)
    sol = solve_bvp(name, T, g0, g1, xi0, xiT, group="SE3", metric=I, **kw)
    spec, params, curve = _product(None, name, (T, g0, g1, xi0, xiT), I, kw.get("eps"))
    assert curve_cost(spec, params, curve, T) == pytest.approx(sol.cost, rel=1e-7)
    assert [r.stage.value for r in sol.stages] == ["newton"]
