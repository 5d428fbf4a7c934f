"""The SE(3) rescue ladder on data that defeated it: the product guess in the frame that
decouples a metric measured off the body's centre, and the product continuation on
more segments.  Battery problems are rebuilt by ``tests/battery.py`` (seed and index)
and solved without a time limit, so the path the ladder takes does not depend on the
machine's speed."""
from __future__ import annotations

import numpy as np
import pytest
from battery import check_se3, problem_se3
from test_lie_bvp import PRODUCT, TENSIONS, T, _se3_data

import sasaki
from sasaki.bvp.budget import TimeBudget
from sasaki.bvp.problems import get_problem
from sasaki.bvp.product import offset, product_curve, product_metric
from sasaki.bvp.stages import Stage
from sasaki.group import SE3

#: a reference point off the centre of mass of test_lie_bvp's body (m)
C = np.array([0.3, -0.2, 0.5])


def _offset_metric(c: np.ndarray) -> np.ndarray:
    """``S^T diag(J, m I3) S``, ``S = [[1, 0], [hat(c), 1]]``: the product metric measured
    at another point, its rotation and translation coupled."""
    S = np.eye(6)
    S[3:, :3] = sasaki.so3.hat(c)
    return S.T @ PRODUCT @ S


def test_the_offset_of_an_offset_metric_is_its_reference_point():
    I = _offset_metric(C)  # noqa: E741
    assert np.abs(I[:3, 3:]).max() > 0.5  # strongly coupled
    assert np.abs(offset(I) - C).max() <= 1e-14
    assert np.abs(offset(PRODUCT)).max() == 0.0
    # the product metric of an exact product measured elsewhere is itself
    assert np.abs(product_metric(I) - I).max() <= 1e-13


@pytest.mark.parametrize("problem", ["geodesic", "cubic", "cubic_tension", "quintic_tension",
                                     "natural_quintic_tension"])
def test_the_product_guess_is_exact_on_a_coupled_offset_metric(problem):
    """The coupled metric of a product measured off the centre: the product curve meets
    the data and is a trajectory of the SE(3) system of that coupled metric (integrated
    by rk8 from its start it stays on itself to 1e-8)."""
    I = _offset_metric(C)  # noqa: E741
    spec = get_problem(problem, "SE3")
    data = _se3_data(problem)
    curve = product_curve(spec, {"I": I, **TENSIONS.get(problem, {})}, data,
                          TimeBudget(np.inf), sasaki.solve_bvp)
    t = np.linspace(0.0, T, 5)
    Y = curve(t)
    G = SE3()
    assert np.abs(G.element(Y[0]) - data[1]).max() <= 1e-12
    assert np.abs(G.element(Y[-1]) - data[2]).max() <= 1e-9
    W = Y[:, 16:].reshape(len(t), -1, 6)
    if problem != "geodesic":
        assert np.abs(W[0, 0] - data[3]).max() <= 1e-9
        assert np.abs(W[-1, 0] - data[4]).max() <= 1e-9
    if problem == "quintic_tension":
        assert np.abs(W[0, 1] - data[5]).max() <= 1e-9
        assert np.abs(W[-1, 1] - data[6]).max() <= 1e-9
    p = {"I": I, "Iinv": np.linalg.inv(I), **TENSIONS.get(problem, {})}
    for i in range(1, len(t)):
        tr = sasaki.integrate(spec.system, Y[0], t[i], n_steps=400, method="rk8", **p)
        assert np.abs(tr.y1 - Y[i]).max() <= 1e-8, (problem, i)


@pytest.mark.parametrize(("seed", "index", "problem"), [(2026, 3, "quintic_tension"),
                                                        (2026, 4, "quintic_tension"),
                                                        (2026, 0, "cubic_tension")])
def test_battery_problem_solves_by_the_product_continuation(monkeypatch, seed, index,
                                                            problem):
    """Seed 2026 #3 and #4 (quintic in tension, T = 2.7 and 5.5 s on 2 and 3 segments):
    the continuation from the product solution stalled at s = 0.56 and 0.69 on the
    rung's segments and reaches the data on twice as many.  #0 (cubic in tension, a
    metric measured 0.34 m off the centre, coupling blocks to 18 against a rotation
    block of 0.8 to 2.3): from the product curve in the given frame it stalled at s =
    0.31 (0.44 on four times the segments), from the one in the decoupled frame it
    reaches the data.  (The ladder's steps without the direct rung, which now runs
    before it and solves these too: tests/test_se3_direct.py.)"""
    import sasaki.bvp.solve as solve_module
    from sasaki.bvp.ladder import FromGuess, FromProduct

    steps = (FromGuess(Stage.NEWTON), FromProduct())
    monkeypatch.setattr(solve_module, "ladder", lambda continuation=True: steps)
    d, kw = problem_se3(seed, index, problem)
    sol = sasaki.solve_bvp(problem, **d, **kw, tol=1e-10, time_limit=None)
    check_se3(sol, d)
    assert sol.stages[-1].stage is Stage.CONTINUATION_PRODUCT
